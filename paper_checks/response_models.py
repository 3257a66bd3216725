"""The response at h >> lambda against G_e: annealed, frozen with merging, frozen without.

The Boltzmann theory describes the annealed process (no positions, no merging); the
paper simulates the frozen one with merging and compares it with the elastic response.
Here the three are run on the same box (2w = 500, theta_M = 30 deg, rho_d = 0.028,
lambda = 1/(2 a rho_d) = 17.9) at depths of several lambda, each bottom profile is
normalized on ``|x|`` <= 2h and compared with G_e (normalized on the same window) and with a
Gaussian of the same rms width, by the L1 distance.  The effect of merging is measured on
two scalars with bootstrap errors, the rms width / h and the central dip G(0) / G(peak)
(peak bins at ``|x|`` = h tan 30 deg), frozen with merging minus frozen without.
"""
from __future__ import annotations

import numpy as np

from chainsplit.numerics.transport import transport

from .common import Check, elastic, plt, profile_width, save, stamp, verdict
from .simulations import Context

MODELS = {"annealed": ("annealed", ("geometry.width=500", "splitting.law=independent-angles",
                                    "tallies.bottom_bins=100")),
          "frozen, merging": ("fig4", ()),
          "frozen, no merging": ("fig4", ("effects.merging=false",))}
# Without merging the chains multiply and the cutoff takes over with depth: f_c = 1e-5 drops
# 6-7 % of the force at h = 200, 1e-6 drops 0.9 % (about 1.4 s a sample on 2 workers, so
# 100 samples); at h = 400 no reachable cutoff suffices (1e-5 drops 77 %), and the check
# says so.
NO_MERGING_CUTOFF = {200: ("effects.cutoff=1e-6",)}


def _shape(per: np.ndarray, x: np.ndarray, h: float) -> np.ndarray:
    """Mean profile over the rows of ``per`` normalized to unit area on ``|x|`` <= 2h."""
    win = np.abs(x) <= 2 * h
    g = per.mean(axis=0)[win]
    return g / (g.sum() * (x[1] - x[0]))


def _scalars(g: np.ndarray, xw: np.ndarray, h: float) -> np.ndarray:
    """(rms width / h, G(0) / G(+-h tan 30deg)) of a normalized profile."""
    c = np.abs(xw) <= max(0.08 * h, 5.0)
    pk = np.abs(np.abs(xw) - h * np.tan(np.radians(30))) <= max(0.08 * h, 5.0)
    return np.array([profile_width(xw, g) / h, g[c].mean() / g[pk].mean()])


def _l1(a: np.ndarray, b: np.ndarray, dx: float) -> float:
    return float(np.sum(np.abs(a - b)) * dx)


def run(ctx: Context) -> list[Check]:
    quick, out = ctx.quick, ctx.out
    # lambda = 17.9, but at theta_M = 30 deg a direction is forgotten only after many
    # collisions: h = 100 is still two-peaked; the full run goes to Figure 4's h = 400
    # (its 1000 samples with merging are the Figure 4 run itself, shared through the cache)
    hs = (100,) if quick else (200, 400)
    n_frozen = {"frozen, merging": 40 if quick else 1000, "frozen, no merging": 40 if quick else 200}
    n_annealed = 8192 if quick else 65536
    rng = np.random.default_rng(11)
    p = plt()
    fig, axes = p.subplots(1, len(hs), figsize=(6 * len(hs), 4.3), squeeze=False)
    rows, checks, exact_rows = [], [], []
    for ax, h in zip(axes[0], hs):
        shapes, boots, runs = {}, {}, {}
        for name, (scene, ov) in MODELS.items():
            n = n_annealed if scene == "annealed" else n_frozen[name]
            if name == "frozen, no merging" and h in NO_MERGING_CUTOFF:
                ov, n = ov + NO_MERGING_CUTOFF[h], min(n, 100)
            r = ctx.runs.shipped(scene, n, ov + (f"geometry.height={h}",))
            x = r.profile()["x"]
            per = r.bottom_samples()
            shapes[name] = _shape(per, x, h)
            # bootstrap over samples for the error of every distance below
            boots[name] = [_shape(per[rng.integers(0, per.shape[0], per.shape[0])], x, h) for _ in range(100)]
            runs[name] = r
        win = np.abs(x) <= 2 * h
        xw, dx = x[win], x[1] - x[0]
        ge = elastic(xw, h)
        ge = ge / (ge.sum() * dx)
        # the exact solution of the annealed medium's equation in the same box
        ann = runs["annealed"]
        exact = transport(ann.scene)
        prof = ann.profile()
        ex_g = exact.bottom_binned(prof["edges"])
        zmax = float(np.max(np.abs((prof["G"] - ex_g) / np.where(prof["G_error"] > 0, prof["G_error"], np.inf))))
        exg = ex_g[win] / (ex_g[win].sum() * dx)
        es = profile_width(xw, exg)
        egauss = np.exp(-xw ** 2 / (2 * es * es))
        egauss /= egauss.sum() * dx
        exact_rows.append((h, _l1(exg, ge, dx), _l1(exg, egauss, dx), es / h, exact))
        checks.append(Check(
            f"annealed response = exact transport (h={h})", "the annealed medium is the stochastic process of the "
            "linear Boltzmann equation: its bottom profile is the equation's exact solution",
            "", zmax, "", verdict(zmax < 4),
            f"largest |MC - exact| / se over the {prof['G'].size} bins < 4 (a false alarm below 1 %)",
            f"{ann.samples} annealed samples, bottom integral {ann.bottom_integral().mean:.5f} +- "
            f"{ann.bottom_integral().error:.5f}; exact transport {exact.angles} angles, {exact.cells} cells, "
            f"k = {exact.k:.4f}, {exact.wall_seconds:.0f} s",
            derived=f"exact transport (bottom integral {exact.wall_forces['bottom'][-1]:.5f})"))
        for name, g in shapes.items():
            s = profile_width(xw, g)
            gauss = np.exp(-xw ** 2 / (2 * s * s))
            gauss /= gauss.sum() * dx
            d_e, d_g = _l1(g, ge, dx), _l1(g, gauss, dx)
            e_e = float(np.std([_l1(b, ge, dx) for b in boots[name]]))
            trust = runs[name].summary()["bottom_integral_stats"]["trustworthy"]
            rows.append((h, name, runs[name].samples, d_e, e_e, d_g, s / h, trust))
            line, = ax.plot(xw / h, g * h, lw=1, label=f"{name}: L1 to G_e {d_e:.3f} +- {e_e:.3f}")
            band = np.std(boots[name], axis=0) * h   # bootstrap over samples, bin by bin
            ax.fill_between(xw / h, g * h - band, g * h + band, color=line.get_color(), alpha=0.25, lw=0)
        ax.plot(xw / h, ge * h, "k--", label="elastic G_e")
        ax.set_xlabel("x / h")
        ax.set_ylabel("h G(x, h), unit area on |x| <= 2h (bands: +- 1 bootstrap se)")
        ax.set_title(f"h = {h} a ({h / runs['annealed'].scene.mean_free_path:.1f} lambda), 2w = 500 a; "
                     + ", ".join(f"{k}: {v.samples}" for k, v in runs.items()) + " samples", fontsize=8)
        ax.legend(fontsize=7)
        xs = {k: (_scalars(shapes[k], xw, h), np.std([_scalars(b, xw, h) for b in boots[k]], axis=0))
              for k in ("frozen, merging", "frozen, no merging")}
        diff = xs["frozen, merging"][0] - xs["frozen, no merging"][0]
        err = np.hypot(xs["frozen, merging"][1], xs["frozen, no merging"][1])
        # the sum of the dropped |f| (the signed vertical component would cancel between
        # chains pointing up and down)
        lost = {k: runs[k].dropped_magnitude() for k in xs}
        worst = max(lost, key=lambda k: float(lost[k].mean))
        same = bool(np.all(np.abs(diff) < 3 * err))
        # a run that loses more than 5 % to the cutoff is not the model any more: the two
        # cannot be compared, so the rule cannot decide (a difference would be the cutoff's)
        status = "UNDECIDED" if float(lost[worst].mean) >= 0.05 else ("PASS" if same else "FAIL")
        finding = ("" if status != "FAIL" else
                   f"merging changes the response at h = {h}: rms width / h by {diff[0]:+.3f} +- {err[0]:.3f} and the "
                   f"dip by {diff[1]:+.3f} +- {err[1]:.3f}, with less than 5 % of the force dropped in both runs")
        checks.append(Check(
            f"merging negligible (h={h})", "the Boltzmann equation neglects merging (the Y process)",
            "merging is left out of the equation (implicitly: no effect)", f"width/h {diff[0]:+.3f}, dip {diff[1]:+.3f}",
            f"{err[0]:.3f}, {err[1]:.3f}", status,
            "merging minus no merging, rms width / h and dip G(0)/G(peak): PASS if each is within 3 bootstrap "
            "se, FAIL otherwise; UNDECIDED when either run drops 5 % of the force or more to the cutoff "
            "(without merging the number of chains grows exponentially with depth and the cutoff takes over: "
            f"here {worst} drops {float(lost[worst].mean):.1%} as a sum of |f|, which can exceed 100 % since the "
            "children of a split carry more than their parent in sum)",
            f"{runs['frozen, merging'].samples} samples with merging, {runs['frozen, no merging'].samples} without; "
            + "; ".join(f"{k}: width/h {v[0][0]:.3f}+-{v[1][0]:.3f}, dip {v[0][1]:.3f}+-{v[1][1]:.3f}, "
                        f"force dropped by the cutoff (sum of |f|) {float(lost[k].mean):.2%} +- {float(lost[k].error):.2%}" for k, v in xs.items()), extra={"difference": diff.tolist(), "error": err.tolist()}, finding=finding))
    fig.suptitle("Response at depth: annealed (Boltzmann) and frozen with / without merging, against G_e",
                 fontsize=10)
    stamp(fig, "independent-angles, theta_M = 30deg, rho_d = 0.028 / a^2 (lambda = 17.9 a), unit load at the top "
          "centre; lengths in units of the defect radius a")
    fig.tight_layout()
    path = out / "response_models.png"
    save(fig, path)
    h = hs[-1]
    _, d_e, d_g, w_ex, exact = exact_rows[-1]
    detail = "; ".join(f"h={hh} {nm} ({k} samples): L1 to G_e {de:.3f}+-{ee:.3f}, to Gaussian {dg:.3f}, "
                       f"rms width/h {w:.3f}{'' if ok else ' (NOT trustworthy)'}"
                       for hh, nm, k, de, ee, dg, w, ok in rows)
    checks.insert(0, Check(
        f"Boltzmann response at h={h} vs G_e", "the Boltzmann theory gives an elastic-like response "
        "at h >> lambda (read on the exact solution of its equation)", "closer to G_e than to a Gaussian",
        f"L1 to G_e {d_e:.3f}, to Gaussian {d_g:.3f}", "", verdict(d_e < d_g),
        "the exact solution's profile (normalized on |x| <= 2h) closer to G_e than to the Gaussian of the "
        "same width; exact, so no error bar", f"exact transport (k = {exact.k:.4f}), rms width/h {w_ex:.3f}; "
        "Monte Carlo: " + detail, figures=[path], extra={"rows": rows},
        derived="exact transport solution of the Boltzmann equation",
        finding=f"the exact solution of the paper's Boltzmann equation at h = {h} is closer to a Gaussian "
        f"(L1 {d_g:.3f}) than to G_e (L1 {d_e:.3f}): in a box a few lambda wide its response is not yet "
        "elastic-like" if d_g < d_e else ""))
    for c in checks:
        c.figures = [path]
    return checks
