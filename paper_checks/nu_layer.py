"""A test of the predicted nu itself: the lateral stress ratio of a confined layer.

Three numbers meet here: the annealed Monte Carlo (the exact stochastic process of the
linear Boltzmann equation), the deterministic solution of that same equation
(``numerics.transport``; its discretization error is below 1e-4), and the P1 closure's
prediction.  The Monte Carlo is judged against the exact solution (they must agree within
the Monte Carlo's error); the closure is an approximation of the same equation, and its
distance from the exact solution is reported as a measured deviation, not a verdict.

A uniform load on a layer with periodic sides depends on the depth z alone, and the
derived constitutive law then gives ``sigma_xx / sigma_zz = Lambda / (Lambda + 2M)`` in
the bulk (``theory.elasticity.confined_ratio``; it equals nu in 2-D).  The annealed
simulation tallies sigma on horizontal slabs by track length; the ratio is read in the
middle fifth of the layer, away from the top and bottom boundary layers.  A ratio above 1
(horizontal stress above the vertical one under a vertical load) is the signature of
nu > 1/(D-1) = 1, the paper's bound.

Why not a point load: in 2-D the stress of a body loaded by tractions alone does not
depend on the elastic constants (Flamant's half-plane solution has no nu), so the bottom
response G_e cannot test nu; a confined layer can.

Deep layers are expensive: with periodic sides no force is lost sideways, the force in
the layer grows with depth (the supercritical branching of the critical-size check) and
so does the number of chains; theta_M = 75 deg is out of reach already at h = 80.
"""
from __future__ import annotations

import math

import numpy as np

from chainsplit.numerics.mc.scene import from_dict
from chainsplit.numerics.poisson import confined_ratio
from chainsplit.numerics.transport import transport

from .common import Check, decide, plt, save, stamp, verdict
from .simulations import Context

LAW = "independent-angles"
#: (theta_M, h, samples per batch); 8 batches with their own seeds give the error
CASES_QUICK = (("60deg", 100.0, 48),)
CASES_FULL = (("45deg", 150.0, 256), ("45deg", 200.0, 128), ("60deg", 100.0, 256))
BATCHES = 8
SLAB = 10.0  # thickness of the tally slabs


def scene(theta: str, h: float):
    return from_dict({"geometry": {"width": 100.0, "height": h, "sides": "periodic"},
                      "source": {"kind": "uniform"},
                      "medium": {"kind": "annealed", "defect_density": 0.028},
                      "splitting": {"law": LAW, "theta_max": theta},
                      "effects": {"merging": False, "small_forces": "roulette", "cutoff": 1e-2,
                                  "branching": "full"},
                      "tallies": {"fields": True, "field_cells": [1, int(round(h / SLAB))], "bottom": True,
                                  "bottom_bins": 10}}, "confined-layer")


def profile(ctx: Context, theta: str, h: float, n: int, seed: int):
    """Per batch and slab: sigma_xx / sigma_zz and sigma_zz (each (BATCHES, slabs)); depths."""
    s = scene(theta, h)
    nz = s.tallies.field_cells[1]
    ratios, szz = [], []
    for b in range(BATCHES):
        r = ctx.runs.run(s, n, seed + b)
        xx, zz = r.field("sigma_xx").mean[:, 0], r.field("sigma_zz").mean[:, 0]
        ratios.append(xx / zz)
        szz.append(zz)
    z = (np.arange(nz) + 0.5) * h / nz
    return np.array(ratios), np.array(szz), z


def run(ctx: Context) -> list[Check]:
    quick, out = ctx.quick, ctx.out
    cases = CASES_QUICK if quick else CASES_FULL
    p = plt()
    fig, ax = p.subplots(figsize=(7, 4.5))
    checks, rows = [], []
    for k, (theta, h, n) in enumerate(cases):
        rat, szz, z = profile(ctx, theta, h, n, seed=900 + 10 * k)
        mid = np.abs(z - h / 2) <= h / 10
        per_batch = rat[:, mid].mean(axis=1)
        m, se = float(per_batch.mean()), float(per_batch.std(ddof=1) / math.sqrt(BATCHES))
        k0 = float(confined_ratio(LAW, theta, 2))
        sc = scene(theta, h)
        lam = sc.mean_free_path
        exact = transport(sc)
        edges = np.linspace(0.0, h, z.size + 1)
        ex_prof = exact.slab_average("sigma_xx", edges) / exact.slab_average("sigma_zz", edges)
        ex = float(ex_prof[mid].mean())
        rows.append((theta, h, m, se, k0, ex, exact.k))
        line = ax.errorbar(z / h, rat.mean(axis=0), rat.std(axis=0, ddof=1) / math.sqrt(BATCHES), fmt=".",
                           label=f"theta_M = {theta}, h = {h:g} a ({h / lam:.1f} lambda): Monte Carlo, "
                                 f"{BATCHES} x {n} samples")
        ax.plot(exact.z / h, exact.sigma_xx / exact.sigma_zz, "-", color=line[0].get_color(), lw=1,
                label=f"exact transport (k = {exact.k:.4f})")
        ax.axhline(k0, color=line[0].get_color(), ls="--", lw=0.8)
        common = (f"{LAW}, theta_M = {theta}, h = {h:g} = {h / lam:.1f} lambda, periodic 2w = 100, uniform load, "
                  f"{BATCHES} batches x {n} samples (seeds {900 + 10 * k}..), mid-layer |z - h/2| <= h/10; "
                  f"exact transport: {exact.angles} angles, {exact.cells} depth cells, k = {exact.k:.5f}")
        zsc = (m - ex) / se
        checks.append(Check(
            f"confined layer: annealed Monte Carlo = exact transport ({theta}, h={h:g})",
            "the annealed medium is the stochastic process of the linear Boltzmann equation: its mid-layer "
            "sigma_xx/sigma_zz is the equation's exact solution", "", m, se,
            verdict(abs(zsc) < 3), "|Monte Carlo - exact| < 3 standard errors (batch means; the exact "
            "solution's discretization error is below 1e-4)", common + f"; z = {zsc:+.2f}",
            derived=f"{ex:.4f} (exact transport)"))
        checks.append(Check(
            f"P1 closure against exact transport ({theta}, h={h:g})",
            "the P1 closure's confined ratio Lambda/(Lambda+2M) (= nu in 2-D) against the exact solution of the "
            "same equation: a measured deviation, not a verdict", "nu(theta_M) (the closure's elasticity)", ex, 1e-4,
            "MEASURED",
            "the closure's error, P1 minus exact",
            f"P1 minus exact {k0 - ex:+.4f} ({(k0 - ex) / ex:+.1%}); the closure drops the angular harmonics of "
            "order 3 and up, which relax over a few mean free paths; this layer is " + f"{h / lam:.1f} lambda "
            f"deep and close to critical (k = {exact.k:.4f}), so the boundary layers reach the middle. " + common,
            derived=f"{k0:.4f} (P1 closure)"))
        # equilibrium d_z sigma_zz = 0 holds exactly for this process: sigma_zz is the same
        # in every slab, boundary layers included.  The slabs share their chains, so the
        # deviations from each batch's own depth average are tested, with their own errors
        dev = szz / szz.mean(axis=1, keepdims=True) - 1
        md, ed = dev.mean(axis=0), dev.std(axis=0, ddof=1) / math.sqrt(BATCHES)
        dof = md.size - 1
        chi = float(np.sum((md / ed) ** 2) / dof)
        flat = float(np.max(np.abs(md)))
        checks.append(Check(
            f"equilibrium: sigma_zz constant in depth ({theta}, h={h:g})", "d_b sigma_ab = 0 (first moment, "
            "exact)", "div sigma = 0", chi, f"{math.sqrt(2 / dof):.2f}", verdict(chi < 1 + 3 * math.sqrt(2 / dof)),
            "chi2/dof of a constant < 1 + 3 sqrt(2/dof)", common + f"; largest slab deviation {flat:.2%}",
            derived="sigma_zz constant (chi2/dof ~ 1)"))
        checks.append(Check(
            f"nu > 1/(D-1) seen ({theta}, h={h:g})", "nu >= 1/(D-1): sigma_xx > sigma_zz under a vertical "
            "load (the bound, read on the confined layer)", "nu >= 1/(D-1)", m, se, decide(m - 1, se),
            "ratio - 1 > 3 standard errors (UNDECIDED within 3)", common, derived="ratio > 1 (2-D)"))
    ax.axhline(1.0, color="k", lw=0.6)
    ax.set_xlabel("z / h")
    ax.set_ylabel("sigma_xx / sigma_zz")
    ax.set_title("Confined layer under a uniform load (annealed medium)\npoints: Monte Carlo +- 1 se; line: exact "
                 "transport; dashed: the P1 closure's confined ratio", fontsize=9)
    ax.legend(fontsize=7)
    stamp(fig, f"{LAW}, periodic sides 2w = 100 a, rho_d = 0.028 / a^2 (lambda = 17.9 a); lengths in units of the "
          "defect radius a")
    fig.tight_layout()
    path = out / "nu_layer.png"
    save(fig, path)
    for c in checks:
        c.figures = [path]
    return checks
