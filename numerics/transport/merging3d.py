"""The mean-field kinetic equation with merging in a laterally uniform 3-D layer, solved
deterministically (docs/physics.md §9): the deterministic reference of the 3-D
``mc.meanfield`` walk.

The depth march, the births and the passes are those of the 2-D slab (``merging.march``);
what changes is the grid of force vectors.  A laterally uniform 3-D population under a
vertical load is symmetric about the vertical, so it is a function of depth, the polar
angle theta of a chain (to the vertical, down positive) and its force f: ``SphereGrid``
has ``n_polar`` nodes theta_i = i pi / (n_polar - 1), the poles included (the load is
vertical), and the 2-D grid's bins of log10 f.  Each node stands for all the azimuths of
its polar angle.

* A split: the law's children (``SplitLaw.children``, ``merging.KERNEL_DRAWS`` draws of a
  fixed seed, the split plane at a uniform azimuth as the Monte Carlo draws it) of a
  vertical parent, turned to each parent node; a child's polar angle is shared linearly
  between its two nodes, its force so that its expected force is exact.  Unlike the 2-D
  kernel, which is one shift on a uniform circle, this is a matrix over parent and child
  nodes (the polar angle is not a rotation-invariant coordinate).
* A merge: the resultant of two chains whose azimuths are independent and uniform, so
  their azimuth difference is uniform on [0, 2 pi) and the sum is again symmetric about
  the vertical.  The resultant of nodes (theta_1, f_1) and (theta_2, f_2) depends on the
  two polar nodes, on f_1 / f_2 (on a logarithmic grid, on the difference of the force
  bins: the sum scales with f_2) and on the azimuth difference, which is integrated by the
  midpoint rule on ``n_azimuth`` points of [0, pi] (the sum is even in it).  Each point is
  binned as a split child is; the points of one (theta_1, theta_2, bin difference) are
  gathered into the distinct bins they reach, so a convolution costs the bins reached, not
  the azimuths.  A share that falls below the lowest force bin is dropped with its force
  (the cutoff); the 2-D table drops a sum whole when it falls below the grid's lowest edge,
  here the share below it is dropped and the rest kept: both conserve the expected force
  and differ within one bin of the cutoff.  A cell's partners are the same for every k of
  the Poisson series, so its merge is built once as a matrix over the bins and applied to
  each k's resultant.

Approximations, all of them resolution: the polar nodes (refining them is the convergence
check), the force bins, the azimuth points, the Poisson tail truncated where P(K > k) <
1e-6, partner bins holding less than 1e-10 of the arrivals left out.  A node on the
horizontal (n_polar odd) holds chains that never leave their depth cell, which is the
limit of a horizontal chain's flight in a laterally uniform layer.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numba
import numpy as np

from ..jit import kernel
from .merging import (KERNEL_DRAWS, KERNEL_SEED, MergeSlab, PairMatrix, check_layer, check_scene, extrapolated,
                      force_bins, march, merge_series)

__all__ = ["SphereGrid", "solve_merging_layer", "solve_scene_3d", "solve_scene_3d_extrapolated"]

#: the most keys of one polar node's pair table counted over all keys (0.4 GB of counts)
DENSE_KEYS = 50_000_000


@dataclass(frozen=True)
class SphereGrid:
    """Force vectors symmetric about the vertical: ``n_polar`` polar nodes (poles included),
    ``n_azimuth`` midpoints of the azimuth difference of a merging pair on [0, pi] (None:
    2 (n_polar - 1), half the polar spacing), ``per_decade`` bins of log10 f from the cutoff
    up to ``f_max``; depth cells ``dz`` in units of lambda."""

    n_polar: int = 13
    n_azimuth: int | None = None
    per_decade: int = 4
    f_max: float = 1.0
    dz_over_lambda: float = 0.25

    def __post_init__(self):
        if isinstance(self.n_polar, bool) or not isinstance(self.n_polar, int) or not 5 <= self.n_polar <= 97:
            raise ValueError(f"n_polar = {self.n_polar!r} is not allowed: an integer in [5, 97]")
        if self.n_azimuth is not None and (isinstance(self.n_azimuth, bool) or not isinstance(self.n_azimuth, int)
                                           or not 2 <= self.n_azimuth <= 512):
            raise ValueError(f"n_azimuth = {self.n_azimuth!r} is not allowed: None or an integer in [2, 512]")
        if not isinstance(self.per_decade, int) or not 2 <= self.per_decade <= 100:
            raise ValueError(f"per_decade = {self.per_decade!r} is not allowed: an integer in [2, 100]")
        if not 0 < self.dz_over_lambda <= 2:
            raise ValueError(f"dz_over_lambda = {self.dz_over_lambda!r} is not allowed: in (0, 2]")

    @property
    def azimuths(self) -> int:
        return 2 * (self.n_polar - 1) if self.n_azimuth is None else self.n_azimuth

    def theta(self) -> np.ndarray:
        """The polar nodes, radians in [0, pi]."""
        return np.linspace(0.0, math.pi, self.n_polar)


def _share(t: np.ndarray, u: np.ndarray, n: int, per_decade: int):
    """The four (polar node, share), (force bin offset, share) pairs of continuous node
    positions ``t`` in [0, n - 1] and force bin offsets ``u``: the angle shared linearly,
    the force so that the expected force is exact."""
    lo_t = np.minimum(np.floor(t), n - 2)
    qt = t - lo_t
    lo_f = np.floor(u)
    pf = (10 ** ((u - lo_f) / per_decade) - 1) / (10 ** (1 / per_decade) - 1)
    lo_t, lo_f = lo_t.astype(np.int64), lo_f.astype(np.int64)
    for th in ((lo_t, 1 - qt), (lo_t + 1, qt)):
        for ff in ((lo_f, 1 - pf), (lo_f + 1, pf)):
            yield th, ff


def split_kernel(law, theta_max: float, grid: SphereGrid) -> tuple[np.ndarray, int]:
    """K[parent node, child node, force shift - offset]: the number-weighted children (2 in
    all) of a chain at each polar node, and the offset of the force shifts."""
    n = grid.n_polar
    rng = np.random.Generator(np.random.SFC64(KERNEL_SEED))
    parent = np.zeros((KERNEL_DRAWS, 3))
    parent[:, 2] = 1.0
    w, kids = law.children(rng, parent, theta_max, 3)
    kx, kz = kids[..., 0].ravel(), kids[..., 2].ravel()
    u = np.log10(w.ravel()) * grid.per_decade
    dth = math.pi / (n - 1)
    lo = np.floor(u)
    off = int(lo.min())   # the force shifts do not depend on the parent: lo and lo + 1
    span = int(lo.max()) - off + 2
    K = np.zeros((n, n, span))
    for p, tp in enumerate(grid.theta()):
        # turned about y by the parent's polar angle (the draws' azimuths are uniform); one
        # parent at a time, so that memory is one parent's draws
        cz = np.clip(kz * math.cos(tp) - kx * math.sin(tp), -1.0, 1.0)
        for (ith, qt), (jf, pf) in _share(np.arccos(cz) / dth, u, n, grid.per_decade):
            K[p] += np.bincount(ith * span + (jf - off), weights=qt * pf, minlength=n * span).reshape(n, span)
    return K / w.shape[0], off


def split_births(src: np.ndarray, K: np.ndarray, off: int, f: np.ndarray, per_decade: int) -> tuple[np.ndarray, float]:
    """The children of the arrivals ``src`` (polar nodes, force bins) that split (above
    f_max kept in the top bin, below the grid dropped).  Returns (children, force dropped)."""
    nf = src.shape[1]
    out = np.zeros(src.shape)
    lost = 0.0
    for k in range(K.shape[2]):
        sf = k + off
        moved = K[:, :, k].T @ src
        if sf > 0:
            sf = min(sf, nf - 1)
            out[:, sf:] += moved[:, :nf - sf]
            out[:, -1] += moved[:, nf - sf:].sum(axis=1)
        elif sf < 0:
            keep = max(nf + sf, 0)
            if keep:
                out[:, :keep] += moved[:, nf - keep:]
            lost += float(np.sum(moved[:, :nf - keep] * f[:nf - keep])) * 10 ** (sf / per_decade)
        else:
            out += moved
    return out, lost


def pair_table(grid: SphereGrid, nf: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Where the sum of two chains falls, by (polar node of the one, of the other, force bin
    of the one minus the other's): row ``(p1 * n + p2) * (2 nf - 1) + d + nf - 1`` holds the
    entries ``start[row]:start[row + 1]`` of (polar node, force bin offset from the other's
    bin, weight), the weights summing to the share of the azimuth differences whose sum
    is not zero (a zero sum carries no force)."""
    n, m, pd = grid.n_polar, grid.azimuths, grid.per_decade
    th = grid.theta()
    dth = math.pi / (n - 1)
    c, s = np.cos(th), np.sin(th)
    cphi = np.cos((np.arange(m) + 0.5) * math.pi / m)
    ratio = 10.0 ** (np.arange(-(nf - 1), nf) / pd)          # f_1 / f_2 by bin difference
    nd = 2 * nf - 1
    rows, nodes, shifts, weights = [], [], [], []
    for p1 in range(n):   # one polar node at a time (its rows are its own): memory n * nd * m
        r1 = ratio[None, :, None]
        # f_2 = 1 along (s_2, 0, c_2); f_1 at azimuth phi: (r1 s_1 cos phi, r1 s_1 sin phi, r1 c_1)
        x = r1 * s[p1] * cphi[None, None, :] + s[:, None, None]
        y2 = (r1 * s[p1]) ** 2 * (1 - cphi[None, None, :] ** 2)
        z = r1 * c[p1] + c[:, None, None]
        r = np.sqrt(x * x + y2 + z * z)
        ok = r > 1e-12
        rs = np.where(ok, r, 1.0)
        t = np.arccos(np.clip(z / rs, -1.0, 1.0)) / dth
        u = np.log10(rs) * pd
        row = np.broadcast_to((np.arange(n)[:, None, None] * nd + np.arange(nd)[None, :, None]), r.shape)[ok]
        parts = list(_share(t[ok], u[ok], n, pd))
        shift = np.concatenate([jf for _, (jf, _) in parts])
        lo = int(shift.min())
        span = int(shift.max()) - lo + 1
        key = (np.concatenate([row] * len(parts)) * n + np.concatenate([ith for (ith, _), _ in parts])) * span \
            + (shift - lo)
        share = np.concatenate([qt * pf / m for (_, qt), (_, pf) in parts])
        if n * nd * n * span <= DENSE_KEYS:
            # a count over every possible key takes half the time of np.unique's sort, and
            # adds each key's shares in the same (input) order: the same weights, bit for bit
            w = np.bincount(key, weights=share, minlength=n * nd * n * span)
            uniq = np.flatnonzero(w > 0)
            w = w[uniq]
        else:
            uniq, inv = np.unique(key, return_inverse=True)
            w = np.bincount(inv, weights=share)
            keep = w > 0
            uniq, w = uniq[keep], w[keep]
        rows.append(p1 * n * nd + uniq // (n * span))
        nodes.append((uniq // span) % n)
        shifts.append(uniq % span + lo)
        weights.append(w)
    row, node, shift, wt = (np.concatenate(v) for v in (rows, nodes, shifts, weights))
    start = np.searchsorted(row, np.arange(n * n * nd + 1))
    return start, node.astype(np.int64), shift.astype(np.int64), wt


@kernel(parallel=True)
def _pair_rows(rows, mat, lost, idx, pw, start, node, shift, wt, fbin, n, nf):  # pragma: no cover - compiled
    """Rows ``rows`` of a ``merging.PairMatrix`` on the polar grid, written into ``mat`` and
    ``lost`` (zero there before): the distribution (polar nodes x force bins, flat) of the
    sum of a chain in bin i and one from the partners (bins ``idx``, weights ``pw``), by the
    table of :func:`pair_table`, and the force it drops below the grid; ``fbin``: the force
    of the bins below the grid, ``fbin[k]`` for bin -1 - k.  Each row is summed by one
    thread in table order, so it does not depend on the number of threads."""
    jth, jfr = idx // nf, idx % nf
    nd = 2 * nf - 1
    for r in numba.prange(rows.shape[0]):
        i = rows[r]
        p1, f1 = i // nf, i % nf
        out = mat[i]
        dropped = 0.0
        for j in range(pw.shape[0]):
            jf = jfr[j]
            row = (p1 * n + jth[j]) * nd + f1 - jf + nf - 1
            wgt = pw[j]
            for e in range(start[row], start[row + 1]):
                b = jf + shift[e]
                if b < 0:
                    dropped += wgt * wt[e] * fbin[-1 - b]
                    continue
                if b >= nf:
                    b = nf - 1
                out[node[e] * nf + b] += wgt * wt[e]
        lost[i] = dropped


def merge_births(a: np.ndarray, mu: float, table, fbin: np.ndarray, prune: float = 1e-10):
    """``merging.merge_births`` on the polar grid: K >= 1 other arrivals with probability
    P(K = k), the arrival the carrier with probability 1/(k + 1), the merged chain the
    resultant of k + 1 arrivals.  Returns (births, merge defects, force dropped)."""
    n, nf = a.shape
    return merge_series(a, mu, lambda idx, pw: PairMatrix(_pair_rows, n * nf, (idx, pw, *table, fbin, n, nf)), prune)


def solve_merging_layer(law, theta_max: float, height: float, lam: float, rho: float, spacing: float,
                        chain_force: float, cutoff: float, grid: SphereGrid = SphereGrid(), tol: float = 2e-3,
                        max_passes: int = 40, tol_force: float = 2e-3, merging: bool = True,
                        start: Callable[[np.ndarray, np.ndarray, int], np.ndarray] | None = None) -> MergeSlab:
    """The laterally uniform 3-D layer under a square lattice of vertical chains ``spacing``
    apart, each carrying ``chain_force``, absorbing top and bottom.

    Parameters
    ----------
    law : SplitLaw;  theta_max : radians in [0, pi/2]
    height, lam, spacing : lengths (units of a), > 0;  rho : defects per unit volume, > 0
    chain_force : > 0;  cutoff : f_c in (0, chain_force), forces below it are dropped
    grid : SphereGrid;  tol, tol_force, max_passes : as in ``merging.solve_merging_slab``
    merging : False: every arrival splits, the linear equation of the annealed medium (the
        scene's ``effects.merging = false``; a check of the grid against the linear solver)
    start : None, or ``start(theta, f, nz)`` returning the first pass's arrivals of chains
        born within each cell, per unit area (``merging.march``), for polar nodes ``theta``
        (radians from the vertical), force bins ``f`` and ``nz`` depth cells

    Returns
    -------
    MergeSlab
        Per unit area; ``sigma_xx`` is sigma_yy too (the layer is symmetric about the vertical).
    """
    check_layer(height, lam, rho, spacing, chain_force, cutoff, grid, tol, tol_force, max_passes)
    t0 = time.perf_counter()
    j0, lf0, f = force_bins(grid, chain_force, cutoff)
    nf = f.size
    n = grid.n_polar
    K, off = split_kernel(law, theta_max, grid)
    if merging:   # the pair table is for merges only
        table = pair_table(grid, nf)
        # the forces of the bins below the grid that a pair's share can reach (bin -1 - k)
        fbin = 10 ** (lf0 + (-0.5 - np.arange(max(1, -int(table[2].min())))) / grid.per_decade)
    phi_top = np.zeros((n, nf))
    phi_top[0, j0] = 1.0 / spacing ** 2   # chains per unit area, vertical (the first node)
    theta = grid.theta()

    def births(a, mu):
        tot = a.sum()
        if tot <= 0:
            return np.zeros(a.shape), 0.0, 0.0, 0.0
        p0 = math.exp(-mu) if merging else 1.0
        out, lost = split_births(a * p0, K, off, f, grid.per_decade)
        if not merging:
            return out, tot, 0.0, lost
        merged, merge_defects, lost_m = merge_births(a, mu, table, fbin)
        return out + merged, tot * p0, merge_defects, lost + lost_m

    nz = max(2, int(round(height / (grid.dz_over_lambda * lam))))
    m = march(np.cos(theta), f, phi_top, births, height / nz, nz, lam, rho, tol, tol_force, max_passes,
              None if start is None else start(theta, f, nz))
    return m.solution(np.sin(theta) / math.sqrt(2), np.cos(theta), t0)   # <n_x^2> = sin^2 / 2


def solve_scene_3d(scene, grid: SphereGrid = SphereGrid()) -> MergeSlab:
    """A 3-D mean-field scene's laterally uniform layer: periodic sides, a uniform load."""
    g, src = scene.geometry, scene.source
    check_scene(scene)
    if g.sides != "periodic" or src.kind != "uniform" or g.dim != 3:
        raise ValueError("the 3-D mean-field solver handles the laterally uniform layer only: geometry.sides = "
                         f"'periodic', source.kind = 'uniform', geometry.dim = 3 (got {g.sides!r}, {src.kind!r}, "
                         f"{g.dim})")
    return solve_merging_layer(scene.law, scene.theta_max, g.height, scene.mean_free_path,
                               scene.medium.defect_density, src.spacing, src.force * src.spacing ** 2 / g.width ** 2,
                               scene.effects.cutoff, grid, merging=scene.effects.merging)


def solve_scene_3d_extrapolated(scene, grid: SphereGrid = SphereGrid()) -> tuple[MergeSlab, dict]:
    """:func:`solve_scene_3d` on n, 2n - 1 and 4n - 3 polar nodes (each halves the polar
    spacing, the azimuth points following), with the stress ratio in the middle fifth and
    the bottom integral extrapolated with the order measured (``numerics.richardson``, on
    the number of polar intervals, k - 1 for k nodes).  Returns the finest solution and
    {quantity: Extrapolation}, the three solutions under ``"grids"`` (``angles``: polar nodes)."""
    ns = (grid.n_polar, 2 * grid.n_polar - 1, 4 * grid.n_polar - 3)
    sols = [solve_scene_3d(scene, replace(grid, n_polar=k, n_azimuth=None if grid.n_azimuth is None
                                          else grid.n_azimuth * (k - 1) // (grid.n_polar - 1))) for k in ns]
    return extrapolated(sols, ns, [k - 1 for k in ns])
