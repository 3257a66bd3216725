"""What accuracy costs in time: nu by several methods against a 60-digit reference.

``accuracy_table()`` measures, for several theta_M including the hard cases, the
relative error of nu and the median time per evaluation of each method; ``write_report``
writes a Markdown table and a log-log error-versus-time plot.  All ratios in one report
come from one run (the machines are shared and noisy).
"""
from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

import mpmath as mp
import numpy as np
import scipy.integrate as si

from .fastpath import nu_curve
from .gauss import np_nodes
from .laws import get_law
from .poisson import nu, nu_function

THETAS = {"1e-6": 1e-6, "30deg": math.radians(30), "1.2": 1.2,
          "pi/2-1e-6": math.pi / 2 - 1e-6, "pi/2-1e-15": math.pi / 2 - 1e-15}


@dataclass
class Row:
    law: str
    method: str
    theta: str
    error: float      # relative error of nu against the 60-digit reference
    seconds: float    # median time per evaluation (one theta_M)


def _median_time(fn, repeats: int) -> float:
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def _rel(x, ref) -> float:
    """Relative error; a NaN or infinite result counts as error 1 (no digit right)."""
    x = float(x)
    return min(abs(x - float(ref)) / float(ref), 1.0) if math.isfinite(x) else 1.0


def _nu_float(dim, a, b) -> float:
    return float(nu_function("numpy")(dim, a, b))


def _closed_uniform_angle(th: np.ndarray) -> np.ndarray:
    """Uniform-angle law, D = 2, closed form in double precision (cancels at small theta)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.arctanh(np.sin(th)) / th - 1.0
        b = 1.0 - np.sin(th) / th
        return nu_function("numpy")(2, a, b)


def _naive_integrands(law):
    """alpha, beta integrands in the plain angles (no change of variable)."""
    if law.name == "independent-angles":
        f = law.integrands(2).all_s.np
        return lambda t1, t2: f(t1, t2, 1.0)  # theta_M = 1 scaling: plain angles
    I = law.integrands(2)
    return I.alpha.np, I.beta.np


def accuracy_table(quick: bool = False) -> list[Row]:
    """Measure every method on every theta_M of ``THETAS`` (D = 2)."""
    rows: list[Row] = []
    rep_fast, rep_slow = (5, 1) if quick else (21, 3)
    sym = get_law("symmetric-uniform-angle")
    ind = get_law("independent-angles")
    for law in (sym, ind):
        thetas = THETAS
        refs = {k: nu(law, v, 2, 60).nu for k, v in thetas.items()}
        grid400 = np.linspace(1e-3, math.pi / 2 - 1e-3, 400)
        fast_nodes = (8, 16, 24, 32) if law is sym else (8, 16, 24)
        for n in fast_nodes:
            t = _median_time(lambda: nu_curve(law, grid400, 2, n), rep_fast) / 400
            for k, v in thetas.items():
                rows.append(Row(law.name, f"numpy fast path, {n} nodes", k,
                                _rel(nu_curve(law, [v], 2, n)[0], refs[k]), t))
        if law is sym:
            t = _median_time(lambda: _closed_uniform_angle(grid400), rep_fast) / 400
            for k, v in thetas.items():
                rows.append(Row(law.name, "closed form, numpy double", k,
                                _rel(_closed_uniform_angle(np.array([v]))[0], refs[k]), t))
            ga, gb = _naive_integrands(law)
            x64, w64 = np_nodes(64)
            for k, v in thetas.items():
                def scipy_quad():
                    a = si.quad(lambda x: ga(x), 0, v, epsabs=0, epsrel=1e-13, limit=200)[0] / v
                    b = si.quad(lambda x: gb(x), 0, v, epsabs=0, epsrel=1e-13, limit=200)[0] / v
                    return _nu_float(2, a, b)

                def gl64():
                    x = v * x64
                    return _nu_float(2, np.sum(w64 * ga(x)), np.sum(w64 * gb(x)))

                def mp_plain():
                    with mp.workdps(15):
                        a = mp.quad(lambda x: 2 * mp.sin(x / 2) ** 2 / mp.cos(x), [0, v]) / v
                        b = mp.quad(lambda x: 2 * mp.sin(x / 2) ** 2, [0, v]) / v
                        return _nu_float(2, float(a), float(b))
                for name, fn in (("scipy.integrate.quad", scipy_quad), ("Gauss-Legendre 64, plain theta", gl64),
                                 ("mpmath quad, plain theta, 15 digits", mp_plain)):
                    t = _median_time(fn, rep_slow * 3)
                    rows.append(Row(law.name, name, k, _rel(fn(), refs[k]), t))
        else:
            f = _naive_integrands(law)
            for k, v in thetas.items():
                def scipy_dblquad():
                    a = si.dblquad(lambda y, x: f(x, y)[1], 0, v, 0, v, epsabs=0, epsrel=1e-12)[0] / v ** 2
                    b = si.dblquad(lambda y, x: f(x, y)[2], 0, v, 0, v, epsabs=0, epsrel=1e-12)[0] / v ** 2
                    return _nu_float(2, a, b)
                t = _median_time(scipy_dblquad, rep_slow)
                rows.append(Row(law.name, "scipy.integrate.dblquad, plain angles", k,
                                _rel(scipy_dblquad(), refs[k]), t))
        digit_list = (15, 30, 50, 100) if law is sym else ((15, 30) if quick else (15, 30, 50))
        for digits in digit_list:
            for k, v in thetas.items():
                val = nu(law, v, 2, digits).nu
                t = _median_time(lambda: nu(law, v, 2, digits), rep_slow)
                with mp.workdps(70):
                    err = float(abs(val - refs[k]) / refs[k])
                rows.append(Row(law.name, f"chainsplit mpmath, {digits} digits", k, max(err, 1e-300), t))
    return rows


def write_report(rows: list[Row], out: Path) -> list[Path]:
    """``bench_accuracy.md`` and ``bench_accuracy.png`` in ``out``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    thetas = list(dict.fromkeys(r.theta for r in rows))
    lines = ["# Accuracy against time: nu(theta_M), D = 2", "",
             "Relative error of nu against chainsplit's mpmath path at 60 digits (itself checked "
             "against closed forms in the tests); time is the median per evaluation of one "
             "theta_M (vectorized methods: a 400-point curve divided by 400). One run, one machine.", ""]
    for law in dict.fromkeys(r.law for r in rows):
        lines += [f"## {law}", "", "| method | " + " | ".join(f"err @ {t}" for t in thetas) + " | time/point |",
                  "|---|" + "---|" * (len(thetas) + 1)]
        for method in dict.fromkeys(r.method for r in rows if r.law == law):
            rs = {r.theta: r for r in rows if r.law == law and r.method == method}
            tmed = statistics.median(r.seconds for r in rs.values())
            lines.append(f"| {method} | " + " | ".join(f"{rs[t].error:.1e}" for t in thetas)
                         + f" | {_fmt_time(tmed)} |")
        lines.append("")
    (out / "bench_accuracy.md").write_text("\n".join(lines))
    fig, axes = plt.subplots(1, 2, figsize=(12, 5), sharey=True)
    for ax, law in zip(axes, dict.fromkeys(r.law for r in rows)):
        for method in dict.fromkeys(r.method for r in rows if r.law == law):
            rs = [r for r in rows if r.law == law and r.method == method]
            ax.loglog([r.seconds for r in rs], [max(r.error, 1e-120) for r in rs], "o-", ms=4, label=method)
        ax.set_title(law)
        ax.set_xlabel("time per evaluation (s)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("relative error of nu (floored at 1e-120)")
    fig.tight_layout()
    fig.savefig(out / "bench_accuracy.png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    return [out / "bench_accuracy.md", out / "bench_accuracy.png"]


def _fmt_time(s: float) -> str:
    return f"{s * 1e6:.2f} µs" if s < 1e-3 else (f"{s * 1e3:.2f} ms" if s < 1 else f"{s:.2f} s")


def targets() -> dict[str, float]:
    """The issue's speed targets, measured (seconds)."""
    th = np.linspace(0, math.pi / 2, 400)
    nu_curve("symmetric-uniform-angle", th, 2)
    out = {}
    out["fig6 curve, 2 dims x 400 points, fast path"] = _median_time(
        lambda: [nu_curve("symmetric-uniform-angle", th, d) for d in (2, 3)], 11)
    out["fig6 curve, 2 dims x 400 points, mpmath 15 digits"] = _median_time(
        lambda: [nu("symmetric-uniform-angle", float(x), d, 15) for d in (2, 3) for x in th], 1)
    nu("symmetric-uniform-angle", 0.5, 2, 50)
    out["one nu at 50 digits, symmetric, 30deg"] = _median_time(
        lambda: nu("symmetric-uniform-angle", "30deg", 2, 50), 11)
    out["one nu at 50 digits, symmetric, pi/2-1e-15"] = _median_time(
        lambda: nu("symmetric-uniform-angle", "pi/2-1e-15", 2, 50), 11)
    out["fast path, 400 points, symmetric"] = _median_time(lambda: nu_curve("symmetric-uniform-angle", th, 2), 21)
    for k in ("30deg", "pi/2-1e-6", "pi/2-1e-15"):
        out[f"independent-angles, 15 digits, {k}"] = _median_time(lambda: nu("independent-angles", k, 2, 15), 3)
    return out
