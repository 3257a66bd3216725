"""The stress under a point load against the elastic half-plane's: is it radial?

The paper reads the network's large-scale response from the bottom profile G(x) against
G_e.  G_e is the bottom row of Flamant's field (``theory.flamant``), which is radial for
every Poisson ratio: sigma_thetatheta = sigma_rtheta = 0 about the load point.  A chain
network's stress (sum f n n per area) is positive semi-definite, and radial only where its
chains line up with the radius; so sigma_thetatheta / sigma_rr in the fan ``|x|`` <= z, in
depth windows of 1-2, 2-4, 4-8 and 8-16 lambda, measures how far the network's stress is
from the elastic one, and an elastic large-scale limit needs it to fall towards 0 with
depth.  Not only an isotropic elastic one: every scale-free response of a half-plane is
radial (``theory.scale_free``: equilibrium and a free surface alone), so the same fall is
needed for anisotropic elasticity with any moduli and for hyperbolic laws.  Measured on
Figure 5's box (2w = 2400, two chains at +-30 deg, f_c = 1e-5) of the frozen network with
merging, with errors from independent runs.  (Deeper, at h = 800, the ratio is still rising
at 16-32 lambda: docs/physics.md section 10.)
"""
from __future__ import annotations

import math

import numpy as np

from chainsplit.numerics.mc.scene import load
from chainsplit.theory import flamant, scale_free

from .common import Check, decide, plt, save, stamp
from .common import elastic as flamant_zz
from .simulations import Context

SEED = 4700
#: field cells of 10 a (lambda = 17.9 a), and the depth windows in units of lambda
CELL = 10.0
WINDOWS = ((1, 2), (2, 4), (4, 8), (8, 16))
#: a window is used when it ends above this fraction of the depth: the absorbing bottom sends
#: no chains up, which changes the field within a few lambda of it (measured: the 4-8 lambda
#: window gives 0.0898 +- 0.0019 at h = 200 and 0.0890 +- 0.0013 at h = 400)
DEPTH_USED = 0.75
#: (height, independent runs, samples each; a multiple of two chunks keeps both workers busy).
#: Measured on 2 cores: the full run 364 s first in, first out (the deepest windows' fall
#: -0.0142 +- 0.0023; 189 s staged, version 0.6), the quick one 21.5 s (-0.021 +- 0.0067, 3.1
#: errors: near the line that its statistics can decide); staged and with the h = 200 cap of
#: ``CAPS``, 8.2 s (-0.0293 +- 0.0055)
QUICK, FULL = (200.0, 4, 8), (400.0, 8, 25)
#: work cap per sample by h (else Figure 5's scene's 2 million, which h = 400 needs: settled
#: samples there took up to 1.5 million updates): at h = 200 the staged settle settled 39 of
#: 40 samples (32 of seed 4700, 8 of seed 4701) within 116 953 updates, and the one that did
#: not is in an exact cycle (period 98 737) that two shuffled retries of 2 million did not
#: leave; its three attempts took 9.4 s of settling, the other 7 samples of its run 1.6 s
CAPS = {200.0: 500_000}


def scene(h: float):
    """Figure 5's frozen box at depth ``h`` with field tallies on cells of :data:`CELL`."""
    nx, nz = int(round(load("fig5").geometry.width / CELL)), int(round(h / CELL))
    cap = [f"effects.max_events={CAPS[h]}"] if h in CAPS else []
    return load("fig5", [f"geometry.height={h:g}", "tallies.fields=true", f"tallies.field_cells=[{nx},{nz}]"] + cap)


def window_sums(fields: dict, x: np.ndarray, z: np.ndarray, lam: float, windows) -> np.ndarray:
    """Per window (rows ``lo`` lambda <= z < ``hi`` lambda): the sums of sigma_thetatheta and
    sigma_rr over the fan ``|x|`` <= z, and of sigma_xx and sigma_zz over the two columns
    astride the axis.  ``fields``: sigma_xx, sigma_zz, sigma_xz per cell (nz, nx); returns
    (windows, 4)."""
    X, Z = np.meshgrid(x, z)
    R = np.hypot(X, Z)
    s, c = X / R, Z / R
    sxx, szz, sxz = fields["sigma_xx"], fields["sigma_zz"], fields["sigma_xz"]
    srr = sxx * s * s + 2 * sxz * s * c + szz * c * c
    stt = sxx * c * c - 2 * sxz * s * c + szz * s * s
    dx = x[1] - x[0]
    out = []
    for lo, hi in windows:
        win = (Z >= lo * lam) & (Z < hi * lam)
        fan, axis = win & (np.abs(X) <= Z), win & (np.abs(X) < dx)
        out.append([stt[fan].sum(), srr[fan].sum(), sxx[axis].sum(), szz[axis].sum()])
    return np.array(out)


def shape_sums(sigma_zz: np.ndarray, x: np.ndarray, z: np.ndarray, lam: float, windows) -> np.ndarray:
    """The vertical stress's shape in the fan, per window (rows ``lo`` lambda <= z < ``hi``
    lambda): the sums over ``|x|`` <= z of sigma_zz u^2 (u = x / z) and of sigma_zz, and the
    sum of sigma_zz over the core ``|u|`` < 1/4; returns (windows, 3).  Their ratios are the
    sigma_zz-weighted mean <u^2> and the core's share, which a profile of fixed shape keeps
    at every depth (Flamant's: 0.2220 and 0.3736 in the continuum).  ``sigma_zz`` per cell
    (nz, nx) at column centres ``x`` and row centres ``z``."""
    X, Z = np.meshgrid(x, z)
    u = X / Z
    out = []
    for lo, hi in windows:
        win = (Z >= lo * lam) & (Z < hi * lam)
        fan = win & (np.abs(u) <= 1)
        out.append([(sigma_zz[fan] * u[fan] ** 2).sum(), sigma_zz[fan].sum(),
                    sigma_zz[win & (np.abs(u) < 0.25)].sum()])
    return np.array(out)


def jackknife(per_run: np.ndarray, stat) -> tuple[float, float]:
    """``stat`` of the runs' summed tallies, and its jackknife error over the runs (each
    left out in turn): independent runs make the error include every correlation between
    cells and windows of one run."""
    k = per_run.shape[0]
    full = stat(per_run.sum(axis=0))
    loo = np.array([stat(per_run.sum(axis=0) - per_run[i]) for i in range(k)])
    return float(full), float(math.sqrt((k - 1) / k * np.sum((loo - loo.mean()) ** 2)))


#: what the verdict says about the chains, in the check's text
_TREND = {"FAIL": "Here their spread across the radius grows with depth instead: the bottom profile can resemble "
                  "G_e while the stress field moves away from the elastic one.",
          "PASS": "Here their spread across the radius shrinks with depth, as an elastic limit needs.",
          "UNDECIDED": "The two deepest windows are not separated by their errors (the full run decides)."}


def _flamant_fan_ratio() -> float:
    """sigma_thetatheta / sigma_rr of the derived elastic field (0 for Flamant's): evaluated,
    so that the reference is the derivation's and not a typed zero."""
    pol = flamant.polar()
    return float((pol["sigma_thetatheta"] / pol["sigma_rr"]).subs({flamant.x: 0.3, flamant.z: 1.0, flamant.P: 1}))


def _scale_free_shear() -> str:
    """(s_rtheta, s_thetatheta) of every scale-free half-plane field, from the derivation."""
    rad = scale_free.radial()
    return f"({rad['s_rtheta']}, {rad['s_thetatheta']})"


def run(ctx: Context) -> list[Check]:
    h, k, n = QUICK if ctx.quick else FULL
    sc = scene(h)
    lam = sc.mean_free_path
    nx, nz = sc.tallies.field_cells
    w = sc.geometry.width
    x = -w / 2 + (np.arange(nx) + 0.5) * (w / nx)
    z = (np.arange(nz) + 0.5) * (h / nz)
    windows = [w for w in WINDOWS if w[1] * lam <= DEPTH_USED * h]
    per, unsettled = [], 0
    for i in range(k):
        r = ctx.runs.run(sc, n, seed=SEED + i, workers=2)
        f = {name: r.field(name).mean for name in ("sigma_xx", "sigma_zz", "sigma_xz")}
        per.append(np.hstack([window_sums(f, x, z, lam, windows), shape_sums(f["sigma_zz"], x, z, lam, windows)]))
        unsettled += int(np.sum(r.per_sample("unsettled")))
    per = np.array(per)
    fan = [jackknife(per, lambda t, j=j: t[j, 0] / t[j, 1]) for j in range(len(windows))]
    axis = [jackknife(per, lambda t, j=j: t[j, 2] / t[j, 3]) for j in range(len(windows))]
    u2 = [jackknife(per, lambda t, j=j: t[j, 4] / t[j, 5]) for j in range(len(windows))]
    core = [jackknife(per, lambda t, j=j: t[j, 6] / t[j, 5]) for j in range(len(windows))]
    fl = shape_sums(np.stack([flamant_zz(x, row) for row in z]), x, z, lam, windows)
    # the deepest window against the one above it: their difference per left-out run
    fall, fall_err = jackknife(per, lambda t: t[-2, 0] / t[-2, 1] - t[-1, 0] / t[-1, 1])
    status = decide(fall, fall_err)
    elastic = _flamant_fan_ratio()
    said = "; ".join(f"{lo}-{hi} lambda: {m:.4f} +- {e:.4f} (axis sigma_xx/sigma_zz {a:.4f} +- {ae:.4f})"
                     for (lo, hi), (m, e), (a, ae) in zip(windows, fan, axis))
    shape_said = "; ".join(f"{lo}-{hi} lambda: {m:.4f} +- {e:.4f} ({fl[j, 0] / fl[j, 1]:.4f}), {c:.3f} +- {ce:.3f} "
                           f"({fl[j, 2] / fl[j, 1]:.3f})"
                           for j, ((lo, hi), (m, e), (c, ce)) in enumerate(zip(windows, u2, core)))
    fig = _figure(ctx, windows, fan, axis, elastic, h, k * n)
    return [Check(
        "radial_stress: the point load's stress approaches the elastic half-plane's",
        "an elastic large-scale limit (the paper's G_e is its bottom row) needs the network's stress to become "
        "radial, sigma_thetatheta / sigma_rr -> 0, with depth",
        "the response is 'pseudo-elastic' at large scale; G_e compared with the bottom profile",
        fall, fall_err, status,
        "fall of sigma_thetatheta / sigma_rr from the window above the deepest to the deepest: PASS if > 3 "
        "jackknife errors (falling, as an elastic limit needs), FAIL if < -3 errors (rising), else UNDECIDED",
        why=f"Flamant's field (derived from its Airy function, any nu) has sigma_thetatheta / sigma_rr = "
            f"{elastic:g} everywhere. Frozen network with merging in Figure 5's box at h = {h:g} (lambda = "
            f"{lam:.1f} a), {k} independent runs of {n} samples (seeds {SEED}-{SEED + k - 1}, {unsettled} "
            f"samples unsettled), fields on {CELL:g}-a cells; in the fan |x| <= z: {said}. A chain "
            "network's stress is positive semi-definite: it can be radial only where its chains line up with "
            "the radius. " + _TREND[status] + " The vertical stress's shape in the fan, <(x/z)^2> weighted by "
            f"sigma_zz and the share of |x| < z/4, against Flamant's on the same cells: {shape_said} (a hoop "
            "stress beside a shape near Flamant's is the shape's drift with depth: theory.scale_free). Any "
            "scale-free response is radial too, whatever the medium "
            f"(theory.scale_free: with sigma = (P/r) s(theta), equilibrium and a free surface give s_rtheta, "
            f"s_thetatheta = {_scale_free_shear()}), so a ratio that does not fall approaches no elastic law "
            "of any anisotropy and no hyperbolic one at these depths. The mean-field equation's deterministic "
            "solution is in docs/physics.md §10.",
        figures=[fig], derived=f"0 (sigma_thetatheta / sigma_rr of Flamant's field: {elastic:g})",
        finding=("the frozen network's stress under a point load moves away from the elastic half-plane's "
                 "(radial) field with depth: sigma_thetatheta / sigma_rr rises from "
                 f"{fan[0][0]:.3f} at {windows[0][0]}-{windows[0][1]} lambda to {fan[-1][0]:.3f} at "
                 f"{windows[-1][0]}-{windows[-1][1]} lambda, where Flamant's field has 0")
        if status == "FAIL" else "",
        extra={"height": h, "runs": k, "samples_per_run": n, "seeds": [SEED + i for i in range(k)],
               "windows_lambda": windows, "fan_ratio": fan, "axis_ratio": axis,
               "fan_mean_u2": u2, "fan_core_share": core,
               "flamant_mean_u2": [float(v) for v in fl[:, 0] / fl[:, 1]],
               "flamant_core_share": [float(v) for v in fl[:, 2] / fl[:, 1]]})]


def _figure(ctx: Context, windows, fan, axis, elastic: float, h: float, samples: int):
    pyplot = plt()
    fig, ax = pyplot.subplots(figsize=(5.5, 3.6))
    mid = [math.sqrt(lo * hi) for lo, hi in windows]
    ax.errorbar(mid, [m for m, _ in fan], [e for _, e in fan], fmt="o-", capsize=3,
                label=r"$\sigma_{\theta\theta}/\sigma_{rr}$ in the fan $|x| \leq z$")
    ax.errorbar(mid, [m for m, _ in axis], [e for _, e in axis], fmt="s--", capsize=3,
                label=r"$\sigma_{xx}/\sigma_{zz}$ on the axis")
    ax.axhline(elastic, color="k", lw=0.8, label="elastic half-plane (Flamant, any $\\nu$)")
    ax.set_xscale("log")
    ax.set_xticks(mid, [f"{lo}-{hi}" for lo, hi in windows])
    ax.minorticks_off()
    ax.set_xlabel(r"depth window, $z/\lambda$")
    ax.set_ylabel("stress ratio")
    ax.legend(fontsize=8, loc="upper left")
    stamp(fig, f"frozen network with merging, Figure 5's box (2w = 2400, h = {h:g}), two chains at +-30 deg, "
               f"f_c = 1e-5, {samples} samples; errors: jackknife over independent runs", y=-0.02)
    path = ctx.out / "radial_stress.png"
    save(fig, path)
    return path
