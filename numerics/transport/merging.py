"""The mean-field kinetic equation with merging, solved deterministically in a laterally
uniform slab (docs/physics.md §9): the deterministic reference of ``mc.meanfield``.  The
depth march (:func:`march`) is shared with the 3-D layer's solver, ``merging3d``.

The unknown is the chain population by depth z, direction theta (to the vertical, down
positive) and force f: on a log-polar grid of force vectors (``MergeGrid``; an odd number
of angles, so that the vertical is a bin centre and the horizontal is not).  Within a
depth cell of height dz the chains entering through a face fly on with probability
``E = exp(-dz / (lam |cos theta|))`` and otherwise arrive at a defect in the cell; the
arrivals A (per unit width) give ``mu = A / (rho dz)``, and produce births:

* with probability exp(-mu) a split: the children's directions and force ratios from the
  law object (``SplitLaw.children``, tabulated once from ``KERNEL_DRAWS`` draws of a fixed
  seed: the same law the Monte Carlo draws), as integer shifts on the grid;
* with probability P(K = k), k >= 1, a merge, of which the arrival is the carrier with
  probability 1/(k + 1): the resultant of k + 1 arrivals of the cell, i.e. the
  (k + 1)-fold Cartesian convolution of the cell's arrival distribution, each pair sum
  binned on the grid (compiled; where a pair's sum falls depends only on the two force
  bins and the angle difference, so it is tabulated once per grid, and the carriers are
  cut into blocks run in parallel and summed in a fixed order).

Births fly out of the cell (the fraction ``lam |cos| (1 - E) / dz`` of a uniformly born
chain) or arrive within it; chains going up are swept from the bottom.  Depth is
marched from the top, so the nonlinearity is met where it acts (a Picard iteration of the
whole field diverges, as in the Monte Carlo); the two things that flow against the
march are the arrivals of the chains born in a cell (iterated within the cell, ``INNER``
times, from the last pass's value) and of chains going up (lagged by one pass); passes are
repeated until mu changes by less than ``tol`` and the forces leaving (through the bottom,
the top, and below the cutoff, per unit of the load) are within ``tol_force`` of their
limit, estimated from the geometric convergence of the last three passes: at large
theta_M mu settles long before the force does (docs/physics.md §9).

Approximations, all of them resolution: forces on the grid's bin centres (the grid's
bins are the error; refining it is the convergence check), Poisson tail truncated where
P(K > k) < 1e-6, partner bins holding less than 1e-10 of the arrivals left out.  Forces below the
cutoff are dropped, as in the Monte Carlo, to within half a force bin: the grid puts the load's
chain force at a bin centre, so its lowest edge lies within half a bin of the cutoff, and the
number of a point load's chains, split down to the cutoff, follows that edge (docs/physics.md §9).
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numba
import numpy as np

from ..jit import kernel
from ..richardson import extrapolate

__all__ = ["KERNEL_DRAWS", "March", "MergeGrid", "MergeSlab", "march", "solve_merging_slab", "solve_scene",
           "solve_scene_extrapolated"]

KERNEL_DRAWS = 1 << 18
KERNEL_SEED = 2024
INNER = 2   # evaluations of a cell's births per pass


@dataclass(frozen=True)
class MergeGrid:
    """Force vectors on a log-polar grid: ``n_theta`` angles (odd) over (-pi, pi],
    ``per_decade`` bins of log10 f from the cutoff up to ``f_max``; depth cells ``dz``
    in units of lambda."""

    n_theta: int = 31
    per_decade: int = 4
    f_max: float = 1.0
    dz_over_lambda: float = 0.25

    def __post_init__(self):
        if not isinstance(self.n_theta, int) or self.n_theta < 9 or self.n_theta % 2 == 0:
            raise ValueError(f"n_theta = {self.n_theta!r} is not allowed: an odd integer >= 9")
        if not isinstance(self.per_decade, int) or not 2 <= self.per_decade <= 100:
            raise ValueError(f"per_decade = {self.per_decade!r} is not allowed: an integer in [2, 100]")
        if not 0 < self.dz_over_lambda <= 2:
            raise ValueError(f"dz_over_lambda = {self.dz_over_lambda!r} is not allowed: in (0, 2]")


@dataclass
class MergeSlab:
    """The solution, per depth cell: ``z`` centres, ``mu``, arrivals; ``crossing`` the
    chains crossing each cell's mid-plane per unit width (both ways); ``sigma_xx``,
    ``sigma_zz``; ``free``, ``split``, ``merge`` fractions of the defects; the bottom
    integral and the force leaving through the top; passes and the last change of mu;
    ``history`` per pass: (change of mu, bottom integral, top force, dropped force);
    ``converged``: the passes ended on their tolerances, not on ``max_passes``;
    ``force_error``: the estimated distance of the forces leaving from their limit."""

    z: np.ndarray
    mu: np.ndarray
    crossing: np.ndarray
    sigma_xx: np.ndarray
    sigma_zz: np.ndarray
    free: np.ndarray
    split: np.ndarray
    merge: np.ndarray
    bottom_integral: float
    top_force: float
    dropped_force: float
    passes: int
    change: float
    seconds: float
    history: tuple = ()
    converged: bool = True
    force_error: float = 0.0

    def stress_ratio_below(self, depth: float) -> float:
        """sigma_xx / sigma_zz summed over the depth cells whose centres lie below ``depth``."""
        z = self.z > depth
        return float(self.sigma_xx[z].sum() / self.sigma_zz[z].sum())

    def summary(self) -> dict:
        """The JSON record (``chainsplit transport --json`` of a mean-field scene)."""
        mid = slice(2 * self.z.size // 5, 3 * self.z.size // 5)
        return {"solver": "mean-field slab (numerics.transport.merging)", "bottom_integral": self.bottom_integral,
                "top_force_z": self.top_force, "dropped_force": self.dropped_force,
                "stress_ratio_mid": float(self.sigma_xx[mid].sum() / self.sigma_zz[mid].sum()),
                "z": self.z.tolist(), "mu": self.mu.tolist(), "chains_per_width": self.crossing.tolist(),
                "free": self.free.tolist(), "split": self.split.tolist(), "merge": self.merge.tolist(),
                "passes": self.passes, "converged": self.converged, "last_change_mu": self.change,
                "force_error": self.force_error if math.isfinite(self.force_error) else None,
                "pass_history": [dict(zip(("change_mu", "bottom_integral", "top_force_z", "dropped_force"), h))
                                 for h in self.history], "wall_seconds": round(self.seconds, 3)}


def _split_kernel(law, theta_max: float, grid: MergeGrid, dth: float, symmetric: bool = False):
    """Shifts (angle bins, log f bins) of the two children on the grid, with their
    weights (2 in all: number-weighted), tabulated from the law's own draws.

    A child between bins is shared between its two neighbours in angle (linearly) and in
    force (so that its expected force is exact, not rounded): on a coarse grid rounding
    to the nearest bin loses force at every split.  ``symmetric``: each draw is taken
    together with its mirror image (x -> -x), each at half weight, so that the kernel is
    mirror-symmetric to rounding and not only to its draws' sampling (every 2-D split is
    mirror-symmetric in distribution: the sampler draws its orientation at random).
    """
    rng = np.random.Generator(np.random.SFC64(KERNEL_SEED))
    parent = np.zeros((KERNEL_DRAWS, 2))
    parent[:, 1] = 1.0
    w, kids = law.children(rng, parent, theta_max, 2)
    if symmetric:
        w, kids = np.concatenate([w, w]), np.concatenate([kids, kids * np.array([-1.0, 1.0])])
    s_th = np.arctan2(kids[..., 0], kids[..., 1]).ravel() / dth
    s_f = np.log10(w.ravel()) * grid.per_decade
    keys, weights = [], []
    for (ith, qth), (jf, pf) in _shares(s_th, s_f, grid.per_decade):
        keys.append(np.stack([ith, jf]))
        weights.append(qth * pf)
    k = np.concatenate(keys, axis=1)
    off = int(k[1].min())
    span = int(k[1].max()) - off + 1
    flat, inv = np.unique((k[0] * span + (k[1] - off)), return_inverse=True)   # one integer key: fast
    wt = np.bincount(inv, weights=np.concatenate(weights)) / w.shape[0]
    return flat // span, flat % span + off, wt


def _shares(s_th: np.ndarray, s_f: np.ndarray, per_decade: int):
    """The four (angle bin, share), (force bin, share) pairs of continuous bin positions:
    angle shared linearly, force so that the expected force is exact."""
    lo_t = np.floor(s_th)
    qt = s_th - lo_t
    lo_f = np.floor(s_f)
    r = 10 ** ((s_f - lo_f) / per_decade)
    pf = (r - 1) / (10 ** (1 / per_decade) - 1)
    lo_t, lo_f = lo_t.astype(np.int64), lo_f.astype(np.int64)
    for th in ((lo_t, 1 - qt), (lo_t + 1, qt)):
        for ff in ((lo_f, 1 - pf), (lo_f + 1, pf)):
            yield th, ff


def solve_merging_slab(law, theta_max: float, height: float, lam: float, rho: float, spacing: float,
                       chain_force: float, cutoff: float, grid: MergeGrid = MergeGrid(), tol: float = 2e-3,
                       max_passes: int = 40, tol_force: float = 2e-3,
                       start: Callable[[np.ndarray, np.ndarray, int], np.ndarray] | None = None) -> MergeSlab:
    """The laterally uniform layer under a comb of vertical chains ``spacing`` apart, each
    carrying ``chain_force``, absorbing top and bottom.

    The equation is invariant under a common scaling of all forces except through the
    cutoff, so only ``cutoff / chain_force`` matters (1.25e-3 in ``confined-frozen``).

    Parameters
    ----------
    law : SplitLaw;  theta_max : radians in [0, pi/2]
    height, lam, spacing : lengths (units of a), > 0;  rho : defects per unit area, > 0
    chain_force : > 0;  cutoff : f_c in (0, chain_force), forces below it are dropped
    grid : MergeGrid;  tol : change of mu, and ``tol_force`` the estimated distance of each
    force leaving from its limit (per unit of the load), below which the passes end;
    max_passes : int >= 1
    start : None, or ``start(theta, f, nz)`` returning the first pass's arrivals of chains
        born within each cell (see :func:`march`), for angle bins ``theta`` (radians from
        the vertical), force bins ``f`` and ``nz`` depth cells
    """
    check_layer(height, lam, rho, spacing, chain_force, cutoff, grid, tol, tol_force, max_passes)
    t0 = time.perf_counter()
    nth = grid.n_theta
    dth = 2 * math.pi / nth
    theta = -math.pi + (np.arange(nth) + 0.5) * dth
    j0, lf0, f = force_bins(grid, chain_force, cutoff)
    nz = max(2, int(round(height / (grid.dz_over_lambda * lam))))
    kth, kf, kw = _split_kernel(law, theta_max, grid, dth)
    tab = _pair_table(nth, f, lf0, grid.per_decade)
    # the load: 1/spacing vertical chains per width (theta = 0 is the middle bin), each
    # with the force f[j0] = chain_force
    phi_top = np.zeros((nth, f.size))
    phi_top[nth // 2, j0] = 1.0 / spacing
    m = march(np.cos(theta), f, phi_top, lambda a, mu: _births(a, mu, kth, kf, kw, f, tab, grid.per_decade),
              height / nz, nz, lam, rho, tol, tol_force, max_passes, None if start is None else start(theta, f, nz))
    return m.solution(np.sin(theta), np.cos(theta), t0)


@dataclass
class March:
    """What :func:`march` leaves: per depth cell the arrivals (nz, angles, force bins) and
    the births' (split defects, merge defects, dropped force) per width, the faces' fluxes
    going down and up (nz + 1, ...), and the passes' record."""

    z: np.ndarray
    dz: float
    f: np.ndarray
    lam: float
    rho: float
    arrivals: np.ndarray
    births: np.ndarray
    down_faces: np.ndarray
    up_faces: np.ndarray
    forces: tuple
    history: list
    passes: int
    change: float
    dforce: float
    converged: bool

    def solution(self, ex: np.ndarray, ez: np.ndarray, t0: float) -> MergeSlab:
        """The :class:`MergeSlab`, with sigma_aa = sum of n f <n_a^2> over the grid, n = lam A / dz
        the chain length per unit volume; ``ex``, ``ez``: the rms n_x and n_z of each angle bin."""
        dz = self.dz
        n = self.lam * self.arrivals / dz
        sxx = np.einsum("jtf,tf->j", n, (ex[:, None] * self.f[None, :]) * ex[:, None])
        szz = np.einsum("jtf,tf->j", n, (ez[:, None] * self.f[None, :]) * ez[:, None])
        total = self.arrivals.sum(axis=(1, 2))
        split = self.births[:, 0] / (self.rho * dz)
        merge = self.births[:, 1] / (self.rho * dz)
        mid = (0.5 * (self.down_faces[:-1] + self.down_faces[1:]).sum(axis=(1, 2))
               + 0.5 * (self.up_faces[:-1] + self.up_faces[1:]).sum(axis=(1, 2)))
        bottom_f, top_f, dropped_f = self.forces   # the last pass's, per unit of the load
        return MergeSlab(z=self.z, mu=total / (self.rho * dz), crossing=mid, sigma_xx=sxx, sigma_zz=szz,
                         free=1 - split - merge, split=split, merge=merge, bottom_integral=bottom_f,
                         top_force=top_f, dropped_force=dropped_f, passes=self.passes, change=self.change,
                         seconds=time.perf_counter() - t0, history=tuple(self.history), converged=self.converged,
                         force_error=float(self.dforce))


def march(c: np.ndarray, f: np.ndarray, phi_top: np.ndarray, births, dz: float, nz: int, lam: float, rho: float,
          tol: float, tol_force: float, max_passes: int, start: np.ndarray | None = None) -> March:
    """The passes of the depth march (the module's docstring), in 2-D or 3-D alike.

    ``c``: cos theta of the angle bins; ``f``: the force bins; ``phi_top``: the load's chains
    entering through the top face, per unit width (2-D) or area (3-D), by (angle, force bin);
    ``births(a, mu)``: a cell's births from its arrivals, as :func:`_births` returns them;
    ``start``: the first pass's arrivals of chains born within each cell, (nz, angles, force
    bins) per unit width or area, >= 0 (None: none, the solvers' start; another start
    asks whether the passes reach the same solution from another population)."""
    nth, nf = phi_top.shape
    if start is not None:
        start = np.asarray(start, float)
        if start.shape != (nz, nth, nf) or not np.all(np.isfinite(start)) or np.any(start < 0):
            low = float(np.nanmin(start)) if start.size else math.nan
            raise ValueError(f"start (shape {start.shape}, smallest {low:g}) is not allowed: finite arrivals >= 0 "
                             f"of shape (nz, angles, force bins) = {(nz, nth, nf)}")
    ac = np.abs(c)
    with np.errstate(divide="ignore"):   # a horizontal bin (3-D) never leaves its cell: E = 0
        E = np.exp(-dz / (lam * ac))[:, None]
    esc = lam * ac[:, None] * (1 - E) / dz
    down = (c > 0)[:, None]
    fz = c[:, None] * f[None, :]
    load = float(np.sum(phi_top * fz))
    lag_within = np.zeros((nz, nth, nf)) if start is None else start.copy()
    lag_up = np.zeros((nz, nth, nf))
    mu = np.zeros(nz)
    change, passes, dforce = np.inf, 0, np.inf
    history = []
    while passes < max_passes and (change > tol or dforce > tol_force):
        passes += 1
        within = np.zeros((nz, nth, nf))
        up_birth = np.zeros((nz, nth, nf))
        arrivals = np.zeros((nz, nth, nf))
        born = np.zeros((nz, 3))   # split and merge defects per width, dropped force
        phi = phi_top.copy()
        new_mu = np.empty(nz)
        phi_faces = np.zeros((nz + 1, nth, nf))
        phi_faces[0] = phi
        for j in range(nz):
            # the births' own arrivals in the cell, iterated here (INNER times) rather than
            # lagged to the next pass: about a tenth of them arrive where they are born
            own = lag_within[j]
            for _ in range(INNER):
                a = phi * (1 - E) + lag_up[j] + own
                m = a.sum() / (rho * dz)
                b, sp_, mg, lost = births(a, m)
                own = b * (1 - esc)
            arrivals[j] = a
            new_mu[j] = m
            born[j, :3] = sp_, mg, lost
            phi = phi * E + np.where(down, b * esc, 0.0)
            within[j] = own
            up_birth[j] = np.where(down, 0.0, b * esc)
            phi_faces[j + 1] = phi
        bottom = phi
        # chains going up, swept from the bottom
        up = np.zeros((nth, nf))
        up_arr = np.zeros((nz, nth, nf))
        up_faces = np.zeros((nz + 1, nth, nf))
        for j in range(nz - 1, -1, -1):
            up_arr[j] = up * (1 - E)
            up = up * E + up_birth[j]
            up_faces[j] = up
        lag_within, lag_up = within, up_arr
        change = float(np.max(np.abs(new_mu - mu)))
        mu = new_mu
        forces = (float(np.sum(bottom * fz)) / load, float(np.sum(up * fz)) / load, float(born[:, 2].sum()) / load)
        if len(history) >= 2:
            dforce = _remaining(history[-2][1:], history[-1][1:], forces)
        history.append((change,) + forces)
    return March(z=(np.arange(nz) + 0.5) * dz, dz=dz, f=f, lam=lam, rho=rho, arrivals=arrivals, births=born,
                 down_faces=phi_faces, up_faces=up_faces, forces=forces, history=history, passes=passes,
                 change=change, dforce=dforce, converged=bool(change <= tol and dforce <= tol_force))


def check_layer(height, lam, rho, spacing, chain_force, cutoff, grid, tol, tol_force, max_passes) -> None:
    """Refuse, by name, a layer's inputs (2-D or 3-D) that :func:`solve_merging_slab` cannot take."""
    check_passes({"height": height, "lam": lam, "rho": rho, "spacing": spacing, "chain_force": chain_force,
                  "tol": tol, "tol_force": tol_force}, max_passes)
    if not 0 < cutoff < chain_force:
        raise ValueError(f"cutoff = {cutoff!r} is not allowed: in (0, chain_force = {chain_force})")
    if not chain_force < grid.f_max:
        raise ValueError(f"chain_force = {chain_force!r} is not allowed: below the grid's f_max = {grid.f_max}")


def check_passes(positive: dict, max_passes) -> None:
    """Refuse, by name, a length, density, force or tolerance that is not a finite number
    > 0, and a ``max_passes`` that is not an integer >= 1 (the slab's and the box's inputs)."""
    for name, v in positive.items():
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r} is not allowed: a finite number > 0")
    if isinstance(max_passes, bool) or not isinstance(max_passes, int) or max_passes < 1:
        raise ValueError(f"max_passes = {max_passes!r} is not allowed: an integer >= 1")


def force_bins(grid: MergeGrid, chain_force: float, cutoff: float) -> tuple[int, float, np.ndarray]:
    """The force grid: (j0, lf0, bin centres).  Its lowest edge lf0 (log10) lies within half
    a bin of the cutoff, so that the load's ``chain_force`` is the centre of bin j0."""
    j0 = int(round((math.log10(chain_force / cutoff)) * grid.per_decade - 0.5))
    lf0 = math.log10(chain_force) - (j0 + 0.5) / grid.per_decade
    nf = int(math.ceil(grid.per_decade * (math.log10(grid.f_max) - lf0)))
    return j0, lf0, 10 ** (lf0 + (np.arange(nf) + 0.5) / grid.per_decade)


def check_scene(scene) -> None:
    """Refuse, by name, a scene the mean-field solvers cannot take: another medium, or small
    forces not handled by the cutoff (the force grid starts there)."""
    if scene.medium.kind != "mean-field":
        raise ValueError(f"medium.kind = {scene.medium.kind!r}: this solver is for the mean-field medium")
    if scene.effects.small_forces != "cutoff":
        raise ValueError(f"effects.small_forces = {scene.effects.small_forces!r}: the solver's force grid starts "
                         "at the cutoff ('cutoff')")


def _remaining(f0, f1, f2) -> float:
    """The largest distance of the forces ``f2`` from their limit, estimated from three
    successive passes converging geometrically: the last change times r / (1 - r), with r
    the ratio of the last two changes (infinite while the changes do not shrink)."""
    out = 0.0
    for a, b, c in zip(f0, f1, f2):
        d1, d2 = abs(b - a), abs(c - b)
        if d2 <= 1e-14:
            continue
        r = d2 / d1 if d1 > 0 else math.inf
        out = max(out, d2 * r / (1 - r) if r < 1 else math.inf)
    return out


def _births(a, mu, kth, kf, kw, f, tab, per_decade):
    """Births in a cell from its arrivals ``a`` (per width): splits with probability
    exp(-mu), merges for K >= 1.  Returns (births, split defects, merge defects, force
    dropped below the cutoff), per unit width."""
    tot = a.sum()
    if tot <= 0:
        return np.zeros(a.shape), 0.0, 0.0, 0.0
    p0 = math.exp(-mu)
    out, lost = split_births(a * p0, kth, kf, kw, f, per_decade)
    merged, merge_defects, lost_m = merge_births(a, mu, tab)
    return out + merged, tot * p0, merge_defects, lost + lost_m


def split_births(src, kth, kf, kw, f, per_decade):
    """The children of the arrivals ``src`` (..., angles, force bins) that split: shifted
    by the kernel's integer offsets (periodic in angle; above f_max kept in the top bin,
    below the grid dropped).  Any leading axes (a row of cells) are carried along.
    Returns (children, force dropped below the cutoff)."""
    nf = src.shape[-1]
    out = np.zeros(src.shape)
    lost = 0.0
    for st, sf, w in zip(kth, kf, kw):
        moved = np.roll(src, st, axis=-2) * w
        if sf > 0:
            sf = min(sf, nf - 1)
            out[..., sf:] += moved[..., :nf - sf]
            out[..., -1] += moved[..., nf - sf:].sum(axis=-1)   # above f_max: kept in the top bin
        elif sf < 0:
            keep = max(nf + sf, 0)   # a child with a tiny share can fall below the whole grid
            if keep:
                out[..., :keep] += moved[..., nf - keep:]
            lost += float(np.sum(moved[..., :nf - keep] * f[:nf - keep])) * 10 ** (sf / per_decade)
        else:
            out += moved
    return out, lost


def merge_births(a, mu, tab, prune: float = 1e-10):
    """The chains leaving the merging defects of a cell with arrivals ``a`` (angles, force
    bins) and mean arrivals ``mu`` per defect: K >= 1 other arrivals with probability
    P(K = k), the arrival the carrier with probability 1/(k + 1), the merged chain the
    resultant of k + 1 arrivals (the (k + 1)-fold convolution of the cell's arrival
    distribution); partner bins holding less than ``prune`` of the arrivals are left out.
    Returns (births, merge defects, force dropped below the cutoff)."""
    nth, nf = a.shape
    return merge_series(a, mu, lambda idx, pw: PairMatrix(_pair_rows, nth * nf, (idx, pw, tab, nth, nf)), prune)


def merge_series(a, mu, merge, prune: float = 1e-10):
    """:func:`merge_births` on any grid: ``merge(idx, pw)`` is the merge with partners from
    bins ``idx`` with weights ``pw`` (a :class:`PairMatrix`), which returns for a
    distribution ``c`` (flat) the distribution of the sum of a chain from ``c`` and a
    partner, and the force it drops below the grid.  The partners are the cell's arrivals
    for every k, so one merge serves the whole series."""
    tot = a.sum()
    out = np.zeros(a.shape)
    pbar = a / tot
    idx = np.flatnonzero(pbar.ravel() > prune)
    pw = pbar.ravel()[idx]
    conv = pbar.ravel().copy()
    op = merge(idx, pw)
    merge_defects = lost = 0.0
    k = 0
    pk = math.exp(-mu)
    tail = 1.0 - pk
    while tail > 1e-6:
        k += 1
        pk *= mu / k
        tail -= pk
        conv, dl = op(conv)
        share = tot * pk / (k + 1)
        out += share * conv.reshape(a.shape)
        lost += share * dl
        merge_defects += share
        conv /= max(conv.sum(), 1e-300)
    return out, merge_defects, lost


class PairMatrix:
    """A merge with fixed partners as a linear map: row i of its matrix is the distribution
    (flat) of the sum of a chain in bin i and a partner, ``lost[i]`` the force that sum drops
    below the grid.  A row is built, by ``rows_kernel(rows, mat, lost, *args)`` (one pass
    through the pair table, as one convolution of a chain in that bin), when a distribution
    first reaches its bin; a cell's series of k + 1-fold sums then costs one pass for each
    bin it reaches, not one for every k and bin (measured: a 3-D layer's series reaches 46-59 %
    of the bins, a 2-D slab's a median of 92 %)."""

    def __init__(self, rows_kernel, size: int, args: tuple):
        self.rows_kernel, self.args = rows_kernel, args
        self.mat = np.zeros((size, size))
        self.lost = np.zeros(size)
        self.built = np.zeros(size, dtype=bool)

    def __call__(self, c: np.ndarray) -> tuple[np.ndarray, float]:
        """The distribution of the sum of a chain from ``c`` (flat) and a partner, and the
        force dropped below the grid; bins of ``c`` holding no more than 1e-10 of its largest
        are left out."""
        floor = 1e-10 * c.max()
        new = np.flatnonzero((c > floor) & ~self.built)
        if new.size:
            self.rows_kernel(new, self.mat, self.lost, *self.args)
            self.built[new] = True
        return _apply(c, floor, self.mat, self.lost)


#: the columns of a pair table (see :func:`_pair_table`)
SHIFT, QT, JF, PF, R, LOST, KIND = range(7)
BINNED, BELOW, ZERO = 0, 1, 2


def _pair_table(nth: int, f: np.ndarray, lf0: float, per_decade: int) -> np.ndarray:
    """Where the sum of two grid vectors falls, by (angle difference, force bin of the
    one, force bin of the other), shared between neighbouring bins: the angle linearly,
    the force so that the expected force is exact.

    The grid is uniform in angle, so the sum of bins (i_theta, i_f) and (j_theta, j_f) is
    the sum for the difference d = i_theta - j_theta rotated by j_theta bins: tabulated
    once per grid, a convolution is then table lookups.  Row (d * nf + i_f) * nf + j_f
    (its numbers side by side, so a lookup touches one place), columns: ``SHIFT`` (angle bins from j_theta to the lower
    neighbour of the sum) and ``QT`` (the upper neighbour's share); ``JF`` (lower force
    bin) and ``PF``; ``R`` (the sum's force); ``LOST`` (the force of the lower force share
    per unit weight, lost where that bin lies below the grid: a sum binned at all is at
    most half a bin below the lowest centre, so its upper share is always on the grid);
    ``KIND``: ``BINNED``, ``BELOW`` the whole grid (``R`` is lost) or a ``ZERO`` sum.
    """
    dth = 2 * math.pi / nth
    nf = f.size
    d = np.arange(nth)[:, None, None] * dth
    fi, fj = f[None, :, None], f[None, None, :]
    # in the frame of the second vector (along its own axis) the first is at angle d
    ry = np.broadcast_to(fi * np.sin(d), (nth, nf, nf))
    rz = fj + fi * np.cos(d)
    r = np.hypot(ry, rz)
    t = np.arctan2(ry, rz) / dth
    shift = np.floor(t)
    with np.errstate(divide="ignore"):
        u = (np.log10(r) - lf0) * per_decade - 0.5
    kind = np.where(r <= 0.0, ZERO, np.where(u < -0.5, BELOW, BINNED))
    u = np.where(kind == BINNED, u, 0.0)
    jf = np.floor(u)
    pf = (10.0 ** ((u - jf) / per_decade) - 1.0) / (10.0 ** (1.0 / per_decade) - 1.0)
    lost = r * 10.0 ** ((jf - u) / per_decade) * (1.0 - pf)
    cols = (shift, t - shift, jf, pf, r, lost, kind)   # the order of SHIFT ... KIND
    return np.stack([np.broadcast_to(c, (nth, nf, nf)).ravel() for c in cols], axis=1).astype(float)


#: the bins a merge's matrix writes are cut into this many blocks, run in parallel, each
#: adding its sources in order: the result does not depend on the number of threads
BLOCKS = 16


@kernel(parallel=True)
def _pair_rows(rows, mat, lost, idx, pw, tab, nth, nf):  # pragma: no cover - compiled
    """Rows ``rows`` of a :class:`PairMatrix` on the grid, written into ``mat`` and ``lost``
    (zero there before): the distribution of the sum of a vector in bin i and one from the
    partners (grid bins ``idx`` with weights ``pw``), binned on the grid by the pair table
    ``tab`` (:func:`_pair_table`), and the force below the cutoff apart.  Each row is summed
    by one thread in partner order, so it does not depend on the number of threads."""
    jth, jfr = idx // nf, idx % nf
    for r in numba.prange(rows.shape[0]):
        i = rows[r]
        out = mat[i]
        dropped = 0.0
        ith, ifr = i // nf, i % nf
        for j in range(pw.shape[0]):
            d = ith - jth[j]
            if d < 0:
                d += nth
            row = tab[(d * nf + ifr) * nf + jfr[j]]
            kind = row[KIND]
            if kind == ZERO:
                continue
            wgt = pw[j]
            if kind == BELOW:
                dropped += wgt * row[R]
                continue
            it = jth[j] + int(row[SHIFT])
            jf = int(row[JF])
            qt, pf = row[QT], row[PF]
            for a in range(2):
                ia = it + a
                if ia >= nth:
                    ia -= nth
                elif ia < 0:
                    ia += nth
                wa = wgt * (qt if a else 1.0 - qt)
                for b in range(2):
                    jb = jf + b
                    if jb < 0:   # b = 0 only (see LOST)
                        dropped += wa * row[LOST]
                        continue
                    if jb >= nf:
                        jb = nf - 1
                    out[ia * nf + jb] += wa * (pf if b else 1.0 - pf)
        lost[i] = dropped


@kernel(parallel=True)
def _apply(c, floor, mat, lost):  # pragma: no cover - compiled
    """``c @ mat`` and ``c @ lost`` over the bins of ``c`` above ``floor`` (the rows built),
    by plain loops with the sources in order in each block of targets, so the sums do not
    depend on the number of threads."""
    size = c.shape[0]
    out = np.zeros(mat.shape[1])
    for blk in numba.prange(BLOCKS):
        lo, hi = blk * out.shape[0] // BLOCKS, (blk + 1) * out.shape[0] // BLOCKS
        for i in range(size):
            ci = c[i]
            if ci <= floor:
                continue
            for t in range(lo, hi):
                out[t] += ci * mat[i, t]
    dropped = 0.0
    for i in range(size):
        if c[i] > floor:
            dropped += c[i] * lost[i]
    return out, dropped


def solve_scene_extrapolated(scene, grid: MergeGrid = MergeGrid()) -> tuple[MergeSlab, dict]:
    """:func:`solve_scene` on N, 2N - 1 and 4N - 3 angles (N = ``grid.n_theta``: each
    halves the angular bin), and the stress ratio in the middle fifth and the bottom
    integral extrapolated to infinitely many angles with the order measured
    (``numerics.richardson``; the angles are the grid's main error, docs/physics.md §9).

    Returns the finest solution and {quantity: Extrapolation}; the three solutions' values
    and seconds are under ``"grids"``."""
    ns = (grid.n_theta, 2 * grid.n_theta - 1, 4 * grid.n_theta - 3)
    return extrapolated([solve_scene(scene, replace(grid, n_theta=n)) for n in ns], ns, ns)


def extrapolated(sols: list, angles, sizes) -> tuple[MergeSlab, dict]:
    """The finest of three solutions on ``angles`` and {quantity: Extrapolation} of the
    stress ratio in the middle fifth and the bottom integral, extrapolated on grid
    ``sizes`` (proportional to one over the angular spacing); the three solutions' values
    and seconds under ``"grids"``."""
    recs = [s.summary() for s in sols]
    out = {key: extrapolate([r[key] for r in recs], sizes) for key in ("stress_ratio_mid", "bottom_integral")}
    out["grids"] = [{"angles": n, "stress_ratio_mid": r["stress_ratio_mid"], "bottom_integral": r["bottom_integral"],
                     "seconds": s.seconds} for n, r, s in zip(angles, recs, sols)]
    return sols[-1], out


def solve_scene(scene, grid: MergeGrid = MergeGrid()) -> MergeSlab:
    """A mean-field scene's laterally uniform layer: periodic sides under a uniform load
    (boxes are refused by name: ``merging_box.solve_scene_box`` solves them)."""
    g, src = scene.geometry, scene.source
    check_scene(scene)
    if g.sides != "periodic" or src.kind != "uniform" or g.dim != 2:
        raise ValueError("the mean-field solver handles the laterally uniform layer only: geometry.sides = "
                         f"'periodic', source.kind = 'uniform', geometry.dim = 2 (got {g.sides!r}, {src.kind!r}, {g.dim}); "
                         "2-D boxes: merging_box.solve_scene_box; 3-D layers: merging3d.solve_scene_3d")
    return solve_merging_slab(scene.law, scene.theta_max, g.height, scene.mean_free_path, scene.medium.defect_density,
                              src.spacing, src.force * src.spacing / g.width, scene.effects.cutoff, grid)
