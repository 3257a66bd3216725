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
that makes that true.)  A sample whose processing has not settled after
``effects.max_events`` node updates is retried in a shuffled order up to
``effects.retries`` times; if it still does not settle it is scored as it stands and
flagged ``unsettled`` (reported with every run, never dropped).
"""
from __future__ import annotations

import math
from collections import deque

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
        pairs = np.unique(np.stack([cells, ids], axis=1), axis=0)
        self.start = np.searchsorted(pairs[:, 0], np.arange(self.nx * self.nz + 1)).astype(np.int64)
        self.items = pairs[:, 1].astype(np.int64)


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


class Network:
    """The Psi-Y network of one sample; ``settle()`` runs the update procedure."""

    def __init__(self, scene: Scene, rng: np.random.Generator, defects: np.ndarray):
        self.scene, self.box = scene, Box.from_scene(scene)
        self.a = scene.medium.defect_radius
        self.px = np.ascontiguousarray(defects[:, 0])
        self.pz = np.ascontiguousarray(defects[:, 1])
        m = defects.shape[0]
        self.m = m
        self.src = m  # node index of the source
        self.grid = Grid(defects, self.a, self.box.half_width, self.box.height)
        th1, th2 = scene.law.sample_angles(rng, m, scene.theta_max, 2)
        self.th1, self.th2 = th1, th2
        self.w = scene.law.weights(th1, th2)
        self.side = np.where(rng.random(m) < 0.5, 1.0, -1.0)
        self.fc = scene.effects.cutoff if scene.effects.small_forces == "cutoff" else 0.0
        self.merging = scene.effects.merging

    def _reset(self):
        self.incoming = [[] for _ in range(self.m)]
        self.outputs = [[] for _ in range(self.m + 1)]
        # chain records: origin, target (>= 0 defect, -1 - wall, -10 dropped), f, nx, nz, ox, oz, end
        self.ch = []
        self.alive = []
        self.rank = np.zeros(self.m + 1, np.int64)
        self.parent = {}  # child chain id -> the incoming chain it split from

    def _pos(self, node):
        return (0.0, 0.0) if node == self.src else (self.px[node], self.pz[node])

    def _emit(self, origin, f, nx_, nz_, queue, dirty):
        ox, oz = self._pos(origin)
        cid = len(self.ch)
        if f < self.fc:
            self.ch.append((origin, -10, f, nx_, nz_, ox, oz, ox, oz))
            self.alive.append(True)
            self.outputs[origin].append(cid)
            return
        g = self.grid
        tmin = -1.0
        while True:
            j, te, tw, wall = ray_cast(ox, oz, nx_, nz_, tmin, origin, self.px, self.pz, self.a,
                                       g.start, g.items, g.cell, g.w, g.h, g.nx, g.nz)
            if j < 0 or not self._is_ancestor(j, origin):
                break
            tmin = te  # pass through an ancestor: no cycles
        if j >= 0:
            self.ch.append((origin, j, f, nx_, nz_, ox, oz, self.px[j], self.pz[j]))
            self.incoming[j].append(cid)
            if not dirty[j]:
                dirty[j] = True
                queue.append(j)
        else:
            self.ch.append((origin, -1 - wall, f, nx_, nz_, ox, oz, ox + tw * nx_, oz + tw * nz_))
        self.alive.append(True)
        self.outputs[origin].append(cid)

    def _is_ancestor(self, j, node) -> bool:
        """Is defect j upstream of ``node`` (through alive incoming chains)?

        Pruned by rank (1 + the largest rank of a node's parents, set when the node is
        updated): an ancestor has a smaller rank.  Ranks can be stale while nodes wait
        in the queue, but in a settled network every node was updated after its inputs
        last changed, so ranks grow along every chain and no cycle can remain.
        """
        if not self.incoming[j] and not self.outputs[j]:
            return False  # a free defect is nobody's ancestor
        rank = self.rank
        rj = rank[j]
        if rj >= rank[node]:
            return False
        seen, stack = set(), [node]
        while stack:
            k = stack.pop()
            if k == j:
                return True
            if k == self.src or k in seen or rank[k] <= rj:
                continue
            seen.add(k)
            stack.extend(self.ch[c][0] for c in self.incoming[k])
        return False

    def settle(self, order_rng: np.random.Generator | None = None) -> tuple[bool, int]:
        """Build the network from scratch; True if it settled within the work cap."""
        self._reset()
        s = self.scene
        queue = deque()
        dirty = np.zeros(self.m, bool)
        th0, F = s.theta0, s.source.force
        if s.source.kind == "two-chains":
            for sgn in (1.0, -1.0):
                self._emit(self.src, F / (2 * math.cos(th0)), sgn * math.sin(th0), math.cos(th0), queue, dirty)
        else:
            self._emit(self.src, F, 0.0, 1.0, queue, dirty)
        cap, events = s.effects.max_events, 0
        while queue:
            if order_rng is not None and len(queue) > 1:
                k = int(order_rng.integers(len(queue)))
                queue.rotate(-k)
            d = queue.popleft()
            dirty[d] = False
            events += 1
            if events > cap:
                return False, events
            self._update(d, queue, dirty)
        return True, events

    def _delete(self, c, queue, dirty):
        """Delete chain c: its target loses an incoming chain and is recomputed."""
        self.alive[c] = False
        tgt = self.ch[c][1]
        if tgt >= 0:
            self.incoming[tgt].remove(c)
            if not dirty[tgt]:
                dirty[tgt] = True
                queue.append(tgt)

    def _split(self, d, c, queue, dirty):
        """The two children of incoming chain c at defect d (frozen angles of d)."""
        _, _, f, nx_, nz_, *_ = self.ch[c]
        s = self.side[d]
        px_, pz_ = -nz_ * s, nx_ * s  # perpendicular, mirrored per defect
        c1, s1 = math.cos(self.th1[d]), math.sin(self.th1[d])
        c2, s2 = math.cos(self.th2[d]), math.sin(self.th2[d])
        for w, ux, uz in ((self.w[d, 0], c1 * nx_ + s1 * px_, c1 * nz_ + s1 * pz_),
                          (self.w[d, 1], c2 * nx_ - s2 * px_, c2 * nz_ - s2 * pz_)):
            self.parent[len(self.ch)] = c
            self._emit(d, f * w, ux, uz, queue, dirty)

    def _update(self, d, queue, dirty):
        inc = self.incoming[d]
        if not self.merging:
            # without merging every incoming chain splits on its own: only the children
            # of chains that left are deleted, only chains without children are split
            live = set(inc)
            keep = []
            for c in self.outputs[d]:
                if self.alive[c] and self.parent[c] not in live:
                    self._delete(c, queue, dirty)
                elif self.alive[c]:
                    keep.append(c)
            self.outputs[d] = keep
            done = {self.parent[c] for c in keep}
            if inc:
                self.rank[d] = 1 + max(self.rank[self.ch[c][0]] for c in inc)
            for c in list(inc):
                if c not in done:
                    self._split(d, c, queue, dirty)
            return
        # merging: the node's output depends on all its inputs, so it is recomputed whole
        for c in self.outputs[d]:
            if self.alive[c]:
                self._delete(c, queue, dirty)
        self.outputs[d] = []
        if not inc:
            return
        self.rank[d] = 1 + max(self.rank[self.ch[c][0]] for c in inc)
        if len(inc) == 1:
            self._split(d, inc[0], queue, dirty)
            return
        rx = sum(self.ch[c][2] * self.ch[c][3] for c in inc)
        rz = sum(self.ch[c][2] * self.ch[c][4] for c in inc)
        f = math.hypot(rx, rz)
        if f > 0:
            self._emit(d, f, rx / f, rz / f, queue, dirty)

    def chains(self) -> np.ndarray:
        """Alive chains as an array: origin, target, f, nx, nz, x0, z0, x1, z1."""
        rows = [r for r, ok in zip(self.ch, self.alive) if ok]
        return np.array(rows, float).reshape(-1, 9)

    def types(self) -> np.ndarray:
        """Per defect: 0 free, 1 split (one parent), 2 merge (two or more parents)."""
        return np.minimum(np.array([len(i) for i in self.incoming]), 2)


def simulate_chunk(scene: Scene, rng: np.random.Generator, n_samples: int) -> dict:
    """``n_samples`` frozen samples, one after the other, from one random stream."""
    tally = ChunkTally(scene, n_samples)
    box = Box.from_scene(scene)
    unsettled = np.zeros(n_samples, bool)
    retried = np.zeros(n_samples, np.int64)
    differs = np.zeros(n_samples, bool)
    delta_bottom = np.zeros(n_samples)
    extra = {}
    for k in range(n_samples):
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
            differs[k] = ok2 and (ch.shape != ch2.shape or delta_bottom[k] > 1e-12)
    out = tally.result()
    out["unsettled"], out["retried"] = unsettled, retried
    if scene.tallies.order_check:
        out["order_differs"], out["order_delta_bottom"] = differs, delta_bottom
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
        tally.absorbed(sid[walls], w, ch[walls, 7:9], ch[walls, 3:5], ch[walls, 2])
    if np.any(dropped):
        tally.dropped(sid[dropped], fn[dropped])


def _bottom_of(ch: np.ndarray, scene: Scene, src: int) -> np.ndarray:
    t = ChunkTally(scene, 1)
    _score(t, 0, ch, src)
    return t.bottom[0] if t.bottom is not None else np.zeros(1)
