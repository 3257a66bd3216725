"""The paper's central claim on the paper's own model: nu of the frozen network in a confined layer.

The frozen Psi-Y network with merging (the model the paper simulates) in a layer with
periodic sides under a uniform load: by symmetry its mean stress depends on the depth z
alone, and if the network behaved like the derived elastic medium, sigma_xx / sigma_zz
would reach the confined ratio Lambda / (Lambda + 2M) (= nu in 2-D) in the bulk, as the
annealed medium's does (``nu_layer``).  Here it is measured against depth, with errors
from the samples, beside:

* the derived nu(theta_M) (the P1 closure of the linear Boltzmann equation);
* the exact solution of that linear equation at the same depth (the annealed medium,
  ``numerics.transport``), where the layer is still subcritical.

Samples whose network did not settle are left out of the ratios (their state is not a
network; they are counted).  The verdict is a measurement: where the ratio is read (three
depth windows), whether it
has a plateau (the three windows agree within 3 combined standard errors) and at what
value, and its distance from nu.  In the full run the laws and angles the paper's
procedure cannot settle are reported with their unsettled counts.

The same in 3-D (the ``frozen3d`` scene: spheres, periodic in x and y, a square lattice of
source chains), against the D = 3 confined ratio nu / (1 - nu) of the derived law and the
3-D exact linear transport.
"""
from __future__ import annotations

import math

import numpy as np

from chainsplit.numerics.mc.network_stats import FORCE_EDGES
from chainsplit.numerics.mc.scene import from_dict, load
from chainsplit.numerics.mc.tallies import ratio_of_means
from chainsplit.numerics.poisson import confined_ratio
from chainsplit.numerics.transport import SupercriticalError, transport

from .common import Check, plt, save, stamp
from .simulations import Context

#: (law, theta_M, h, samples); the quick run reads the paper's rule at 30 deg only
CASES_QUICK = (("independent-angles", "30deg", 400.0, 24),)
CASES_FULL = (("independent-angles", "30deg", 400.0, 200), ("symmetric-uniform-angle", "30deg", 400.0, 200),
              ("independent-angles", "30deg", 800.0, 48), ("independent-angles", "45deg", 100.0, 48))
#: work cap per sample by (theta_M, h), else ``DEFAULT_CAP`` node updates.  At 30 deg and
#: h = 400 the staged settle (``effects.order``, version 0.6) settles in few updates, and the
#: cap mostly prices the samples that never settle (their shuffled retries ran to the cap):
#: measured on 200 samples of each law, independent angles settled first time within 4 110
#: updates (184 samples) and the symmetric law within 285 545 (149; 99 % within 86 063), the
#: shuffled retries rescued 3 and 4 samples at 77 602-162 415 updates, and none between that
#: and 2 million; under a cap of 2 million those 200 samples took 75 s and 276 s on 2 cores,
#: 97 % of it in samples that did not settle.  At h = 800 (45 lambda) first in, first out
#: needed 4 million (23 of 24 samples settled under it); staged, 18 of 24 settled first time
#: within 7 786 updates and a retry rescued 1 at 394 192, none of the other 5 under 4 million
#: (seed 4102, 72 s, 97 % of it in those 6).  At 45 deg and h = 100 the samples that settled
#: took under 30 000 (4 measured), so a smaller cap saves the time of those that do not
#: (docs/physics.md section 6a)
DEFAULT_CAP = 2_000_000
CAPS = {("30deg", 400.0): 500_000, ("30deg", 800.0): 1_000_000, ("45deg", 100.0): 400_000}
#: where the paper's procedure does not settle: a few samples with a small work cap, to count
#: (measured beyond it: at 45 deg 4 of 4 samples at h = 200 still do not settle under 10
#: million updates, while at h = 100 most do (32 of 48); at 60 deg 3 of 4 do not at h = 50)
UNSETTLED_FULL = (("independent-angles", "45deg", 200.0, 6), ("independent-angles", "60deg", 200.0, 6))
#: the 3-D layer (the ``frozen3d`` scene: 2w = 100, spheres, lambda = 11.4): (law, theta_M, h,
#: samples).  First in, first out needed 3.5 to 4 million node updates at h = 400; the staged
#: settle (version 0.6) settled 47 of 48 samples within 33 113 updates at h = 200 and 10 of 12
#: within 66 278 at h = 400, and its shuffled retries rescued none of the other 3 under 8 million
#: (6 retries, 33-37 s each at h = 400): hence a cap of 1 million.  A settled sample's settle
#: takes about 0.12 s at h = 200 and 0.30 s at h = 400 (one core, 2026-12-22).  192 samples at
#: both depths (188 and 182 settle; 49 and 60 s on 2 workers), not 48 and 12: the mean field's
#: deterministic solution is held against them to 0.3 % of the ratio (merging_3d, docs section 9)
CASES_3D_QUICK = (("independent-angles", "30deg", 100.0, 8),)
CASES_3D_FULL = (("independent-angles", "30deg", 200.0, 192), ("independent-angles", "30deg", 400.0, 192))
CAP_3D = 1_000_000
#: in 3-D already at 45 deg: 4 of 4 samples do not settle at h = 50 or 100 under 2 million
#: updates, 2 of 4 at h = 25 (measured)
UNSETTLED_3D_FULL = (("independent-angles", "45deg", 50.0, 4),)
SLABS = 20
WINDOWS = ((0.2, 0.4), (0.4, 0.6), (0.6, 0.8))
SEED = 4100


def scene(law: str, theta: str, h: float, max_events: int | None = None):
    """The confined 2-D layer at depth h; ``max_events`` the work cap (None: ``CAPS`` or
    ``DEFAULT_CAP``)."""
    if max_events is None:
        max_events = CAPS.get((theta, h), DEFAULT_CAP)
    return from_dict({"geometry": {"width": 500.0, "height": h, "sides": "periodic"},
                      "source": {"kind": "uniform", "spacing": 4.0},
                      "splitting": {"law": law, "theta_max": theta},
                      "effects": {"merging": True, "small_forces": "cutoff", "cutoff": 1e-5,
                                  "max_events": max_events},
                      "tallies": {"fields": True, "field_cells": [1, SLABS], "bottom_bins": 50,
                                  "merging_stats": True}}, "confined-frozen")


def scene3d(law: str, theta: str, h: float, max_events: int = CAP_3D):
    """The shipped ``frozen3d`` layer at depth h."""
    return load("frozen3d", [f"geometry.height={h}", f"splitting.law={law!r}", f"splitting.theta_max={theta!r}",
                             f"effects.max_events={max_events}", f"tallies.field_cells=[1, {SLABS}]"])


def annealed_scene3d(law: str, theta: str, h: float):
    """The 3-D layer filled with the annealed medium."""
    return load("confined3d", [f"geometry.height={h}", f"splitting.law={law!r}", f"splitting.theta_max={theta!r}",
                               "effects.small_forces='none'", "effects.cutoff=0.0"])


def annealed_scene(law: str, theta: str, h: float):
    """The same layer filled with the annealed medium (the linear Boltzmann equation)."""
    return from_dict({"geometry": {"width": 500.0, "height": h, "sides": "periodic"}, "source": {"kind": "uniform"},
                      "medium": {"kind": "annealed", "defect_density": 0.028},
                      "splitting": {"law": law, "theta_max": theta},
                      "effects": {"merging": False, "small_forces": "none", "cutoff": 0.0}}, "confined-annealed")


def settled_rows(r) -> np.ndarray:
    """Every settled sample's sigma_xx and sigma_zz per depth row, (samples, 2, SLABS)."""
    return r.data["row_sigma"][~r.data["unsettled"].astype(bool)]


def windows(rows: np.ndarray):
    """sigma_xx / sigma_zz in each depth window (:func:`ratio_of_means` over the samples):
    (means, errors)."""
    z = (np.arange(SLABS) + 0.5) / SLABS
    out = []
    for lo, hi in WINDOWS:
        sel = (z >= lo) & (z <= hi)
        est = ratio_of_means(rows[:, 0, sel].sum(axis=1), rows[:, 1, sel].sum(axis=1))
        out.append((est.mean, est.error))
    return np.array(out)


def merging_row(r, law: str, theta: str, h: float, n: int) -> Check:
    """What merging does in this layer: chain density and force against depth, the merged
    fraction, incoming counts, and the tail of P(f) at the bottom (settled samples only)."""
    keep = ~r.data["unsettled"].astype(bool)
    d = {k: r.data[k][keep] for k in r.data if k.startswith("ms_")}
    n = int(keep.sum())
    c, fo = d["ms_crossing"], d["ms_force"]
    top, mid, deep = slice(0, SLABS // 5), slice(2 * SLABS // 5, 3 * SLABS // 5), slice(4 * SLABS // 5, SLABS)

    def mean_se(a, sl):
        v = a[:, sl].mean(axis=1)
        return v.mean(), v.std(ddof=1) / math.sqrt(v.size)
    (c_mid, e_mid), (c_deep, e_deep) = mean_se(c, mid), mean_se(c, deep)
    f_mid = fo[:, mid].sum() / c[:, mid].sum()
    f_deep = fo[:, deep].sum() / c[:, deep].sum()
    sp_, mg = d["ms_split"].sum(axis=0), d["ms_merge"].sum(axis=0)
    frac = float(mg[mid].sum() / (sp_[mid].sum() + mg[mid].sum()))
    inc = d["ms_incoming"].sum(axis=0)
    inc_txt = ", ".join(f"{k + 2}{'+' if k == inc.size - 1 else ''}: {v / inc.sum():.1%}" for k, v in enumerate(inc))
    # P(f) at the bottom above the mean: the slope of ln P against f/<f> (an exponential
    # tail is a straight line)
    hist = d["ms_bottom_f"].sum(axis=0)
    x = 10 ** ((FORCE_EDGES[1:] + FORCE_EDGES[:-1]) / 2)
    dens = hist / np.diff(10 ** FORCE_EDGES)
    sel = (x > 1) & (hist >= 5)
    slope = float(np.polyfit(x[sel], np.log(dens[sel]), 1)[0]) if sel.sum() >= 3 else float("nan")
    steady = abs(c_mid - c_deep) < 3 * math.hypot(e_mid, e_deep)
    return Check(
        f"frozen network, confined layer: what merging does ({law}, {theta}, h={h:g})",
        "(numbers for a kinetic theory with merging; the paper gives none)", "", c_deep, e_deep, "MEASURED",
        "steady if the chain density in 0.4-0.6 h and 0.8-1.0 h agree within 3 standard errors",
        f"chains per unit width {c[:, top].mean():.4f} (top fifth), {c_mid:.4f} +- {e_mid:.4f} (middle), "
        f"{c_deep:.4f} +- {e_deep:.4f} (bottom fifth): {'steady' if steady else 'not steady'}; mean force per "
        f"chain {f_mid:.5f} (middle), {f_deep:.5f} (bottom fifth); defects in the middle fifth that merge (Y) "
        f"{frac:.1%} of those with incoming chains; incoming chains at merging defects {inc_txt}; P(f) of the "
        f"chains reaching the bottom above the mean: ln P falls with slope {slope:.2f} per <f> "
        f"(an exponential tail exp(-f/f0) has f0/<f> = {-1 / slope if slope < 0 else float('nan'):.2f}); "
        f"{int(hist.sum())} chains from {n} samples")


def _layer(ctx: Context, ax, sc, law: str, theta: str, h: float, n: int, seed: int, annealed) -> list[Check]:
    """The ratio against depth in one layer: its check, its curve on ``ax``, and (2-D) what
    merging does."""
    dim = sc.geometry.dim
    lam = sc.mean_free_path
    r = ctx.runs.run(sc, n, seed, workers=2)
    sm = r.summary()
    # the derived confined ratio sigma_xx/sigma_zz: nu in 2-D, nu / (1 - nu) in 3-D
    k0 = float(confined_ratio(law, theta, dim))
    z = (np.arange(SLABS) + 0.5) * h / SLABS
    rows = settled_rows(r)
    per_row = [ratio_of_means(rows[:, 0, i], rows[:, 1, i]) for i in range(SLABS)]
    ratio, err = np.array([e.mean for e in per_row]), np.array([e.error for e in per_row])
    win = windows(rows)
    mid = r.stress_ratio_mid()
    spread = max(abs(win[i, 0] - win[j, 0]) / math.hypot(win[i, 1], win[j, 1])
                 for i in range(3) for j in range(i + 1, 3))
    plateau = spread < 3
    line = ax.errorbar(z / lam, ratio, err, fmt="o", ms=3,
                       label=f"frozen, {law}, {theta}, h = {h:g}: {n} samples ({sm.get('unsettled', 0)} unsettled)")
    try:
        ex = transport(annealed)
        ex_txt = (f"exact linear transport (the annealed medium) at the same depth: mid-layer "
                  f"{ex.stress_ratio_mid():.4f} "
                  f"(k = {ex.k:.4f})")
        ax.plot(ex.z / lam, ex.sigma_xx / ex.sigma_zz, "-", color=line[0].get_color(), lw=1,
                label=f"exact linear transport, annealed medium (k = {ex.k:.3f})")
    except SupercriticalError as e:
        ex_txt = f"the annealed medium is supercritical at this depth ({e})"
    label = f"derived confined ratio = {k0:.3f}"
    if label not in ax.get_legend_handles_labels()[1]:   # one dashed line per value
        ax.axhline(k0, color=line[0].get_color(), ls="--", lw=0.8, label=label)
    where = ", ".join(f"{lo:.1f}-{hi:.1f} h: {m:.4f} +- {e:.4f}" for (lo, hi), (m, e) in zip(WINDOWS, win))
    deep = abs(win[1, 0] - win[2, 0]) / math.hypot(win[1, 1], win[2, 1])
    found = (f"a plateau at {win[1, 0]:.4f} +- {win[1, 1]:.4f}" if plateau else
             f"no plateau: the ratio still changes with depth (windows differ by {spread:.1f} standard errors; "
             f"the two deeper ones by {deep:.1f})")
    # in 3-D the bottom profile is radial, out to r = w (its integral misses the corners of
    # the square): the force reaching the bottom is the number to read
    reach = (f"bottom integral {sm['bottom_integral']:.4f}" if dim == 2 else
             f"force reaching the bottom {sm['walls_mean_force']['bottom'][-1]:.4f} of the load")
    if dim == 2:
        layer = "Periodic 2w = 500, uniform load (a comb 4 apart)"
        what, derived = "against nu", f"{k0:.4f} (derived nu = confined ratio in 2-D)"
    else:
        layer = (f"3-D: spheres, periodic sides 2w = {sc.geometry.width:g} in x and y, uniform load (a square "
                 f"lattice 4 apart)")
        what, derived = "against the D = 3 theory", f"{k0:.4f} (derived nu/(1 - nu) in 3-D, nu = {k0 / (1 + k0):.4f})"
    checks = [Check(
        f"frozen network{', 3-D' if dim == 3 else ''}, confined layer: sigma_xx/sigma_zz {what} ({law}, {theta}, "
        f"h={h:g})",
        "large-scale pseudo-elastic behaviour with the Poisson ratio nu(theta_M), on the paper's own model "
        "(frozen defects with merging)", "nu(theta_M) (large-scale pseudo-elastic behaviour)", mid.mean, mid.error,
        "MEASURED",
        "plateau if the three depth windows agree within 3 combined standard errors; the mid-layer ratio "
        "against the derived confined ratio is a measured deviation",
        f"{found}; windows {where}; mid-layer minus the derived ratio {mid.mean - k0:+.4f} ({(mid.mean - k0) / k0:+.0%}); "
        f"{ex_txt}. {layer}, h = {h:g} = {h / lam:.1f} lambda, "
        f"cutoff {sc.effects.cutoff:g}, {sc.effects.order} settle (work cap {sc.effects.max_events:,} updates), {n} samples (seed "
        f"{seed}), {sm.get('unsettled', 0)} unsettled "
        f"(left out of every ratio: their state is not a network), {reach}",
        derived=derived)]
    if dim == 2:
        checks.append(merging_row(r, law, theta, h, n))
    return checks


def run(ctx: Context) -> list[Check]:
    cases = CASES_QUICK if ctx.quick else CASES_FULL
    p = plt()
    fig, (ax, ax3) = p.subplots(1, 2, figsize=(11, 4.5))
    checks = []
    for k, (law, theta, h, n) in enumerate(cases):
        checks += _layer(ctx, ax, scene(law, theta, h), law, theta, h, n, SEED + k,
                         annealed_scene(law, theta, h))
    for k, (law, theta, h, n) in enumerate(CASES_3D_QUICK if ctx.quick else CASES_3D_FULL):
        checks += _layer(ctx, ax3, scene3d(law, theta, h), law, theta, h, n, SEED + 20 + k,
                         annealed_scene3d(law, theta, h))
    if not ctx.quick:
        unsettled = [(scene(law, theta, h, max_events=400_000), "", law, theta, h, n) for law, theta, h, n in UNSETTLED_FULL]
        unsettled += [(scene3d(law, theta, h, max_events=400_000), ", 3-D", law, theta, h, n)
                      for law, theta, h, n in UNSETTLED_3D_FULL]
        for sc, d3, law, theta, h, n in unsettled:
            r = ctx.runs.run(sc, n, SEED + 50, workers=2)
            sm = r.summary()
            checks.append(Check(
                f"frozen network{d3}, confined layer: does the paper's procedure settle? ({law}, {theta}, h={h:g})",
                "the Psi-Y update procedure reaches a steady network", "(implicit: the procedure is run to a steady network)",
                sm.get("unsettled", 0), 0, "MEASURED", "unsettled samples out of those run (work cap 400 000 "
                "node updates, 2 shuffled retries)",
                f"{sm.get('unsettled', 0)} of {n} unsettled; no ratio is read where the network does not exist"))
    for a_, lam in ((ax, 1 / (2 * 0.028)), (ax3, 1 / (math.pi * 0.028))):
        a_.axhline(1.0, color="k", lw=0.6)
        a_.set_xlabel(f"depth z / lambda (lambda = {lam:.1f} a)")
        a_.set_ylabel("sigma_xx / sigma_zz")
        a_.legend(fontsize=6)
    ax.set_title("2-D: frozen network with merging, confined layer", fontsize=9)
    ax3.set_title("3-D: the same with spheres, periodic in x and y", fontsize=9)
    fig.suptitle("dashed: derived confined ratio; line: exact linear transport (the annealed medium)", fontsize=9)
    stamp(fig, "2-D: periodic sides 2w = 500 a, uniform load (a comb of vertical chains 4 a apart), rho_d = 0.028 / a^2, "
          "cutoff 1e-5; 3-D: 2w = 100 a, a square lattice 4 a apart, rho_d = 0.028 / a^3, cutoff 2e-6; errors: delta "
          "method over the settled samples")
    fig.tight_layout()
    path = ctx.out / "frozen_confined.png"
    save(fig, path)
    for c in checks:
        c.figures = [path]
    return checks
