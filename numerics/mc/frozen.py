"""The frozen medium with merging: the paper's Psi-Y network (Section 2), in 2-D (discs) or
3-D (spheres), with absorbing or periodic sides (``defects.py``: a chain that leaves one side
enters the other).  In 3-D a split puts both children in one plane through the incoming
direction, at the defect's frozen azimuth, and a merge goes along the 3-D resultant; the
settle kernel is compiled once per dimension (``defects.is_three``).

Defects (``defects.py``) are placed before any chain moves; each defect draws its split
(angles, force weights and mirror side) once, from the scene's law through
``SplitLaw.pool``, so the split belongs to the defect.  A node's output is decided by its
current incoming chains:

* none: free (no output);
* one: split with the defect's frozen split, relative to the incoming direction;
* two or more: merge (the paper's Y): one chain along the resultant of the incoming
  force vectors, with its magnitude.

Whenever a node's incoming set changes, its outputs are deleted (their targets lose an
incoming chain and are recomputed in turn) and new outputs are cast.  Nodes are
processed shallowest first (``"depth"``: a binary heap keyed by the defect's depth z; when
every chain points down each node is then updated once, after all its inputs are final),
by rank (``"rank"``: keyed by 1 + the largest rank among the node's inputs when it is
queued, a topological order of the network as it stands, which upward chains do not
upset), first in, first out (``"fifo"``, breadth first), or, the default,
``"depth-rank-fifo"``: shallowest first for up to ``DEPTH_UPDATES`` updates per defect, then
by rank for ``RANK_UPDATES`` more, then first in, first out, each from the state reached
(shallowest first is 2-10 times cheaper than first in, first out where it settles, and never
settles under a point load in wide boxes, where by rank mostly does; docs/physics.md,
section 6b).  Segments run
from node centre to node centre; chains below the cutoff are dropped (and booked).

Cycles: a chain never interacts with a defect that is one of its own ancestors; it
passes through it.  (The paper says its procedure allows no cycles; this is the rule
that makes that true.)  With merging, ancestry runs through nodes (a merged output
depends on every input); without merging each chain is on its own and its ancestors are
the defects of its lineage.  A sample whose processing has not settled after
``effects.max_events`` node updates is retried in a shuffled order up to
``effects.retries`` times; if it still does not settle it is scored as it stands and
flagged ``unsettled`` (reported with every run, never dropped).

Every order but a retry's is a deterministic map of the network's state, so
a sample that does not settle is either in an exact cycle of states or wandering.  The
settle watches a fingerprint of the state (Brent's cycle search) and, once a period is
confirmed, stops early in the very state the work cap would have reached (the same
network, bit for bit; ``cycle_period`` records the period), or, with ``effects.cycles =
"resolve"``, in the cycle's state with the fewest queued defects, without retries
(``resolved``; still ``unsettled``: that state is not a consistent network).

Locks (``effects.lock_after = L``, off by default).  A stated rule that ends samples the
paper's procedure does not: a defect updated L times keeps, from then on, the type it
has (merge if it has two or more inputs, else split); a locked merge sends on the
resultant of whatever reaches it (one input passes unsplit), a locked split splits each
input on its own.  Force is conserved at every defect, so the ledger closes.  As long as no
defect reaches L updates nothing changes: where the paper's procedure settles with fewer
than L updates per defect, the network is the same, bit for bit.  Locks do not provably
end the procedure, so a defect updated REMOVE_AFTER * L times is removed from the medium
(its inputs are cast again through it): every defect is then updated at most
REMOVE_AFTER * L times, and the procedure ends.  Each sample records the locked defects that
break the paper's rule in the end (``locked``) and the removed ones (``removed``); such a
sample is a network of the lock rule, not of the paper's, and is not ``unsettled``.  What
locks cost where they act (up to a quarter of a sample's defects break the paper's rule,
and at 45 deg most defects are removed) is measured in docs/physics.md, section 6.
"""
from __future__ import annotations

import json
import math
from typing import NamedTuple

import numpy as np

from ..jit import kernel
from ..sampling import W1, W2, child_dirs
from . import network_stats
from .budget import ROWS_PER_DEFECT
from .defects import GIVEN_UP, Medium, cast, is_three, place_defects
from .geometry import BOTTOM, Box, source_chains
from .scene import Scene
from .tallies import ChunkTally

__all__ = ["CHAIN_COLUMNS", "CHAIN_COLUMNS_3D", "DROPPED", "Network", "UNIT", "chain_columns", "chain_slices",
           "simulate_chunk"]

UNIT = 1  # samples per random stream: each sample has its own (see run.py)

# outcome of a settle
SETTLED, UNSETTLED, FULL, CYCLE, LOCKED, PRUNED = 0, 1, 2, 3, 4, 5
#: with ``effects.lock_after = L``, a defect updated REMOVE_AFTER * L times is removed
REMOVE_AFTER = 20
#: ``effects.order = "depth-rank-fifo"`` (the default): shallowest first for up to DEPTH_UPDATES
#: node updates per defect, then by rank for RANK_UPDATES more, then first in, first out, each
#: from the state reached.  Where shallowest first settles it needs 1.3-2 updates per defect
#: (Figure 4's box: 90 % of samples within 2.1); it never settles under a point load in boxes
#: 1000 wide or more, where by rank settles most samples within 6-14 (Figure 5's box at
#: h = 400), against first in, first out's 40-75 (docs/physics.md, section 6b)
DEPTH_UPDATES = 2
RANK_UPDATES = 15
# a chain's target: a defect index >= 0, a wall (-1 - wall index), or dropped by the cutoff
DROPPED = -10
# columns of the chain arrays: integer ``ci`` and float ``cf``
ORIGIN, TARGET, PARENT = range(3)
F, NX, NZ, X0, Z0, X1, Z1 = range(7)
# in 3-D three more float columns, after those of 2-D (so that the helpers that read only
# F, NX, NZ serve both)
NY, Y0, Y1 = range(7, 10)
# the scalar state of a settle (an int64 array, so that the helpers can update it)
N_CHAINS, Q_HEAD, Q_LEN, STAMP, OVERFLOW, BY_DEPTH, START_IGNORE, H_CHAINS, H_RANK, TRACK, REMOVALS, SWITCH, SWITCH_RANK = range(13)
# st[BY_DEPTH] (the name predates the rank order): 0 first in, first out; else the heap's key,
# BY_Z (depth) or BY_RANK
BY_Z, BY_RANK = 1, 2

#: columns of :meth:`Network.chains` (and of the ``network_chains`` tally) in 2-D, and in 3-D
CHAIN_COLUMNS = ("origin", "target", "force", "nx", "nz", "x0", "z0", "x1", "z1")
CHAIN_COLUMNS_3D = ("origin", "target", "force", "nx", "ny", "nz", "x0", "y0", "z0", "x1", "y1", "z1")
C_ORIGIN, C_TARGET, C_FORCE = 0, 1, 2
C_DIR, C_START, C_END = slice(3, 5), slice(5, 7), slice(7, 9)


def chain_slices(dim: int) -> tuple[slice, slice, slice]:
    """The direction, start and end columns of :meth:`Network.chains` in ``dim`` dimensions."""
    return (C_DIR, C_START, C_END) if dim == 2 else (slice(3, 6), slice(6, 9), slice(9, 12))


def chain_columns(dim: int) -> tuple[str, ...]:
    """The column names of :meth:`Network.chains` in ``dim`` dimensions."""
    return CHAIN_COLUMNS if dim == 2 else CHAIN_COLUMNS_3D


def wall_of(target: np.ndarray) -> np.ndarray:
    """Wall index of the chains whose target is a wall (-1 - wall)."""
    return -1 - target


def is_wall(target: np.ndarray) -> np.ndarray:
    return (target < 0) & (target != DROPPED)


class Net(NamedTuple):
    """The network's arrays.  Chains are never reused: ``ci``, ``cf`` (columns ORIGIN..,
    F..), ``alive``; a node's incoming chains form a doubly linked list in arrival order
    (``in_*``), its outputs a singly linked list (``out_*``); queued nodes a ring buffer
    (each node at most once, marked ``dirty``)."""

    ci: np.ndarray
    cf: np.ndarray
    alive: np.ndarray
    in_next: np.ndarray
    in_prev: np.ndarray
    out_next: np.ndarray
    mark: np.ndarray
    in_head: np.ndarray
    in_tail: np.ndarray
    n_in: np.ndarray
    out_head: np.ndarray
    rank: np.ndarray
    queue: np.ndarray
    depth: np.ndarray   # each node's depth z (the key of the depth order)
    rkey: np.ndarray    # by rank: 1 + the largest rank among a node's inputs when it was queued
    dirty: np.ndarray
    seen: np.ndarray
    stack: np.ndarray
    st: np.ndarray


class Locks(NamedTuple):
    """Per defect, the lock rule's state (kept apart from :class:`Net`: carried in the Net
    tuple, these arrays measured about 5 % slower on Figure 4's scene, locks on or off)."""

    updates: np.ndarray  # number of updates so far (counted with lock_after only)
    locked: np.ndarray   # the type once locked: 0 not locked, 1 split, 2 merge
    removed: np.ndarray  # taken out of the medium (the backstop of the lock)


class Network:
    """The Psi-Y network of one sample; ``settle()`` runs the update procedure.

    The procedure itself is compiled: it is sequential by nature, each update depending
    on the last, so it cannot be vectorized.
    """

    def __init__(self, scene: Scene, rng: np.random.Generator, defects: np.ndarray, room: int = 0):
        """``room``: chain rows to start with at least (the room an earlier sample of the same
        scene grew to; it changes no result, only how often a settle is rerun with more)."""
        self.scene, self.box = scene, Box.from_scene(scene)
        m = defects.shape[0]
        self.m = m
        self.src = m  # node index of the source
        self.dim = scene.geometry.dim
        split = scene.law.pool(rng, m, scene.theta_max, self.dim)
        self.medium = Medium.build(defects, scene.medium.defect_radius, self.box, split)
        # a float whatever the scene spelled (an int would compile the settle loop again)
        self.fc = float(scene.effects.cutoff) if scene.effects.small_forces == "cutoff" else 0.0
        self.merging = scene.effects.merging
        _, pos, dirs, f = source_chains(scene, rng, 1)
        # rows (f, nx, nz, x, z), in 3-D followed by (ny, y)
        cols = [f, dirs[:, 0], dirs[:, -1], pos[:, 0], pos[:, -1]]
        self.source = np.column_stack(cols + ([dirs[:, 1], pos[:, 1]] if self.dim == 3 else []))
        # With merging an update emits at most two chains, so sources + 2 max_events chains
        # always suffice; the room is cleared when a settle starts, so small boxes start
        # with less and grow on demand (a settle that runs out is rerun with twice the room)
        cap = scene.effects.max_events
        self._capacity = max(int(min(2 * cap + self.source.shape[0] + 1, ROWS_PER_DEFECT * (m + 1))), room)
        self._state = None

    def settle(self, order_rng: np.random.Generator | None = None) -> tuple[bool, int]:
        """Build the network from scratch; True if it settled within the work cap.

        ``order_rng`` shuffles the processing order (each step takes a random queued
        node instead of the oldest); None is first in, first out.
        """
        seed = -1 if order_rng is None else int(order_rng.integers(2 ** 62))
        while True:
            # a retry (order_rng) is always a shuffled first-in-first-out order: the heap
            # orders are deterministic and would only repeat themselves
            order = self.scene.effects.order
            staged = order == "depth-rank-fifo" and order_rng is None
            heap = 0 if order_rng is not None else {"depth": BY_Z, "rank": BY_RANK, "depth-rank-fifo": BY_Z}.get(order, 0)
            # the update counts at which shallowest first gives way to rank, and rank to first in, first out
            switch = DEPTH_UPDATES * self.m if staged else -1
            switch_rank = (DEPTH_UPDATES + RANK_UPDATES) * self.m if staged else -1
            net = _new_net(self.m, self._capacity, self.medium.pz, heap,
                           self.scene.effects.start_in_disc == "ignore", self.dim, switch, switch_rank)
            # the cycle search starts at a quarter of the cap, so that samples that settle
            # (Figure 4: 99 % within 100 000 updates of a 500 000 cap) do not pay for it
            cap, budget = self.scene.effects.max_events, self.scene.effects.lock_after
            # with locks the state includes the update counts, which the fingerprint
            # leaves out: no cycle search (the locks end the procedure instead)
            search_from = cap // 4 if budget == 0 else cap + 1
            # the order changes at the switch, and with it the map whose cycles are sought
            search_from = max(search_from, switch, switch_rank)
            locks = Locks(np.zeros(self.m, np.int64), np.zeros(self.m, np.int8), np.zeros(self.m, np.bool_))
            status, events, period = _settle(self.medium, net, locks, self.source, self.fc, self.merging, cap, seed,
                                             self.scene.effects.cycles == "resolve", search_from, budget)
            if status != FULL:
                break
            self._capacity *= 2  # the run is deterministic, so a rerun with room is the same run
        self._state, self._locks = net, locks
        self.violations, self.removed = _violations(net.n_in, locks.locked), int(net.st[REMOVALS])
        # a settle that ended by the locks' rule, not the paper's
        if status == SETTLED and self.removed:
            status = PRUNED
        elif status == SETTLED and self.violations:
            status = LOCKED
        # how it ended (SETTLED, UNSETTLED, CYCLE, LOCKED or PRUNED) and the exact
        # cycle's period (0: none found)
        self.status, self.period = int(status), int(period)
        return status == SETTLED, int(events)

    def chains(self) -> np.ndarray:
        """Alive chains, one row each, columns :data:`CHAIN_COLUMNS` (in 3-D :data:`CHAIN_COLUMNS_3D`)."""
        net = self._state
        keep = np.flatnonzero(net.alive[:net.st[N_CHAINS]])
        cf = net.cf[keep]
        if self.dim == 3:   # into the order of CHAIN_COLUMNS_3D
            cf = cf[:, [F, NX, NY, NZ, X0, Y0, Z0, X1, Y1, Z1]]
        return np.concatenate([net.ci[keep, :PARENT].astype(float), cf], axis=1)

    def types(self) -> np.ndarray:
        """Per defect: 0 free, 1 split (one parent), 2 merge (two or more parents)."""
        return np.minimum(self._state.n_in, 2)


def _new_net(m: int, capacity: int, depth: np.ndarray, heap: int, start_ignore: bool, dim: int = 2,
             switch: int = -1, switch_rank: int = -1) -> Net:
    """An empty network; ``heap`` 0 (first in, first out), BY_Z or BY_RANK; ``switch`` and
    ``switch_rank``: the update counts of the staged order's two changes (-1: none)."""
    st = np.zeros(13, np.int64)
    st[BY_DEPTH], st[START_IGNORE], st[SWITCH], st[SWITCH_RANK] = heap, start_ignore, switch, switch_rank
    return Net(ci=np.empty((capacity, 3), np.int64), cf=np.empty((capacity, 7 if dim == 2 else 10)),
               alive=np.zeros(capacity, np.bool_), in_next=np.empty(capacity, np.int64),
               in_prev=np.empty(capacity, np.int64), out_next=np.empty(capacity, np.int64),
               mark=np.zeros(capacity, np.int64), in_head=-np.ones(m, np.int64), in_tail=-np.ones(m, np.int64),
               n_in=np.zeros(m, np.int64), out_head=-np.ones(m + 1, np.int64), rank=np.zeros(m + 1, np.int64),
               queue=np.empty(m + 1, np.int64), depth=depth, rkey=np.zeros(m, np.int64),
               dirty=np.zeros(m, np.bool_),
               seen=np.zeros(m + 1, np.int64), stack=np.empty(capacity + 1, np.int64), st=st)


# Without numba's runtime (``refcounts=False``), and so are the helpers it calls, which are
# compiled with its flags: every helper call, inlined or not, increfs and decrefs each array
# of the Net and Medium tuples it is passed, with atomic instructions that also stall the
# loads around them.  They were 84 % of a settle's time (Figure 5's box at h = 400: 0.52 s
# against 0.083 s a sample, the same networks bit for bit).  The kernel must allocate nothing.
@kernel(refcounts=False)
def _settle(med, net, locks, source, fc, merging, cap, seed, resolve, search_from, budget):  # pragma: no cover - compiled
    """The update procedure of the module docstring, from an empty network ``net``.
    Returns (status, node updates, cycle period); status FULL means the chain arrays were
    too small.  With ``budget > 0`` the locks of the module docstring apply (whether they
    changed the network is read by :meth:`Network.settle`).  In a deterministic order (``seed < 0``) the procedure is a map of the
    network's state, so a state that recurs recurs forever.  From update ``search_from`` on
    the state's fingerprint is watched (Brent's cycle search); once a period is confirmed
    (the state recurs twice more) the run stops in the state the work cap would have
    reached (UNSETTLED: the same network, fewer updates), or with ``resolve`` in the
    state of the cycle with the fewest queued nodes (CYCLE)."""
    # a constant of each compiled version (a 3-D medium is another type): the 2-D kernel
    # has no 3-D branch (read from the medium at run time, it cost Figure 4 about 4 %)
    three = is_three(med)
    m = med.px.shape[0]
    src = m
    st = net.st
    if seed >= 0:
        np.random.seed(seed)
    for s in range(source.shape[0]):
        oy, ny_ = (source[s, 6], source[s, 5]) if three else (0.0, 0.0)
        _emit(med, net, locks.removed, src, source[s, 3], oy, source[s, 4], source[s, 0], source[s, 1], ny_,
              source[s, 2], -1, fc, merging, three)
    events = 0
    # Brent's search for an exact cycle of the state (deterministic orders only): the
    # fingerprint at ``saved`` (``lam`` updates ago) against the present one; a candidate
    # period is accepted when the state recurs twice more after it
    stop, halt, period = cap, -1, 0
    saved, lam, power = np.int64(0), 0, 1
    cand, c_start, c_fp, best_len, best_at = 0, 0, np.int64(0), np.int64(1 << 62), 0
    while st[Q_LEN] > 0:
        if st[OVERFLOW]:
            return FULL, events, period
        if events == halt:
            return CYCLE, events, period
        if seed < 0 and period == 0 and events >= search_from:
            if not st[TRACK]:
                _start_tracking(net, m)
            fp = _fingerprint(net)
            if cand == 0:
                if lam > 0 and fp == saved:
                    cand, c_start, c_fp, best_len, best_at = lam, events, fp, st[Q_LEN], events
                else:
                    if lam == 0 or lam == power:
                        saved, lam, power = fp, 0, 2 * power
                    lam += 1
            else:
                k = events - c_start
                if k < cand and st[Q_LEN] < best_len:
                    best_len, best_at = st[Q_LEN], events
                if k % cand == 0:
                    if fp != c_fp:
                        cand, saved, lam, power = 0, fp, 1, 1   # not a cycle: search on
                    elif k == 2 * cand:
                        period = cand
                        if resolve:
                            # the cycle's state with the fewest queued (not yet consistent)
                            # nodes, at its next recurrence
                            halt = best_at + period * ((events - best_at + period - 1) // period)
                            if halt == events:
                                return CYCLE, events, period
                        else:
                            # the state the work cap would end in recurs within one period
                            stop = events + (cap - events) % period
        if st[BY_DEPTH] and events == st[SWITCH]:
            # the staged order: shallowest first has not settled, so by rank from the state
            # reached; then, if that has not settled either, first in, first out (the heap's
            # array, read in order, is the queue)
            if st[BY_DEPTH] == BY_Z and st[SWITCH_RANK] > events:
                _to_rank(net)
                st[SWITCH] = st[SWITCH_RANK]
            else:
                st[BY_DEPTH], st[Q_HEAD] = 0, 0
        if st[BY_DEPTH]:
            d = _pop_shallowest(net)
        else:
            qh, ql = st[Q_HEAD], st[Q_LEN]
            if seed >= 0 and ql > 1:
                k = (qh + np.random.randint(0, ql)) % (m + 1)
                net.queue[qh], net.queue[k] = net.queue[k], net.queue[qh]
            d = net.queue[qh]
            st[Q_HEAD], st[Q_LEN] = (qh + 1) % (m + 1), ql - 1
        net.dirty[d] = False
        events += 1
        if events > stop:
            return UNSETTLED, cap + 1, period
        if budget > 0:
            if st[REMOVALS] and locks.removed[d]:
                continue
            if locks.updates[d] >= REMOVE_AFTER * budget:
                _remove(med, net, locks, d, fc, merging)
                continue
            if locks.updates[d] >= budget and locks.locked[d] == 0:
                # the type it has now (a defect with no input yet locks as a split)
                locks.locked[d] = 2 if net.n_in[d] >= 2 else 1
            locks.updates[d] += 1
        # the outputs to delete: all of them when merging (the output depends on every
        # input); without merging only the children of chains that have left
        st[STAMP] += 1
        stamp = st[STAMP]
        if not merging:
            c = net.in_head[d]
            while c >= 0:
                net.mark[c] = stamp
                c = net.in_next[c]
        keep_head = -1
        c = net.out_head[d]
        while c >= 0:
            nxt = net.out_next[c]
            if net.alive[c]:
                p = net.ci[c, PARENT]
                if merging or abs(net.mark[p]) != stamp:  # both children of a live chain stay
                    _delete(net, c)
                else:
                    net.out_next[c] = keep_head
                    keep_head = c
                    net.mark[p] = -stamp  # this incoming chain already has its children
            c = nxt
        net.out_head[d] = keep_head
        if net.n_in[d] == 0:
            continue
        r = 0
        c = net.in_head[d]
        while c >= 0:
            r = max(r, net.rank[net.ci[c, ORIGIN]])
            c = net.in_next[c]
        if st[TRACK]:
            st[H_RANK] += _mix((m + 1) * (r + 1) + d) - _mix((m + 1) * net.rank[d] + d)
        net.rank[d] = r + 1
        lk = locks.locked[d] if budget > 0 else 0
        if (not merging or net.n_in[d] == 1 or lk == 1) and lk != 2:
            c = net.in_head[d]
            while c >= 0:
                if merging or net.mark[c] != -stamp:
                    f = net.cf[c, F]
                    ny_, oy = (net.cf[c, NY], med.py[d]) if three else (0.0, 0.0)
                    ax, ay, az, bx, by, bz = child_dirs(net.cf[c, NX], ny_, net.cf[c, NZ], med.split, d, not three)
                    _emit(med, net, locks.removed, d, med.px[d], oy, med.pz[d], f * med.split[W1, d], ax, ay, az, c,
                          fc, merging, three)
                    _emit(med, net, locks.removed, d, med.px[d], oy, med.pz[d], f * med.split[W2, d], bx, by, bz, c,
                          fc, merging, three)
                c = net.in_next[c]
        else:
            rx, ry, rz = 0.0, 0.0, 0.0
            c = net.in_head[d]
            while c >= 0:
                rx += net.cf[c, F] * net.cf[c, NX]
                rz += net.cf[c, F] * net.cf[c, NZ]
                if three:
                    ry += net.cf[c, F] * net.cf[c, NY]
                c = net.in_next[c]
            # (one call site: each inlined _emit costs compile time)
            f = math.sqrt(rx * rx + ry * ry + rz * rz) if three else math.hypot(rx, rz)
            if f > 0:
                oy = med.py[d] if three else 0.0
                _emit(med, net, locks.removed, d, med.px[d], oy, med.pz[d], f, rx / f, ry / f, rz / f, -1, fc,
                      merging, three)
    if st[OVERFLOW]:
        return FULL, events, period
    return SETTLED, events, period


@kernel
def _violations(n_in, locked):  # pragma: no cover - compiled
    """Locked defects whose output breaks the paper's rule in the present state: locked as
    a merge with one input (it passes it on unsplit), or as a split with two or more (it
    splits each instead of merging them)."""
    n = 0
    for d in range(locked.shape[0]):
        lk, k = locked[d], n_in[d]
        if (lk == 2 and k == 1) or (lk == 1 and k >= 2):
            n += 1
    return n


# The per-chain helpers (_emit, _delete, _is_ancestor, and the ray cast) are inlined: a call
# passes the Net and Medium tuples as some 250 scalars, and inlining them took a settled
# Figure 4 sample (h = 400) from 45 ms to 34 ms with identical networks.
@kernel(inline="always")
def _emit(med, net, removed, origin, ox, oy, oz, f, nx_, ny_, nz_, parent, fc, merging, three):  # pragma: no cover
    """Cast a chain from ``origin``; it stops at the first defect that is not one of its
    ancestors (no cycles), at a wall, or at once if below the cutoff.  (``oy``, ``ny_``: read in
    3-D only, ``three``, a constant of each settle kernel.)"""
    st = net.st
    cid = st[N_CHAINS]
    if cid >= net.ci.shape[0]:
        st[OVERFLOW] = 1
        return
    st[N_CHAINS] = cid + 1
    m = med.px.shape[0]
    ci, cf = net.ci, net.cf
    ci[cid, ORIGIN], ci[cid, PARENT] = origin, parent
    cf[cid, F], cf[cid, NX], cf[cid, NZ], cf[cid, X0], cf[cid, Z0] = f, nx_, nz_, ox, oz
    net.alive[cid] = True
    net.out_next[cid] = net.out_head[origin]
    net.out_head[origin] = cid
    if three:
        cf[cid, NY], cf[cid, Y0], cf[cid, Y1] = ny_, oy, oy
    if f < fc:
        ci[cid, TARGET] = DROPPED
        cf[cid, X1], cf[cid, Z1] = ox, oz
        if st[TRACK]:
            st[H_CHAINS] += _chain_hash(net, cid)
        return
    # entry points count from -1 (a chain starting inside a disc ahead of it hits it) or,
    # with start_in_disc = 'ignore', from 0 (only discs entered after the start)
    tmin = 0.0 if st[START_IGNORE] else -1.0
    while True:
        j, te, tw, wall = cast(med, ox, oy, oz, nx_, ny_, nz_, tmin, origin, three)
        if j < 0:
            break
        if st[REMOVALS] and removed[j]:
            tmin = te   # a removed defect is not there
            continue
        if merging:
            # a merged node's output depends on all its inputs: ancestry is through nodes
            if not _is_ancestor(net, j, origin, m):
                break
        elif not _in_lineage(j, parent, ci):
            # without merging every chain is on its own: its ancestors are its lineage
            break
        tmin = te  # pass through an ancestor
    if j >= 0:
        ci[cid, TARGET] = j
        # segments run from centre to centre on the unwrapped line (across a periodic seam
        # the target's image is 2w away from the disc itself)
        x1 = med.px[j]
        if med.periodic:
            x1 += 2 * med.w * round((ox + te * nx_ - x1) / (2 * med.w))
        cf[cid, X1], cf[cid, Z1] = x1, med.pz[j]
        if three:
            y1 = med.py[j]
            if med.periodic:
                y1 += 2 * med.w * round((oy + te * ny_ - y1) / (2 * med.w))
            cf[cid, Y1] = y1
        # append to j's incoming list (arrival order)
        net.in_next[cid], net.in_prev[cid] = -1, net.in_tail[j]
        if net.in_tail[j] >= 0:
            net.in_next[net.in_tail[j]] = cid
        else:
            net.in_head[j] = cid
        net.in_tail[j] = cid
        net.n_in[j] += 1
        _enqueue(net, j)
    elif wall == GIVEN_UP:
        ci[cid, TARGET] = DROPPED
        cf[cid, X1], cf[cid, Z1] = ox, oz
    else:
        ci[cid, TARGET] = -1 - wall
        cf[cid, X1], cf[cid, Z1] = ox + tw * nx_, oz + tw * nz_
        if three:
            cf[cid, Y1] = oy + tw * ny_
    if st[TRACK]:
        st[H_CHAINS] += _chain_hash(net, cid)


@kernel   # not inlined: only the lock rule's backstop calls it, rarely
def _remove(med, net, locks, d, fc, merging):  # pragma: no cover - compiled
    """Take defect d out of the medium: its outputs are deleted and every chain that ends
    at it is cast again from its own origin, now passing through d.  Force is conserved:
    the network stays a network of the remaining defects."""
    locks.removed[d] = True
    net.st[REMOVALS] += 1
    c = net.out_head[d]
    while c >= 0:
        if net.alive[c]:
            _delete(net, c)
        c = net.out_next[c]
    net.out_head[d] = -1
    c = net.in_head[d]
    while c >= 0:
        nxt = net.in_next[c]
        origin, parent = net.ci[c, ORIGIN], net.ci[c, PARENT]
        ox, oz, f, nx_, nz_ = net.cf[c, X0], net.cf[c, Z0], net.cf[c, F], net.cf[c, NX], net.cf[c, NZ]
        oy, ny_ = (net.cf[c, Y0], net.cf[c, NY]) if is_three(med) else (0.0, 0.0)
        _delete(net, c)
        _emit(med, net, locks.removed, origin, ox, oy, oz, f, nx_, ny_, nz_, parent, fc, merging, is_three(med))
        c = nxt


@kernel
def _mix(x):  # pragma: no cover - compiled
    """A 64-bit mixer (splitmix64's finalizer, in wrapping int64 arithmetic)."""
    x = (x ^ (x >> 31)) * 0x3C79AC492BA7B653
    x = (x ^ (x >> 29)) * 0x1C69B3F74AC4AE35
    return x ^ (x >> 32)


@kernel(inline="always")
def _chain_hash(net, c):  # pragma: no cover - compiled
    """Hash of chain c's origin, target, force and direction (their bits to 2^-52)."""
    ci, cf, s = net.ci, net.cf, 4503599627370496.0   # 2^52
    return _mix(ci[c, ORIGIN] * 0x100000001 + ci[c, TARGET] + np.int64(cf[c, F] * s) * 0x2545F4914F6CDD1D
                + np.int64(cf[c, NX] * s) * 0x5851F42D4C957F2D + np.int64(cf[c, NZ] * s) * 0x14057B7EF767814F)


@kernel
def _start_tracking(net, m):  # pragma: no cover - compiled
    """The fingerprint's sums from scratch; _emit, _delete and the updates keep them on."""
    st = net.st
    st[TRACK] = 1
    h = np.int64(0)
    for c in range(st[N_CHAINS]):
        if net.alive[c]:
            h += _chain_hash(net, c)
    st[H_CHAINS] = h
    h = np.int64(0)
    for d in range(m):
        h += _mix((m + 1) * net.rank[d] + d)
    st[H_RANK] = h


@kernel(inline="always")
def _fingerprint(net):  # pragma: no cover - compiled
    """Hash of the settle's state: the alive chains (a sum over them, kept up to date by
    _emit and _delete), the ranks (likewise), the number of queued nodes and the next one.
    (The queued set is left out: kept up to date inside the inlined _enqueue, its sum came
    out wrong, apparently numba's inlining; the chains and ranks that follow from it are in.)"""
    st = net.st
    nxt = net.queue[0] if st[BY_DEPTH] else net.queue[st[Q_HEAD]]
    return st[H_CHAINS] + st[H_RANK] * 0x5851F42D4C957F2D + _mix(nxt * 0x9E3779B1 + st[Q_LEN])


@kernel(inline="always")
def _enqueue(net, j):  # pragma: no cover - compiled
    if not net.dirty[j]:
        st = net.st
        net.dirty[j] = True
        if st[BY_DEPTH] == BY_RANK:
            _rank_key(net, j)
        if st[BY_DEPTH]:
            _push_by_depth(net, j)
        else:
            net.queue[(st[Q_HEAD] + st[Q_LEN]) % net.queue.shape[0]] = j
            st[Q_LEN] += 1


@kernel(inline="always")
def _rank_key(net, j):  # pragma: no cover - compiled
    """The rank node j would have if updated now (1 + its inputs' largest origin rank): by
    rank a node comes after every node it hangs from in the network as it stands, a
    topological order of it, whatever the chains' directions."""
    r = 0
    c = net.in_head[j]
    while c >= 0:
        r = max(r, net.rank[net.ci[c, ORIGIN]])
        c = net.in_next[c]
    net.rkey[j] = r + 1


@kernel
def _to_rank(net):  # pragma: no cover - compiled
    """Re-key the queued nodes by rank and rebuild the heap (the staged order's first change)."""
    st = net.st
    n = st[Q_LEN]
    # into the ancestor search's stack, idle here: the settle allocates nothing (it runs
    # without numba's runtime, see _settle)
    queued = net.stack
    for i in range(n):
        queued[i] = net.queue[i]
    st[Q_LEN] = 0
    st[BY_DEPTH] = BY_RANK
    for i in range(n):
        _rank_key(net, queued[i])
        _push_by_depth(net, queued[i])


@kernel(inline="always")
def _before(net, a, b):  # pragma: no cover - compiled
    """Heap order: by rank (if so ordered), then the shallower node, then the index (so the
    order is total)."""
    if net.st[BY_DEPTH] == BY_RANK:
        ra, rb = net.rkey[a], net.rkey[b]
        if ra != rb:
            return ra < rb
    da, db = net.depth[a], net.depth[b]
    return da < db or (da == db and a < b)


@kernel
def _push_by_depth(net, j):  # pragma: no cover - compiled
    """Insert j in the binary heap net.queue[:Q_LEN] keyed by depth."""
    q, st = net.queue, net.st
    i = st[Q_LEN]
    st[Q_LEN] = i + 1
    while i > 0:
        p = (i - 1) // 2
        if not _before(net, j, q[p]):
            break
        q[i] = q[p]
        i = p
    q[i] = j


@kernel
def _pop_shallowest(net):  # pragma: no cover - compiled
    """Remove and return the shallowest queued node."""
    q, st = net.queue, net.st
    top = q[0]
    n = st[Q_LEN] - 1
    st[Q_LEN] = n
    if n > 0:
        last = q[n]
        i = 0
        while True:
            c = 2 * i + 1
            if c >= n:
                break
            if c + 1 < n and _before(net, q[c + 1], q[c]):
                c += 1
            if not _before(net, q[c], last):
                break
            q[i] = q[c]
            i = c
        q[i] = last
    return top


@kernel(inline="always")
def _delete(net, c):  # pragma: no cover - compiled
    """Delete chain c: its target loses an incoming chain and is queued for an update."""
    net.alive[c] = False
    if net.st[TRACK]:
        net.st[H_CHAINS] -= _chain_hash(net, c)
    t = net.ci[c, TARGET]
    if t < 0:
        return
    p, q = net.in_prev[c], net.in_next[c]
    if p >= 0:
        net.in_next[p] = q
    else:
        net.in_head[t] = q
    if q >= 0:
        net.in_prev[q] = p
    else:
        net.in_tail[t] = p
    net.n_in[t] -= 1
    _enqueue(net, t)


@kernel
def _in_lineage(j, parent, ci):  # pragma: no cover - compiled
    """Is defect j the origin of chain ``parent`` or of one of its forebears?"""
    p = parent
    while p >= 0:
        if ci[p, ORIGIN] == j:
            return True
        p = ci[p, PARENT]
    return False


@kernel(inline="always")
def _is_ancestor(net, j, node, m):  # pragma: no cover - compiled
    """Is defect j upstream of ``node`` (through alive incoming chains)?

    Pruned by rank (1 + the largest rank of a node's parents, set when the node is
    updated): an ancestor has a smaller rank.  Ranks can be stale while nodes wait in
    the queue, but in a settled network every node was updated after its inputs last
    changed, so ranks grow along every chain and no cycle can remain.
    """
    if net.out_head[j] < 0:
        # a defect that has never emitted a chain is nobody's ancestor.  (Not only the free
        # ones: shallowest first reaches deeper targets before they are updated, and their
        # rank 0 would prune nothing, a search of the whole cone above ``node``: in the 3-D
        # layer at h = 400 that made an update cost 260 us, against 12 us at h = 200.)
        return False
    rj = net.rank[j]
    if rj >= net.rank[node]:
        return False
    net.st[STAMP] += 1
    stamp = net.st[STAMP]
    stack = net.stack
    top = 0
    stack[0] = node
    while top >= 0:
        k = stack[top]
        top -= 1
        if k == j:
            return True
        if k == m or net.seen[k] == stamp or net.rank[k] <= rj:
            continue
        net.seen[k] = stamp
        c = net.in_head[k]
        while c >= 0:
            top += 1
            stack[top] = net.ci[c, ORIGIN]
            c = net.in_next[c]
    return False


#: the chain rows the last sample of each scene grew to, in this process (by the scene's
#: JSON): a worker's next chunk of the same run starts with them
_ROOM: dict[str, int] = {}


def simulate_chunk(scene: Scene, rngs: list, n_samples: int) -> dict:
    """``n_samples`` frozen samples, one after the other, sample k from ``rngs[k]``."""
    tally = ChunkTally(scene, n_samples, UNIT)
    box = Box.from_scene(scene)
    dirs, start, end = chain_slices(box.dim)
    unsettled = np.zeros(n_samples, bool)
    retried = np.zeros(n_samples, np.int64)
    period = np.zeros(n_samples, np.int64)
    resolved = np.zeros(n_samples, bool)
    locked = np.zeros(n_samples, np.int64)
    removed = np.zeros(n_samples, np.int64)
    differs = np.zeros(n_samples, bool)
    delta_bottom = np.zeros(n_samples)
    delta_integral = np.zeros(n_samples)
    extra = {}
    stats = {key: [] for key in network_stats.KEYS} if scene.tallies.merging_stats else None
    # Without merging a settle can outgrow the first room (an update emits two chains per
    # input): Figure 4's box at h = 400 casts about 500 000 chains into 400 000 rows, and the
    # rerun with twice the room cost 35-40 % of each sample.  The next sample starts with the
    # room the last one grew to, and so does the process's next chunk of the same scene.
    key = json.dumps(scene.to_dict(), sort_keys=True, default=str)
    room = _ROOM.get(key, 0)
    for k in range(n_samples):
        rng = rngs[k]
        defects = place_defects(rng, box.half_width, box.height, scene.medium.defect_density,
                                scene.medium.defect_radius, box.periodic, scene.medium.discs == "inside", box.dim)
        net = Network(scene, rng, defects, room)
        ok, events = net.settle()
        period[k] = net.period
        resolved[k] = net.status == CYCLE
        tries = 0
        while not ok and not resolved[k] and tries < scene.effects.retries:
            tries += 1
            ok, events = net.settle(np.random.default_rng(rng.integers(2 ** 63)))
        # a network of the lock rule is consistent (its ledger closes): not unsettled
        unsettled[k], retried[k] = not ok and net.status not in (LOCKED, PRUNED), tries
        locked[k], removed[k] = net.violations, net.removed
        room = _ROOM[key] = net._capacity
        ch = net.chains()
        _score(tally, k, ch, net.src, box)
        if tally.fields_on:
            live = ch[ch[:, C_TARGET] != DROPPED]
            seg = live[:, end] - live[:, start]
            ell = np.hypot(seg[:, 0], seg[:, 1]) if box.dim == 2 else np.linalg.norm(seg, axis=1)
            tally.track(np.full(live.shape[0], k), live[:, start], live[:, dirs], live[:, C_FORCE], ell, rng)
        tally.n_events[k] = events
        if stats is not None:
            one = network_stats.sample_stats(ch, chain_columns(box.dim), defects, net._state.n_in,
                                             scene.geometry.width, box.height, scene.tallies.field_cells[1],
                                             -1 - BOTTOM)
            for key in stats:
                stats[key].append(one[key])
        if scene.tallies.network and k == 0:
            extra = {"network_chains": ch, "network_defects": defects, "network_types": net.types()}
        if scene.tallies.order_check and ok:
            # settle() rebuilds from scratch, so the same network is simply rerun shuffled
            base = _bottom_of(ch, scene, net.src)
            ok2, _ = net.settle(np.random.default_rng(rng.integers(2 ** 63)))
            ch2 = net.chains()
            b2 = _bottom_of(ch2, scene, net.src)
            delta_bottom[k] = float(np.max(np.abs(base - b2))) if ok2 else np.nan
            delta_integral[k] = float(np.sum(b2) - np.sum(base)) if ok2 else np.nan
            differs[k] = ok2 and (ch.shape != ch2.shape or delta_bottom[k] > 1e-12)
    out = tally.result()
    out["unsettled"], out["retried"] = unsettled, retried
    out["cycle_period"], out["resolved"] = period, resolved
    if scene.effects.lock_after:
        out["locked"], out["removed"] = locked, removed
    if tally.fields_on:
        # every sample's sigma_xx and sigma_zz per depth row (summed across), so that
        # ratios can be formed from the settled samples alone: (n, 2, nz)
        f = tally.fields.reshape(n_samples, 6, tally.nz, tally.nx).sum(axis=3)
        out["row_sigma"] = f[:, [3, 5], :]
    if stats is not None:
        out.update({key: np.array(v) for key, v in stats.items()})
    if scene.tallies.order_check:
        out["order_differs"], out["order_delta_bottom"] = differs, delta_bottom
        out["order_delta_integral"] = delta_integral
    out.update(extra)
    return out


def _score(tally: ChunkTally, k: int, ch: np.ndarray, src: int, box: Box) -> None:
    """Book sample k: applied force (the source's chains), walls, cutoff losses."""
    sid = np.full(ch.shape[0], k)
    dirs, _, end_cols = chain_slices(box.dim)
    fn = ch[:, C_FORCE, None] * ch[:, dirs]
    from_src = ch[:, C_ORIGIN] == src
    tally.applied(sid[from_src], fn[from_src])
    walls = is_wall(ch[:, C_TARGET])
    dropped = ch[:, C_TARGET] == DROPPED
    if np.any(walls):
        end = ch[walls, end_cols]
        if box.periodic:   # an exit across the seam is binned where it really is
            end = end.copy()
            end[:, :-1] = (end[:, :-1] + box.half_width) % (2 * box.half_width) - box.half_width
        tally.absorbed(k, wall_of(ch[walls, C_TARGET]).astype(np.intp), end, ch[walls, dirs],
                       ch[walls, C_FORCE])
    if np.any(dropped):
        tally.dropped(sid[dropped], fn[dropped])
    tally.close(k)


def _bottom_of(ch: np.ndarray, scene: Scene, src: int) -> np.ndarray:
    t = ChunkTally(scene, 1, keep_rows=True)
    _score(t, 0, ch, src, Box.from_scene(scene))
    return t.bottom[0] if t.bins else np.zeros(1)
