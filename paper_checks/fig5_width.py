"""Figure 5: width against h (2w = 2400) and the shape at large h against G_e and a Gaussian."""
from __future__ import annotations

import numpy as np

from .common import Check, elastic, plt, power_law_fit, profile_width, verdict
from .simulations import Context

HEIGHTS_QUICK = (50, 100, 200)
#: h = 800 is left out: at f_c = 1e-5 its samples do not settle (12 of 12 at a cap of 3e6
#: updates, one still unsettled at 1e7), and at 1e-4 they cost ~14 s each
HEIGHTS_FULL = (50, 100, 200, 400)


def widths(ctx: Context):
    """(h, rms width, bootstrap error, RunResult) for each h."""
    hs, n = (HEIGHTS_QUICK, 8) if ctx.quick else (HEIGHTS_FULL, 100)
    rng = np.random.default_rng(5)
    rows = []
    for h in hs:
        r = ctx.runs.shipped("fig5", n, (f"geometry.height={h}",))
        x = r.profile()["x"]
        per = r.bottom_samples()
        win = np.abs(x) <= 3 * h  # window: the far tails hold few, noisy chains
        wfun = lambda rows_: profile_width(x[win], rows_.mean(axis=0)[win])  # noqa: E731
        boot = [wfun(per[rng.integers(0, per.shape[0], per.shape[0])]) for _ in range(200)]
        rows.append((h, wfun(per), float(np.std(boot)), r))
    return rows


def _window_width(g, x, h):
    win = np.abs(x) <= 3 * h
    return profile_width(x[win], g[win])


def run(ctx: Context) -> list[Check]:
    out = ctx.out
    rows = widths(ctx)
    hs = np.array([r[0] for r in rows], float)
    ws = np.array([r[1] for r in rows])
    es = np.array([r[2] for r in rows])
    slope, slope_err, icpt = power_law_fit(hs, ws, es)
    # shape at the largest h
    h, _, _, r = rows[-1]
    prof = r.profile()
    x, g = prof["x"], prof["G"]
    win = np.abs(x) <= 3 * h
    dx = x[1] - x[0]
    gn = g[win] / (g[win].sum() * dx)
    ge = elastic(x[win], h)
    ge /= ge.sum() * dx
    s = _window_width(g, x, h)
    gg = np.exp(-x[win] ** 2 / (2 * s * s))
    gg /= gg.sum() * dx
    d_el = float(np.sum(np.abs(gn - ge)) * dx)
    d_ga = float(np.sum(np.abs(gn - gg)) * dx)
    p = plt()
    fig, (a1, a2) = p.subplots(1, 2, figsize=(11, 4.3))
    a1.errorbar(hs, ws, es, fmt="o")
    a1.plot(hs, np.exp(icpt) * hs ** slope, "-", label=f"fit: width ~ h^{slope:.2f}")
    a1.set_xscale("log")
    a1.set_yscale("log")
    a1.set_xlabel("h")
    a1.set_ylabel("rms width (|x| < 3h)")
    a1.legend()
    a2.plot(x[win] / h, gn * h, "k.", ms=3, label=f"simulation h = {h:g}")
    a2.plot(x[win] / h, ge * h, "-", label=f"elastic G_e (L1 distance {d_el:.3f})")
    a2.plot(x[win] / h, gg * h, "--", label=f"Gaussian, same width (L1 {d_ga:.3f})")
    a2.set_xlabel("x / h")
    a2.legend(fontsize=8)
    fig.suptitle("Figure 5: width against h, and the shape at the largest h (2w = 2400)")
    fig.tight_layout()
    path = out / "fig5_width.png"
    fig.savefig(path, dpi=150)
    p.close(fig)
    return [
        Check("Figure 5 width ~ h", "the width of the response grows like h", "slope 1",
              float(slope), slope_err, verdict(abs(slope - 1) < 3 * slope_err + 0.05),
              "3 standard errors (+0.05 for the finite window)", "weighted log-log fit, bootstrap errors",
              figures=[path]),
        Check("Figure 5 shape: elastic, not Gaussian", "the large-h shape is close to G_e, not Gaussian",
              "closer to G_e", f"L1 to G_e {d_el:.3f}, to Gaussian {d_ga:.3f}", "",
              verdict(d_el < d_ga), "L1(G_e) < L1(Gaussian)", "both normalized on |x| < 3h"),
    ]
