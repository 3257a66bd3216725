"""The frozen medium's defects: their placement, the cell grid, and ray casting.

Defects are non-overlapping discs of radius a, placed by random sequential addition at
density rho_d before any chain moves.  A chain hits a defect when its line passes within
a of the centre; :func:`ray_cast` finds the first such defect along a ray by walking the
cells of a :class:`Grid` that the ray crosses, and the distance to the walls.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..jit import kernel
from .geometry import wall_distance

__all__ = ["Grid", "Medium", "place_defects", "ray_cast"]


def place_defects(rng: np.random.Generator, half_width: float, height: float, density: float,
                  radius: float) -> np.ndarray:
    """Random sequential addition of non-overlapping discs, centres in the box.

    The number of discs is Poisson(density * area); candidates that overlap an already
    placed disc are rejected and redrawn.  Returns the centres, shape (n, 2).
    """
    area = 2 * half_width * height
    n = rng.poisson(density * area)
    return _rsa(rng.random((4 * n + 64, 2)), n, half_width, height, radius)


@kernel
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
        g = Grid(centres, radius, box.half_width, box.height)
        return cls(np.ascontiguousarray(centres[:, 0]), np.ascontiguousarray(centres[:, 1]), radius, split,
                   g.start, g.items, g.cell, g.w, g.h, g.nx, g.nz)


@kernel
def ray_cast(med, ox, oz, nx_, nz_, tmin, exclude):  # pragma: no cover - compiled
    """First disc of ``med`` (other than ``exclude``) whose entry point lies beyond
    ``tmin`` along the ray from (ox, oz) along (nx_, nz_), and the distance to the walls.
    Returns (index or -1, entry distance, wall distance, wall index)."""
    px, pz, a, start, items, cell, w = med.px, med.pz, med.a, med.start, med.items, med.cell, med.w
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
