"""Tallies: raw per-chunk sums from the engines, and the statistics that judge them.

Engines call a :class:`ChunkTally`; it keeps per-sample scores (so that every error bar
and every convergence statistic comes from independent samples) and per-bin sums.
:func:`statistics` turns per-sample scores into mean, standard error and the checks a
transport code uses to decide whether a tally can be trusted (MCNP's: relative error,
variance of the variance, figure of merit over the run, slope of the tail of the largest
scores), with a plain verdict.
"""
from __future__ import annotations

import math

import numpy as np

from .geometry import Box
from .scene import Scene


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


class ChunkTally:
    """Accumulates what one chunk of samples scores (only the tallies asked for)."""

    def __init__(self, scene: Scene, n: int, unit: int = 1):
        self.scene, self.n, self.unit = scene, n, unit
        self.box = Box.from_scene(scene)
        d, W = self.box.dim, self.box.n_walls
        self.bins = scene.tallies.bottom_bins
        self.vec = {k: np.zeros((n, d)) for k in ("applied", "dropped", "roulette", "capped")}
        self.walls = np.zeros((n, W, d))
        self.bottom = np.zeros((n, self.bins)) if scene.tallies.bottom else None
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

    def absorbed(self, sid, wall, end, dirs, f):
        d = self.box.dim
        for j in range(d):
            _add_at(self.walls, sid, wall * d + j, f * dirs[:, j])
        if self.bottom is None:
            return
        b = wall == 1
        w = self.box.half_width
        if self.box.dim == 2:
            coord = (end[b, 0] + w) / (2 * w)      # x across the full width
        else:
            coord = np.hypot(end[b, 0], end[b, 1]) / w  # radius; corners beyond w not binned
            b[b] = coord < 1
            coord = coord[coord < 1]
        k = np.clip((coord * self.bins).astype(np.intp), 0, self.bins - 1)
        # vertical stress: a chain crossing the line scores f |n_z| (compression positive)
        _add_at(self.bottom, sid[b], k, f[b] * np.abs(dirs[b, -1]))

    def dropped(self, sid, fn):
        self._vec("dropped", sid, fn)

    def events(self, counts):
        self.n_events += counts

    def track(self, sid, pos, dirs, f, ell, rng):
        """Track-length estimator on the field grid (2-D): the whole flight is scored at
        one uniformly drawn point of it, which is unbiased for every cell."""
        u = rng.random(sid.size)
        p = pos + (u * ell)[:, None] * dirs
        w, h = self.box.half_width, self.box.height
        ix = np.clip(((p[:, 0] + w) / (2 * w) * self.nx).astype(np.intp), 0, self.nx - 1)
        iz = np.clip((p[:, -1] / h * self.nz).astype(np.intp), 0, self.nz - 1)
        cell = iz * self.nx + ix
        nx_, nz_ = dirs[:, 0], dirs[:, -1]
        fl = f * ell
        ncell = self.nx * self.nz
        for k, g in enumerate((1.0, nx_, nz_, nx_ * nx_, nx_ * nz_, nz_ * nz_)):
            _add_at(self.fields, sid, k * ncell + cell, fl * g)

    # result --------------------------------------------------------------------
    def result(self) -> dict:
        walls_total = self.walls.sum(axis=1)
        residual = (self.vec["applied"] - walls_total - self.vec["dropped"]
                    - self.vec["roulette"] - self.vec["capped"])
        norm = np.linalg.norm(self.vec["applied"], axis=1)
        out = {
            "applied": self.vec["applied"], "walls": self.walls,
            "dropped": self.vec["dropped"], "roulette": self.vec["roulette"],
            "capped_force": self.vec["capped"], "capped": self.capped_flag,
            "events": self.n_events,
            "ledger_residual": np.linalg.norm(residual, axis=1) / np.where(norm > 0, norm, 1.0),
            "ledger_residual_vec": residual,
        }
        # sums over samples are kept per unit of randomness (partials in a leading axis) and
        # added up only by combine(), in unit order: so they do not depend on the chunks
        out["n"] = np.array([min(self.unit, self.n - a) for a in range(0, self.n, self.unit)])
        if self.bottom is not None:
            out["bottom_integral"] = self.bottom.sum(axis=1)
            out["bottom_sum"] = self._partials(self.bottom)
            out["bottom_sumsq"] = self._partials(self.bottom ** 2)
            if self.scene.tallies.bottom_samples:
                out["bottom_samples"] = self.bottom
        if self.fields_on:
            out["fields_sum"] = self._partials(self.fields)
            out["fields_sumsq"] = self._partials(self.fields ** 2)
        return out

    def _partials(self, a: np.ndarray) -> np.ndarray:
        return np.stack([a[i:i + self.unit].sum(axis=0) for i in range(0, self.n, self.unit)])


SUMMED = ("bottom_sum", "bottom_sumsq", "fields_sum", "fields_sumsq", "n")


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
        else:
            out[key] = np.concatenate([np.atleast_1d(v) for v in vals], axis=0)
    return out


def statistics(x: np.ndarray, seconds: float | None = None, cumulative_points: int = 10) -> dict:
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
