"""The frozen medium's defects: their placement, the cell grid, and ray casting.

Defects are non-overlapping discs of radius a (spheres in 3-D), placed by random
sequential addition at density rho_d before any chain moves.  A chain hits a defect when
its line passes within a of the centre; :func:`ray_cast` finds the first such defect along
a ray by walking the cells of a :class:`Grid` that the ray crosses, and the distance to
the walls.

Periodic sides (x = -w and x = +w the same line; in 3-D also y = -w and y = +w): defects
are placed without overlap across the seams (distances taken modulo 2w), a defect within a
of a seam is also listed as a *ghost* copy shifted by 2w on the other side (in 3-D a defect
at a corner has three ghosts), so a ray near the seam sees it whole, and a ray that reaches
a side continues from the other side.  Distances along a ray are then measured on the
unwrapped line, and a hit is reported by the defect's own index.
"""
from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import numpy as np
from numba.extending import overload

from ..jit import kernel
from .geometry import wall_distance

__all__ = ["GIVEN_UP", "Grid", "MAX_WRAPS", "Medium", "Medium3", "cast", "is_three", "place_defects", "ray_cast"]


def place_defects(rng: np.random.Generator, half_width: float, height: float, density: float,
                  radius: float, periodic: bool = False, inside: bool = False, dim: int = 2) -> np.ndarray:
    """Random sequential addition of non-overlapping discs (spheres in 3-D), centres in the box.

    The number of defects is Poisson(density * volume), the volume (2w)^(dim-1) h;
    candidates that overlap an already placed defect are rejected and redrawn.  With
    ``periodic`` sides overlap is tested across the seams too (both, in 3-D).  With
    ``inside`` the defects lie wholly in the box (centres at least a from every wall; the
    sides only when they are not periodic), at the same density.  Returns the centres,
    shape (n, dim): (x, z) or (x, y, z).
    """
    w, h = half_width, height
    if inside:
        w, h = (half_width if periodic else half_width - radius), height - 2 * radius
    n = rng.poisson(density * (2 * w) ** (dim - 1) * h)
    out = _rsa(rng.random((4 * n + 64, dim)), n, w, h, radius, periodic)
    if inside:
        out[:, -1] += radius
    return out


@kernel
def _rsa(u, n, w, h, a, periodic):  # pragma: no cover - compiled
    """The candidates u (rows of uniforms: x, z or x, y, z) in order, each kept unless it
    overlaps one kept before (a cell grid of side >= 2a finds the neighbours)."""
    three = u.shape[1] == 3
    if periodic:
        # whole cells of at least 2a across the period, so neighbours wrap exactly
        nx = max(int(2 * w / (2.0 * a)), 1)
        cell = max(2 * w / nx, 2.0 * a)
    else:
        cell = 2.0 * a
        nx = int(math.ceil(2 * w / cell)) + 1
    ny = nx if three else 1
    nz = int(math.ceil(h / (2.0 * a))) + 1
    zcell = 2.0 * a
    head = -np.ones(nx * ny * nz, np.int64)
    nxt = -np.ones(n, np.int64)
    out = np.empty((n, u.shape[1]))
    k = 0
    for c in range(u.shape[0]):
        if k == n:
            break
        x = -w + 2 * w * u[c, 0]
        y = -w + 2 * w * u[c, 1] if three else 0.0
        z = h * u[c, u.shape[1] - 1]
        ix, iz = min(int((x + w) / cell), nx - 1), int(z / zcell)
        iy = min(int((y + w) / cell), ny - 1) if three else 0
        ok = True
        lo, hi = (ix - 1, ix + 2) if periodic else (max(ix - 1, 0), min(ix + 2, nx))
        ylo, yhi = 0, 1
        if three:
            ylo, yhi = (iy - 1, iy + 2) if periodic else (max(iy - 1, 0), min(iy + 2, ny))
        for kx in range(lo, hi):
            jx = kx % nx
            if periodic and nx < 3 and kx != jx:
                continue   # fewer than three cells: each is already visited unwrapped
            for ky in range(ylo, yhi):
                jy = ky % ny
                if periodic and ny < 3 and ky != jy:
                    continue
                for jz in range(max(iz - 1, 0), min(iz + 2, nz)):
                    p = head[(jz * ny + jy) * nx + jx]
                    while p >= 0:
                        dx, dz = out[p, 0] - x, out[p, u.shape[1] - 1] - z
                        dy = out[p, 1] - y if three else 0.0
                        if periodic:
                            dx -= 2 * w * round(dx / (2 * w))
                            if three:
                                dy -= 2 * w * round(dy / (2 * w))
                        if dx * dx + dy * dy + dz * dz < 4 * a * a:
                            ok = False
                        p = nxt[p]
        if ok:
            out[k, 0], out[k, u.shape[1] - 1] = x, z
            if three:
                out[k, 1] = y
            cidx = (iz * ny + iy) * nx + ix
            nxt[k] = head[cidx]
            head[cidx] = k
            k += 1
    return out[:k]


class Grid:
    """Each defect listed in every cell it overlaps, so a ray checks only the cells it
    crosses (CSR arrays ``start``, ``items`` for the compiled ray cast; cells numbered
    (iz * ny + iy) * nx + ix, with ny = 1 in 2-D).  The cell must be at least 2a across,
    so that the corners of a defect's bounding box find every cell it overlaps."""

    def __init__(self, pos: np.ndarray, radius: float, half_width: float, height: float, cell: float = 4.0):
        self.cell, self.w, self.h = cell, half_width, height
        dim = pos.shape[1]
        self.nx = int(math.ceil(2 * half_width / cell))
        self.ny = self.nx if dim == 3 else 1
        self.nz = int(math.ceil(height / cell))
        ids, cells = [], []
        for corner in itertools.product((-radius, radius), repeat=dim):
            ix = np.clip(((pos[:, 0] + corner[0] + half_width) / cell).astype(np.int64), 0, self.nx - 1)
            iz = np.clip(((pos[:, -1] + corner[-1]) / cell).astype(np.int64), 0, self.nz - 1)
            iy = 0
            if dim == 3:
                iy = np.clip(((pos[:, 1] + corner[1] + half_width) / cell).astype(np.int64), 0, self.ny - 1)
            cells.append((iz * self.ny + iy) * self.nx + ix)
            ids.append(np.arange(pos.shape[0]))
        cells, ids = np.concatenate(cells), np.concatenate(ids)
        # distinct (cell, disc) pairs in (cell, disc) order, through one integer key, by a
        # sort and a mask: numpy 2.4's np.unique hashes them first and is 9 times slower
        # (2.4 ms against 0.26 ms in Figure 4's box, 14.7 ms against 1.6 ms in Figure 5's)
        n = max(pos.shape[0], 1)
        key = np.sort(cells * n + ids)
        key = key[np.concatenate(([True], key[1:] != key[:-1]))]
        self.start = np.searchsorted(key // n, np.arange(self.nx * self.ny * self.nz + 1)).astype(np.int64)
        self.items = (key % n).astype(np.int64)


class Medium(NamedTuple):
    """A sample's defects as the compiled procedures see them (in 2-D the y fields are
    empty and never read)."""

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
    py: np.ndarray      # 3-D only (see Medium3)
    gy: np.ndarray
    gny: int

    @classmethod
    def build(cls, centres: np.ndarray, radius: float, box, split: np.ndarray) -> "Medium":
        m, w, dim = centres.shape[0], box.half_width, centres.shape[1]
        alias = np.arange(m)
        seen = centres
        if box.periodic:
            # a ghost image for every seam a defect straddles (in 3-D the corner image
            # too, when it straddles both)
            ghosts, of = [], []
            for shift in itertools.product((-1, 0, 1), repeat=dim - 1):
                if not any(shift):
                    continue
                near = np.ones(m, bool)
                for ax, s_ in enumerate(shift):
                    if s_:   # an image at x - 2w s for a defect within a of the side x = w s
                        near &= centres[:, ax] * s_ > w - radius
                ghosts.append(centres[near] - 2 * w * np.array(list(shift) + [0.0]))
                of.append(np.flatnonzero(near))
            seen = np.concatenate([centres] + ghosts)
            alias = np.concatenate([alias] + of)
        g = Grid(seen, radius, w, box.height, max(4.0, 2 * radius))
        col = lambda a, k: np.ascontiguousarray(a[:, k])   # noqa: E731
        empty = np.empty(0)
        kind = Medium3 if dim == 3 else Medium
        return kind(col(centres, 0), col(centres, -1), col(seen, 0), col(seen, -1), alias.astype(np.int64),
                    bool(box.periodic), float(radius), split, g.start, g.items, float(g.cell), g.w, g.h, g.nx, g.nz,
                    col(centres, 1) if dim == 3 else empty, col(seen, 1) if dim == 3 else empty, g.ny)


class Medium3(Medium):
    """A 3-D medium: the same fields (y filled in), but another type to the compiler, so
    that every kernel taking a medium is compiled once per dimension with
    :func:`is_three` a constant (no 3-D branch in the 2-D kernels)."""

    __slots__ = ()


def is_three(med) -> bool:
    """Is ``med`` a 3-D medium?  In compiled code a constant of its type."""
    return isinstance(med, Medium3)


@overload(is_three, jit_options={"cache": True})
def _is_three_compiled(med):  # pragma: no cover - typing
    three = getattr(med, "instance_class", None) is Medium3
    return lambda med: three


#: a chain that goes round a periodic box (travels 2w sideways) more than this many times
#: without ending is given up (booked as dropped): only a nearly horizontal chain gets there, one that meets
#: only its own ancestors (which it passes through) or no disc at all
MAX_WRAPS = 8
#: the wall index ray_cast reports for a ray given up after MAX_WRAPS
GIVEN_UP = -2


# inlined into the settle's chain emission (see frozen._emit): a call would pass the Medium
# tuple's arrays as scalars once per chain
@kernel(inline="always")
def ray_cast(med, ox, oy, oz, nx_, ny_, nz_, tmin, exclude):  # pragma: no cover - compiled
    """First defect of ``med`` (other than ``exclude``) whose entry point lies beyond
    ``tmin`` along the ray from (ox, oy, oz) along ``(nx_, ny_, nz_)`` (in 2-D ``oy`` and ``ny_``
    are not read), and the distance to the walls.  Returns (defect index or -1, entry
    distance, wall distance, wall index); with periodic sides, distances along the
    unwrapped ray, and the wall is the top or the bottom (or GIVEN_UP)."""
    return cast(med, ox, oy, oz, nx_, ny_, nz_, tmin, exclude, is_three(med))


@kernel(inline="always")
def cast(med, ox, oy, oz, nx_, ny_, nz_, tmin, exclude, three):  # pragma: no cover - compiled
    """:func:`ray_cast` with the dimension ``three`` given by the caller (the settle's
    compile-time constant, see :func:`is_three`)."""
    if three:
        return _ray_cast3(med, ox, oy, oz, nx_, ny_, nz_, tmin, exclude)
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


# not inlined: inlined at every chain emission of the settle it took the compile from
# under a minute to six
@kernel
def _ray_cast3(med, ox, oy, oz, nx_, ny_, nz_, tmin, exclude):  # pragma: no cover - compiled
    """ray_cast in 3-D: the same wrapping through the sides, now in x and in y (a ray given
    up once it has gone MAX_WRAPS periods sideways)."""
    w = med.w
    done = 0.0
    side = math.sqrt(nx_ * nx_ + ny_ * ny_)
    for _ in range(4 * MAX_WRAPS):
        if max(tmin, done) * side > 2 * w * MAX_WRAPS:
            break
        j, te, tw, wall = _cast_in_box3(med, ox, oy, oz, nx_, ny_, nz_, tmin, exclude, done)
        if j >= 0:
            return j, te + done, tw + done, wall
        if wall < 2 or not med.periodic:
            return -1, 1e300, tw + done, wall
        done += tw
        ox, oy, oz = ox + tw * nx_, oy + tw * ny_, oz + tw * nz_
        if wall == 2:
            ox += 2 * w
        elif wall == 3:
            ox -= 2 * w
        elif wall == 4:
            oy += 2 * w
        else:
            oy -= 2 * w
    return -1, 1e300, done, GIVEN_UP


@kernel
def _cast_in_box3(med, ox, oy, oz, nx_, ny_, nz_, tmin, exclude, done):  # pragma: no cover - compiled
    """_cast_in_box in 3-D: the cell walk through (x, y, z) cells, spheres of radius a."""
    px, py, pz, alias, a, start, items, cell, w = (med.gx, med.gy, med.gz, med.alias, med.a, med.start, med.items,
                                                   med.cell, med.w)
    gnx, gny, gnz = med.gnx, med.gny, med.gnz
    tw, wall = wall_distance(ox, oy, oz, nx_, ny_, nz_, w, med.h, False, False)
    ix = min(max(int((ox + w) / cell), 0), gnx - 1)
    iy = min(max(int((oy + w) / cell), 0), gny - 1)
    iz = min(max(int(oz / cell), 0), gnz - 1)
    sx, sy, sz = (1 if nx_ > 0 else -1), (1 if ny_ > 0 else -1), (1 if nz_ > 0 else -1)
    bx, dx, by, dy, bz, dz = 1e300, 1e300, 1e300, 1e300, 1e300, 1e300
    if nx_ != 0:
        bx, dx = (-w + (ix + (1 if nx_ > 0 else 0)) * cell - ox) / nx_, cell / abs(nx_)
    if ny_ != 0:
        by, dy = (-w + (iy + (1 if ny_ > 0 else 0)) * cell - oy) / ny_, cell / abs(ny_)
    if nz_ != 0:
        bz, dz = ((iz + (1 if nz_ > 0 else 0)) * cell - oz) / nz_, cell / abs(nz_)
    best, bt = -1, 1e300
    while True:
        c = (iz * gny + iy) * gnx + ix
        for q in range(start[c], start[c + 1]):
            j = items[q]
            if alias[j] == exclude:
                continue
            rx, ry, rz = px[j] - ox, py[j] - oy, pz[j] - oz
            tc = rx * nx_ + ry * ny_ + rz * nz_
            d2 = rx * rx + ry * ry + rz * rz - tc * tc
            if d2 < a * a and tc > 0:
                te = tc - math.sqrt(a * a - d2)
                if te + done > tmin and te < bt:
                    best, bt = j, te
        t_next = min(bx, by, bz)
        if best >= 0 and bt <= t_next:
            break
        if t_next >= tw:
            break
        if t_next == bx:
            ix += sx
            bx += dx
            if ix < 0 or ix >= gnx:
                break
        elif t_next == by:
            iy += sy
            by += dy
            if iy < 0 or iy >= gny:
                break
        else:
            iz += sz
            bz += dz
            if iz < 0 or iz >= gnz:
                break
    if best >= 0 and bt < tw:
        return alias[best], bt, tw, wall
    return -1, 1e300, tw, wall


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
