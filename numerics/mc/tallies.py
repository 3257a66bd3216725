"""Tallies: raw per-chunk sums from the engines, and the statistics that judge them.

Engines call a :class:`ChunkTally`; it keeps per-sample scores (so that every error bar
and every convergence statistic comes from independent samples) and per-bin sums.  An
absorbed chain is booked by :func:`score_exit` and a finished sample folded in by
:func:`close_sample`, compiled functions that the annealed kernel calls directly and the
frozen engine through :meth:`ChunkTally.absorbed` and :meth:`ChunkTally.close`.
:func:`convergence` turns per-sample scores into mean, standard error and the checks a
transport code uses to decide whether a tally can be trusted (MCNP's: relative error,
variance of the variance, figure of merit over the run, slope of the tail of the largest
scores), with a plain verdict.

This module alone knows how the tallies are laid out in arrays.  Everything else reads
them by name, through the functions at the end (:func:`wall_force`, :func:`field`,
:func:`bottom_profile`, ...) that ``RunResult`` offers as methods.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..jit import kernel
from .geometry import BOTTOM, WALL_NAMES, Box
from .scene import Scene

__all__ = ["FIELDS", "ChunkTally", "Estimate", "bottom_integral", "bottom_profile", "combine", "convergence",
           "dropped_force", "dropped_magnitude", "field", "summarize", "wall_force"]

#: the field tallies, in their order in the arrays: T[g] = (1/V) sum f l g(n) per cell
#: for g = 1, n_x, n_z, n_x n_x, n_x n_z, n_z n_z; in the paper's normalization
#: p = T[1]/D, J = T[n]/D, sigma = T[n n]
FIELDS = ("p", "J_x", "J_z", "sigma_xx", "sigma_xz", "sigma_zz")
_FIELD_OVER_D = {"p", "J_x", "J_z"}


@dataclass(frozen=True)
class Estimate:
    """A tallied quantity: mean and standard error (arrays or floats, same shape)."""

    mean: object
    error: object


def _add_at(target: np.ndarray, rows: np.ndarray, cols, values: np.ndarray) -> None:
    """``target[rows, cols] += values`` with repeated indices, by bincount over the rows
    actually hit (np.add.at does the same about ten times slower)."""
    if rows.size == 0:
        return
    lo, hi = int(rows.min()), int(rows.max()) + 1
    block = target[lo:hi]
    width = int(np.prod(block.shape[1:]))
    flat = (rows - lo) * width + cols  # cols: an index array, or one column for all
    block += np.bincount(flat, weights=values, minlength=block.size).reshape(block.shape)


@kernel
def _track(fields, sid, pos, dirs, f, ell, u, w, h, periodic, nx, nz):  # pragma: no cover - compiled
    """``ChunkTally.track``'s scores: flight i at the point ``u[i]`` of its length, in the
    cell it falls in, for the six fields (the order of :data:`FIELDS`).  Summed first into
    a block of the rows hit, flight by flight, and the block then added: the sums and
    their rounding of :func:`_add_at`."""
    lo, hi = sid.min(), sid.max() + 1
    block = np.zeros((hi - lo, fields.shape[1], fields.shape[2]))
    last = pos.shape[1] - 1
    for i in range(sid.shape[0]):
        s = u[i] * ell[i]
        x, z = pos[i, 0] + s * dirs[i, 0], pos[i, last] + s * dirs[i, last]
        if periodic:   # a flight across the seam is scored where it really is
            x = (x + w) % (2 * w) - w
        ix = min(max(int((x + w) / (2 * w) * nx), 0), nx - 1)
        iz = min(max(int(z / h * nz), 0), nz - 1)
        cell = iz * nx + ix
        a, b = dirs[i, 0], dirs[i, last]
        fl = f[i] * ell[i]
        r = block[sid[i] - lo]
        r[0, cell] += fl
        r[1, cell] += fl * a
        r[2, cell] += fl * b
        r[3, cell] += fl * (a * a)
        r[4, cell] += fl * (a * b)
        r[5, cell] += fl * (b * b)
    fields[lo:hi] += block


class ChunkTally:
    """Accumulates what one chunk of samples scores (only the tallies asked for).

    The bottom stress is scored one sample at a time into ``row`` (by
    :func:`score_exit`, which the compiled engines call directly) and folded into the
    per-unit sums when the sample is closed (:func:`close_sample`): so no engine keeps an
    (n, bins) array unless every sample's profile is asked for (``bottom_samples``).
    """

    def __init__(self, scene: Scene, n: int, unit: int = 1, keep_rows: bool | None = None):
        self.scene, self.n, self.unit = scene, n, unit
        self.box = Box.from_scene(scene)
        d, W = self.box.dim, self.box.n_walls
        self.bins = scene.tallies.bottom_bins if scene.tallies.bottom else 0
        # "exchange": the mean-field medium's force handed on in merges minus received
        self.vec = {k: np.zeros((n, d)) for k in ("applied", "dropped", "roulette", "capped", "exchange")}
        # the dropped vector's components cancel between chains pointing up and down, so the
        # size of what the cutoff removes is its own scalar: the sum of the dropped forces
        self.dropped_abs = np.zeros(n)
        self.walls = np.zeros((n, W, d))
        units = -(-n // unit)
        self.bottom_sum = np.zeros((units, self.bins))
        self.bottom_sumsq = np.zeros((units, self.bins))
        self.bottom_integral = np.zeros(n)
        keep = scene.tallies.bottom_samples if keep_rows is None else keep_rows
        self.bottom = np.zeros((n if keep else 0, self.bins))
        self.row = np.zeros(2 * self.bins + 1)  # profile, touched bins, their count
        self.capped_flag = np.zeros(n, bool)
        self.n_events = np.zeros(n, np.int64)
        self.fields_on = bool(scene.tallies.fields)
        if self.fields_on:
            self.nx, self.nz = scene.tallies.field_cells
            self.fields = np.zeros((n, 6, self.nx * self.nz))

    # scoring -------------------------------------------------------------------
    def applied(self, sid, fn):
        self._vec("applied", sid, fn)

    def _vec(self, key, sid, fn):
        d = fn.shape[1]
        for j in range(d):
            _add_at(self.vec[key], sid, j, fn[:, j])

    def absorbed(self, k: int, wall, end, dirs, f) -> None:
        """Chains of sample ``k`` absorbed at ``wall`` (array), ending at ``end`` (n, dim)
        with directions ``dirs`` (n, dim) and forces ``f``."""
        _exits(self.walls[k], self.row, wall, end, dirs, f, self.box.half_width)

    def close(self, k: int) -> None:
        """Sample ``k`` is scored: fold its bottom profile into the sums."""
        u = k // self.unit
        close_sample(self.row, self.bottom_sum[u], self.bottom_sumsq[u], self.bottom_integral,
                     self.bottom, k)

    def dropped(self, sid, fn):
        self._vec("dropped", sid, fn)
        np.add.at(self.dropped_abs, sid, np.linalg.norm(fn, axis=1))

    def track(self, sid, pos, dirs, f, ell, rng):
        """Track-length estimator on the field grid (cells in x and z; in 3-D each cell spans
        the whole y range): the whole flight is scored at one uniformly drawn point of it,
        which is unbiased for every cell."""
        u = rng.random(sid.size)
        if sid.size:
            _track(self.fields, sid, pos, dirs, f, ell, u, self.box.half_width, self.box.height,
                   self.box.periodic, self.nx, self.nz)

    # result --------------------------------------------------------------------
    def result(self) -> dict:
        residual = (self.vec["applied"] - self.vec["dropped"] - self.vec["roulette"] - self.vec["capped"]
                    - self.vec["exchange"])
        for j in range(self.walls.shape[1]):  # numpy's sum over a short middle axis is slow
            residual -= self.walls[:, j]
        norm = np.linalg.norm(self.vec["applied"], axis=1)
        out = {
            "applied": self.vec["applied"], "walls": self.walls,
            "dropped": self.vec["dropped"], "dropped_abs": self.dropped_abs, "roulette": self.vec["roulette"],
            "capped_force": self.vec["capped"], "capped": self.capped_flag, "exchange": self.vec["exchange"],
            "events": self.n_events,
            "ledger_residual": np.linalg.norm(residual, axis=1) / np.where(norm > 0, norm, 1.0),
            "ledger_residual_vec": residual,
        }
        # sums over samples are kept per unit of randomness (partials in a leading axis) and
        # added up only by combine(), in unit order: so they do not depend on the chunks
        out["n"] = np.array([min(self.unit, self.n - a) for a in range(0, self.n, self.unit)])
        if self.bins:
            out["bottom_integral"] = self.bottom_integral
            out["bottom_sum"], out["bottom_sumsq"] = self.bottom_sum, self.bottom_sumsq
            if self.scene.tallies.bottom_samples:
                out["bottom_samples"] = self.bottom
        if self.fields_on:
            out["fields_sum"] = self._partials(self.fields)
            out["fields_sumsq"] = self._partials(self.fields ** 2)
            # every sample's sigma_xx and sigma_zz summed over the middle fifth of the depth,
            # so the mid-layer ratio gets its error from the samples themselves (covariance
            # included)
            rows = mid_rows(self.nz)
            cols = (rows[:, None] * self.nx + np.arange(self.nx)).ravel()
            out["mid_sigma"] = np.stack([self.fields[:, 3, cols].sum(axis=1), self.fields[:, 5, cols].sum(axis=1)],
                                        axis=1)
        return out

    def _partials(self, a: np.ndarray) -> np.ndarray:
        return np.stack([a[i:i + self.unit].sum(axis=0) for i in range(0, self.n, self.unit)])


@kernel(inline="always")
def score_exit(walls_k, row, wall, x, y, nx, ny, nz, f, w, planar):  # pragma: no cover - compiled
    """Book one chain absorbed at ``wall`` at (x, y) with direction n and force f: its
    force vector on that wall (``walls_k``: shape (walls, dim) of its sample) and, at the
    bottom, its vertical stress f ``|n_z|`` (compression positive) in its bin of ``row``: x
    across the full width in 2-D, the radius in 3-D (corners beyond w are not binned).

    ``row`` has ``bins`` entries, then the list of bins touched so far and its length
    (the last entry), so that closing a sample costs its chains, not the bins."""
    if planar:
        walls_k[wall, 0] += f * nx
        walls_k[wall, 1] += f * nz
    else:
        walls_k[wall, 0] += f * nx
        walls_k[wall, 1] += f * ny
        walls_k[wall, 2] += f * nz
    bins = (row.shape[0] - 1) // 2
    g = f * abs(nz)
    if wall != BOTTOM or bins == 0 or not g > 0.0:
        return
    if planar:
        c = (x + w) / (2 * w)
    else:
        c = math.sqrt(x * x + y * y) / w
        if c >= 1:
            return
    b = min(max(int(c * bins), 0), bins - 1)
    if row[b] == 0.0:  # scores are positive: a zero bin is untouched
        nt = int(row[-1])
        row[bins + nt] = b
        row[-1] = nt + 1
    row[b] += g


@kernel(inline="always")
def close_sample(row, bsum, bsumsq, integral, rows, k):  # pragma: no cover - compiled
    """Fold the finished sample k's profile (``row``, see :func:`score_exit`) into its
    unit's sums (in sample order, so grouping samples into chunks changes nothing), record
    its integral (and the profile itself if ``rows`` is not empty), and clear ``row``."""
    bins = (row.shape[0] - 1) // 2
    tot = 0.0
    for j in range(int(row[-1])):
        b = int(row[bins + j])
        v = row[b]
        bsum[b] += v
        bsumsq[b] += v * v
        tot += v
        if rows.shape[0]:
            rows[k, b] = v
        row[b] = 0.0
    row[-1] = 0.0
    integral[k] = tot


@kernel
def _exits(walls_k, row, wall, end, dirs, f, w):  # pragma: no cover - compiled
    planar = end.shape[1] == 2
    for i in range(f.shape[0]):
        if planar:
            score_exit(walls_k, row, wall[i], end[i, 0], 0.0, dirs[i, 0], 0.0, dirs[i, 1], f[i], w, True)
        else:
            score_exit(walls_k, row, wall[i], end[i, 0], end[i, 1], dirs[i, 0], dirs[i, 1], dirs[i, 2],
                       f[i], w, False)


SUMMED = ("bottom_sum", "bottom_sumsq", "fields_sum", "fields_sumsq", "n", "mf_arrivals")


def combine(chunks: list[dict]) -> dict:
    """Chunks in chunk order: per-sample arrays concatenated; sums added one unit of
    randomness after the other (each chunk holds its units' partial sums), so the result
    does not depend on how units were grouped into chunks."""
    out: dict = {}
    for key in chunks[0]:
        vals = [c[key] for c in chunks]
        if key in SUMMED:
            acc = np.zeros_like(np.asarray(vals[0][0], dtype=float))
            for v in vals:
                for part in v:
                    acc = acc + part
            out[key] = acc
        elif len(vals) == 1:
            out[key] = np.atleast_1d(vals[0])
        else:
            out[key] = np.concatenate([np.atleast_1d(v) for v in vals], axis=0)
    return out


def convergence(x: np.ndarray, seconds: float | None = None, cumulative_points: int = 10) -> dict:
    """Mean, standard error and MCNP-style convergence checks of per-sample scores.

    Returns a dict with ``mean``, ``se``, ``rel_error`` (R), ``vov`` (variance of the
    variance), ``fom`` (1/(R^2 T)) and ``fom_drift`` (relative spread of the FOM over
    the second half of the run), ``tail_slope`` (slope of the PDF of the largest
    scores, Hill estimator over the top 5 %; MCNP asks for >= 3, i.e. finite
    variance), ``r_decrease`` (does R fall like 1/sqrt(N) over the run?) and
    ``trustworthy`` with the list of failed checks in ``problems``.
    """
    x = np.asarray(x, float)
    n = x.size
    res = {"n": n}
    if n < 2:
        return res | {"mean": float(x.mean()) if n else math.nan, "se": math.inf, "rel_error": math.inf,
                      "vov": math.inf, "trustworthy": False, "problems": ["fewer than 2 samples"]}
    mean = x.mean()
    d = x - mean
    s2 = np.sum(d * d)
    se = math.sqrt(s2 / (n * (n - 1)))
    R = se / abs(mean) if mean != 0 else math.inf
    vov = float(np.sum(d ** 4) / s2 ** 2 - 1.0 / n) if s2 > 0 else 0.0
    res |= {"mean": float(mean), "se": float(se), "rel_error": float(R), "vov": vov}
    # R along the run (cumulative), for the 1/sqrt(N) and FOM checks
    marks = np.unique(np.linspace(max(2, n // cumulative_points), n, cumulative_points).astype(int))
    Rs = []
    for m in marks:
        xm = x[:m]
        sm = xm.std(ddof=1) / math.sqrt(m)
        Rs.append(sm / abs(xm.mean()) if xm.mean() != 0 else math.inf)
    Rs = np.array(Rs)
    res["r_history"] = [float(r) for r in Rs]
    half = marks >= n / 2
    if seconds:
        with np.errstate(divide="ignore"):  # R = 0 when every sample scores the same
            fom = 1.0 / (Rs ** 2 * (seconds * marks / n))
        res["fom"] = float(fom[-1])
        res["fom_drift"] = float(np.std(fom[half]) / np.mean(fom[half])) if np.sum(half) > 1 else 0.0
    # R should fall roughly like N^-1/2 over the second half
    if np.sum(half) > 1 and np.all(np.isfinite(Rs[half])) and np.all(Rs[half] > 0):
        slope = np.polyfit(np.log(marks[half]), np.log(Rs[half]), 1)[0]
        res["r_slope"] = float(slope)
    top = np.sort(x[x > 0])[::-1]
    k = max(10, int(0.05 * top.size))
    if top.size > k + 1:
        tail = top[: k + 1]
        hill = np.mean(np.log(tail[:-1] / tail[-1]))
        res["tail_slope"] = float(1.0 + 1.0 / hill) if hill > 0 else math.inf
    problems = []
    if not R < 0.1:
        problems.append(f"relative error R = {R:.3g} >= 0.1")
    if not vov < 0.1:
        problems.append(f"variance of the variance {vov:.3g} >= 0.1")
    if res.get("tail_slope", math.inf) < 3:
        problems.append(f"tail slope {res['tail_slope']:.2f} < 3 (infinite variance likely)")
    if res.get("r_slope", -0.5) > -0.25:
        problems.append(f"R does not fall like N^-1/2 (log-log slope {res['r_slope']:.2f})")
    if res.get("fom_drift", 0.0) > 0.3:
        problems.append(f"figure of merit drifts by {res['fom_drift']:.0%} over the second half")
    res["problems"] = problems
    res["trustworthy"] = not problems
    return res


def _per_sample(a: np.ndarray) -> Estimate:
    """Mean over samples (axis 0) and its standard error."""
    n = a.shape[0]
    se = a.std(axis=0, ddof=1) / math.sqrt(n) if n > 1 else np.full(a.shape[1:], np.inf)
    return Estimate(a.mean(axis=0), se)


def wall_force(result: dict, wall: str, per_sample: bool = False):
    """Mean force vector absorbed by ``wall`` (one of ``WALL_NAMES`` present in the box),
    per sample, with its standard error (components x, [y,] z); with ``per_sample`` the
    force vector of every sample, shape (samples, dim)."""
    walls = result["walls"]
    names = WALL_NAMES[:walls.shape[1]]
    if wall not in names:
        raise ValueError(f"wall must be one of {names}, got {wall!r}")
    f = walls[:, names.index(wall)]
    return f if per_sample else _per_sample(f)


def dropped_force(result: dict) -> Estimate:
    """Mean force vector dropped by the cutoff, per sample (components x, [y,] z).

    Signed: a dropped chain pointing up counts negative in z, so this is the cutoff's share
    of the ledger, not the size of what it removed (see :func:`dropped_magnitude`)."""
    return _per_sample(result["dropped"])


def dropped_magnitude(result: dict) -> Estimate:
    """Mean sum of the forces ``|f|`` the cutoff dropped, per sample (in units of the applied
    force when that is 1): never negative, whatever the chains' directions."""
    if "dropped_abs" not in result:
        raise KeyError("this run predates the dropped-force magnitude tally (chainsplit 0.4); rerun it")
    return _per_sample(result["dropped_abs"])


def bottom_integral(result: dict) -> Estimate:
    """Integral of the bottom stress per sample: mean and standard error."""
    b = result["bottom_integral"]
    return Estimate(float(b.mean()), float(b.std(ddof=1) / math.sqrt(b.size)) if b.size > 1 else math.inf)


def field(result: dict, scene: Scene, name: str) -> Estimate:
    """A field tally (one of :data:`FIELDS`) per cell, shape (nz, nx): mean and standard
    error over samples, per unit area (2-D) or volume (3-D: the cells span the y range)."""
    if name not in FIELDS:
        raise ValueError(f"field must be one of {FIELDS}, got {name!r}")
    nx, nz = scene.tallies.field_cells
    V = (scene.geometry.width / nx) * (scene.geometry.height / nz) * (scene.geometry.width if scene.geometry.dim == 3
                                                                       else 1.0)
    n = int(result["n"])
    k = FIELDS.index(name)
    m = result["fields_sum"].reshape(6, nz, nx)[k] / n
    var = np.maximum(result["fields_sumsq"].reshape(6, nz, nx)[k] / n - m ** 2, 0) / (n - 1)
    scale = V * (scene.geometry.dim if name in _FIELD_OVER_D else 1)
    return Estimate(m / scale, np.sqrt(var) / scale)


def mid_rows(nz: int) -> np.ndarray:
    """Rows of the field grid whose centres lie in the middle fifth of the depth (the
    middle row when none does)."""
    centres = (np.arange(nz) + 0.5) / nz
    rows = np.flatnonzero((centres >= 0.4) & (centres <= 0.6))
    return rows if rows.size else np.array([nz // 2])


def ratio_of_means(a: np.ndarray, b: np.ndarray) -> Estimate:
    """mean(a) / mean(b) of paired per-sample values, its standard error by the delta
    method with the samples' covariance (nan for fewer than two samples)."""
    r = a.mean() / b.mean()
    if a.size < 2:
        return Estimate(float(r), float("nan"))
    c = np.cov(a, b, ddof=1)
    var = (c[0, 0] / a.mean() ** 2 + c[1, 1] / b.mean() ** 2 - 2 * c[0, 1] / (a.mean() * b.mean())) * r ** 2
    return Estimate(float(r), float(np.sqrt(max(var, 0.0) / a.size)))


def stress_ratio_mid(result: dict) -> Estimate:
    """sigma_xx / sigma_zz over the middle fifth of the depth (:func:`ratio_of_means` of
    the samples' mid-layer sums).  Frozen samples that did not settle are left out (their
    state is not a network); when none settled there is no ratio: NaN."""
    m = result["mid_sigma"]
    if "unsettled" in result and np.any(result["unsettled"]):
        if np.all(result["unsettled"]):
            return Estimate(float("nan"), float("nan"))
        m = m[~result["unsettled"].astype(bool)]
    return ratio_of_means(m[:, 0], m[:, 1])


#: the largest 3-standard-error band of the mean field's exchange (a share of the load)
#: within which a field is called self-consistent
EXCHANGE_KNOWN = 0.2


def summarize(result: dict, samples: int, seconds: float, uniform_load: bool = False) -> dict:
    """The tallies' part of a run's JSON record (with ``uniform_load`` and field tallies,
    the mid-layer stress ratio ``stress_ratio_mid`` and its error)."""
    d = result
    unsettled = d["unsettled"].astype(bool) if "unsettled" in d else np.zeros(samples, bool)
    out = {  # an unsettled network is scored as it stands, with chains still pending, so
             # its ledger need not close: reported apart
           "ledger_residual": float(np.max(d["ledger_residual"][~unsettled], initial=0.0)),
           "ledger_residual_mean_vec": [float(v) for v in d["ledger_residual_vec"].mean(axis=0)],
           "ledger_residual_mean_vec_error": [float(v) for v in
                                              d["ledger_residual_vec"].std(axis=0, ddof=1) / math.sqrt(samples)]
           if samples > 1 else None,
           "capped_samples": int(np.sum(d["capped"])),
           "events_mean": float(np.mean(d["events"]))}
    out["walls_mean_force"] = {WALL_NAMES[k]: [float(v) for v in d["walls"][:, k].mean(axis=0)]
                               for k in range(d["walls"].shape[1])}
    out["dropped_mean_force"] = [float(v) for v in d["dropped"].mean(axis=0)]
    if "dropped_abs" in d:
        out["dropped_mean_magnitude"] = float(np.mean(d["dropped_abs"]))
    if "mf_arrivals" in d:
        # the mean field's self-consistency: the exchange vanishes on average
        ex = d["exchange"]
        out["exchange_mean"] = [float(v) for v in ex.mean(axis=0)]
        out["exchange_mean_error"] = [float(v) for v in ex.std(axis=0, ddof=1) / math.sqrt(samples)] \
            if samples > 1 else None
        # a verdict a user can read: "yes" when the z exchange is within 3 standard errors
        # of zero and those are below EXCHANGE_KNOWN of the load (the field's rows are then
        # consistent with the population they carry), "no" beyond 3 standard errors,
        # "undecided" when the error is too large to tell
        if samples > 1:
            z, ze = out["exchange_mean"][-1], out["exchange_mean_error"][-1]   # z, the last component
            out["field_self_consistent"] = ("no" if abs(z) > 3 * ze else
                                            "yes" if 3 * ze <= EXCHANGE_KNOWN else "undecided")
    if "bottom_integral" in d:
        st = convergence(d["bottom_integral"], seconds)
        out["bottom_integral"] = st["mean"]
        out["bottom_integral_error"] = st["se"]
        out["bottom_integral_stats"] = st
    for key in ("unsettled", "order_differs", "retried", "resolved"):
        if key in d:
            out[key] = int(np.sum(d[key]))
    if "locked" in d:   # frozen samples ended by locks: how many, and how far from the paper's rule
        for key in ("locked", "removed"):
            out[f"{key}_samples"] = int(np.sum(d[key] > 0))
            out[f"{key}_defects_mean"] = float(np.mean(d[key]))
    if "cycle_period" in d:   # frozen samples whose first settle was found in an exact cycle
        out["cycled"] = int(np.sum(d["cycle_period"] > 0))
    if "mid_sigma" in d and uniform_load:
        est = stress_ratio_mid(d)
        if math.isfinite(est.mean):
            out["stress_ratio_mid"], out["stress_ratio_mid_error"] = est.mean, est.error
        else:   # JSON has no NaN: no number, and why
            out["stress_ratio_mid"] = out["stress_ratio_mid_error"] = None
            out["stress_ratio_mid_note"] = "no sample settled: an unsettled state is not a network"
    if np.any(unsettled):
        out["ledger_residual_unsettled"] = float(np.max(d["ledger_residual"][unsettled]))
        if "bottom_integral" in d and np.sum(~unsettled) > 1:
            b = d["bottom_integral"][~unsettled]
            out["bottom_integral_settled_only"] = [float(b.mean()), float(b.std(ddof=1) / math.sqrt(b.size))]
    if "order_delta_bottom" in d:
        # what the processing order does: largest change of a bin, and the change of
        # the mean bottom integral (shuffled minus the scene's order) with its error
        out["order_delta_bottom_max"] = float(np.nanmax(d["order_delta_bottom"], initial=0.0))
        di = d["order_delta_integral"][np.isfinite(d["order_delta_integral"])]
        if di.size > 1:
            out["order_delta_integral_mean"] = [float(di.mean()), float(di.std(ddof=1) / math.sqrt(di.size))]
    return out


def bottom_profile(result: dict, scene: Scene) -> dict:
    """G(x, h) per bin: mean and standard error (per unit length; per unit area in 3-D)."""
    n = int(result["n"])
    bins = scene.tallies.bottom_bins
    w = scene.geometry.width / 2
    s, s2 = result["bottom_sum"], result["bottom_sumsq"]
    mean = s / n
    var = np.maximum(s2 / n - mean ** 2, 0.0) * n / max(n - 1, 1)
    se = np.sqrt(var / n)
    if scene.geometry.dim == 2:
        edges = np.linspace(-w, w, bins + 1)
        size = np.diff(edges)
    else:
        edges = np.linspace(0, w, bins + 1)
        size = np.pi * np.diff(edges ** 2)
    centers = (edges[1:] + edges[:-1]) / 2
    return {"x": centers, "edges": edges, "G": mean / size, "G_error": se / size}
