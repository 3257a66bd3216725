"""Figure 5: width against h (2w = 2400) and the shape at large h against G_e and a Gaussian."""
from __future__ import annotations

import math

import numpy as np

from chainsplit.numerics.elastic_layer import base_profile

from .common import (LENGTH_UNIT, Check, decide, elastic, plain_log_ticks, plt, power_law_fit, profile_width, save,
                     stamp, verdict)
from .simulations import Context

HEIGHTS_QUICK = (50, 100, 200)
HEIGHTS_FULL = (50, 100, 200, 400)
#: the deepest point of the full run, with its own sample count and work cap: its samples
#: take 3-5 million node updates to settle first in, first out (12 of 12 settled under a
#: cap of 8 million, about 9 s a sample on one core), more than the scene's default cap.
#: The box (half width 1200) is only 1.5 h wide there, so the window ``|x| <= 3h`` of the fit
#: would be cut by the walls: every depth is read again on ``|x| <= DEEP_WINDOW h``, h = 800 too
DEEP_FULL = (800, 24, 8_000_000)   # h, samples, work cap (node updates)
DEEP_WINDOW = 1.5


def widths(ctx: Context):
    """(h, rms width, bootstrap error, RunResult) for each h of the fit."""
    return widths_of(ctx, HEIGHTS_QUICK, 8) if ctx.quick else widths_of(ctx, HEIGHTS_FULL, 100)


def widths_of(ctx: Context, heights, samples: int, overrides: tuple = (), window: float = 3.0):
    """Figure 5's box at each h of ``heights`` (``samples`` samples, scene ``overrides``):
    (h, rms width of the mean bottom profile on ``|x| <= window h``, its bootstrap error over
    the samples, RunResult) for each h."""
    rng = np.random.default_rng(5)
    rows = []
    for h in heights:
        r = ctx.runs.shipped("fig5", samples, (f"geometry.height={h}",) + tuple(overrides))
        x = r.profile()["x"]
        per = r.bottom_samples()
        win = np.abs(x) <= window * h  # window: the far tails hold few, noisy chains
        wfun = lambda rows_: profile_width(x[win], rows_.mean(axis=0)[win])  # noqa: E731
        boot = [wfun(per[rng.integers(0, per.shape[0], per.shape[0])]) for _ in range(200)]
        rows.append((h, wfun(per), float(np.std(boot)), r))
    return rows


def _window_width(g, x, h):
    win = np.abs(x) <= 3 * h
    return profile_width(x[win], g[win])


def _shapes(per: np.ndarray, x: np.ndarray, h: float):
    """On the window |x| <= 3h: the window, the bin width, the mean bottom profile of ``per``
    (samples, bins) normalized to unit area, G_e and the Gaussian of the profile's rms width
    (both normalized the same way), and the profile's normalization."""
    win = np.abs(x) <= 3 * h
    dx = x[1] - x[0]
    g = per.mean(axis=0)[win]
    norm = g.sum() * dx
    ge = elastic(x[win], h)
    ge /= ge.sum() * dx
    s = profile_width(x[win], g)
    gg = np.exp(-x[win] ** 2 / (2 * s * s))
    gg /= gg.sum() * dx
    return win, dx, g / norm, ge, gg, norm


def shape_distances(per: np.ndarray, x: np.ndarray, h: float) -> tuple[float, float]:
    """L1 distances of the mean bottom profile of ``per`` to G_e and to the Gaussian of the
    same rms width, all three normalized on ``|x| <= 3h``."""
    _, dx, gn, ge, gg, _ = _shapes(per, x, h)
    return float(np.sum(np.abs(gn - ge)) * dx), float(np.sum(np.abs(gn - gg)) * dx)


#: the planar Poisson ratios of the bonded layers the base profile is held against (a
#: positive strain energy needs -1 < nu < 1); the smooth base is the same for every nu
LAYER_NUS = tuple(np.round(np.linspace(-0.9, 0.95, 38), 3))


def layer_shapes(x: np.ndarray, h: float) -> dict:
    """The base profiles of elastic layers of thickness ``h`` on a rigid base under a point
    load, at the bin centres ``x``, each normalized to unit area on them: {(base, nu): profile}."""
    dx = x[1] - x[0]
    out = {}
    for base, nus in (("bonded", LAYER_NUS), ("smooth", (0.0,))):
        for nu in nus:
            g = base_profile(x, h, float(nu), base)
            out[(base, float(nu))] = g / (g.sum() * dx)
    return out


def rigid_base_margin(per: np.ndarray, x: np.ndarray, h: float, layers: dict) -> tuple[float, tuple, float, float]:
    """How much nearer G_e the mean bottom profile of ``per`` is than the nearest layer of
    ``layers`` (L1 on ``|x| <= 3h``, all normalized there): (L1(nearest layer) - L1(G_e), that
    layer's key, its L1, L1(G_e))."""
    win, dx, gn, ge, _, _ = _shapes(per, x, h)
    l1 = {key: float(np.sum(np.abs(gn - g)) * dx) for key, g in layers.items()}
    best = min(l1, key=l1.get)
    d_el = float(np.sum(np.abs(gn - ge)) * dx)
    return l1[best] - d_el, best, l1[best], d_el


def run(ctx: Context) -> list[Check]:
    out = ctx.out
    rows = widths(ctx)
    hs = np.array([r[0] for r in rows], float)
    ws = np.array([r[1] for r in rows])
    es = np.array([r[2] for r in rows])
    slope, slope_err, icpt = power_law_fit(hs, ws, es)
    # shape at the largest h, with bootstrap errors over samples on both distances and on
    # their difference (the two share the samples, so the difference is bootstrapped whole)
    h, _, _, r = rows[-1]
    prof = r.profile()
    x = prof["x"]
    per = r.bottom_samples()
    d_el, d_ga = shape_distances(per, x, h)
    rng = np.random.default_rng(55)
    boot = np.array([shape_distances(per[rng.integers(0, per.shape[0], per.shape[0])], x, h) for _ in range(200)])
    e_el, e_ga = boot.std(axis=0)
    e_diff = float(np.std(boot[:, 1] - boot[:, 0]))
    win, dx, gn, ge, gg, norm = _shapes(per, x, h)
    gerr = per[:, win].std(axis=0, ddof=1) / np.sqrt(per.shape[0]) / norm
    n = r.samples
    # the other elastic reading of a finite layer: the bottom as a rigid base (bonded or smooth)
    layers = layer_shapes(x[win], h)
    rb, rb_key, rb_l1, _ = rigid_base_margin(per, x, h, layers)
    rb_boot = [rigid_base_margin(per[rng.integers(0, per.shape[0], per.shape[0])], x, h, layers)[0]
               for _ in range(200)]
    rb_err = float(np.std(rb_boot))
    nearest = f"{rb_key[0]} base" + (f", nu = {rb_key[1]:g}" if rb_key[0] == "bonded" else "")
    layer_width = {key: profile_width(x[win], g) / h for key, g in layers.items()}
    bonded_w = [w for key, w in layer_width.items() if key[0] == "bonded"]
    deep = []
    if not ctx.quick:
        # every depth on the window the box allows at the deepest (the fit's own runs)
        h_deep, n_deep, cap = DEEP_FULL
        deep = (widths_of(ctx, HEIGHTS_FULL, 100, window=DEEP_WINDOW)
                + widths_of(ctx, (h_deep,), n_deep, (f"effects.max_events={cap}",), window=DEEP_WINDOW))
    # samples (and unsettled ones) per depth: the deepest point of the full run has fewer
    def counts(rws):
        return ", ".join(f"{rw[3].samples} at h = {rw[0]:g}" + (f" ({u} unsettled)" if (u := rw[3].summary().get(
            "unsettled", 0)) else "") for rw in rws)
    per_h, per_fit = counts(rows + deep[-1:]), counts(rows)
    p = plt()
    fig, (a1, a2) = p.subplots(1, 2, figsize=(11, 4.6))
    a1.errorbar(hs, ws, es, fmt="ko", label="simulation (bootstrap errors)")
    if deep:
        dh = np.array([rw[0] for rw in deep], float)
        dw, de = np.array([rw[1] for rw in deep]), np.array([rw[2] for rw in deep])
        d_slope, d_err, d_icpt = power_law_fit(dh, dw, de)
        # the local slopes between neighbouring depths (independent runs: the relative
        # errors add in quadrature)
        local = [(dh[i], dh[i + 1], math.log(dw[i + 1] / dw[i]) / math.log(dh[i + 1] / dh[i]),
                  math.hypot(de[i] / dw[i], de[i + 1] / dw[i + 1]) / math.log(dh[i + 1] / dh[i]))
                 for i in range(dh.size - 1)]
        a1.errorbar(dh, dw, de, fmt="s", mfc="none", color="C2",
                    label=f"on |x| < {DEEP_WINDOW:g} h (the box at h = {dh[-1]:g})")
        a1.plot(dh, np.exp(d_icpt) * dh ** d_slope, "--", color="C2",
                label=f"fit over h = {dh[0]:g} to {dh[-1]:g}: slope {d_slope:.3f} +- {d_err:.3f}")
    a1.plot(hs, np.exp(icpt) * hs ** slope, "-", label=f"fit over h = {hs[0]:g} to {hs[-1]:g}: "
            f"slope {slope:.3f} +- {slope_err:.3f}")
    guide = np.array([hs[0] / 1.3, hs[-1] * 1.3])
    a1.plot(guide, ws[0] * guide / hs[0], "k:", lw=0.9, label="slope 1 (elastic, hyperbolic)")
    a1.plot(guide, ws[0] * np.sqrt(guide / hs[0]), "k--", lw=0.9, label="slope 1/2 (diffusive)")
    a1.axvspan(hs[0], hs[-1], color="0.92", zorder=0)
    a1.set_xscale("log")
    a1.set_yscale("log")
    plain_log_ticks(a1)
    a1.set_xlabel(f"depth h / {LENGTH_UNIT}")
    a1.set_ylabel(f"rms width on |x| < 3h (squares: |x| < {DEEP_WINDOW:g} h), / {LENGTH_UNIT}")
    a1.legend(fontsize=8, loc="upper left")
    a1.set_title("width against depth (shaded: fit range)", fontsize=10)
    a2.fill_between(x[win] / h, (gn - gerr) * h, (gn + gerr) * h, color="0.75", step="mid",
                    label="simulation +- 1 standard error")
    a2.plot(x[win] / h, gn * h, "k-", lw=0.8, drawstyle="steps-mid", label=f"simulation, h = {h:g} {LENGTH_UNIT}")
    a2.plot(x[win] / h, ge * h, "-", color="C0", label=f"elastic G_e (L1 {d_el:.3f} +- {e_el:.3f})")
    a2.plot(x[win] / h, gg * h, "--", color="C3", label=f"Gaussian, same width (L1 {d_ga:.3f} +- {e_ga:.3f})")
    a2.plot(x[win] / h, layers[rb_key] * h, ":", color="C2", label=f"nearest elastic layer on a rigid base ({nearest}; "
            f"L1 {rb_l1:.3f})")
    a2.set_xlabel("x / h")
    a2.set_ylabel("h G(x, h) (unit area on |x| < 3h)")
    a2.set_ylim(min(0.0, float(np.min(layers[rb_key] * h))), None)
    a2.axhline(0.0, color="k", lw=0.5)
    a2.legend(fontsize=8, loc="upper left", framealpha=0.9)
    a2.set_title(f"shape at h = {h:g} {LENGTH_UNIT}", fontsize=10)
    fig.suptitle("Figure 5: width of the response against depth, and its shape at the largest depth")
    stamp(fig, f"frozen medium with merging, independent-angles law, theta_M = 30deg, rho_d = 0.028 / a^2, "
          f"box 2w = 2400 {LENGTH_UNIT}, cutoff 1e-5; samples: {per_h}; lengths in units of the defect "
          f"radius a")
    fig.tight_layout()
    path = out / "fig5_width.png"
    save(fig, path)
    margin = d_ga - d_el
    more = []
    if deep:
        loc = ", ".join(f"{a:g}-{b:g}: {v:.3f} +- {e:.3f}" for a, b, v, e in local)
        more = [Check(
            f"Figure 5 width ~ h on |x| < {DEEP_WINDOW:g} h, h = {dh[0]:g} to {dh[-1]:g}",
            "the width of the response grows like h", "slope 1",
            d_slope, d_err, verdict(abs(d_slope - 1) < 3 * d_err + 0.05),
            "/slope - 1/ < 3 standard errors + 0.05 (the finite window), as for the fit on |x| < 3h",
            f"weighted log-log fit of the rms width on |x| < {DEEP_WINDOW:g} h (the widest window the box allows at "
            f"h = {dh[-1]:g}) over h = {', '.join(f'{v:g}' for v in dh)} (samples: {counts(deep)}; work cap {cap:,} "
            f"updates at h = {dh[-1]:g}); widths {', '.join(f'{w:.1f} +- {e:.1f}' for w, e in zip(dw, de))}; local "
            f"slopes {loc}", figures=[path],
            finding=f"on |x| < {DEEP_WINDOW:g} h the width grows as h^{d_slope:.3f} +- {d_err:.3f}"
            if abs(d_slope - 1) >= 3 * d_err + 0.05 else "")]
    return [
        Check("Figure 5 width ~ h", "the width of the response grows like h", "slope 1",
              float(slope), slope_err, verdict(abs(slope - 1) < 3 * slope_err + 0.05),
              "/slope - 1/ < 3 standard errors + 0.05 (the finite window)",
              f"weighted log-log fit of the rms width on |x| < 3h over h = {', '.join(f'{v:g}' for v in hs)} "
              f"(samples: {per_fit}), bootstrap errors", figures=[path],
              finding=f"over h = {hs[0]:g} to {hs[-1]:g} the width grows as h^{slope:.3f} +- {slope_err:.3f}: faster "
              f"than h by {(slope - 1) / slope_err:.0f} standard errors, beyond the 0.05 allowed for the finite window "
              "(the law the paper states holds to within 10 % in the exponent)"
              + (f"; on |x| < {DEEP_WINDOW:g} h the slope over h = {dh[0]:g} to {dh[-1]:g} is {d_slope:.3f} +- "
                 f"{d_err:.3f} (next check): the excess is in the tails between {DEEP_WINDOW:g} h and 3 h, which at "
                 f"h = {hs[-1]:g} reach the side walls" if deep else "")
              if abs(slope - 1) >= 3 * slope_err + 0.05
              else ""),
        Check("Figure 5 shape: elastic, not Gaussian", "the large-h shape is close to G_e, not Gaussian",
              "closer to G_e", margin, e_diff, decide(margin, e_diff),
              "L1(Gaussian) - L1(G_e) > 3 bootstrap standard errors: PASS; < -3: FAIL; otherwise UNDECIDED",
              f"at h = {h:g}: L1 to G_e {d_el:.3f} +- {e_el:.3f}, to the Gaussian of the same width "
              f"{d_ga:.3f} +- {e_ga:.3f}; the difference is bootstrapped over the {n} samples as a whole; all "
              "three normalized on |x| < 3h", figures=[path], derived="L1(Gaussian) - L1(G_e) > 0"),
        Check("Figure 5 base: a half-plane's depth, not a rigid base",
              "(not in the paper) the paper's elastic reference is the half-plane's stress at depth h; an elastic "
              "layer of thickness h on a rigid base is the other reading, and the only stress response that depends "
              "on nu", "closer to G_e", rb, rb_err, decide(rb, rb_err),
              "L1(nearest rigid-base layer) - L1(G_e) > 3 bootstrap standard errors: PASS; < -3: FAIL; otherwise "
              "UNDECIDED; the nearest over bonded bases with nu = -0.9 to 0.95 and the smooth base",
              f"at h = {h:g}: L1 to G_e {d_el:.3f}, to the nearest layer ({nearest}) {rb_l1:.3f}; rms width on "
              f"|x| < 3h / h: simulation {_window_width(per.mean(axis=0), x, h) / h:.3f}, G_e "
              f"{profile_width(x[win], ge) / h:.3f}, bonded layers {min(bonded_w):.3f} to {max(bonded_w):.3f}, "
              f"smooth {layer_width[('smooth', 0.0)]:.3f} (the smooth layer's profile and the bonded ones' up to "
              "nu = 0.3 go negative, tension, beyond 1.3 to 1.7 h); the layer is infinite, the box's side walls are "
              "at 1200", figures=[path],
              derived="elastic layer on a rigid base (theory.elastic_layer), all nu"),
    ] + more
