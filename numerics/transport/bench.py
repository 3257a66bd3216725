"""What accuracy costs in time: the deterministic solver against the Monte Carlo
(``chainsplit bench transport``).

Three quantities: the mid-layer stress ratio of a confined slab, the bottom integral of
a box (the shipped ``annealed`` box with --quick, Figure 4's 500 x 400 otherwise), and the
stress ratio of the mean-field equation with merging in a layer.  For each: the solver at
several resolutions (error against its finest one, or its extrapolation) and the Monte
Carlo at several sample counts (error: its standard error, with its distance from the
reference beside it), with the measured wall time of each, in one table and one log-log
plot.  Then the speed targets, and the box's solve on its symmetric half against the whole
box (medians of three, alternated), for the linear equation and for the mean-field one.  All from one run on one machine.
"""
from __future__ import annotations

import math
import statistics
import time
from pathlib import Path

from ..mc.run import run
from ..mc.scene import load
from .box import solve_box
from .solve import _angular, _check, critical, transport

__all__ = ["transport_bench", "write_report"]


def _timed(fn):
    t0 = time.perf_counter()
    v = fn()
    return v, time.perf_counter() - t0


def _study(name, scene, value_of, grids, reference, mc_value, samples):
    """Rows (quantity, method, setting, value, error, seconds)."""
    ref, tref = _timed(lambda: value_of(transport(scene, *reference)))
    rows = [(name, "solver", f"{reference[0]} angles, {reference[1]} cells/lambda (reference)", ref, 0.0, tref)]
    for n, c in grids:
        v, t = _timed(lambda: value_of(transport(scene, n, c)))
        rows.append((name, "solver", f"{n} angles, {c} cells/lambda", v, abs(v - ref) / abs(ref), t))
    for k in samples:
        (m, se), t = _timed(lambda: mc_value(run(scene, k, seed=1)))
        rows.append((name, "Monte Carlo", f"{k} samples (|MC - ref| / ref = {abs(m - ref) / abs(ref):.1e})", m,
                     se / abs(ref), t))
    return rows


def _slab_ratio(r):
    return r.stress_ratio_mid()


def _mc_ratio(r):
    # the middle fifth of a 10-slab field grid: slabs 4 and 5; error from the slabs' own
    # standard errors (ratio of means, first order)
    xx, zz = r.field("sigma_xx"), r.field("sigma_zz")
    a, b = xx.mean[4:6, 0].mean(), zz.mean[4:6, 0].mean()
    ea, eb = math.hypot(*xx.error[4:6, 0]) / 2, math.hypot(*zz.error[4:6, 0]) / 2
    return a / b, a / b * math.hypot(ea / a, eb / b)


def _mean_field_study(quick: bool) -> list:
    """The mean-field equation's stress ratio below h/2 in a layer (the ``confined-mean-field``
    scene, h = 50 with --quick, else 100): the deterministic solver on grids of N angles x
    bins a decade (error against its extrapolation to infinitely many angles from 31, 61
    and 121, ``numerics.richardson``), and the DSMC at several sample counts, each count run
    on 4 independent fields (error: the scatter of the 4, since one field's own error
    misses its sampling error; time: the 4 runs)."""
    from ..richardson import extrapolate
    from .merging import MergeGrid, solve_scene
    h = 50.0 if quick else 100.0
    pd = 4 if quick else 8
    scene = load("confined-mean-field", [f"geometry.height={h}", "tallies.field_cells=[1, 10]"])
    name = f"mean-field layer sigma_xx/sigma_zz below h/2 (h = {h:g})"
    sols = {nth: solve_scene(scene, MergeGrid(nth, pd)) for nth in (31, 61, 121)}
    ratio = {n: sols[n].stress_ratio_below(h / 2) for n in sols}
    ext = extrapolate([ratio[n] for n in (31, 61, 121)], (31, 61, 121))
    rows = [(name, "solver", f"31, 61, 121 angles x {pd}/decade extrapolated (reference; order {ext.order:.2f})",
             ext.value, ext.error / abs(ext.value), sum(s.seconds for s in sols.values()))]
    rows += [(name, "solver", f"{n} angles x {pd}/decade", ratio[n],
              abs(ratio[n] - ext.value) / abs(ext.value), sols[n].seconds) for n in (31, 61, 121)]
    for k in ((64, 256) if quick else (64, 256, 1024)):
        vals, t0 = [], time.perf_counter()
        for i in range(4):
            r = run(scene, k, seed=100 + i)
            xx, zz = r.field("sigma_xx").mean.ravel(), r.field("sigma_zz").mean.ravel()
            vals.append(xx[5:].sum() / zz[5:].sum())
        m = sum(vals) / 4
        se = math.sqrt(sum((v - m) ** 2 for v in vals) / 12)
        rows.append((name, "Monte Carlo", f"4 fields x {k} samples (|MC - ref| / ref = "
                     f"{abs(m - ext.value) / abs(ext.value):.1e})", m, se / abs(ext.value), time.perf_counter() - t0))
    return rows


def transport_bench(quick: bool = False) -> dict:
    slab = load("confined", ["geometry.height=50"])   # the Monte Carlo as shipped: full branching, roulette
    rows = _study("confined slab sigma_xx/sigma_zz (2-D, 60deg, h = 50)", slab, _slab_ratio,
                  [(64, 10), (128, 20), (256, 40)], (1024, 80), _mc_ratio,
                  (4096, 16384, 65536) if quick else (4096, 16384, 65536, 262144))
    box = load("annealed", [] if quick else ["geometry.width=500", "geometry.height=400"])

    def mc_bottom(r):
        e = r.bottom_integral()
        return e.mean, e.error
    rows += _study("bottom integral of the box " + ("200 x 100" if quick else "500 x 400"), box,
                   lambda r: r.wall_forces["bottom"][-1], [(64, 4), (128, 8)], (256, 16) if quick else (192, 12),
                   mc_bottom, (4096, 16384, 65536) if quick else (4096, 16384, 65536, 262144))
    rows += _mean_field_study(quick)
    targets = _half_box(box)
    targets |= _half_merging_box(quick)
    # 2-D slab at H = H_c / 2 converged to 1e-6: the default resolution against a fine one
    s = load("confined")
    Hc = critical(s, "geometry.height")["critical_value"]
    half = load("confined", [f"geometry.height={Hc / 2!r}"])
    fine = transport(half, 960, 40, extrapolate=True).stress_ratio_mid()
    r, t = _timed(lambda: transport(half))
    targets["2-D slab at H_c/2, default grid: seconds"] = t
    targets["2-D slab at H_c/2, default grid: relative error of the mid ratio"] = abs(r.stress_ratio_mid() - fine) / fine
    r, t = _timed(lambda: transport(half, 120, extrapolate=True))
    targets["2-D slab at H_c/2, 120 and 240 angles extrapolated: seconds"] = t
    targets["2-D slab at H_c/2, 120 and 240 angles extrapolated: relative error"] = abs(r.stress_ratio_mid() - fine) / fine
    # H_c of a 2-D slab: the default grid's value against a fine one
    hc_fine = critical(s, "geometry.height", angles=1024, cells=80)["critical_value"]
    rec, t = _timed(lambda: critical(s, "geometry.height"))
    targets["2-D slab H_c, default grid: seconds"] = t
    targets["2-D slab H_c, default grid: relative error"] = abs(rec["critical_value"] - hc_fine) / hc_fine
    return {"rows": rows, "targets": targets}


def _half_box(scene) -> dict:
    """The box's fixed-source solve (eigenvalue included) on the whole box and on its
    symmetric half, alternated three times in one run: medians and their ratio."""
    n, c = _check(scene, None, None)
    ang = _angular(scene, n)
    times = {False: [], True: []}
    for _ in range(3):
        for half in (False, True):
            times[half].append(_timed(lambda: solve_box(scene, ang, scene.mean_free_path / c, half=half))[1])
    whole, half = statistics.median(times[False]), statistics.median(times[True])
    g = scene.geometry
    name = f"box {g.width:g} x {g.height:g}, default grid"
    return {f"{name}, whole box: median seconds of 3": whole, f"{name}, symmetric half box: median seconds of 3": half,
            f"{name}: half / whole": half / whole}


def _half_merging_box(quick: bool) -> dict:
    """The mean-field equation's box solver under Figure 5's point load (h = 50, 2w = 600
    with --quick, else 2400; columns of 10 a) on the whole box and on its mirrored half,
    alternated three times in one run: medians, their ratio, and the two bottom integrals'
    difference (the whole box's kernel is symmetric only to its draws' sampling)."""
    from .merging_box import BOX_GRID, solve_scene_box
    w = 600.0 if quick else 2400.0
    sc = load("fig5", ["geometry.height=50", f"geometry.width={w:g}", "medium.kind=mean-field"])
    times, sols = {False: [], True: []}, {}
    for _ in range(3):
        for half in (False, True):
            sols[half] = solve_scene_box(sc, BOX_GRID, dx_over_lambda=10.0 / sc.mean_free_path, half=half)
            times[half].append(sols[half].seconds)
    whole, half = statistics.median(times[False]), statistics.median(times[True])
    name = f"mean-field box {w:g} x 50, columns of 10 a"
    return {f"{name}, whole box: median seconds of 3": whole, f"{name}, mirrored half: median seconds of 3": half,
            f"{name}: half / whole": half / whole,
            f"{name}: bottom integral, half - whole": sols[True].bottom_integral - sols[False].bottom_integral}


def write_report(res: dict, out: Path) -> list[Path]:
    """``bench_transport.md`` and ``bench_transport.png`` in ``out``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# Accuracy against time: exact transport and the Monte Carlo", "",
             "Solver error: relative to its own finest grid (the reference row). Monte Carlo error: its "
             "relative standard error, with its distance from the reference beside it. Wall times of one "
             "run on this machine (2 cores).", "",
             "| quantity | method | setting | value | relative error | seconds |", "|---|---|---|---|---|---|"]
    for q, m, setting, v, e, t in res["rows"]:
        lines.append(f"| {q} | {m} | {setting} | {v:.8g} | {e:.1e} | {t:.2f} |")
    lines += ["", "## Speed targets", "", "| what | value |", "|---|---|"]
    lines += [f"| {k} | {v:.3g} |" for k, v in res["targets"].items()]
    (out / "bench_transport.md").write_text("\n".join(lines) + "\n")
    quantities = list(dict.fromkeys(r[0] for r in res["rows"]))
    fig, axes = plt.subplots(1, len(quantities), figsize=(5.5 * len(quantities), 4.2))
    for ax, q in zip(axes, quantities):
        for m, style in (("solver", "o-"), ("Monte Carlo", "s--")):
            pts = [(t, e) for qq, mm, _, _, e, t in res["rows"] if qq == q and mm == m and e > 0]
            if pts:
                ax.loglog(*zip(*pts), style, label=m)
        ax.set_title(q, fontsize=9)
        ax.set_xlabel("wall time (s)")
        ax.set_ylabel("relative error")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(out / "bench_transport.png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    return [out / "bench_transport.md", out / "bench_transport.png"]
