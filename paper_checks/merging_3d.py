"""The mean-field theory with merging in 3-D, held against the 3-D frozen network and solved two ways.

In the full run only, on ``frozen_confined``'s 3-D layer (spheres, periodic in x and y, a
square lattice of vertical chains, h = 200: 17.6 lambda):

* the mean field's sigma_xx/sigma_zz against the 3-D frozen network's in the depth windows
  (measured, over independent DSMC fields);
* the equation's deterministic solution (``numerics.transport.merging3d``, polar nodes
  and force bins refined and extrapolated) against its DSMC (``numerics.mc.meanfield``) in
  the same windows;
* the deterministic solution against the frozen network twice as deep (h = 400: 35 lambda).
"""
from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np

from chainsplit.numerics.mc.scene import from_dict
from chainsplit.numerics.richardson import extrapolate
from chainsplit.numerics.transport.merging3d import SphereGrid, solve_scene_3d
from chainsplit.theory import merging

from . import frozen_confined as fc_check
from .common import Check
from .merging_theory import LAW, THETA, _as_mean_field, _fractions
from .simulations import Context

#: independent fields, their scatter the error (one field's samples miss the field's own
#: sampling error, docs/physics.md section 9), each built in 12 sweeps: with the default 3 the
#: fields' z exchange stays at -0.03 to -0.055 of the load (not self-consistent), with 6 it is
#: within its errors but the stress ratio is still 0.006 above the deterministic solution's
#: (3.2-3.6 combined errors); about 150 s a field on 2 cores
FIELDS_3D, SAMPLES_3D, MF_SAMPLES_3D, SWEEPS_3D, SEED_3D = 4, 256, 128, 12, 4800
#: the deterministic grids: polar nodes (their intervals halved twice) at 4 and at 8 force bins a
#: decade, force bins a decade (doubled twice) on the coarsest nodes, and the nodes extrapolated
#: from NODES_3D at 4 bins a decade (97, SphereGrid's most, halves the error of 17, 33, 65 and
#: decides the network's residual: docs/physics.md section 9; 59 s at h = 200, 90 s at h = 400)
ANGLES_3D, BINS_3D, NODES_3D = (17, 33, 65), (4, 8, 16), (33, 65, 97)
GRIDS_3D = tuple(sorted({(k, b) for k in ANGLES_3D for b in BINS_3D[:2]} | {(ANGLES_3D[0], b) for b in BINS_3D}
                        | {(k, BINS_3D[0]) for k in NODES_3D}))


def mean_field_scene3d(h: float):
    """The 3-D layer of ``frozen_confined`` (spheres, periodic in x and y, the same load,
    law and cutoff) filled with the mean-field medium, its merging statistics on."""
    sc = _as_mean_field(fc_check.scene3d(LAW, THETA, h), MF_SAMPLES_3D)
    sc["medium"]["mf_iterations"] = SWEEPS_3D
    sc["tallies"]["merging_stats"] = True
    return from_dict(sc, "confined-mean-field-3d")


def run(ctx: Context) -> list[Check]:
    if ctx.quick:
        return []
    law, theta, h, n = fc_check.CASES_3D_FULL[0]
    frozen = ctx.runs.run(fc_check.scene3d(law, theta, h), n, fc_check.SEED + 20, workers=2)
    runs = [ctx.runs.run(mean_field_scene3d(h), SAMPLES_3D, SEED_3D + i, workers=2) for i in range(FIELDS_3D)]
    per = np.array([_windows(r) for r in runs])   # (fields, windows): sigma_xx / sigma_zz of each field's samples
    mm, me = per.mean(axis=0), per.std(axis=0, ddof=1) / math.sqrt(FIELDS_3D)
    fw = fc_check.windows(fc_check.settled_rows(frozen))
    return ([_against_frozen(frozen, fw, runs, mm, me, h, n)] + _deterministic(ctx, runs, mm, me, fw, h)
            + [_deeper(ctx)])


def _deeper(ctx: Context) -> Check:
    """The deterministic solution against the frozen network twice as deep (h = 400, 35 lambda:
    ``frozen_confined``'s second 3-D layer, its run shared), where no DSMC is run (a field
    there would take about ten minutes)."""
    law, theta, h, n = fc_check.CASES_3D_FULL[1]
    frozen = ctx.runs.run(fc_check.scene3d(law, theta, h), n, fc_check.SEED + 21, workers=2)
    fw = fc_check.windows(fc_check.settled_rows(frozen))
    sols, windows = _solved(ctx, mean_field_scene3d(h))
    det, derr, parts = deterministic_estimate(windows)
    rows = []
    for w, (lo, hi) in enumerate(fc_check.WINDOWS):
        d, c = det[w] - fw[w, 0], math.hypot(derr[w], fw[w, 1])
        rows.append(f"{lo:g}-{hi:g} h: deterministic {det[w]:.4f} +- {derr[w]:.4f} ({_grid_text(windows, parts, w)}), "
                    f"frozen {fw[w, 0]:.4f} +- {fw[w, 1]:.4f}: {d:+.4f} +- {c:.4f} "
                    f"({'differ' if abs(d) > 3 * c else 'undecided'}, {d / fw[w, 0]:+.1%})")
    return Check(
        f"merging theory in 3-D: sigma_xx/sigma_zz of the confined layer (h = {h:g}), frozen against the "
        "mean-field equation's deterministic solution",
        "(the ratio of the 3-D frozen network, from the theory of its merging)", "", float(det[1]), float(derr[1]),
        "MEASURED",
        "measured: the deterministic solution (this column: the middle window; extrapolated in the grids as at "
        "h = 200) against the frozen network in each depth window; the two differ where the difference exceeds "
        "3 combined errors, else undecided",
        "; ".join(rows) + f" ({int((~frozen.data['unsettled'].astype(bool)).sum())} settled of {n} frozen samples; "
        f"the longest solve {max(s.seconds for s in sols.values()):.0f} s)")


def _grid_text(windows: dict, parts: dict, w: int) -> str:
    """The grids' values in window ``w`` and their extrapolations (:func:`deterministic_estimate`)."""
    ea, eb, es = parts["angles"][w], parts["bins"][w], parts["step"][w]
    nodes = ", ".join(f"{windows[(k, BINS_3D[0])][w]:.4f}" for k in NODES_3D)
    bins = ", ".join(f"{windows[(ANGLES_3D[0], b)][w]:.4f}" for b in BINS_3D)
    steps = ", ".join(f"{windows[(k, BINS_3D[1])][w] - windows[(k, BINS_3D[0])][w]:+.4f}" for k in ANGLES_3D)
    return (f"nodes {', '.join(map(str, NODES_3D))}: {nodes} -> {ea.value:.4f} +- {ea.error:.4f} (order "
            f"{ea.order:.2f}); bins {bins} -> "
            f"{eb.value:.4f} +- {eb.error:.4f} (order {eb.order:.2f}); the bins' first step on "
            f"{', '.join(map(str, ANGLES_3D))} nodes {steps} -> {es.value:+.4f} +- {es.error:.1e} (order "
            f"{es.order:.2f}), the correction scaled by {parts['scale'][w]:.3f}")


def _windows(r) -> list[float]:
    """sigma_xx / sigma_zz of a run's samples in each of ``frozen_confined``'s depth windows."""
    fs = r.data["fields_sum"]
    z = (np.arange(fs.shape[1]) + 0.5) / fs.shape[1]
    return [fs[3, (z >= lo) & (z <= hi)].sum() / fs[5, (z >= lo) & (z <= hi)].sum() for lo, hi in fc_check.WINDOWS]


def _against_frozen(frozen, fw, runs, mm, me, h, n) -> Check:
    mus = np.array([r.data["mf_mu"].ravel() for r in runs])
    deep = mus[:, int(0.4 * mus.shape[1]):-1].mean(axis=1)
    merged = np.array([_fractions({k: v for k, v in r.data.items() if k.startswith("ms_")},
                                  r.scene.medium.defect_density)["merge"][0] for r in runs])
    diffs, verdicts = mm - fw[:, 0], []
    for d, e1, e2 in zip(diffs, me, fw[:, 1]):
        c = math.hypot(e1, e2)
        verdicts.append(f"{d:+.4f} +- {c:.4f} ({'differ' if abs(d) > 3 * c else 'undecided'})")
    where = ", ".join(f"{lo:g}-{hi:g} h" for lo, hi in fc_check.WINDOWS)
    return Check(
        f"merging theory in 3-D: sigma_xx/sigma_zz of the confined layer (h = {h:g}), frozen against mean field",
        "(the ratio of the 3-D frozen network, from the theory of its merging)", "", float(mm[1]), float(me[1]),
        "MEASURED",
        "measured: the mean field (this column: the middle window) against the frozen network in each depth "
        "window; the two differ where the difference exceeds 3 combined errors, else undecided",
        f"windows {where}: mean field {np.array2string(mm, precision=4)} +- {np.array2string(me, precision=4)} "
        f"({FIELDS_3D} independent fields of {MF_SAMPLES_3D} samples a row measurement in {SWEEPS_3D} sweeps, "
        f"{SAMPLES_3D} samples each; "
        f"error: the fields' scatter / sqrt({FIELDS_3D})), frozen {np.array2string(fw[:, 0], precision=4)} +- "
        f"{np.array2string(fw[:, 1], precision=4)} ({int((~frozen.data['unsettled'].astype(bool)).sum())} settled "
        f"of {n} samples); mean field minus frozen: {'; '.join(verdicts)}. Mean field: deep mu per field "
        f"{np.array2string(deep, precision=3)} (below 1 by the cutoff's chain losses, cutoff "
        f"{runs[0].scene.effects.cutoff:g}), merging defects in the deep layer {merged.mean():.4f} +- "
        f"{merged.std(ddof=1) / math.sqrt(merged.size):.4f} of all (derived at mu* = 1: "
        f"{float(merging.fractions()[2]):.4f})")


def deterministic_estimate(values: dict) -> tuple[np.ndarray, np.ndarray, dict]:
    """The deterministic solution's windows with the grid's error, from ``values`` {(polar
    nodes, bins a decade): per-window values} on ``GRIDS_3D``.

    The polar nodes (``NODES_3D``) are extrapolated (Richardson, order measured, on the
    intervals) at 4 bins a decade; the force bins' correction is extrapolated on the coarsest nodes and carried to
    infinitely many nodes by the bins' first step (4 to 8 a decade), which is itself measured
    on every node count and extrapolated: the bins' error shrinks as the nodes are refined
    (by about a tenth from 17 nodes to the limit, docs/physics.md section 9), so adding the
    coarsest nodes' correction would count it too large.  This assumes that the bins' series
    has one shape at every node count (measured on 33 nodes, section 9).  The error is the
    three extrapolations' in quadrature.  Returns (values, errors, parts)."""
    ang = [np.asarray(values[(k, BINS_3D[0])]) for k in NODES_3D]
    bins = [np.asarray(values[(ANGLES_3D[0], b)]) for b in BINS_3D]
    steps = [np.asarray(values[(k, BINS_3D[1])]) - np.asarray(values[(k, BINS_3D[0])]) for k in ANGLES_3D]
    out, err, parts = [], [], {"angles": [], "bins": [], "step": [], "scale": []}
    for w in range(ang[0].size):
        ea = extrapolate([a[w] for a in ang], [k - 1 for k in NODES_3D])
        eb = extrapolate([b[w] for b in bins], list(BINS_3D))
        es = extrapolate([d[w] for d in steps], [k - 1 for k in ANGLES_3D])
        corr, first = eb.value - bins[0][w], steps[0][w]
        scale = es.value / first   # the bins' error in the nodes' limit over that on the coarsest nodes
        out.append(ea.value + scale * corr)
        err.append(math.hypot(ea.error, scale * eb.error, corr * es.error / first))
        parts["angles"].append(ea)
        parts["bins"].append(eb)
        parts["step"].append(es)
        parts["scale"].append(scale)
    return np.array(out), np.array(err), parts


def _solved(ctx: Context, scene) -> tuple[dict, dict]:
    """The deterministic solutions of ``scene`` on the grids of :func:`deterministic_estimate`
    (saved with the session's runs), and their sigma_xx/sigma_zz in each depth window."""
    H = scene.geometry.height
    sols = {}
    for k, b in GRIDS_3D:
        grid = SphereGrid(n_polar=k, per_decade=b)
        sols[(k, b)] = ctx.runs.solved("mean-field-layer-3d", {"scene": scene.to_dict(), "grid": asdict(grid)},
                                       lambda g=grid: solve_scene_3d(scene, g))
    windows = {key: [float(s.sigma_xx[(s.z > lo * H) & (s.z < hi * H)].sum()
                           / s.sigma_zz[(s.z > lo * H) & (s.z < hi * H)].sum()) for lo, hi in fc_check.WINDOWS]
               for key, s in sols.items()}
    return sols, windows


def _deterministic(ctx: Context, runs, mm, me, fw, h) -> list[Check]:
    scene = runs[0].scene
    H = scene.geometry.height
    sols, windows = _solved(ctx, scene)
    det, derr, parts = deterministic_estimate(windows)
    fine = sols[(NODES_3D[-1], BINS_3D[0])]
    finest_bins = sols[(ANGLES_3D[0], BINS_3D[-1])]
    deep = (fine.z > 0.4 * H) & (fine.z < 0.95 * H)
    exch = np.array([r.summary()["exchange_mean"][-1] for r in runs])
    exch_err = np.array([r.summary()["exchange_mean_error"][-1] for r in runs])
    mus = np.array([r.data["mf_mu"].ravel() for r in runs])
    mu_dsmc = mus[:, int(0.4 * mus.shape[1]):-1].mean(axis=1)
    checks = []
    for w, (lo, hi) in enumerate(fc_check.WINDOWS):
        tot = math.hypot(me[w], derr[w])
        diff = det[w] - mm[w]
        to_frozen = det[w] - fw[w, 0]
        c_frozen = math.hypot(derr[w], fw[w, 1])
        checks.append(Check(
            f"mean-field equation in the 3-D layer (h = {h:g}), sigma_xx/sigma_zz at {lo:g}-{hi:g} h: deterministic "
            "against its DSMC",
            "(issue: the equation solved two ways agrees within the Monte Carlo error)", "", float(det[w]),
            float(derr[w]), "PASS" if abs(diff) < 3 * tot else "FAIL",
            f"PASS if /deterministic - DSMC/ < 3 (DSMC error (+) grid error); the DSMC the mean of {FIELDS_3D} "
            f"independent fields ({MF_SAMPLES_3D} samples a row measurement in {SWEEPS_3D} sweeps, "
            f"{SAMPLES_3D} samples each), its error their scatter / sqrt({FIELDS_3D}); the deterministic value "
            "extrapolated in the polar nodes "
            f"({', '.join(map(str, NODES_3D))} at {BINS_3D[0]} force bins a decade) plus the force bins' "
            f"correction ({', '.join(map(str, BINS_3D))} a decade on {ANGLES_3D[0]} nodes) scaled by the bins' "
            f"first step ({BINS_3D[0]} to {BINS_3D[1]} a decade) extrapolated in the nodes, its error the three "
            "extrapolations' in quadrature",
            f"deterministic {det[w]:.4f} +- {derr[w]:.4f} against the DSMC's {mm[w]:.4f} +- {me[w]:.4f} (fields: "
            f"{', '.join(f'{v:.4f}' for v in (r[w] for r in map(_windows, runs)))}): difference {diff:+.4f} +- "
            f"{tot:.4f}. Against the frozen network's {fw[w, 0]:.4f} +- {fw[w, 1]:.4f}: {to_frozen:+.4f} +- "
            f"{c_frozen:.4f} ({'differ' if abs(to_frozen) > 3 * c_frozen else 'undecided'}: 3 combined errors). "
            f"Deterministic: {_grid_text(windows, parts, w)}. "
            f"Deep layer (0.4-0.95 h): mu {fine.mu[deep].mean():.4f} "
            f"({NODES_3D[-1]} nodes), {finest_bins.mu[deep].mean():.4f} ({BINS_3D[-1]} bins a decade); DSMC "
            f"{np.array2string(mu_dsmc, precision=4)} per field. The DSMC fields' z exchange (zero for a "
            f"self-consistent field) {', '.join(f'{x:+.3f} +- {e:.3f}' for x, e in zip(exch, exch_err))}; the "
            f"deterministic passes {fine.passes} ({fine.seconds:.0f} s on {NODES_3D[-1]} nodes), forces leaving "
            f"per unit load: bottom {fine.bottom_integral:.4f}, top {fine.top_force:+.1e}, dropped "
            f"{fine.dropped_force:.4f} (the rest is the grid's loss)", derived=""))
    return checks
