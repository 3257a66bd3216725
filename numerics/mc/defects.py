"""The frozen medium's defects: their placement, the cell grid, and ray casting.

Defects are non-overlapping discs of radius a, placed by random sequential addition at
density rho_d before any chain moves.  A chain hits a defect when its line passes within
a of the centre; :func:`ray_cast` finds the first such defect along a ray by walking the
cells of a :class:`Grid` that the ray crosses, and the distance to the walls.

Periodic sides (x = -w and x = +w the same line): discs are placed without overlap across
the seam (distances taken modulo 2w), a disc within a of the seam is also listed as a
*ghost* copy shifted by 2w on the other side (so a ray near the seam sees it whole), and a
ray that reaches a side continues from the other side.  Distances along a ray are then
measured on the unwrapped line, and a hit is reported by the disc's own index.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..jit import kernel
from .geometry import wall_distance

__all__ = ["GIVEN_UP", "Grid", "MAX_WRAPS", "Medium", "place_defects", "ray_cast"]


def place_defects(rng: np.random.Generator, half_width: float, height: float, density: float,
                  radius: float, periodic: bool = False, inside: bool = False) -> np.ndarray:
    """Random sequential addition of non-overlapping discs, centres in the box.

    The number of discs is Poisson(density * area); candidates that overlap an already
    placed disc are rejected and redrawn.  With ``periodic`` sides overlap is tested
    across the seam too.  With ``inside`` the discs lie wholly in the box (centres at
    least a from every wall; the sides only when they are not periodic), at the same
    density.  Returns the centres, shape (n, 2).
    """
    if not inside:
        n = rng.poisson(density * 2 * half_width * height)
        return _rsa(rng.random((4 * n + 64, 2)), n, half_width, height, radius, periodic)
    w = half_width if periodic else half_width - radius
    h = height - 2 * radius
    n = rng.poisson(density * 2 * w * h)
    out = _rsa(rng.random((4 * n + 64, 2)), n, w, h, radius, periodic)
    out[:, 1] += radius
    return out


@kernel
def _rsa(u, n, w, h, a, periodic):  # pragma: no cover - compiled
    if periodic:
        # whole cells of at least 2a across the period, so neighbours wrap exactly
        nx = max(int(2 * w / (2.0 * a)), 1)
        cell = max(2 * w / nx, 2.0 * a)
    else:
        cell = 2.0 * a
        nx = int(math.ceil(2 * w / cell)) + 1
    nz = int(math.ceil(h / (2.0 * a))) + 1
    zcell = 2.0 * a
    head = -np.ones(nx * nz, np.int64)
    nxt = -np.ones(n, np.int64)
    out = np.empty((n, 2))
    k = 0
    for c in range(u.shape[0]):
        if k == n:
            break
        x = -w + 2 * w * u[c, 0]
        z = h * u[c, 1]
        ix, iz = min(int((x + w) / cell), nx - 1), int(z / zcell)
        ok = True
        lo, hi = (ix - 1, ix + 2) if periodic else (max(ix - 1, 0), min(ix + 2, nx))
        for kx in range(lo, hi):
            jx = kx % nx
            if periodic and nx < 3 and kx != jx:
                continue   # fewer than three cells: each is already visited unwrapped
            for jz in range(max(iz - 1, 0), min(iz + 2, nz)):
                p = head[jz * nx + jx]
                while p >= 0:
                    dx, dz = out[p, 0] - x, out[p, 1] - z
                    if periodic:
                        dx -= 2 * w * round(dx / (2 * w))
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
    it crosses (CSR arrays ``start``, ``items`` for the compiled ray cast)."""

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
        # distinct (cell, disc) pairs in (cell, disc) order, through one integer key
        # (np.unique on rows of pairs is several times slower)
        n = max(pos.shape[0], 1)
        key = np.unique(cells * n + ids)
        self.start = np.searchsorted(key // n, np.arange(self.nx * self.nz + 1)).astype(np.int64)
        self.items = (key % n).astype(np.int64)


class Medium(NamedTuple):
    """A sample's defects as the compiled procedures see them."""

    px: np.ndarray      # centres (m,)
    pz: np.ndarray
    gx: np.ndarray      # centres as the ray cast sees them: the discs, then their ghosts
    gz: np.ndarray
    alias: np.ndarray   # the disc each of gx, gz is (its own index for the discs)
    periodic: bool
    a: float            # radius
    split: np.ndarray   # each defect's frozen split, (8, m): rows of ``sampling.POOL_ROWS``
    start: np.ndarray   # the cell grid (see Grid)
    items: np.ndarray
    cell: float
    w: float            # half width and height of the box
    h: float
    gnx: int            # grid cells across and down
    gnz: int

    @classmethod
    def build(cls, centres: np.ndarray, radius: float, box, split: np.ndarray) -> "Medium":
        m, w = centres.shape[0], box.half_width
        alias = np.arange(m)
        seen = centres
        if box.periodic:
            left, right = centres[:, 0] < -w + radius, centres[:, 0] > w - radius
            ghosts = np.concatenate([centres[left] + [2 * w, 0.0], centres[right] - [2 * w, 0.0]])
            seen = np.concatenate([centres, ghosts])
            alias = np.concatenate([alias, np.flatnonzero(left), np.flatnonzero(right)])
        g = Grid(seen, radius, w, box.height)
        return cls(np.ascontiguousarray(centres[:, 0]), np.ascontiguousarray(centres[:, 1]),
                   np.ascontiguousarray(seen[:, 0]), np.ascontiguousarray(seen[:, 1]), alias.astype(np.int64),
                   bool(box.periodic), radius, split, g.start, g.items, g.cell, g.w, g.h, g.nx, g.nz)


#: a chain that goes round a periodic box (travels 2w sideways) more than this many times
#: without ending is given up (booked as dropped): only a nearly horizontal chain gets there, one that meets
#: only its own ancestors (which it passes through) or no disc at all
MAX_WRAPS = 8
#: the wall index ray_cast reports for a ray given up after MAX_WRAPS
GIVEN_UP = -2


# inlined into the settle's chain emission (see frozen._emit): a call would pass the Medium
# tuple's arrays as scalars once per chain
@kernel(inline="always")
def ray_cast(med, ox, oz, nx_, nz_, tmin, exclude):  # pragma: no cover - compiled
    """First disc of ``med`` (other than ``exclude``) whose entry point lies beyond
    ``tmin`` along the ray from (ox, oz) along ``(nx_, nz_)``, and the distance to the walls.
    Returns (disc index or -1, entry distance, wall distance, wall index); with periodic
    sides, distances along the unwrapped ray, and the wall is the top or the bottom (or
    GIVEN_UP)."""
    if not med.periodic:
        return _cast_in_box(med, ox, oz, nx_, nz_, tmin, exclude, 0.0)
    w = med.w
    done = 0.0
    for _ in range(MAX_WRAPS):
        if tmin * abs(nx_) > 2 * w * MAX_WRAPS:
            break   # passed through ancestors round and round: given up
        j, te, tw, wall = _cast_in_box(med, ox, oz, nx_, nz_, tmin, exclude, done)
        if j >= 0:
            return j, te + done, tw + done, wall
        if wall < 2:
            return -1, 1e300, tw + done, wall
        # through a side: on from the same point of the other side
        done += tw
        ox, oz = ox + tw * nx_ + (2 * w if wall == 2 else -2 * w), oz + tw * nz_
    return -1, 1e300, done, GIVEN_UP


@kernel(inline="always")
def _cast_in_box(med, ox, oz, nx_, nz_, tmin, exclude, done):  # pragma: no cover - compiled
    """ray_cast inside the box, the sides taken as walls (ghost discs included), for a ray
    that has already travelled ``done``: an entry point counts if ``done + t > tmin``, in
    the ray's own distance (tested there, not as t > tmin - done, whose rounding would let
    a passed disc be found again and again)."""
    px, pz, alias, a, start, items, cell, w = med.gx, med.gz, med.alias, med.a, med.start, med.items, med.cell, med.w
    gnx, gnz = med.gnx, med.gnz
    tw, wall = wall_distance(ox, 0.0, oz, nx_, 0.0, nz_, w, med.h, True, False)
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
            if alias[j] == exclude:
                continue
            rx, rz = px[j] - ox, pz[j] - oz
            tc = rx * nx_ + rz * nz_
            d2 = rx * rx + rz * rz - tc * tc
            if d2 < a * a and tc > 0:
                te = tc - math.sqrt(a * a - d2)
                if te + done > tmin and te < bt:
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
        return alias[best], bt, tw, wall
    return -1, 1e300, tw, wall
