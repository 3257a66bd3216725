"""The frozen medium with merging: the paper's Psi-Y network (Section 2), in 2-D.

Defects are non-overlapping discs of radius a, placed by random sequential addition at
density rho_d before any chain moves; each defect draws its split angles (and the side
of its first child) once, from the scene's law (``numerics.laws``), so the angles belong
to the defect.  A node's output is decided by its current incoming chains:

* none: free (no output);
* one: split with the defect's frozen angles, relative to the incoming direction;
* two or more: merge (the paper's Y): one chain along the resultant of the incoming
  force vectors, with its magnitude.

Whenever a node's incoming set changes, its outputs are deleted (their targets lose an
incoming chain and are recomputed in turn) and new outputs are cast.  Nodes are
processed first in, first out (breadth first; the notes measured depth first to cost far
more).  Segments run from node centre to node centre: a chain hits a defect when its
line passes within a of the centre; chains below the cutoff are dropped (and booked).

Cycles: a chain never interacts with a defect that is one of its own ancestors; it
passes through it.  (The paper says its procedure allows no cycles; this is the rule
that makes that true.)  With merging, ancestry runs through nodes (a merged output
depends on every input); without merging each chain is on its own and its ancestors are
the defects of its lineage.  A sample whose processing has not settled after
``effects.max_events`` node updates is retried in a shuffled order up to
``effects.retries`` times; if it still does not settle it is scored as it stands and
flagged ``unsettled`` (reported with every run, never dropped).
"""
from __future__ import annotations

import math
import numba
import numpy as np

from .geometry import Box
from .scene import Scene
from .tallies import ChunkTally

NO_HIT = -1


# defects ----------------------------------------------------------------------
def place_defects(rng: np.random.Generator, half_width: float, height: float, density: float,
                  radius: float) -> np.ndarray:
    """Random sequential addition of non-overlapping discs, centres in the box.

    The number of discs is Poisson(density * area); candidates that overlap an already
    placed disc are rejected and redrawn.
    """
    area = 2 * half_width * height
    n = rng.poisson(density * area)
    return _rsa(rng.random((4 * n + 64, 2)), n, half_width, height, radius)


@numba.njit(cache=True)
def _rsa(u, n, w, h, a):  # pragma: no cover - compiled
    cell = 2.0 * a
    nx = int(math.ceil(2 * w / cell)) + 1
    nz = int(math.ceil(h / cell)) + 1
    head = -np.ones(nx * nz, np.int64)
    nxt = -np.ones(n, np.int64)
    out = np.empty((n, 2))
    k = 0
    for c in range(u.shape[0]):
        if k == n:
            break
        x = -w + 2 * w * u[c, 0]
        z = h * u[c, 1]
        ix, iz = int((x + w) / cell), int(z / cell)
        ok = True
        for jx in range(max(ix - 1, 0), min(ix + 2, nx)):
            for jz in range(max(iz - 1, 0), min(iz + 2, nz)):
                p = head[jz * nx + jx]
                while p >= 0:
                    dx, dz = out[p, 0] - x, out[p, 1] - z
                    if dx * dx + dz * dz < 4 * a * a:
                        ok = False
                    p = nxt[p]
        if ok:
            out[k, 0], out[k, 1] = x, z
            cidx = iz * nx + ix
            nxt[k] = head[cidx]
            head[cidx] = k
            k += 1
    return out[:k]


class Grid:
    """Each disc listed in every cell its disc overlaps, so a ray checks only the cells
    it crosses (CSR arrays for the compiled ray cast)."""

    def __init__(self, pos: np.ndarray, radius: float, half_width: float, height: float, cell: float = 4.0):
        self.cell, self.w, self.h = cell, half_width, height
        self.nx = int(math.ceil(2 * half_width / cell))
        self.nz = int(math.ceil(height / cell))
        ids, cells = [], []
        for dx in (-radius, radius):
            for dz in (-radius, radius):
                ix = np.clip(((pos[:, 0] + dx + half_width) / cell).astype(np.int64), 0, self.nx - 1)
                iz = np.clip(((pos[:, 1] + dz) / cell).astype(np.int64), 0, self.nz - 1)
                cells.append(iz * self.nx + ix)
                ids.append(np.arange(pos.shape[0]))
        cells, ids = np.concatenate(cells), np.concatenate(ids)
        # distinct (cell, disc) pairs in (cell, disc) order, through one integer key:
        # np.unique(..., axis=0) on the pairs took 6-10 % of a Figure 4 sample
        n = max(pos.shape[0], 1)
        key = np.unique(cells * n + ids)
        self.start = np.searchsorted(key // n, np.arange(self.nx * self.nz + 1)).astype(np.int64)
        self.items = (key % n).astype(np.int64)


@numba.njit(cache=True)
def ray_cast(ox, oz, nx_, nz_, tmin, exclude, px, pz, a, start, items, cell, w, h, gnx, gnz):  # pragma: no cover
    """First disc whose entry point lies beyond ``tmin`` along the ray, and the distance
    to the walls.  Returns (index or -1, entry distance, wall distance, wall index)."""
    # walls: 0 top, 1 bottom, 2 left, 3 right
    tw, wall = 1e300, -1
    if nz_ < 0:
        t = -oz / nz_
        if t < tw:
            tw, wall = t, 0
    if nz_ > 0:
        t = (h - oz) / nz_
        if t < tw:
            tw, wall = t, 1
    if nx_ < 0:
        t = (-w - ox) / nx_
        if t < tw:
            tw, wall = t, 2
    if nx_ > 0:
        t = (w - ox) / nx_
        if t < tw:
            tw, wall = t, 3
    if tw < 0:
        tw = 0.0
    # cell walk (Amanatides-Woo)
    ix = min(max(int((ox + w) / cell), 0), gnx - 1)
    iz = min(max(int(oz / cell), 0), gnz - 1)
    sx = 1 if nx_ > 0 else -1
    sz = 1 if nz_ > 0 else -1
    if nx_ != 0:
        bx = (-w + (ix + (1 if nx_ > 0 else 0)) * cell - ox) / nx_
        dx = cell / abs(nx_)
    else:
        bx, dx = 1e300, 1e300
    if nz_ != 0:
        bz = ((iz + (1 if nz_ > 0 else 0)) * cell - oz) / nz_
        dz = cell / abs(nz_)
    else:
        bz, dz = 1e300, 1e300
    best, bt = -1, 1e300
    while True:
        c = iz * gnx + ix
        for q in range(start[c], start[c + 1]):
            j = items[q]
            if j == exclude:
                continue
            rx, rz = px[j] - ox, pz[j] - oz
            tc = rx * nx_ + rz * nz_
            d2 = rx * rx + rz * rz - tc * tc
            if d2 < a * a and tc > 0:
                te = tc - math.sqrt(a * a - d2)
                if te > tmin and te < bt:
                    best, bt = j, te
        t_next = min(bx, bz)
        if best >= 0 and bt <= t_next:
            break
        if t_next >= tw:
            break
        if bx < bz:
            ix += sx
            bx += dx
            if ix < 0 or ix >= gnx:
                break
        else:
            iz += sz
            bz += dz
            if iz < 0 or iz >= gnz:
                break
    if best >= 0 and bt < tw:
        return best, bt, tw, wall
    return -1, 1e300, tw, wall


# chain status in the compiled core
SETTLED, UNSETTLED, FULL = 0, 1, 2
DROPPED = -10  # target of a chain dropped by the cutoff (walls are -1 - wall index)


def source_rows(scene: Scene, rng: np.random.Generator) -> np.ndarray:
    """The source's chains as rows (f, nx, nz, x, z): two chains at +-theta0 or one
    vertical chain from the top centre, or a uniform load, a comb of vertical chains
    ``source.spacing`` apart at a random offset, sharing the force equally (merging
    makes the frozen model nonlinear, so a uniform load is not one chain at a random x)."""
    th0, F = scene.theta0, scene.source.force
    kind = scene.source.kind
    if kind == "two-chains":
        return np.array([[F / (2 * math.cos(th0)), sgn * math.sin(th0), math.cos(th0), 0.0, 0.0]
                         for sgn in (1.0, -1.0)])
    if kind == "vertical":
        return np.array([[F, 0.0, 1.0, 0.0, 0.0]])
    w, sp = scene.geometry.width / 2, scene.source.spacing
    x = np.arange(-w + sp * rng.random(), w, sp)
    rows = np.zeros((x.size, 5))
    rows[:, 0], rows[:, 2], rows[:, 3] = F / x.size, 1.0, x
    return rows


class Network:
    """The Psi-Y network of one sample; ``settle()`` runs the update procedure.

    The procedure itself is ``_settle`` (compiled): it is sequential by nature, each
    update depending on the last, so it cannot be vectorized.
    """

    def __init__(self, scene: Scene, rng: np.random.Generator, defects: np.ndarray):
        self.scene, self.box = scene, Box.from_scene(scene)
        self.a = scene.medium.defect_radius
        self.px = np.ascontiguousarray(defects[:, 0])
        self.pz = np.ascontiguousarray(defects[:, 1])
        m = defects.shape[0]
        self.m = m
        self.src = m  # node index of the source
        self.grid = Grid(defects, self.a, self.box.half_width, self.box.height)
        # the defect's frozen split: cos, sin of its two angles, force weights, mirror side
        pool = scene.law.pool(rng, m, scene.theta_max, 2)
        self.trig = np.ascontiguousarray(pool[:4].T)
        self.w = np.ascontiguousarray(pool[4:6].T)
        self.side = np.ascontiguousarray(pool[6])
        self.fc = scene.effects.cutoff if scene.effects.small_forces == "cutoff" else 0.0
        self.merging = scene.effects.merging
        self.source = source_rows(scene, rng)
        # chains are never reused, and a run that outgrows its arrays is rerun with twice
        # the room (16 (m + 1) made a quarter of Figure 4's samples run twice).  With
        # merging an update emits at most two chains, so sources + 2 max_events is enough;
        # untouched room costs no memory, but alive and mark are cleared (9 bytes a chain),
        # hence at most 256 (m + 1) to start with (small boxes)
        cap = scene.effects.max_events
        self._capacity = int(min(2 * cap + self.source.shape[0] + 1, 256 * (m + 1)))
        self._state = None

    def settle(self, order_rng: np.random.Generator | None = None) -> tuple[bool, int]:
        """Build the network from scratch; True if it settled within the work cap.

        ``order_rng`` shuffles the processing order (each step takes a random queued
        node instead of the oldest); None is first in, first out.
        """
        seed = -1 if order_rng is None else int(order_rng.integers(2 ** 62))
        g = self.grid
        while True:
            state = _settle(self.px, self.pz, self.a, self.trig, self.w, self.side, self.source,
                            self.fc, self.merging, self.scene.effects.max_events, seed, self._capacity,
                            g.start, g.items, g.cell, g.w, g.h, g.nx, g.nz)
            if state[0] != FULL:
                break
            self._capacity *= 2  # the run is deterministic, so a rerun with room is the same run
        self._state = state
        return state[0] == SETTLED, int(state[1])

    def chains(self) -> np.ndarray:
        """Alive chains as an array: origin, target, f, nx, nz, x0, z0, x1, z1."""
        _, _, n, ci, cf, alive, _ = self._state
        keep = np.flatnonzero(alive[:n])
        return np.concatenate([ci[keep, :2].astype(float), cf[keep]], axis=1)

    def types(self) -> np.ndarray:
        """Per defect: 0 free, 1 split (one parent), 2 merge (two or more parents)."""
        return np.minimum(self._state[6], 2)


@numba.njit(cache=True)
def _settle(px, pz, a, trig, wgt, side, source, fc, merging, cap, seed, capacity,
            start, items, cell, w, h, gnx, gnz):  # pragma: no cover - compiled
    """The update procedure of the module docstring, from an empty network.

    Chains live in flat arrays: ``ci`` = (origin, target, parent chain), ``cf`` = (f, nx,
    nz, x0, z0, x1, z1).  Incoming chains of a node form a doubly linked list in arrival
    order, outputs a singly linked list; queued nodes a ring buffer (each node at most
    once, marked dirty).  Returns (status, events, chains made, ci, cf, alive, incoming counts);
    status FULL means ``capacity`` chains were not enough.
    """
    m = px.shape[0]
    src = m
    ci = np.empty((capacity, 3), np.int64)
    cf = np.empty((capacity, 7))
    alive = np.zeros(capacity, np.bool_)
    in_next = np.empty(capacity, np.int64)
    in_prev = np.empty(capacity, np.int64)
    out_next = np.empty(capacity, np.int64)
    mark = np.zeros(capacity, np.int64)
    in_head = -np.ones(m, np.int64)
    in_tail = -np.ones(m, np.int64)
    n_in = np.zeros(m, np.int64)
    out_head = -np.ones(m + 1, np.int64)
    rank = np.zeros(m + 1, np.int64)
    queue = np.empty(m + 1, np.int64)
    dirty = np.zeros(m, np.bool_)
    seen = np.zeros(m + 1, np.int64)
    stack = np.empty(capacity + 1, np.int64)
    if seed >= 0:
        np.random.seed(seed)
    # scalar state in small arrays so the helpers can update it
    st = np.zeros(5, np.int64)  # 0 chains, 1 queue head, 2 queue length, 3 stamp, 4 overflow
    for s in range(source.shape[0]):
        _emit(src, source[s, 3], source[s, 4], source[s, 0], source[s, 1], source[s, 2], -1, px, pz, a, fc, ci, cf, alive,
              in_next, in_prev, in_head, in_tail, n_in, out_next, out_head, rank, queue, dirty,
              seen, stack, st, merging, start, items, cell, w, h, gnx, gnz)
    events = 0
    while st[2] > 0:
        if st[4]:
            return FULL, events, st[0], ci, cf, alive, n_in
        qh, ql = st[1], st[2]
        if seed >= 0 and ql > 1:
            k = (qh + np.random.randint(0, ql)) % (m + 1)
            queue[qh], queue[k] = queue[k], queue[qh]
        d = queue[qh]
        st[1], st[2] = (qh + 1) % (m + 1), ql - 1
        dirty[d] = False
        events += 1
        if events > cap:
            return UNSETTLED, events, st[0], ci, cf, alive, n_in
        # the outputs to delete: all of them when merging (the output depends on every
        # input); without merging only the children of chains that have left
        st[3] += 1
        stamp = st[3]
        if not merging:
            c = in_head[d]
            while c >= 0:
                mark[c] = stamp
                c = in_next[c]
        keep_head = -1
        c = out_head[d]
        while c >= 0:
            nxt = out_next[c]
            if alive[c]:
                p = ci[c, 2]
                if merging or abs(mark[p]) != stamp:  # both children of a live chain stay
                    _delete(c, ci, alive, in_next, in_prev, in_head, in_tail, n_in, queue, dirty, st)
                else:
                    out_next[c] = keep_head
                    keep_head = c
                    mark[p] = -stamp  # this incoming chain already has its children
            c = nxt
        out_head[d] = keep_head
        if n_in[d] == 0:
            continue
        r = 0
        c = in_head[d]
        while c >= 0:
            r = max(r, rank[ci[c, 0]])
            c = in_next[c]
        rank[d] = r + 1
        if not merging or n_in[d] == 1:
            c = in_head[d]
            while c >= 0:
                if merging or mark[c] != -stamp:
                    f, nx_, nz_ = cf[c, 0], cf[c, 1], cf[c, 2]
                    sd = side[d]
                    qx, qz = -nz_ * sd, nx_ * sd  # perpendicular, mirrored per defect
                    c1, s1, c2, s2 = trig[d, 0], trig[d, 1], trig[d, 2], trig[d, 3]
                    _emit(d, px[d], pz[d], f * wgt[d, 0], c1 * nx_ + s1 * qx, c1 * nz_ + s1 * qz, c, px, pz, a, fc, ci, cf,
                          alive, in_next, in_prev, in_head, in_tail, n_in, out_next, out_head, rank, queue,
                          dirty, seen, stack, st, merging, start, items, cell, w, h, gnx, gnz)
                    _emit(d, px[d], pz[d], f * wgt[d, 1], c2 * nx_ - s2 * qx, c2 * nz_ - s2 * qz, c, px, pz, a, fc, ci, cf,
                          alive, in_next, in_prev, in_head, in_tail, n_in, out_next, out_head, rank, queue,
                          dirty, seen, stack, st, merging, start, items, cell, w, h, gnx, gnz)
                c = in_next[c]
        else:
            rx, rz = 0.0, 0.0
            c = in_head[d]
            while c >= 0:
                rx += cf[c, 0] * cf[c, 1]
                rz += cf[c, 0] * cf[c, 2]
                c = in_next[c]
            f = math.hypot(rx, rz)
            if f > 0:
                _emit(d, px[d], pz[d], f, rx / f, rz / f, -1, px, pz, a, fc, ci, cf, alive, in_next, in_prev, in_head,
                      in_tail, n_in, out_next, out_head, rank, queue, dirty, seen, stack, st,
                      merging, start, items, cell, w, h, gnx, gnz)
    if st[4]:
        return FULL, events, st[0], ci, cf, alive, n_in
    return SETTLED, events, st[0], ci, cf, alive, n_in


@numba.njit(cache=True)
def _emit(origin, ox, oz, f, nx_, nz_, parent, px, pz, a, fc, ci, cf, alive, in_next, in_prev, in_head, in_tail,
          n_in, out_next, out_head, rank, queue, dirty, seen, stack, st, merging,
          start, items, cell, w, h, gnx, gnz):  # pragma: no cover - compiled
    """Cast a chain from ``origin``; it stops at the first defect that is not one of its
    ancestors (no cycles), at a wall, or at once if below the cutoff."""
    cid = st[0]
    if cid >= ci.shape[0]:
        st[4] = 1
        return
    st[0] = cid + 1
    m = px.shape[0]
    ci[cid, 0], ci[cid, 2] = origin, parent
    cf[cid, 0], cf[cid, 1], cf[cid, 2], cf[cid, 3], cf[cid, 4] = f, nx_, nz_, ox, oz
    alive[cid] = True
    out_next[cid] = out_head[origin]
    out_head[origin] = cid
    if f < fc:
        ci[cid, 1] = DROPPED
        cf[cid, 5], cf[cid, 6] = ox, oz
        return
    tmin = -1.0
    while True:
        j, te, tw, wall = ray_cast(ox, oz, nx_, nz_, tmin, origin, px, pz, a, start, items, cell, w, h, gnx, gnz)
        if j < 0:
            break
        if merging:
            # a merged node's output depends on all its inputs: ancestry is through nodes
            if not _is_ancestor(j, origin, m, ci, in_next, in_head, out_head, rank, seen, stack, st):
                break
        elif not _in_lineage(j, parent, ci):
            # without merging every chain is on its own: its ancestors are its lineage
            break
        tmin = te  # pass through an ancestor
    if j >= 0:
        ci[cid, 1] = j
        cf[cid, 5], cf[cid, 6] = px[j], pz[j]
        # append to j's incoming list (arrival order)
        in_next[cid], in_prev[cid] = -1, in_tail[j]
        if in_tail[j] >= 0:
            in_next[in_tail[j]] = cid
        else:
            in_head[j] = cid
        in_tail[j] = cid
        n_in[j] += 1
        if not dirty[j]:
            dirty[j] = True
            queue[(st[1] + st[2]) % (m + 1)] = j
            st[2] += 1
    else:
        ci[cid, 1] = -1 - wall
        cf[cid, 5], cf[cid, 6] = ox + tw * nx_, oz + tw * nz_


@numba.njit(cache=True)
def _delete(c, ci, alive, in_next, in_prev, in_head, in_tail, n_in, queue, dirty, st):  # pragma: no cover
    """Delete chain c: its target loses an incoming chain and is queued for an update."""
    alive[c] = False
    t = ci[c, 1]
    if t < 0:
        return
    p, q = in_prev[c], in_next[c]
    if p >= 0:
        in_next[p] = q
    else:
        in_head[t] = q
    if q >= 0:
        in_prev[q] = p
    else:
        in_tail[t] = p
    n_in[t] -= 1
    if not dirty[t]:
        dirty[t] = True
        m1 = queue.shape[0]
        queue[(st[1] + st[2]) % m1] = t
        st[2] += 1


@numba.njit(cache=True)
def _in_lineage(j, parent, ci):  # pragma: no cover - compiled
    """Is defect j the origin of chain ``parent`` or of one of its forebears?"""
    p = parent
    while p >= 0:
        if ci[p, 0] == j:
            return True
        p = ci[p, 2]
    return False


@numba.njit(cache=True)
def _is_ancestor(j, node, m, ci, in_next, in_head, out_head, rank, seen, stack, st):  # pragma: no cover
    """Is defect j upstream of ``node`` (through alive incoming chains)?

    Pruned by rank (1 + the largest rank of a node's parents, set when the node is
    updated): an ancestor has a smaller rank.  Ranks can be stale while nodes wait in
    the queue, but in a settled network every node was updated after its inputs last
    changed, so ranks grow along every chain and no cycle can remain.
    """
    if in_head[j] < 0 and out_head[j] < 0:
        return False  # a free defect is nobody's ancestor
    rj = rank[j]
    if rj >= rank[node]:
        return False
    st[3] += 1
    stamp = st[3]
    top = 0
    stack[0] = node
    while top >= 0:
        k = stack[top]
        top -= 1
        if k == j:
            return True
        if k == m or seen[k] == stamp or rank[k] <= rj:
            continue
        seen[k] = stamp
        c = in_head[k]
        while c >= 0:
            top += 1
            stack[top] = ci[c, 0]
            c = in_next[c]
    return False


UNIT = 1  # samples per random stream: each sample has its own (see run.py)


def simulate_chunk(scene: Scene, rngs: list, n_samples: int) -> dict:
    """``n_samples`` frozen samples, one after the other, sample k from ``rngs[k]``."""
    tally = ChunkTally(scene, n_samples, UNIT)
    box = Box.from_scene(scene)
    unsettled = np.zeros(n_samples, bool)
    retried = np.zeros(n_samples, np.int64)
    differs = np.zeros(n_samples, bool)
    delta_bottom = np.zeros(n_samples)
    delta_integral = np.zeros(n_samples)
    extra = {}
    for k in range(n_samples):
        rng = rngs[k]
        defects = place_defects(rng, box.half_width, box.height, scene.medium.defect_density,
                                scene.medium.defect_radius)
        net = Network(scene, rng, defects)
        ok, events = net.settle()
        tries = 0
        while not ok and tries < scene.effects.retries:
            tries += 1
            ok, events = net.settle(np.random.default_rng(rng.integers(2 ** 63)))
        unsettled[k], retried[k] = not ok, tries
        ch = net.chains()
        _score(tally, k, ch, net.src)
        if tally.fields_on:
            live = ch[ch[:, 1] != DROPPED]
            seg = live[:, 7:9] - live[:, 5:7]
            tally.track(np.full(live.shape[0], k), live[:, 5:7], live[:, 3:5], live[:, 2],
                        np.hypot(seg[:, 0], seg[:, 1]), rng)
        tally.n_events[k] = events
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
    if scene.tallies.order_check:
        out["order_differs"], out["order_delta_bottom"] = differs, delta_bottom
        out["order_delta_integral"] = delta_integral
    out.update(extra)
    return out


def _score(tally: ChunkTally, k: int, ch: np.ndarray, src: int) -> None:
    """Book sample k: applied force (the source's chains), walls, cutoff losses."""
    sid = np.full(ch.shape[0], k)
    fn = ch[:, 2:3] * ch[:, 3:5]
    from_src = ch[:, 0] == src
    tally.applied(sid[from_src], fn[from_src])
    walls = (ch[:, 1] < 0) & (ch[:, 1] > -10)
    dropped = ch[:, 1] == -10
    if np.any(walls):
        w = (-1 - ch[walls, 1]).astype(np.intp)
        tally.absorbed(k, w, ch[walls, 7:9], ch[walls, 3:5], ch[walls, 2])
    if np.any(dropped):
        tally.dropped(sid[dropped], fn[dropped])
    tally.close(k)


def _bottom_of(ch: np.ndarray, scene: Scene, src: int) -> np.ndarray:
    t = ChunkTally(scene, 1, keep_rows=True)
    _score(t, 0, ch, src)
    return t.bottom[0] if t.bins else np.zeros(1)
