"""A kinetic theory with merging, held against the paper's frozen network.

The mean-field theory of ``theory.merging`` (docs/physics.md §9) predicts, with nothing
fitted, that the chain population of a deep layer settles where each defect is reached
by mu* = 1 chain on average, so that a fraction 1/e of the defects is free, 1/e splits
and 1 - 2/e merges, with (e - 1)/(e - 2) chains at a merge.  Two things are checked:

* the mean-field medium (``numerics.mc.meanfield``, a DSMC of that kinetic equation)
  against the derived fixed point: exact against exact, so a PASS or a FAIL (with the
  cutoff small enough not to remove chains: 1e-8);
* the theory (through its DSMC, at the frozen scene's own cutoff) against the frozen
  network in the same confined layer and in Figure 4's box under a point load: measured
  deviations, with the errors of both;
* the equation's two solutions against each other in a thinner layer: the DSMC (over runs
  on independent fields) and the deterministic solver (``numerics.transport.merging``);
* the kind of large-scale response (elastic-like, hyperbolic or diffusive) the mean field's
  point load shows, from its width exponent and its shape against depth (measured, not derived);
* the 3-D layer is ``merging_3d``'s.
"""
from __future__ import annotations

import math

import numpy as np

from chainsplit.numerics.mc.meanfield import cells
from chainsplit.numerics.mc.scene import from_dict
from chainsplit.numerics.mc.tallies import EXCHANGE_KNOWN, ratio_of_means
from chainsplit.numerics.moments import moments
from chainsplit.theory import merging

from . import fig5_width
from . import frozen_confined as fc_check
from .common import Check, elastic, plt, power_law_fit, profile_width, save, stamp
from .simulations import Context

SEED = 4500
LAW, THETA, H = "independent-angles", "30deg", 400.0
SLABS = fc_check.SLABS
DEEP = slice(2 * SLABS // 5, SLABS - 1)   # from 0.4 h to the last slab but one (the bottom lacks upward chains)


#: the under-relaxed field construction (docs/physics.md section 9): its sweeps and damping
DAMPED = {"mf_iterations": 6, "mf_damping": 0.5}
DAMPED_SAYS = f"{DAMPED['mf_iterations']} sweeps, damping {DAMPED['mf_damping']:g}"


def mean_field_scene(cutoff: float, mf_samples: int, damped: bool = False):
    """The confined layer of ``frozen_confined`` filled with the mean-field medium
    (``damped``: the under-relaxed sweeps of ``DAMPED``, for a field that is self-consistent
    at a tiny cutoff; docs/physics.md section 9)."""
    # the frozen layer's own work cap was lowered for its unsettled samples; the mean field's
    # samples never reach a cap, so its scene keeps the default and its runs are unchanged
    sc = _as_mean_field(fc_check.scene(LAW, THETA, H, max_events=fc_check.DEFAULT_CAP), mf_samples)
    if damped:
        sc["medium"].update(DAMPED)
    sc["effects"].update({"cutoff": cutoff})
    return from_dict(sc, "confined-mean-field")


def _as_mean_field(frozen_scene, mf_samples: int) -> dict:
    """A frozen scene's dict with the mean-field medium instead (the frozen-only keys dropped)."""
    sc = frozen_scene.to_dict()
    sc.pop("name")
    sc["medium"].update({"kind": "mean-field", "mf_samples": mf_samples})
    for key in ("order", "start_in_disc", "retries"):
        sc["effects"].pop(key)
    sc["medium"].pop("discs")
    return sc


def _per_sample(d: dict, key: str, sl=DEEP) -> np.ndarray:
    return d[key][:, sl].mean(axis=1)


def _mean_se(v: np.ndarray) -> tuple[float, float]:
    return float(v.mean()), float(v.std(ddof=1) / math.sqrt(v.size))


def _fractions(d: dict, rho: float) -> dict:
    """Deep-layer defect fractions (free, split, merge) per sample, with errors."""
    sp_, mg = _per_sample(d, "ms_split") / rho, _per_sample(d, "ms_merge") / rho
    return {"free": _mean_se(1 - sp_ - mg), "split": _mean_se(sp_), "merge": _mean_se(mg)}


def _ratio(d: dict, num: str, den: str) -> tuple[float, float]:
    """Ratio of the deep-layer means over the samples, with its delta-method error."""
    est = ratio_of_means(_per_sample(d, num), _per_sample(d, den))
    return est.mean, est.error


def _incoming(d: dict) -> float:
    inc = d["ms_incoming"].sum(axis=0)
    return float(np.sum((np.arange(inc.size) + 2) * inc) / inc.sum())


def run(ctx: Context) -> list[Check]:
    quick = ctx.quick
    n_frozen = 24 if quick else 200          # frozen_confined's own run, shared
    # the quick run's fields from 64 samples a row measurement: half the time of 128 (5.3 s and
    # 9.6 s against 2.6 s and 4.8 s for the two layers), deep mu 0.994 +- 0.006 against 0.997 +- 0.006
    n_mf, mf_samples = (256, 64) if quick else (1024, 256)
    frozen = ctx.runs.run(fc_check.scene(LAW, THETA, H), n_frozen, fc_check.SEED, workers=2)
    keep = ~frozen.data["unsettled"].astype(bool)
    fd = {k: v[keep] for k, v in frozen.data.items() if k.startswith("ms_")}
    mf = ctx.runs.run(mean_field_scene(1e-5, mf_samples), n_mf, SEED, workers=2)
    # at the tiny cutoff the default 3 undamped sweeps leave the field's exchange at
    # +0.115 +- 0.020 of the load (not self-consistent); damped, it vanishes
    exact = ctx.runs.run(mean_field_scene(1e-8, mf_samples, damped=True), n_mf, SEED + 1, workers=2)
    rho = mf.scene.medium.defect_density
    lam = mf.scene.mean_free_path
    checks = []

    # 1. the DSMC against the derived fixed point (exact against exact)
    mu_star = float(merging.fixed_point())
    rows = exact.data["mf_mu"].ravel()
    deep_rows = rows[int(0.4 * rows.size):-1]
    mu_deep, mu_se = float(deep_rows.mean()), float(deep_rows.std(ddof=1) / math.sqrt(deep_rows.size))
    ok = abs(mu_deep - mu_star) < 3 * mu_se
    sm = exact.summary()
    checks.append(Check(
        "mean-field DSMC: deep chain population against the derived fixed point mu* = 1",
        "(this package's theory: mu* solves g(mu) = mu, whatever the law and density)", "", mu_deep, mu_se,
        "PASS" if ok else "FAIL",
        "|mu - mu*| < 3 standard errors (the scatter of the field's rows below 0.4 h; cutoff 1e-8 so that the "
        "cutoff removes no chains)",
        f"mu per field row below 0.4 h: {np.array2string(deep_rows, precision=3)}; exchange (force handed on in "
        f"merges minus received, a zero mean means a self-consistent field) {sm['exchange_mean'][1]:+.4f} +- "
        f"{sm['exchange_mean_error'][1]:.4f} (self-consistent: {sm['field_self_consistent']}; {DAMPED_SAYS}); "
        f"bottom integral {sm['bottom_integral']:.4f} +- "
        f"{sm['bottom_integral_error']:.4f}; {n_mf} samples, field from {mf_samples} samples per row measurement",
        derived=f"{mu_star:g} (merging.fixed_point)"))

    # 2. fractions, incoming chains, chain density, stress ratio: frozen against mean field
    derived = [float(v) for v in merging.fractions()]
    ff, mff = _fractions(fd, rho), _fractions(mf.data, rho)
    txt = "; ".join(f"{k}: frozen {ff[k][0]:.4f} +- {ff[k][1]:.4f}, mean field {mff[k][0]:.4f} +- {mff[k][1]:.4f}, "
                    f"derived (f_c -> 0) {v:.4f}" for k, v in zip(("free", "split", "merge"), derived))
    dm = ff["merge"][0] - mff["merge"][0]
    checks.append(Check(
        "merging theory: fraction of merging defects in the deep layer, frozen against mean field",
        "(a theory of the frozen network has to reproduce it)", "", mff["merge"][0], mff["merge"][1], "MEASURED",
        "measured: the mean field (this column) against the frozen network, both with errors",
        f"{txt}; frozen minus mean field (merge) {dm:+.4f} +- {math.hypot(ff['merge'][1], mff['merge'][1]):.4f}. "
        f"Deep layer: slabs from 0.4 h to the last but one; frozen {int(keep.sum())} settled samples, mean field "
        f"{n_mf} samples, both at the cutoff 1e-5 (its chain losses lower the mean field's mu to "
        f"{mf.data['mf_mu'].ravel()[int(0.4 * rows.size):-1].mean():.3f})",
        derived=f"{derived[2]:.4f} (1 - 2/e)"))
    m_der = float(merging.mean_incoming())
    checks.append(Check(
        "merging theory: chains meeting at a merging defect, frozen against mean field",
        "(the theory: a Poisson number, E[m given m >= 2])", "", _incoming(mf.data), "", "MEASURED",
        "measured: the mean field (this column) against the frozen network; the frozen network's defects exclude "
        "each other and its sibling chains diverge, so its arrivals need not be Poisson",
        f"frozen {_incoming(fd):.4f}, mean field {_incoming(mf.data):.4f}, derived at mu* {m_der:.4f}",
        derived=f"{m_der:.4f} ((e-1)/(e-2))"))
    cf, cm = _mean_se(_per_sample(fd, "ms_crossing")), _mean_se(_per_sample(mf.data, "ms_crossing"))
    checks.append(Check(
        "merging theory: chains per unit width in the deep layer, frozen against mean field",
        "(a bounded steady chain population)", "", cm[0], cm[1], "MEASURED",
        "measured: the mean field (this column) against the frozen network, both with errors",
        f"frozen {cf[0]:.4f} +- {cf[1]:.4f}, mean field {cm[0]:.4f} +- {cm[1]:.4f} per a: frozen minus mean field "
        f"{cf[0] - cm[0]:+.4f} +- {math.hypot(cf[1], cm[1]):.4f} ({(cf[0] - cm[0]) / cm[0]:+.0%}); mean field at "
        f"f_c = 1e-8: {_mean_se(_per_sample(exact.data, 'ms_crossing'))[0]:.4f}"))
    a0 = float(moments(LAW, THETA).a0)
    eta_star = float(merging.bounded_efficiency().subs(merging.a0, a0))
    ef, em = _ratio(fd, "ms_merge_out", "ms_merge_in"), _ratio(mf.data, "ms_merge_out", "ms_merge_in")
    checks.append(Check(
        "merging theory: merging efficiency eta (resultant over the sum of the merging forces) against eta*",
        "(the theory: a force density that neither grows nor decays needs eta = (e - a0)/(e - 1))", "", em[0], em[1],
        "MEASURED", "measured: the mean field (this column) and the frozen network against eta*, with errors",
        f"mean field {em[0]:.4f} +- {em[1]:.4f}, frozen {ef[0]:.4f} +- {ef[1]:.4f}, eta* {eta_star:.4f} "
        f"(a0 = {a0:.6f} for {LAW} at {THETA}); mean field minus eta* {em[0] - eta_star:+.4f}, frozen minus eta* "
        f"{ef[0] - eta_star:+.4f}",
        derived=f"{eta_star:.4f} ((e - a0)/(e - 1))"))
    rf, rm = frozen.stress_ratio_mid(), mf.stress_ratio_mid()
    checks.append(Check(
        "merging theory: sigma_xx/sigma_zz in the middle of the confined layer, frozen against mean field",
        "(the ratio the frozen network shows, from the theory of its merging)", "", rm.mean, rm.error, "MEASURED",
        "measured: the mean field (this column) against the frozen network, both with errors",
        f"mean field {rm.mean:.4f} +- {rm.error:.4f}, frozen {rf.mean:.4f} +- {rf.error:.4f}: mean field minus "
        f"frozen {rm.mean - rf.mean:+.4f} +- {math.hypot(rm.error, rf.error):.4f}. The mean field's error is its "
        f"field's samples' only: runs on independent fields scatter several times more in this ratio "
        f"(docs/physics.md section 9), so the deviation's size is uncertain beyond the error shown"))

    # 3. the point load in Figure 4's box (and Figure 5's in the full run): bottom integral
    widths = (500.0,) if quick else (500.0, 2400.0)
    box_rows = []
    for w in widths:
        frozen_box = (ctx.runs.shipped("fig4", 24 if quick else 1000, ("geometry.height=400",)) if w == 500.0 else
                      ctx.runs.shipped("fig5", 100, ("geometry.height=400",)))
        base = "fig4" if w == 500.0 else "fig5"
        if w == 500.0:
            mfb = ctx.runs.shipped(base, 256 if quick else 1024,
                                   ("geometry.height=400", "medium.kind=mean-field", f"medium.mf_samples={mf_samples}"))
        else:   # the under-relaxed field of the width comparison (its run at h = 400, shared)
            mfb = ctx.runs.shipped(base, 256, ("geometry.height=400",) + MF_POINT)
        bf, bm = frozen_box.bottom_integral(), mfb.bottom_integral()
        ex = mfb.summary()
        box_rows.append((w, bf, bm))
        checks.append(Check(
            f"merging theory: bottom integral under a point load, h = 400, 2w = {w:g}, frozen against mean field",
            "(the frozen network's bounded response)", "", bm.mean, bm.error, "MEASURED",
            "measured: the mean field (this column) against the frozen network, both with errors",
            f"mean field {bm.mean:.4f} +- {bm.error:.4f} ({mfb.samples} samples), frozen {bf.mean:.4f} +- "
            f"{bf.error:.4f} ({frozen_box.samples} samples); mean field minus frozen {bm.mean - bf.mean:+.4f} +- "
            f"{math.hypot(bm.error, bf.error):.4f}. A point load is where a mean field is weakest: one sample's "
            f"chains are one tree, while the field averages the trees of all samples. Exchange "
            f"{ex['exchange_mean'][1]:+.4f} +- {ex['exchange_mean_error'][1]:.4f} (zero: self-consistent; known to be: "
            f"{ex['field_self_consistent']})"))

    checks += _deterministic(ctx, quick)
    if not quick:   # full run only: even the coarsest grid would add about 10 s to the quick minute
        checks += [_modes(ctx), _overload(ctx)]
    _figure(ctx, fd, mf.data, exact.data, rho, lam, derived, n_frozen, n_mf)
    for c in checks:
        c.figures = [ctx.out / "merging_theory.png"]
    return checks + _widths(ctx, quick) + ([] if quick else _box(ctx))


#: the grid of the hydrodynamic modes (full run only): 31 angles and 4 force bins a decade (the
#: Jacobian is 1240 evaluations of a cell's births: about 15 s)
MODES_GRID = (31, 4)
#: the wavenumbers of the overload's whole response: 12 Gauss-Legendre panels on [0, 2] / lam (8
#: nodes each; [0, 3] on 24 panels moves the split depth by 0.02 lam for a chain one force bin
#: lighter than the load's and by 0.11 lam for the state source, measured on 31 x 4)
OVERLOAD_K = (2.0, 12)


def _modes_record(grid) -> dict:
    from chainsplit.numerics.transport import merging_modes as mm
    from chainsplit.numerics.transport import merging_overload as mo
    from chainsplit.numerics.transport.merging import MergeGrid
    st = mm.uniform_state_scene(mean_field_scene(1e-5, 256), MergeGrid(*grid))
    J = mm.jacobian(st)
    m = mm.modes(st, J)
    ov = mo.overload(st, J, "chain", kmax=OVERLOAD_K[0], panels=OVERLOAD_K[1])
    z0, v0 = ov.delay()
    return {"state": {"mu": st.mu, "K": st.K, "kept": st.kept, "free": st.free, "split": st.split,
                      "merge": st.merge, "iterations": st.iterations, "seconds": st.seconds}, "modes": m.summary(),
            "overload": {"split": ov.split_depth(), "split_half": ov.split_depth(smooth=0.5),
                         "split_two": ov.split_depth(smooth=2.0), "z0": z0, "V0": v0, "I1": ov.I1, "M1": ov.M1,
                         "ratio": ov.ratio, "predicted": ov.predicted_split(m.c, m.D_h), "seconds": ov.seconds,
                         "well_posed": ov.decaying == ov.downward}}


def _modes_solved(ctx: Context, grid) -> dict:
    """The modes' record on ``grid``, made once and shared by the two rows that read it."""
    return ctx.runs.solved("mean-field-modes", {"grid": list(grid), "law": LAW, "theta": THETA,
                                                "overload_k": list(OVERLOAD_K)}, lambda: _modes_record(grid))


def _modes(ctx: Context) -> Check:
    """The large-scale limit: the hydrodynamic modes of the uniform state, measured on the
    linearized kinetic operator (``numerics.transport.merging_modes``), against the closure's
    first order (``theory.merging_hydro``: c = sqrt(K))."""
    from chainsplit.theory import merging_hydro
    grid = MODES_GRID
    rec = _modes_solved(ctx, grid)
    st, m = rec["state"], rec["modes"]
    lam = mean_field_scene(1e-5, 256).mean_free_path
    dev = m["c_over_sqrt_K"] - 1
    return Check(
        "merging theory, large-scale limit: the modes' slope c on the kinetic operator against the closure's sqrt(K)",
        "(this package's theory: the uniform state turned and scaled closes force balance as a wave equation, "
        "dx/dz = +-sqrt(K))", "", dev, "", "MEASURED",
        "measured: c / sqrt(K) - 1, the first order's deviation from the linearized equation on one grid "
        "(c and D_h fitted on the pair's product and sum at k = 0.02 to 0.1 per lambda)",
        f"grid {grid[0]} angles x {grid[1]} force bins a decade; uniform state (no depth): mu {st['mu']:.4f}, "
        f"free/split/merge {st['free']:.4f}/{st['split']:.4f}/{st['merge']:.4f}, K = sigma_xx/sigma_zz "
        f"{st['K']:.5f}, sqrt(K) {m['sqrt_K']:.5f}; modes: c {m['c']:.5f}, D_h {m['D_h_lambda']:.3f} lambda, "
        f"k = 0 rates {m['s0'][0]:+.5f} and {m['s0'][1]:+.5f} per lambda (the grid's conservation error and the "
        f"cutoff's leak), slowest other |s| {m['slowest_other_rate']:.4f} per lambda; two Gaussians of these modes "
        f"alone part at z* = 2 D_h / c^2 = {m['z_star_lambda']:.1f} lambda ({m['z_star_lambda'] * lam:.0f} a); a "
        f"real overload's peaks part deeper (next row). Hyperbolic at large scale: the point load on an empty "
        f"layer is not such an overload (docs/physics.md section 9)",
        derived=f"c = sqrt(K) = {m['sqrt_K']:.5f} (merging_hydro.dispersion: s = {merging_hydro.dispersion(2)[1]})")


def _overload(ctx: Context) -> Check:
    """Where a point overload's two peaks part: the linearized equation's whole response
    (``numerics.transport.merging_overload``) against z* = 2 D_h / c^2 and against the crossover
    delayed by the source's relaxation (``theory.merging_hydro.relaxation_delay``)."""
    grid = MODES_GRID
    rec = _modes_solved(ctx, grid)
    m, ov = rec["modes"], rec["overload"]
    return Check(
        "merging theory, large-scale limit: the depth where a point overload on a loaded layer parts into two peaks",
        "(this package's theory: two Gaussians at +-c (z - z0), variance 2 D_h z + V0, part at the delayed crossover; "
        "z* = 2 D_h / c^2 without delay)", "", ov["split"], "", "MEASURED",
        "measured: the depth (lambda) where the linearized equation's whole response to one more vertical chain of "
        "the load's force, "
        "seen through a Gaussian of 1 lambda, turns from a maximum at x = 0 into a minimum; set beside z* and the "
        "delayed crossover, whose distance from it is the two-mode picture's error",
        f"grid {grid[0]} x {grid[1]}; split at {ov['split']:.2f} lambda ({ov['split_half']:.2f} seen through 0.5 "
        f"lambda, {ov['split_two']:.2f} through 2); z* = {m['z_star_lambda']:.2f} lambda; the source's lateral-stress "
        f"deficit (k = 0, against the slow mode's ratio {ov['ratio']:.5f}): I1 = {ov['I1']:.4f} lambda, "
        f"M1 = {ov['M1']:.3f} lambda^2, so z0 = {ov['z0']:.2f} lambda and V0 = {ov['V0']:.2f} lambda^2; the delayed "
        f"crossover {ov['predicted']:.2f} lambda, {ov['split'] - ov['predicted']:+.2f} lambda from the split on this "
        f"grid, a distance that shrinks as the grid is refined (to zero within its error on six grids up to "
        f"121 x 4 and 31 x 16, where the split itself converges to about 28 lambda: docs/physics.md section 9). "
        f"Problem well posed (decaying modes = downward bins): {ov['well_posed']}; {ov['seconds']:.0f} s",
        derived=f"z* = {m['z_star_lambda']:.2f} lambda, delayed crossover {ov['predicted']:.2f} lambda")


#: the width of the response under a point load in Figure 5's box: the frozen network's
#: runs are Figure 5's own; the mean field's field is under-relaxed (undamped, its rows
#: swing between unchecked growth and merging away: docs/physics.md section 9)
MF_POINT = ("medium.kind=mean-field", "medium.mf_samples=128") + tuple(f"medium.{k}={v}" for k, v in DAMPED.items())
WIDTH_HEIGHTS_QUICK = (50, 100)


def _slopes_say(diff: float, err: float) -> str:
    """What a difference of slopes (mean field minus frozen) says, by 3 combined errors."""
    if abs(diff) <= 3 * err:
        return "The two slopes agree within 3 combined standard errors."
    if diff > 0:
        return ("The mean field spreads faster: one sample's chains merge only with the average population of "
                "all samples, which is thin away from the load, so its tree keeps branching sideways where the "
                "frozen network's own chains would meet (a correlation the mean field leaves out).")
    return "The mean field spreads more slowly than the frozen network."


def _peakedness(per: np.ndarray, x: np.ndarray, h: float) -> float:
    """The mean bottom profile's level near the load (``|x| < h/4``) over its level on the
    flanks (``h/4 <= |x| < 3h/4``): above 1 a single peak at the load (as G_e), below 1 two
    peaks off the centre (a wave-like, hyperbolic response)."""
    g = per.mean(axis=0) if per.ndim == 2 else per
    centre, flank = np.abs(x) < 0.25 * h, (np.abs(x) >= 0.25 * h) & (np.abs(x) < 0.75 * h)
    return float(g[centre].mean() / g[flank].mean())


def _peakedness_with_error(per: np.ndarray, x: np.ndarray, h: float, rng: np.random.Generator) -> tuple[float, float]:
    """:func:`_peakedness` of the samples ``per`` and its bootstrap error (200 resamplings)."""
    boot = [_peakedness(per[rng.integers(0, per.shape[0], per.shape[0])], x, h) for _ in range(200)]
    return _peakedness(per, x, h), float(np.std(boot))


def _character(runs: dict, x: np.ndarray, h: float, slopes: dict, trend: dict) -> Check:
    """What kind of large-scale equation the mean field's point-load response follows,
    from numbers measured on its solutions: the width's exponent on ``|x| < 1.5 h`` (1 for an
    elastic or a hyperbolic response, 1/2 for a diffusive one), and at the deepest
    self-consistent h whether the profile has one peak at the load or two off it, and
    whether it is closer to G_e than to the Gaussian of its width; the frozen network's
    numbers beside it.  The load is Figure 5's two chains at +-30 deg from one point: an
    elastic medium feels only their resultant (a vertical point force, whose response G_e
    has one peak), so two peaks are the chains' directions remembered, as a hyperbolic
    (wave-like) equation carries them.  ``x``: the bottom bins' centres.  ``trend``: per
    model, (h, centre over flanks, its error) at every h, the deepest (``h``) last, to show
    whether that memory fades with depth."""
    rng = np.random.default_rng(77)
    got = {}
    for name, r in runs.items():
        per = r.bottom_samples()
        d = fig5_width.shape_distances(per, x, h)
        bd = np.array([fig5_width.shape_distances(per[rng.integers(0, per.shape[0], per.shape[0])], x, h)
                       for _ in range(200)])
        # (centre over flanks and its error at h, from the trend; the shape distances)
        got[name] = trend[name][-1][1:] + (d[1] - d[0], float(np.std(bd[:, 1] - bd[:, 0])), d)
    p_e = _peakedness(elastic(x, h), x, h)
    s_, e_ = slopes["mean field"]
    p_, ep, margin, em_, d = got["mean field"]
    spread = ("diffusive (width ~ h^1/2)" if abs(s_ - 0.5) < 3 * e_ else
              "ballistic (width ~ h)" if abs(s_ - 1.0) < 3 * e_ else f"neither h nor h^1/2 (slope {s_:.3f})")
    peaks = ("one peak at the load" if p_ - 1 > 3 * ep else "two peaks off the load" if 1 - p_ > 3 * ep
             else "undecided between one and two peaks")
    near = ("closer to G_e than to the Gaussian" if margin > 3 * em_ else
            "closer to the Gaussian than to G_e" if margin < -3 * em_ else "as close to G_e as to the Gaussian")
    if spread.startswith("ballistic") and peaks == "one peak at the load" and near.startswith("closer to G_e"):
        verdict = "elastic-like"
    elif spread.startswith("ballistic") and peaks == "two peaks off the load":
        # two peaks that fade with depth are the load's directions not yet forgotten
        (_, v1, e1), (_, v2, e2) = trend["mean field"][-2:]
        fading = v2 - v1 > 3 * math.hypot(e1, e2)
        verdict = ("undecided: two peaks, but fading with depth (centre over flanks rising by more than 3 errors "
                   "between the two deepest h), so not yet the large-scale limit" if fading else
                   "hyperbolic (wave-like)")
    elif spread.startswith("diffusive"):
        verdict = "diffusive"
    else:
        verdict = "undecided"
    fz = got["frozen"]
    return Check(
        "mean-field equation: the large-scale character of its point-load response (elastic, hyperbolic or "
        "diffusive), measured", "(issue: the nonlinear equation's hydrodynamic limit)", "", p_, ep, "MEASURED",
        "width exponent within 3 errors of 1 (ballistic) or 1/2 (diffusive); centre over flanks (|x| < h/4 "
        "against h/4-3h/4) above 1 by 3 errors: one peak, below: two; L1(Gaussian) - L1(G_e) beyond 3 errors; "
        "elastic-like = ballistic, one peak and closer to G_e; hyperbolic = ballistic with two peaks",
        f"{verdict}: width exponent on |x| < {fig5_width.DEEP_WINDOW:g} h {s_:.3f} +- {e_:.3f}, {spread}; at "
        f"h = {h:g} centre over flanks {p_:.3f} +- {ep:.3f} ({peaks}; G_e has {p_e:.3f}), L1 to G_e {d[0]:.3f} "
        f"and to the Gaussian {d[1]:.3f} ({near}, margin {margin:+.3f} +- {em_:.3f}). The frozen network at the "
        f"same h: width exponent {slopes['frozen'][0]:.3f} +- {slopes['frozen'][1]:.3f}, centre over flanks "
        f"{fz[0]:.3f} +- {fz[1]:.3f}, L1 to G_e {fz[4][0]:.3f}, to the Gaussian {fz[4][1]:.3f}. Centre over flanks "
        f"against h: " + "; ".join(f"{k} " + ", ".join(f"{hh:g}: {v:.3f} +- {e:.3f}" for hh, v, e in t)
                                   for k, t in trend.items())
        + ". The load is two chains at +-30 deg from one point: an elastic medium feels only their vertical "
        "resultant (one peak, as G_e), so two peaks are the chains' directions carried to depth. Errors: bootstrap "
        "over samples (one field for the mean field). This classifies the response; it derives no equation",
        derived="")


def _widths(ctx: Context, quick: bool) -> list[Check]:
    """The rms width of the bottom profile against h, frozen network against mean field,
    with their power-law slopes (Figure 5's window and fit) over the heights where the
    mean field is known to be self-consistent (its run's ``field_self_consistent``)."""
    hs = WIDTH_HEIGHTS_QUICK if quick else fig5_width.HEIGHTS_FULL
    n_frozen = 8 if quick else 100   # Figure 5's runs, shared
    n_mf = 256
    fz = fig5_width.widths_of(ctx, hs, n_frozen)
    mf = fig5_width.widths_of(ctx, hs, n_mf, MF_POINT)
    h = np.array(hs, float)
    wf, ef = np.array([r[1] for r in fz]), np.array([r[2] for r in fz])
    wm, em = np.array([r[1] for r in mf]), np.array([r[2] for r in mf])
    sums = [r[3].summary() for r in mf]
    ok = np.array([s_["field_self_consistent"] == "yes" for s_ in sums])
    table = "; ".join(f"h = {hh:g}: frozen {a:.1f} +- {da:.1f}, mean field {b:.1f} +- {db:.1f} (ratio {b / a:.2f}, "
                      f"mean-field bottom integral {s_['bottom_integral']:.3f}, z exchange "
                      f"{s_['exchange_mean'][1]:+.3f} +- {s_['exchange_mean_error'][1]:.3f}: self-consistent "
                      f"{s_['field_self_consistent']})"
                      for hh, a, da, b, db, s_ in zip(hs, wf, ef, wm, em, sums))
    if ok.sum() >= 2:
        sf, sef = power_law_fit(h[ok], wf[ok], ef[ok])[:2]
        sm, sem = power_law_fit(h[ok], wm[ok], em[ok])[:2]
        # the same runs on the narrower window of Figure 5's deep check (on |x| < 3h the
        # frozen network's excess over slope 1 is in the tails between 1.5 h and 3 h)
        core = [fig5_width.widths_of(ctx, hs, n, over, window=fig5_width.DEEP_WINDOW)
                for n, over in ((n_frozen, ()), (n_mf, MF_POINT))]
        (cf, cef), (cm, cem) = (power_law_fit(h[ok], np.array([r[1] for r in c])[ok],
                                              np.array([r[2] for r in c])[ok])[:2] for c in core)
        deepest = int(np.flatnonzero(ok)[-1])
        x_ = fz[0][3].profile()["x"]
        rng_ = np.random.default_rng(78)
        trend = {k: [(float(hh),) + _peakedness_with_error(r[3].bottom_samples(), x_, hh, rng_)
                     for hh, r, keep in zip(h, rows, ok) if keep] for k, rows in (("frozen", fz), ("mean field", mf))}
        character = _character({"frozen": fz[deepest][3], "mean field": mf[deepest][3]}, x_, float(h[deepest]),
                               {"frozen": (cf, cef), "mean field": (cm, cem)}, trend)
        character.figures = [ctx.out / "merging_theory_width.png"]
        fit = (f"slopes over h = {', '.join(f'{v:g}' for v in h[ok])} (the mean field self-consistent): frozen "
               f"{sf:.3f} +- {sef:.3f}, mean field {sm:.3f} +- {sem:.3f}, difference {sm - sf:+.3f} +- "
               f"{math.hypot(sef, sem):.3f}. " + _slopes_say(sm - sf, math.hypot(sef, sem))
               + f" On |x| < {fig5_width.DEEP_WINDOW:g} h: frozen {cf:.3f} +- {cef:.3f}, mean field {cm:.3f} +- "
               f"{cem:.3f}, difference {cm - cf:+.3f} +- {math.hypot(cef, cem):.3f}.")
    else:
        sf = sef = sm = sem = float("nan")
        fit = "fewer than two heights with a self-consistent mean field: no slope."
        character = None
    left = [f"{v:g}" for v, k in zip(hs, ok) if not k]
    p = plt()
    fig, ax = p.subplots(figsize=(5.2, 4))
    ax.errorbar(h, wf, ef, fmt="o", label=f"frozen network ({n_frozen} samples): slope {sf:.2f} +- {sef:.2f}")
    ax.errorbar(h[ok], wm[ok], em[ok], fmt="s", label=f"mean field ({n_mf} samples): slope {sm:.2f} +- {sem:.2f}")
    if left:
        ax.errorbar(h[~ok], wm[~ok], em[~ok], fmt="s", mfc="none", color="C1",
                    label="mean field, field not known to be self-consistent")
    ax.plot(h, wf[0] * h / h[0], "k:", lw=0.8, label="slope 1")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("h (a)")
    ax.set_ylabel("rms width of the bottom profile on |x| < 3h (a)")
    ax.legend(fontsize=7)
    stamp(fig, f"Figure 5's box (2w = 2400 a), two chains at +-30 deg, {LAW} {THETA}, f_c = 1e-5; mean field "
          f"128 samples a row measurement, {DAMPED_SAYS}")
    fig.tight_layout()
    save(fig, ctx.out / "merging_theory_width.png")
    return [c for c in (character,) if c is not None] + [Check(
        "merging theory: width of the response against h under a point load (2w = 2400), frozen against mean field",
        "(the frozen network's width grows like h)", "", sm, sem, "MEASURED",
        "measured: the mean field's slope (this column) against the frozen network's over the same heights, both "
        "with Figure 5's window and fit; heights where the mean field's exchange does not vanish within 3 standard "
        f"errors, or is too uncertain (3 standard errors above {EXCHANGE_KNOWN:g} of the load), are shown but not "
        "fitted",
        f"{fit} Widths: {table}. The mean field's errors are its samples' on one field; a field's own sampling "
        "error is not in them and is the larger (measured at h = 100: five independent fields of 128 samples a "
        "row measurement scatter by 2.1 a, each with a bootstrap error of about 1 a; docs/physics.md section 9)"
        + (f"; not fitted: h = {', '.join(left)}" if left else ""),
        figures=[ctx.out / "merging_theory_width.png"])]


def _figure(ctx, fd, md, xd, rho, lam, derived, n_frozen, n_mf) -> None:
    p = plt()
    fig, (a1, a2) = p.subplots(1, 2, figsize=(10, 4.2))
    z = (np.arange(SLABS) + 0.5) * H / SLABS / lam
    for d, lab, st in ((fd, f"frozen ({n_frozen} samples)", "o"), (md, f"mean field, f_c = 1e-5 ({n_mf})", "s"),
                       (xd, f"mean field, f_c = 1e-8 ({n_mf})", "^")):
        c = d["ms_crossing"]
        a1.errorbar(z, c.mean(0), c.std(0, ddof=1) / math.sqrt(c.shape[0]), fmt=st, ms=3, label=lab)
    a1.set_xlabel("depth z / lambda")
    a1.set_ylabel("chains crossing per unit width (1/a)")
    a1.set_ylim(bottom=0)
    a1.legend(fontsize=7)
    for d, st, lab in ((fd, "o", "frozen"), (md, "s", "mean field 1e-5")):
        sp_, mg = d["ms_split"] / rho, d["ms_merge"] / rho
        for v, col, name in ((1 - sp_ - mg, "C0", "free"), (sp_, "C1", "split"), (mg, "C2", "merge")):
            a2.plot(z, v.mean(0), st, color=col, ms=3, mfc="none" if st == "s" else col,
                    label=f"{name}, {lab}")
    for v, col in zip(derived, ("C0", "C1", "C2")):
        a2.axhline(v, color=col, ls="--", lw=0.8)
    a2.set_xlabel("depth z / lambda")
    a2.set_ylabel("fraction of the defects")
    a2.set_ylim(0, 0.6)
    a2.legend(fontsize=6, ncol=2)
    a2.set_title("dashed: derived at mu* = 1 (1/e, 1/e, 1 - 2/e)", fontsize=8)
    stamp(fig, f"confined layer: periodic 2w = 500 a, h = {H:g} a, uniform load (comb 4 a apart), {LAW} "
          f"{THETA}, rho_d = {rho} / a^2")
    fig.tight_layout()
    save(fig, ctx.out / "merging_theory.png")


#: the deterministic solution against the DSMC: a layer of 5.6 lambda, grids (angles, bins
#: per decade of force).  The full run doubles the angles twice at 8 bins a decade (the
#: angles are the grid's main error: extrapolated, with the order measured) and adds 61
#: angles at 4 bins a decade (the change measures the force bins' error); about 4 s, then
#: 7, 18, 79 and 9 s on this machine's 2 cores
H_DET = 100.0
GRIDS_QUICK = ((31, 4),)
GRIDS_FULL = ((31, 8), (61, 8), (121, 8), (61, 4))


def _deterministic(ctx: Context, quick: bool) -> list[Check]:
    """The mean-field equation solved twice: by its DSMC and deterministically
    (``numerics.transport.merging``), in the same layer; deep-layer numbers compared with
    the DSMC's error and, in the full run, the grid's: the deterministic values extrapolated
    to infinitely many angles (``numerics.richardson``, order measured on three grids),
    with the correction's size and the force bins' change as its error."""
    from chainsplit.numerics.laws import get_law
    from chainsplit.numerics.richardson import extrapolate
    from chainsplit.numerics.transport.merging import MergeGrid, solve_merging_slab
    grids = GRIDS_QUICK if quick else GRIDS_FULL
    sc = mean_field_scene(1e-5, 256).to_dict()
    sc["geometry"]["height"] = H_DET
    sc["tallies"]["field_cells"] = [1, 10]
    scene = from_dict(sc, "layer-mean-field")
    # the DSMC's error must include its field's sampling error (a field is built from
    # finite samples, and its rows' errors move the whole population): independent runs,
    # each on its own field, and the error of their mean from their scatter
    n, n_fields = 256, (4 if quick else 8)
    runs = [ctx.runs.run(scene, n, SEED + 10 + i, workers=2) for i in range(n_fields)]
    rho, lam = scene.medium.defect_density, scene.mean_free_path
    deep = slice(5, 10)   # z > h/2

    def one(r):
        d = r.data
        sxx, szz = r.field("sigma_xx").mean.ravel(), r.field("sigma_zz").mean.ravel()
        merge = _per_sample(d, "ms_merge", deep).mean() / rho
        return {"merging defects": merge,
                "free defects": 1 - _per_sample(d, "ms_split", deep).mean() / rho - merge,
                "chains per unit width": _per_sample(d, "ms_crossing", deep).mean(),
                "sigma_xx/sigma_zz": sxx[deep].sum() / szz[deep].sum(),
                "bottom integral": r.bottom_integral().mean}
    per_field = [one(r) for r in runs]
    mc = {k: _mean_se(np.array([p[k] for p in per_field])) for k in per_field[0]}
    chain_force = scene.source.force * scene.source.spacing / scene.geometry.width
    sols = []
    for nth, pd in grids:
        sols.append(solve_merging_slab(get_law(LAW), scene.theta_max, H_DET, lam, rho, scene.source.spacing,
                                       chain_force, scene.effects.cutoff, MergeGrid(nth, pd)))
    def det(s):
        z = s.z > H_DET / 2
        return {"merging defects": float(s.merge[z].mean()), "free defects": float(s.free[z].mean()),
                "chains per unit width": float(s.crossing[z].mean()),
                "sigma_xx/sigma_zz": s.stress_ratio_below(H_DET / 2),
                "bottom integral": float(s.bottom_integral)}
    vals = [det(s) for s in sols]
    checks = []
    for key in ("merging defects", "free defects", "chains per unit width", "sigma_xx/sigma_zz", "bottom integral"):
        m, se = mc[key]
        if quick:
            v, grid_err, how = vals[0][key], float("nan"), "coarse grid"
        else:
            ext = extrapolate([vals[i][key] for i in range(3)], [grids[i][0] for i in range(3)])
            force_err = abs(vals[1][key] - vals[3][key])
            v, grid_err = ext.value, math.hypot(ext.error, force_err)
            how = (f"extrapolated in the angles {v:.4f} (order {ext.order:.2f}, correction {ext.error:.4f}; "
                   f"force bins' change {force_err:.4f})")
        tot = math.sqrt(se ** 2 + (grid_err if math.isfinite(grid_err) else 0.0) ** 2)
        if abs(v - m) < 3 * tot:
            status = "PASS"
        else:   # beyond the DSMC's error: a FAIL only if the grid's error is known
            status = "FAIL" if math.isfinite(grid_err) else "UNDECIDED"
        rule = (f"PASS if /deterministic - DSMC/ < 3 (DSMC error (+) grid error), else FAIL; the DSMC error from the "
                f"scatter of {n_fields} runs on independent fields, the grid error the angles' extrapolation "
                "correction (+) the change from 4 to 8 force bins a decade"
                + ("; not measured in the quick run, which says UNDECIDED where the DSMC error alone does not "
                   "cover the difference" if quick else ""))
        s = sols[0 if quick else 2]   # the finest in angles
        checks.append(Check(
            f"mean-field equation, deterministic against DSMC: {key}"
            f"{'' if key == 'bottom integral' else ' below h/2'} (layer h = {H_DET:g})",
            "(this package: the two solutions of the same equation agree)", "", m, se, status, rule,
            f"DSMC {m:.4f} +- {se:.4f} ({n_fields} runs of {n} samples, each on its own field from 256 samples a row: "
            f"{', '.join(f'{p[key]:.4f}' for p in per_field)}); deterministic "
            f"{', '.join(f'{vv[key]:.4f} (grid {g[0]} x {g[1]}/decade)' for vv, g in zip(vals, grids))}"
            f", {how}; difference {v - m:+.4f}; {s.passes} passes, last change of mu {s.change:.1e}, "
            f"{sum(x.seconds for x in sols):.0f} s in all",
            derived=f"{v:.4f} (deterministic solution)"))
    return checks


#: the mean-field equation in Figure 5's box solved deterministically (full run only) and by
#: its DSMC on independent fields.  The deterministic solution is on columns a quarter of the
#: bottom tally's bins (the columns are the main error under a point load: its two peaks are
#: a few columns apart).  On this machine's 2 cores, idle, the six solves take 40 s (10-a
#: columns), 74 s (5 a), 138 s (2.5 a), 143 s (61 angles on 10 a), 119 s (4 force bins a
#: decade on 10 a) and 71 s (rows of lambda/4 on 10 a); with the DSMC about 11 min,
#: once per results folder (cached).  Deeper boxes are measured in docs/physics.md §9 (8 to
#: 20 min each)
BOX_HEIGHTS = (50,)
#: independent DSMC fields per height, and their samples per row measurement: a run's
#: bootstrap over its samples misses its field's own sampling error, which is the larger at
#: 128 samples (measured at h = 100: 5 fields of 128 samples scatter by 2.1 a in width, each
#: with a bootstrap error of 0.9-1.1 a; 4 fields of 2048 samples by 1.1 a, their bootstrap's size)
BOX_FIELDS, BOX_MF_SAMPLES = 8, 512
BOX_SEED = 4600
#: the DSMC's own discretization: its field is constant on cells about lambda wide and high,
#: so its error includes the change on cells half as wide and high (``BOX_FINE_FIELDS``
#: fields of ``BOX_FINE_SAMPLES`` samples a row measurement, four times as many, so that a
#: cell's count is as noisy as before): measured at h = 50, the centre over flanks goes from
#: 0.67 to 0.33 from cells of 36 a to 18 a (the default) and to 0.31 and 0.25 at 9 a and 4.5 a
BOX_FINE_FIELDS, BOX_FINE_SAMPLES = 4, 2048
#: the deterministic grid's refinements of ``BOX_GRID`` (31 angles, 2 force bins a decade, rows
#: of lambda/2), each measured on columns of one DSMC tally bin (their changes are the grid
#: error beside the columns'): angles doubled, force bins doubled, rows halved
BOX_REFINED = {"angles": {"n_theta": 61}, "force bins": {"per_decade": 4}, "rows": {"dz_over_lambda": 0.25}}


def _box(ctx: Context) -> list[Check]:
    """The deterministic box solution against the DSMC under Figure 5's point load: bottom
    integral, rms width on ``|x| <= 3h`` and centre over flanks.  The DSMC's value is the
    mean over ``BOX_FIELDS`` independent fields, its error their scatter over the square root
    of their number (the fields' sampling error and the samples' together; the bottom
    integral's with the fields' mean force error, the exchange, added), combined with its
    field cells' error (the change on cells half as wide and high).  The deterministic
    value is on columns of a quarter tally bin; its grid error is the change from columns
    of half a bin, combined with the change each refinement of ``BOX_REFINED`` makes on
    columns of one bin."""
    from dataclasses import asdict, replace

    from chainsplit.numerics.transport.merging_box import BOX_GRID, solve_scene_box
    n_mf = 256
    over = tuple(o for o in MF_POINT if "mf_samples" not in o) + (f"medium.mf_samples={BOX_MF_SAMPLES}",)

    def solve(sc, dx, grid=BOX_GRID):
        params = {"scene": sc.to_dict(), "grid": asdict(grid), "dx": dx, "half": True}
        return ctx.runs.solved("mean-field-box", params, lambda: solve_scene_box(
            sc, grid, dx_over_lambda=dx / sc.mean_free_path))

    def values(b, h):
        return {"bottom integral": b.bottom_integral, "rms width on |x| <= 3h": b.width(),
                "centre over flanks": _peakedness(b.bottom, b.x, h)}

    def per_field(runs, h):
        x = runs[0].profile()["x"]
        win = np.abs(x) <= 3 * h
        return {"bottom integral": np.array([r.bottom_integral().mean for r in runs]),
                "rms width on |x| <= 3h": np.array([profile_width(x[win], r.bottom_samples().mean(0)[win])
                                                    for r in runs]),
                "centre over flanks": np.array([_peakedness(r.bottom_samples(), x, h) for r in runs])}

    checks, sols, fields = [], [], []
    for h in BOX_HEIGHTS:
        runs = [ctx.runs.shipped("fig5", n_mf, (f"geometry.height={h}",) + over, seed=BOX_SEED + k)
                for k in range(BOX_FIELDS)]
        fields.append(runs)
        nx, nz = cells(runs[0].scene)
        fine_over = tuple(o for o in over if "mf_samples" not in o) + (
            f"medium.mf_samples={BOX_FINE_SAMPLES}", f"medium.mf_cells=[{2 * nx}, {2 * nz}]")
        fine = [ctx.runs.shipped("fig5", n_mf, (f"geometry.height={h}",) + fine_over, seed=BOX_SEED + k)
                for k in range(BOX_FINE_FIELDS)]
        x = runs[0].profile()["x"]
        vals_of, fine_of = per_field(runs, h), per_field(fine, h)
        exch = np.array([r.summary()["exchange_mean"][1] for r in runs])
        ex_mean, ex_se = float(exch.mean()), float(exch.std(ddof=1) / math.sqrt(exch.size))
        tops = np.array([r.summary()["walls_mean_force"]["top"][1] for r in runs])
        bins = float(x[1] - x[0])
        b, half = solve(runs[0].scene, bins / 4), solve(runs[0].scene, bins / 2)
        base = solve(runs[0].scene, bins)
        refined = {k: solve(runs[0].scene, bins, replace(BOX_GRID, **v)) for k, v in BOX_REFINED.items()}
        sols.append(b)
        det, hv, bv = values(b, h), values(half, h), values(base, h)
        rv = {k: values(v, h) for k, v in refined.items()}
        for key, v in det.items():
            vals = vals_of[key]
            m, se = float(vals.mean()), float(vals.std(ddof=1) / math.sqrt(vals.size))
            if key == "bottom integral":
                se = math.hypot(se, abs(ex_mean) + ex_se)
            m_fine = float(fine_of[key].mean())
            se = math.hypot(se, m_fine - m)
            changes = {"columns": v - hv[key]} | {k: rv[k][key] - bv[key] for k in BOX_REFINED}
            g = math.hypot(*changes.values())
            tot = math.hypot(se, g)
            status = "PASS" if abs(v - m) < 3 * tot else "FAIL"
            checks.append(Check(
                f"mean-field equation in Figure 5's box (h = {h:g}): {key}, deterministic against its DSMC",
                "(issue: the equation solved two ways agrees within the Monte Carlo error)", "", v, g, status,
                "PASS if /deterministic - DSMC/ < 3 (DSMC error (+) grid error); the DSMC value the mean over "
                f"{BOX_FIELDS} independent fields ({BOX_MF_SAMPLES} samples a row measurement, {DAMPED_SAYS}; "
                f"{n_mf} samples each), its error their scatter / sqrt({BOX_FIELDS})"
                + (f" (+) the fields' mean z exchange {ex_mean:+.4f} +- {ex_se:.4f}" if key == "bottom integral"
                   else "") + f" (+) the change on field cells half as wide and high ({2 * nx} x {2 * nz} cells, "
                f"{BOX_FINE_FIELDS} fields of {BOX_FINE_SAMPLES} samples); the grid error the change from columns "
                f"of {bins / 2:g} a to {bins / 4:g} a (+) the change each refinement makes on columns of {bins:g} a ("
                + ", ".join(f"{k}: {', '.join(f'{a} {getattr(BOX_GRID, a)} -> {c}' for a, c in r.items())}"
                            for k, r in BOX_REFINED.items()) + ")",
                f"deterministic {v:.4f} against the DSMC's {m:.4f} +- {se:.4f} (fields: "
                f"{', '.join(f'{u:.3f}' for u in vals)}; on the finer field cells {m_fine:.4f}): difference "
                f"{v - m:+.4f} +- {tot:.4f}. Grid changes: "
                + ", ".join(f"{k} {c:+.4f}" for k, c in changes.items())
                + f". Grid: {b.z.size} rows x {b.x.size} columns, {BOX_GRID.n_theta} angles, "
                f"{BOX_GRID.per_decade} force bins a decade; {b.passes} passes (converged: {b.converged}) in "
                f"{b.seconds:.0f} s; forces leaving per unit load: bottom {b.bottom_integral:.4f}, top "
                f"{b.top_force:+.4f} (DSMC {tops.mean():+.4f} +- {tops.std(ddof=1) / math.sqrt(tops.size):.4f}), "
                f"sides {b.side_force:.1e}, dropped {b.dropped_force:.1e}; the rest, "
                f"{1 - b.bottom_integral - b.top_force - b.side_force - b.dropped_force:.4f}, is the grid's loss "
                "(children shared between angle bins)", derived=""))
    _box_figure(ctx, fields, sols)
    for c in checks:
        c.figures = [ctx.out / "merging_theory_box.png"]
    return checks


def _box_figure(ctx: Context, fields, sols) -> None:
    p = plt()
    fig, axes = p.subplots(1, len(fields), figsize=(5 * len(fields), 3.8))
    for ax, runs, b, h in zip(np.atleast_1d(axes), fields, sols, BOX_HEIGHTS):
        x = runs[0].profile()["x"]
        dx = x[1] - x[0]
        means = np.array([r.bottom_samples().mean(0) / dx for r in runs])
        m, e = means.mean(0), means.std(0, ddof=1) / math.sqrt(len(runs))
        win = np.abs(x) <= 3 * h
        ax.fill_between(x[win], (m - e)[win], (m + e)[win], color="C1", alpha=0.35, lw=0,
                        label=f"DSMC ({len(runs)} fields), 1 standard error")
        ax.plot(b.x[np.abs(b.x) <= 3 * h], b.bottom[np.abs(b.x) <= 3 * h], "k-", lw=1,
                label=f"deterministic ({b.passes} passes)")
        ax.plot(x[win], elastic(x[win], h), "b:", lw=0.8, label="G_e")
        ax.set_xlabel("x (a)")
        ax.set_ylabel("vertical force through the bottom per unit width")
        ax.set_title(f"h = {h:g}", fontsize=9)
        ax.legend(fontsize=7)
    stamp(fig, f"Figure 5's box (2w = 2400 a), two chains at +-30 deg, {LAW} {THETA}, f_c = 1e-5: the mean-field "
          f"equation solved deterministically and by its DSMC ({DAMPED_SAYS})")
    fig.tight_layout()
    save(fig, ctx.out / "merging_theory_box.png")
