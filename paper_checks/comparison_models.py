"""Comparison models side by side with the simulation: hyperbolic, diffusive, telegraph, elastic."""
from __future__ import annotations

import math

import numpy as np
from scipy import special

from .simulations import Context
from .common import LENGTH_UNIT, Check, decide, elastic, plain_log_ticks, plt, power_law_fit, profile_width, save, stamp
from .fig5_width import widths


def diffusion_constant(w0: float, h0: float) -> float:
    """Dd of the diffusive (q-model) response fitted to rms width w0 at depth h0."""
    return w0 ** 2 / (2 * h0)


def model_widths(hs: np.ndarray, w0: float, h0: float, c0: float) -> dict[str, np.ndarray]:
    """rms widths on ``|x|`` < 3h of each model, anchored at the smallest simulated h.

    hyperbolic: two peaks at +-c0 h (width c0 h); diffusive (q-model): sqrt(2 Dd h), Dd
    fitted at h0; telegraph (a persistent random walk of speed c0 in x as h grows, the
    Goldstein-Kac process): sigma^2 = 2 Dd (h - tau (1 - exp(-h/tau))) with tau = Dd / c0^2,
    crossing from c0 h to sqrt(2 Dd h); elastic: G_e on the same window.
    """
    x = np.linspace(-3, 3, 6001)
    el = profile_width(x, elastic(x, 1.0))
    Dd = diffusion_constant(w0, h0)
    tau = Dd / c0 ** 2
    return {"hyperbolic": c0 * hs, "diffusive": np.sqrt(2 * Dd * hs),
            "telegraph": np.sqrt(2 * Dd * (hs - tau * (1 - np.exp(-hs / tau)))),
            "elastic": el * hs}


def telegraph(x: np.ndarray, h: float, c0: float, Dd: float) -> np.ndarray:
    """Goldstein-Kac density at depth h (speed c0, diffusion constant Dd = c0^2 tau): the
    continuous part for ``|x|`` < c0 h; the two fronts at +-c0 h, of weight exp(-a h)/2 each
    (a = 1/(2 tau)), are put in the bins that hold them."""
    a = c0 ** 2 / (2 * Dd)
    xi = np.sqrt(np.clip(h * h - (x / c0) ** 2, 0, None))
    inside = np.abs(x) < c0 * h
    # exp(-a h) I_k(a xi) = i_ke(a xi) exp(a (xi - h)), without overflow
    with np.errstate(invalid="ignore", divide="ignore"):
        cont = a / (2 * c0) * np.exp(a * (xi - h)) * (special.i0e(a * xi)
                                                      + np.where(xi > 0, h * special.i1e(a * xi) / xi, a * h / 2))
    g = np.where(inside, cont, 0.0)
    dx = x[1] - x[0]
    for sgn in (-1, 1):
        g[np.argmin(np.abs(x - sgn * c0 * h))] += 0.5 * math.exp(-a * h) / dx
    return g


def profiles(rows, c0: float, Dd: float, path) -> None:
    """Normalized bottom profiles at each h, simulation against the four models."""
    p = plt()
    fig, axes = p.subplots(1, len(rows), figsize=(3.6 * len(rows), 3.6), squeeze=False, sharey=True)
    for ax, (h, _, _, r) in zip(axes[0], rows):
        prof = r.profile()
        x, g = prof["x"], prof["G"]
        win = np.abs(x) <= 3 * h
        xw, dx = x[win], x[1] - x[0]

        def norm(v):
            return v / (v.sum() * dx) * h

        sd = math.sqrt(2 * Dd * h)
        hyp = np.exp(-(np.abs(xw) - c0 * h) ** 2 / (2 * dx * dx))  # two peaks, one bin wide
        ax.plot(xw / h, norm(g[win]), "k.", ms=3, label="simulation")
        ax.plot(xw / h, norm(hyp), "-", lw=0.8, label="hyperbolic")
        ax.plot(xw / h, norm(np.exp(-xw ** 2 / (2 * sd * sd))), "-", label="diffusive")
        ax.plot(xw / h, norm(telegraph(xw, h, c0, Dd)), "-", label="telegraph")
        ax.plot(xw / h, norm(elastic(xw, h)), "--", label="elastic")
        ax.set_title(f"h = {h} {LENGTH_UNIT}")
        ax.set_xlabel("x / h")
        ax.set_ylim(0, 1.6)
    axes[0][0].set_ylabel("h G (unit area on |x| < 3h)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=5, fontsize=8)
    fig.suptitle("Bottom response against the comparison models (diffusion constant fitted at the smallest h)")
    stamp(fig, f"frozen medium with merging, independent-angles, theta_M = 30deg, box 2w = 2400 {LENGTH_UNIT}, "
          f"{rows[0][3].samples} samples per depth; lengths in units of the defect radius a", y=-0.08)
    fig.tight_layout()
    save(fig, path)


def run(ctx: Context) -> list[Check]:
    out = ctx.out
    rows = widths(ctx)
    hs = np.array([r[0] for r in rows], float)
    ws = np.array([r[1] for r in rows])
    es = np.array([r[2] for r in rows])
    c0 = math.tan(math.radians(30))
    mods = model_widths(hs, ws[0], hs[0], c0)
    p = plt()
    fig, ax = p.subplots(figsize=(6.5, 4.5))
    ax.errorbar(hs, ws, es, fmt="ko", label="simulation (frozen, merging)")
    slopes = {}
    for name, w in mods.items():
        sl = np.polyfit(np.log(hs), np.log(w), 1)[0]
        slopes[name] = sl
        ax.plot(hs, w, "-", label=f"{name} (slope {sl:.2f})")
    ax.set_xscale("log")
    ax.set_yscale("log")
    plain_log_ticks(ax)
    ax.set_xlabel(f"depth h / {LENGTH_UNIT}")
    ax.set_ylabel(f"rms width on |x| < 3h, / {LENGTH_UNIT}")
    ax.legend(fontsize=8)
    ax.set_title("Width against h: simulation and comparison models")
    stamp(fig, f"independent-angles, theta_M = 30deg, box 2w = 2400 {LENGTH_UNIT}, {rows[0][3].samples} samples "
          "per depth; the models are anchored at the smallest h")
    fig.tight_layout()
    path = out / "comparison_models.png"
    save(fig, path)
    path2 = out / "comparison_profiles.png"
    profiles(rows, c0, diffusion_constant(ws[0], hs[0]), path2)
    # the same weighted fit as Figure 5's check, so both rows report one slope
    sim_slope, slope_err, _ = power_law_fit(hs, ws, es)
    chi = {k: float(np.sum(((ws - v) / es) ** 2) / len(hs)) for k, v in mods.items()}
    best = min(chi, key=chi.get)
    return [Check("width scaling rules out diffusion", "width ~ h rules out the telegraph/diffusive "
                  "(sqrt h) description", "slope 1, not 1/2", float(sim_slope), slope_err,
                  decide(sim_slope - 0.75, slope_err), "closer to 1 than to 1/2: slope - 3/4 > 3 standard errors "
                  "(< -3: FAIL; in between: UNDECIDED)",
                  "the weighted fit of Figure 5's check (same slope and error); chi^2 per point: " + ", ".join(f"{k} {v:.1f}" for k, v in chi.items()) + f"; best {best}",
                  figures=[path, path2], extra={"model_slopes": slopes})]
