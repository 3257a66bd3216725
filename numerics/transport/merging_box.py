"""The mean-field kinetic equation with merging in a 2-D box, solved deterministically:
the reference of ``mc.meanfield`` under point loads (Figures 4 and 5), where the DSMC's
field construction is weakest (docs/physics.md §9).

The equation, the grid of force vectors and the births of a cell are those of the
laterally uniform solver (``merging``): the population by direction and force on a
log-polar grid, and in each cell of the box, from its arrivals A, ``mu = A / (rho dx dz)``,
splits with probability exp(-mu) (the law's own children, tabulated once) and merges for
K >= 1 partners (the (k + 1)-fold convolution of the cell's arrivals).  What the box adds
is where the chains go: the box is cut into rows dz high and columns dx wide, and a
chain crossing a row moves sideways by (distance flown) tan theta.  For each direction the
row's four transfers are tabulated once, as weights by column offset:

* a chain entering through a row's face (uniformly over its column) flies through with
  probability ``E = exp(-dz / (lam |cos theta|))`` and leaves by the opposite face dz tan theta
  further on, or arrives at a defect in the row after a flight s (density exp(-s/lam)/lam);
* a chain born in the row (uniformly over its cell) leaves by the row's face ahead of it
  (probability ``lam |cos| (1 - E) / dz``) or arrives within the row;

a displacement d (in columns) of a chain spread uniformly over its column lands in the
columns floor(d) and floor(d) + 1 with the shares 1 - frac(d) and frac(d), exactly.  The
load's chains (two at +-theta0 from one point, one vertical, or a uniform comb) are traced
exactly until their first arrival: from their true point and direction, their arrivals in
each row go to the columns they fall in, with the direction shared between the two
nearest angle bins.  Rows are marched from the top; the births' arrivals within their own
row are iterated there (``merging.INNER`` times, starting from the last pass's), chains
going up are swept from the bottom and lagged by one pass, and passes repeat until mu
changes by less than ``tol`` in every cell and the forces leaving (bottom, sides, top,
dropped) are within ``tol_force`` of their limit, as in the slab.  Walls absorb, or the
sides are periodic.  A point load between absorbing walls is solved on the right half, the
side at the load a mirror that reflects every chain into the mirror image of its direction
(the angle grid is symmetric about the vertical, and the split kernel is tabulated from its
draws and their mirror images): half the columns, the whole box's solution (a test holds
the two to rounding).

Approximations beyond the slab's (all resolution): the cells' size (refining dx and dz is
the check), and cells whose merging arrivals carry less than ``floor`` of the load's force
have their merges left out, that force booked as dropped (so the ledger still closes).  With a uniform load and periodic sides the box is the slab: the tests hold the
two to rounding.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from ..jit import kernel
from .merging import (INNER, MergeGrid, _pair_table, _remaining, _split_kernel, check_passes, check_scene, force_bins,
                      merge_births, split_births)

__all__ = ["BOX_GRID", "Beam", "MergeBox", "solve_merging_box", "solve_scene_box"]

#: flights are followed to this many mean free paths (exp(-40) of the chains fly further)
REACH = 40.0
#: the box's default grid: 31 angles, 2 force bins a decade, rows (and columns) of lambda/2.
#: Coarser than the slab's default (31 x 4, rows of lambda/4): a box has hundreds of
#: columns, and its merges cost as much per cell as the slab's (docs/physics.md §9 measures
#: what each refinement changes)
BOX_GRID = MergeGrid(31, 2, dz_over_lambda=0.5)


@dataclass
class MergeBox:
    """The solution: column centres ``x`` and row centres ``z`` (units of a); per cell
    (row, column): ``mu``, ``merge`` (fraction of the defects merging), ``sigma_xx``,
    ``sigma_zz``, ``sigma_xz`` (per unit area, for a unit load; x to the right, z down;
    ``sigma_xz`` is None in a solution made before it was kept); ``bottom`` the vertical
    force through the bottom per unit width per unit load (the Monte Carlo's bottom
    profile); the forces
    leaving per unit load: ``bottom_integral``, ``side_force``, ``top_force``,
    ``dropped_force`` (below the cutoff, and the merges of the cells under ``floor``);
    ``passes``, ``change`` (the last change of mu), ``history`` per pass (change of mu,
    bottom, sides, top, dropped), ``converged``, ``force_error`` as in ``MergeSlab``;
    ``mirrored``: solved on the right half with a mirror at x = 0 and unfolded; ``theta``
    (angle bins from the vertical, down positive) and ``f`` (force bins) of the grid, and
    ``arrivals`` the chains arriving in each cell by bin, (rows, columns, angles, force
    bins), per unit of the whole load (the population a cell's merges draw from; None in
    a solution made before they were kept)."""

    x: np.ndarray
    z: np.ndarray
    mu: np.ndarray
    merge: np.ndarray
    sigma_xx: np.ndarray
    sigma_zz: np.ndarray
    bottom: np.ndarray
    bottom_integral: float
    side_force: float
    top_force: float
    dropped_force: float
    passes: int
    change: float
    seconds: float
    history: tuple = ()
    converged: bool = True
    force_error: float = 0.0
    sigma_xz: np.ndarray | None = None
    mirrored: bool = False
    theta: np.ndarray | None = None
    f: np.ndarray | None = None
    arrivals: np.ndarray | None = None

    def width(self, window: float = 3.0) -> float:
        """RMS half-width sqrt(<x^2>) of the bottom profile on ``|x| <= window h`` (units of a)."""
        h = self.z[-1] + 0.5 * (self.z[1] - self.z[0])
        win = np.abs(self.x) <= window * h
        g = np.clip(self.bottom[win], 0, None)
        return float(math.sqrt(np.sum(g * self.x[win] ** 2) / np.sum(g)))

    def summary(self) -> dict:
        """The JSON record (``chainsplit transport --json`` of a mean-field scene in a box)."""
        return {"solver": "mean-field box (numerics.transport.merging_box)", "bottom_integral": self.bottom_integral,
                "side_force_z": self.side_force, "top_force_z": self.top_force, "dropped_force": self.dropped_force,
                "rms_width_3h": self.width(), "x": self.x.tolist(), "bottom_profile": self.bottom.tolist(),
                "z": self.z.tolist(), "mu_max": float(self.mu.max()),
                "passes": self.passes, "converged": self.converged, "last_change_mu": self.change,
                "mirrored_half": self.mirrored,
                "force_error": self.force_error if math.isfinite(self.force_error) else None,
                "pass_history": [dict(zip(("change_mu", "bottom_integral", "side_force_z", "top_force_z",
                                           "dropped_force"), h)) for h in self.history],
                "wall_seconds": round(self.seconds, 3)}


@dataclass(frozen=True)
class Beam:
    """A chain of the load: from ``x0`` (units of a, from the box's left wall) at the top,
    at ``theta`` to the vertical, ``count`` chains of force ``force``."""

    x0: float
    theta: float
    count: float
    force: float


def _offsets(d: np.ndarray, w: np.ndarray, point: float | None = None) -> tuple[int, np.ndarray]:
    """Column offsets of displacements ``d`` (columns) with weights ``w``: (lowest offset,
    weights by offset).  ``point`` None: a chain spread uniformly over its column (shared
    between floor(d) and floor(d) + 1); else the chain's position within its column, in [0, 1)."""
    if point is None:
        lo = np.floor(d)
        q = d - lo
        o = np.concatenate([lo, lo + 1]).astype(np.int64)
        ww = np.concatenate([w * (1 - q), w * q])
    else:
        o = np.floor(point + d).astype(np.int64)
        ww = w
    base = int(o.min())
    return base, np.bincount(o - base, weights=ww)


def _flight(c: float, t: float, dz: float, lam: float, point: float | None = None, born: bool = False):
    """The arrivals within a row and the exit through its far face, by column offset, of
    a chain with ``|cos theta| = c`` and sideways step ``t`` = sin theta / dx per unit
    flight: entering through a face (``born`` False), or born uniformly over the row's
    height (``born`` True).  Returns ((lo, weights) of the arrivals, (lo, weights) of the
    exits), the totals exact: (1 - E, E) entering, (1 - esc, esc) born."""
    L = dz / c
    E = math.exp(-L / lam)
    smax = min(L, REACH * lam)
    n = int(min(200_000, 400 + smax * abs(t) / 0.02))   # 50 nodes a column crossed, at least 400
    s = (np.arange(n) + 0.5) * (smax / n)
    dens = np.exp(-s / lam) / lam * (smax / n)
    if born:
        dens = dens * (1 - s / L)   # the chain's remaining depth in the row exceeds s |cos|
        esc = lam * c * (1 - E) / dz
        r = (np.arange(n) + 0.5) * (dz / n)   # the depth left to fly, uniform
        exit_ = _offsets(r / c * t, np.exp(-r / (lam * c)) / n, point)
        totals = (1 - esc, esc)
    else:
        exit_ = _offsets(np.array([L * t]), np.array([E]), point)
        totals = (1 - E, E)
    arr = _offsets(s * t, dens, point)
    out = []
    for (lo, w), tot in zip((arr, exit_), totals):
        out.append((lo, w * (tot / w.sum()) if w.sum() > 0 else w))
    return out


def _tables(theta: np.ndarray, dx: float, dz: float, lam: float):
    """For every direction the four transfers of a row ((lo, weights by offset) stacked as
    padded arrays): entering -> arrivals, entering -> exit, born -> arrivals, born -> exit."""
    rows = [[], [], [], []]
    for th in theta:
        c, t = abs(math.cos(th)), math.sin(th) / dx
        (a_lo, a_w), (e_lo, e_w) = _flight(c, t, dz, lam)
        (b_lo, b_w), (x_lo, x_w) = _flight(c, t, dz, lam, born=True)
        for k, item in enumerate(((a_lo, a_w), (e_lo, e_w), (b_lo, b_w), (x_lo, x_w))):
            rows[k].append(item)
    out = []
    for items in rows:
        width = max(w.size for _, w in items)
        lo = np.array([lo for lo, _ in items], np.int64)
        wts = np.zeros((len(items), width))
        nk = np.zeros(len(items), np.int64)
        for i, (_, w) in enumerate(items):
            w = np.where(w > 1e-14 * w.max(), w, 0.0)
            wts[i, :w.size] = w
            nk[i] = w.size
        out.append((lo, wts, nk))
    return out


@kernel
def _move(src, lo, wts, nk, periodic, mirror, out, gone):  # pragma: no cover - compiled
    """out[i + lo[t] + k, t, :] += wts[t, k] src[i, t, :]: the chains of every column moved
    sideways by the transfer's offsets; with absorbing sides the chains moved past a wall
    are added to ``gone`` (angles, force bins) instead.  ``mirror``: the left side reflects,
    a chain moved to column -1 - i landing in column i in the mirror image of its direction
    (index nth - 1 - t: the angle grid is symmetric about the vertical)."""
    nx, nth, nf = src.shape
    for t in range(nth):
        for i in range(nx):
            live = False
            for f in range(nf):
                if src[i, t, f] != 0.0:
                    live = True
                    break
            if not live:
                continue
            for k in range(nk[t]):
                w = wts[t, k]
                if w == 0.0:
                    continue
                ii = i + lo[t] + k
                tt = t
                if mirror and ii < 0:
                    ii, tt = -1 - ii, nth - 1 - t
                if ii < 0 or ii >= nx:
                    if periodic:
                        ii %= nx
                    else:
                        for f in range(nf):
                            gone[tt, f] += w * src[i, t, f]
                        continue
                for f in range(nf):
                    out[ii, tt, f] += w * src[i, t, f]


def _apply(table, src, periodic, gone, mirror=False):
    out = np.zeros(src.shape)
    _move(src, table[0], table[1], table[2], periodic, mirror, out, gone)
    return out


def solve_merging_box(law, theta_max: float, height: float, width: float, lam: float, rho: float,
                      beams: list[Beam], cutoff: float, grid: MergeGrid = BOX_GRID, dx_over_lambda: float | None = None,
                      periodic: bool = False, tol: float = 2e-3, max_passes: int = 100, tol_force: float = 2e-3,
                      floor: float = 1e-7, prune: float = 1e-7, reuse: float = 1e-4, mirror: bool = False,
                      symmetric_kernel: bool | None = None) -> MergeBox:
    """The box [0, ``width``] x [0, ``height``] under the chains ``beams``, absorbing top
    and bottom, the sides absorbing or ``periodic``; with ``mirror`` the right half of a
    box symmetric about x = 0.

    ``mirror``: the left side x = 0 reflects every chain into the mirror image of its
    direction, which holds exactly the solutions symmetric about x = 0 on half the columns
    (the solution of a symmetric load is symmetric, and the equation's terms map mirror
    images onto mirror images); the beams then start at ``x0`` >= 0 from the mirror and
    point down or to the right, the mirror images of the load's other chains.  The
    solution is returned unfolded on the whole box [-``width``, ``width``] (``x`` from the
    mirror, the left half the mirror image: ``sigma_xz`` changes sign), per unit of the
    whole load (twice the beams').

    Parameters
    ----------
    law : SplitLaw;  theta_max : radians in [0, pi/2]
    height, width, lam : lengths (units of a), > 0;  rho : defects per unit area, > 0
    beams : the load's chains (``Beam``), their forces below ``grid.f_max``; the first
        beam's force is a bin centre of the force grid
    cutoff : f_c in (0, the beams' force), forces below it are dropped
    grid : MergeGrid (angles, force bins, rows of ``grid.dz_over_lambda`` lam);
    dx_over_lambda : columns' width in lam, in (0, 4] (default: the rows' height)
    tol, tol_force, max_passes : as in ``merging.solve_merging_slab`` (a point load needs more
        passes than a slab: its flanks fill with flat chains that turn up and down, one
        turn a pass; 24, 38 and 42 passes at h = 50, 100 and 200 in Figure 5's box)
    reuse : a cell whose arrivals changed by at most this fraction (L1) since its last merge
        evaluation takes that evaluation again, in [0, 1e-2] (0: only when unchanged)
    prune : partner bins holding less than this fraction of a cell's arrivals are left out
        of its merges, in [0, 1e-3] (the slab keeps 1e-10; the box has thousands of cells)
    floor : cells whose merging arrivals carry less force than this (per unit load)
        skip their merges (that force booked as dropped), in [0, 1e-3]
    mirror : the half box with a reflecting left side (above); absorbing right side only
    symmetric_kernel : the split kernel tabulated from its draws and their mirror images
        (``merging._split_kernel``; default: ``mirror``, which needs it to be symmetric to
        rounding as the whole box is only to its draws' sampling)
    """
    check_passes({"height": height, "width": width, "lam": lam, "rho": rho, "tol": tol, "tol_force": tol_force},
                 max_passes)
    if not beams:
        raise ValueError("beams = [] is not allowed: at least one chain of the load")
    fmax = max(b.force for b in beams)
    if not 0 < cutoff < min(b.force for b in beams):
        raise ValueError(f"cutoff = {cutoff!r} is not allowed: in (0, the load's smallest chain force)")
    if not fmax < grid.f_max:
        raise ValueError(f"the load's chain force {fmax!r} is not allowed: below the grid's f_max = {grid.f_max}")
    dxl = grid.dz_over_lambda if dx_over_lambda is None else dx_over_lambda
    if not (isinstance(dxl, (int, float)) and 0 < dxl <= 4):
        raise ValueError(f"dx_over_lambda = {dx_over_lambda!r} is not allowed: in (0, 4]")
    if not 0 <= reuse <= 1e-2:
        raise ValueError(f"reuse = {reuse!r} is not allowed: in [0, 1e-2]")
    if not 0 <= prune <= 1e-3:
        raise ValueError(f"prune = {prune!r} is not allowed: in [0, 1e-3]")
    if not 0 <= floor <= 1e-3:
        raise ValueError(f"floor = {floor!r} is not allowed: in [0, 1e-3]")
    if mirror and periodic:
        raise ValueError("mirror = True is not allowed with periodic sides: the half box's right side absorbs")
    for bm in beams if mirror else ():
        if bm.x0 < 0 or bm.theta < 0:
            raise ValueError(f"a beam at x0 = {bm.x0!r}, theta = {bm.theta!r} is not allowed in a mirrored half box: "
                             "x0 >= 0 and theta in [0, pi/2) (its mirror image is the load's other half)")
    t0 = time.perf_counter()
    nth, pd = grid.n_theta, grid.per_decade
    dth = 2 * math.pi / nth
    theta = -math.pi + (np.arange(nth) + 0.5) * dth
    _, lf0, f = force_bins(grid, beams[0].force, cutoff)
    nf = f.size
    nz = max(2, int(round(height / (grid.dz_over_lambda * lam))))
    nx = max(2, int(round(width / (dxl * lam))))
    dz, dx = height / nz, width / nx
    c = np.cos(theta)
    down = c > 0
    enter_arr, enter_exit, born_arr, born_exit = _tables(theta, dx, dz, lam)
    kth, kf, kw = _split_kernel(law, theta_max, grid, dth, mirror if symmetric_kernel is None else symmetric_kernel)
    tab = _pair_table(nth, f, lf0, pd)
    fz = c[:, None] * f[None, :]
    load = sum(b.count * b.force * math.cos(b.theta) for b in beams)
    src_arr, src_bottom, src_side = _beam_arrivals(beams, theta, f, lf0, pd, nx, nz, dx, dz, lam, periodic)
    area = rho * dx * dz
    shape = (nz, nx, nth, nf)
    lag_within, lag_up = np.zeros(shape), np.zeros(shape)
    mu = np.zeros((nz, nx))
    change, passes, dforce = np.inf, 0, np.inf
    history = []
    memos = [_Memo(nx, nth, nf) for _ in range(nz)]
    while passes < max_passes and (change > tol or dforce > tol_force):
        passes += 1
        gone = np.zeros((nth, nf))
        within, up_birth, arrivals = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        merges = np.zeros((nz, nx))
        dropped = 0.0
        phi = np.zeros((nx, nth, nf))
        new_mu = np.empty((nz, nx))
        for j in range(nz):
            top = _apply(enter_arr, phi, periodic, gone, mirror) + src_arr[j] + lag_up[j]
            own = lag_within[j]
            for it in range(INNER):
                a = top + own
                m = a.sum(axis=(1, 2)) / area
                b, mg, lost = _row_births(a, m, kth, kf, kw, f, tab, pd, floor * load, fz, prune, memos[j], reuse)
                # only the last evaluation's births fly on: the earlier ones' wall losses are not booked
                own = _apply(born_arr, b, periodic, gone if it == INNER - 1 else np.zeros_like(gone), mirror)
            arrivals[j], new_mu[j], merges[j] = a, m, mg
            dropped += lost
            bd = np.where(down[None, :, None], b, 0.0)
            phi = _apply(enter_exit, phi, periodic, gone, mirror) + _apply(born_exit, bd, periodic, gone, mirror)
            within[j] = own
            up_birth[j] = _apply(born_exit, b - bd, periodic, gone, mirror)
        bottom = phi
        up = np.zeros((nx, nth, nf))
        up_arr = np.zeros(shape)
        for j in range(nz - 1, -1, -1):
            up_arr[j] = _apply(enter_arr, up, periodic, gone, mirror)
            up = _apply(enter_exit, up, periodic, gone, mirror) + up_birth[j]
        lag_within, lag_up = within, up_arr
        change = float(np.max(np.abs(new_mu - mu)))
        mu = new_mu
        forces = (float(np.sum(bottom * fz)) / load + src_bottom.sum() / load,
                  (float(np.sum(gone * fz)) + src_side) / load, float(np.sum(up * fz)) / load, dropped / load)
        if len(history) >= 2:
            dforce = _remaining(history[-2][1:], history[-1][1:], forces)
        history.append((change,) + forces)
    n = lam * arrivals / (dx * dz)
    sxx = np.einsum("jitf,tf->ji", n, (np.sin(theta) ** 2)[:, None] * f[None, :])
    szz = np.einsum("jitf,tf->ji", n, (c ** 2)[:, None] * f[None, :])
    sxz = np.einsum("jitf,tf->ji", n, (np.sin(theta) * c)[:, None] * f[None, :])
    prof = (np.einsum("itf,tf->i", bottom, fz) + src_bottom) / dx   # force per unit width
    x = (np.arange(nx) + 0.5) * dx
    merge, whole = merges / area, load
    if not mirror:
        x = x - width / 2
    else:
        # unfold: the left half the mirror image, every density per unit of the whole load
        # (twice the half's; the forces leaving, as fractions of the load, are unchanged)
        x = np.concatenate([-x[::-1], x])
        whole = 2 * load
        mu, merge, sxx, szz, prof = (np.concatenate([v[..., ::-1], v], axis=-1) for v in (mu, merge, sxx, szz, prof))
        sxz = np.concatenate([-sxz[:, ::-1], sxz], axis=1)
        # the left half's chains are the mirror images: columns and directions reversed
        arrivals = np.concatenate([arrivals[:, ::-1, ::-1], arrivals], axis=1)
    return MergeBox(x=x, z=(np.arange(nz) + 0.5) * dz, mu=mu, merge=merge, sigma_xx=sxx / whole,
                    sigma_zz=szz / whole, sigma_xz=sxz / whole, bottom=prof / whole,
                    bottom_integral=forces[0], side_force=forces[1], top_force=forces[2], dropped_force=forces[3],
                    passes=passes, change=change, seconds=time.perf_counter() - t0, history=tuple(history),
                    converged=bool(change <= tol and dforce <= tol_force), force_error=float(dforce),
                    mirrored=mirror, theta=theta, f=f, arrivals=arrivals / whole)


class _Memo:
    """A row's last merge evaluation per column: its arrivals and what they gave."""

    def __init__(self, nx: int, nth: int, nf: int):
        self.a = np.zeros((nx, nth, nf))
        self.out = np.zeros((nx, nth, nf))
        self.mg = np.zeros(nx)
        self.dl = np.zeros(nx)
        self.valid = np.zeros(nx, bool)


def _row_births(a, mu, kth, kf, kw, f, tab, pd, skip, fz, prune, memo: _Memo, reuse: float):
    """Births of a row of cells (columns, angles, force bins) with their mu: splits for
    the whole row at once, merges cell by cell.  A cell whose arrivals differ from those
    of its last merge evaluation (``memo``) by at most ``reuse`` of their total (L1) takes
    that evaluation again.  Returns (births, merge defects per column, force dropped:
    below the cutoff, and the merges of cells carrying less than ``skip``)."""
    p0 = np.exp(-mu)
    out, lost = split_births(a * p0[:, None, None], kth, kf, kw, f, pd)
    merges = np.zeros(a.shape[0])
    for i in np.flatnonzero(mu > 0):
        if float(np.sum(a[i] * f)) * (1 - p0[i]) < skip:
            # an arrival merges with probability 1 - exp(-mu): the force those arrivals
            # would carry on, booked as dropped (quadratic in a thin population, so the
            # wide flanks of a point load, reached by a few flat chains, cost nothing)
            lost += float(np.sum(a[i] * fz)) * (1 - p0[i])
            continue
        if not (memo.valid[i] and np.abs(a[i] - memo.a[i]).sum() <= reuse * a[i].sum()):
            # late passes change most cells very little (only the slow turning chains
            # move): re-evaluating them would cost as much as the first pass
            memo.out[i], memo.mg[i], memo.dl[i] = merge_births(a[i], mu[i], tab, prune)
            memo.a[i] = a[i]
            memo.valid[i] = True
        out[i] += memo.out[i]
        merges[i] = memo.mg[i]
        lost += memo.dl[i]
    return out, merges, lost


def _beam_arrivals(beams, theta, f, lf0, pd, nx, nz, dx, dz, lam, periodic):
    """The load's chains traced exactly to their first arrival: arrivals per row (rows,
    columns, angles, force bins), the vertical force of those that reach the bottom
    uncollided (by column) and of those leaving by a side wall."""
    nth, nf = theta.size, f.size
    dth = theta[1] - theta[0]
    arr = np.zeros((nz, nx, nth, nf))
    bottom = np.zeros(nx)
    side = 0.0
    width = nx * dx
    for bm in beams:
        c, s = math.cos(bm.theta), math.sin(bm.theta)
        if c <= 0:
            raise ValueError(f"a load chain at theta = {bm.theta!r} rad is not allowed: it must point down (|theta| < pi/2)")
        u = (bm.theta + math.pi) / dth - 0.5
        ilo = int(math.floor(u))
        q = u - ilo
        jf = int(round((math.log10(bm.force) - lf0) * pd - 0.5))
        for j in range(nz):
            x = bm.x0 + j * dz * s / c
            if not periodic and not 0 <= x < width:
                side += bm.count * bm.force * c * math.exp(-j * dz / (lam * c))
                break
            x %= width
            i0, p = int(x // dx), (x % dx) / dx
            (lo, w), _ = _flight(c, s / dx, dz, lam, point=p)
            weight = bm.count * math.exp(-j * dz / (lam * c))
            for k, wk in enumerate(w):
                col = i0 + lo + k
                if not 0 <= col < nx:
                    if not periodic:
                        side += weight * wk * bm.force * c
                        continue
                    col %= nx
                arr[j, col, ilo % nth, jf] += weight * wk * (1 - q)
                arr[j, col, (ilo + 1) % nth, jf] += weight * wk * q
        else:
            x = bm.x0 + nz * dz * s / c
            through = bm.count * math.exp(-nz * dz / (lam * c)) * bm.force * c
            if periodic or 0 <= x < width:
                bottom[int((x % width) // dx)] += through
            else:
                side += through
    return arr, bottom, side


def solve_scene_box(scene, grid: MergeGrid = BOX_GRID, dx_over_lambda: float | None = None, half: bool = True,
                    **kw) -> MergeBox:
    """A 2-D mean-field scene in its box, under its source: two chains at +-theta0 from the
    top centre, one vertical chain there, or a uniform comb (one vertical beam per column,
    ``dx / spacing`` chains each).  The force grid reaches at least 4 times the load (``grid.f_max``
    raised if below).

    ``half``: a point load (two chains or one vertical chain) between absorbing sides is
    solved on the right half with a mirror at the load (``solve_merging_box``'s ``mirror``),
    2 round(w / (2 dx)) columns in all, at about half the cost; the vertical chain is then
    shared between the two columns beside the load.  The whole box (``half`` False) keeps
    the kernel's draws as they are, so its solution is symmetric only to their sampling:
    the two differ by that (docs/physics.md §9 measures by how much).  Ignored for a
    uniform load or periodic sides."""
    g, src = scene.geometry, scene.source
    check_scene(scene)
    if g.dim != 2:
        raise ValueError(f"geometry.dim = {g.dim}: the mean-field box solver is 2-D")
    F, w = src.force, g.width
    # a point load's chains carry forces of order the load, and merges add them: the force
    # grid must reach above the load (above f_max a chain is kept in the top bin, losing force)
    grid = replace(grid, f_max=max(grid.f_max, 4.0 * F))
    mirror = half and src.kind in ("two-chains", "vertical") and g.sides != "periodic"
    if src.kind == "two-chains":
        th = scene.theta0
        fb = F / (2 * math.cos(th))
        beams = [Beam(0.0, th, 1.0, fb)] if mirror else [Beam(w / 2, th, 1.0, fb), Beam(w / 2, -th, 1.0, fb)]
    elif src.kind == "vertical":
        beams = [Beam(0.0, 0.0, 0.5, F)] if mirror else [Beam(w / 2, 0.0, 1.0, F)]
    elif src.kind == "uniform":
        lam = scene.mean_free_path
        dxl = grid.dz_over_lambda if dx_over_lambda is None else dx_over_lambda
        nx = max(2, int(round(w / (dxl * lam))))
        dx = w / nx
        beams = [Beam((i + 0.5) * dx, 0.0, dx / src.spacing, F * src.spacing / w) for i in range(nx)]
    else:
        raise ValueError(f"source.kind = {src.kind!r}: the box solver takes 'two-chains', 'vertical' or 'uniform'")
    return solve_merging_box(scene.law, scene.theta_max, g.height, w / 2 if mirror else w, scene.mean_free_path,
                             scene.medium.defect_density, beams, scene.effects.cutoff, grid, dx_over_lambda,
                             periodic=g.sides == "periodic", mirror=mirror, **kw)
