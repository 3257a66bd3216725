"""Comparison models side by side with the simulation: hyperbolic, diffusive, telegraph, elastic."""
from __future__ import annotations

import math

import numpy as np

from .common import Check, elastic, plt, profile_width, verdict
from .fig5_width import widths


def model_widths(hs: np.ndarray, w0: float, h0: float, c0: float) -> dict[str, np.ndarray]:
    """rms widths on |x| < 3h of each model, anchored at the smallest simulated h.

    hyperbolic: two peaks at +-c0 h (width c0 h); diffusive (q-model): sqrt(2 Dd h), Dd
    fitted at h0; telegraph: sigma^2 = 2 Dd (h - tau (1 - exp(-h/tau))) with ballistic
    speed c0 (tau = 2 Dd / c0^2), crossing from c0 h to sqrt(2 Dd h); elastic: G_e on the
    same window.
    """
    x = np.linspace(-3, 3, 6001)
    el = profile_width(x, elastic(x, 1.0))
    Dd = w0 ** 2 / (2 * h0)
    tau = 2 * Dd / c0 ** 2
    return {"hyperbolic": c0 * hs, "diffusive": np.sqrt(2 * Dd * hs),
            "telegraph": np.sqrt(2 * Dd * (hs - tau * (1 - np.exp(-hs / tau)))),
            "elastic": el * hs}


def run(quick: bool, out) -> list[Check]:
    rows = widths(quick)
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
    ax.set_xlabel("h")
    ax.set_ylabel("rms width")
    ax.legend(fontsize=8)
    ax.set_title("Width against h: simulation and comparison models")
    fig.tight_layout()
    path = out / "comparison_models.png"
    fig.savefig(path, dpi=150)
    p.close(fig)
    sim_slope = np.polyfit(np.log(hs), np.log(ws), 1)[0]
    chi = {k: float(np.sum(((ws - v) / es) ** 2) / len(hs)) for k, v in mods.items()}
    best = min(chi, key=chi.get)
    return [Check("width scaling rules out diffusion", "width ~ h rules out the telegraph/diffusive "
                  "(sqrt h) description", "slope 1, not 1/2", float(sim_slope), "",
                  verdict(abs(sim_slope - 1) < abs(sim_slope - 0.5)), "closer to 1 than to 1/2",
                  "chi^2 per point: " + ", ".join(f"{k} {v:.1f}" for k, v in chi.items()) + f"; best {best}",
                  figures=[path], extra={"model_slopes": slopes})]
