"""Monte Carlo throughput and the cost of each effect (``chainsplit bench mc``)."""
from __future__ import annotations

import resource
import statistics
import time

import numpy as np

from . import budget
from .footprint import peak_memory
from .run import run
from .scene import from_dict, load

#: the workloads whose memory is measured: (label, scene, overrides, samples full / quick, workers)
MEMORY_WORKLOADS = (
    ("fig4 (h = 400, 2w = 500)", "fig4", [], (1000, 64), 2),
    ("fig5 (h = 400, 2w = 2400)", "fig5", [], (32, 8), 2),
    ("annealed, branch-sampled (h = 200, 2w = 500)", "annealed",
     ["geometry.height=200", "geometry.width=500", "effects.branching=sample"], (1 << 21, 1 << 18), 2),
    ("mean field, confined layer (h = 400)", "confined-mean-field", [], (256, 128), 2),
    ("frozen 3-D (h = 200, 2w = 100)", "frozen3d", [], (8, 2), 2),
)


def _timed(scene, samples, seed=1, **kw):
    ts, r = [], None
    for k in range(kw.pop("repeats", 3)):
        t0 = time.perf_counter()
        r = run(scene, samples, seed=seed + k, **kw)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), r


def _rate(scene, samples, repeats):
    """Collisions per second of whole runs (default chunks, tallies, reduction):
    median, lowest and highest over ``repeats`` runs of different seeds."""
    rates = []
    for k in range(repeats):
        t0 = time.perf_counter()
        r = run(scene, samples, seed=1 + k)
        rates.append(float(r.per_sample("events").sum()) / (time.perf_counter() - t0))
    return statistics.median(rates), min(rates), max(rates)


def _annealed(width: float = 400.0, height: float = 200.0, **eff):
    return from_dict({"geometry": {"width": float(width), "height": float(height)},
                      "medium": {"kind": "annealed"},
                      "effects": {"merging": False, "small_forces": "none", "cutoff": 0.0} | eff}, "bench-annealed")


def _exponent(per: dict) -> float:
    """Slope of log(cost) against log(size): the fitted scaling exponent."""
    return float(np.polyfit(np.log(list(per)), np.log(list(per.values())), 1)[0])


def _cost_by_size(label: str, scene: str, heights, widths, h_for_widths: float, samples) -> dict:
    """Seconds per sample of a shipped scene against h (at its own width) and against 2w
    (at ``h_for_widths``), with the fitted exponents; ``samples(size)`` samples each."""
    out = {}
    for var, key, values in (("h", "geometry.height", heights), ("2w", "geometry.width", widths)):
        fixed = [f"geometry.height={h_for_widths}"] if var == "2w" else []
        per = {}
        for v in values:
            k = samples(v)
            t, _ = _timed(load(scene, fixed + [f"{key}={v}", "tallies.fields=false"]), k, repeats=1)
            per[v] = t / k
        out[f"{label}_seconds_per_sample_by_{var}"] = per
        out[f"{label}_cost_exponent_in_{var}"] = _exponent(per)
    return out


def scaling(quick: bool = False) -> dict:
    """Cost per sample against h and 2w for both engines (each over a factor 8), and the
    parallel efficiency from 1 to 2 workers (t_1 / (2 t_2), 1 is perfect)."""
    out: dict = {}
    n_ann = 16384 if quick else 65536
    for label, values, make in (("h", (50, 100, 200, 400), lambda v: _annealed(height=v, branching="sample")),
                                ("2w", (100, 200, 400, 800), lambda v: _annealed(width=v, branching="sample"))):
        per = {}
        for v in values:
            sc = make(v)
            run(sc, 4096, seed=0)
            t, _ = _timed(sc, n_ann, repeats=3)
            per[v] = t / n_ann
        out[f"annealed_seconds_per_sample_by_{label}"] = per
        out[f"annealed_cost_exponent_in_{label}"] = _exponent(per)
    per = {}
    for v in (125, 250, 500, 1000):   # absorbing box, Figure 4's scene at h = 100
        sc = load("fig4", ["geometry.height=100", f"geometry.width={v}"])
        run(sc, 1, seed=0)
        t, _ = _timed(sc, 32, repeats=1)
        per[v] = t / 32
    out["frozen_seconds_per_sample_by_2w"] = per
    out["frozen_cost_exponent_in_2w"] = _exponent(per)
    # the fixed cost of an annealed run (intercept of time against samples) and the rate at
    # the margin (collisions added over time added between the two largest runs), in memory
    sc = _annealed(branching="sample")
    sizes = (4096, 16384, 65536, 1 << 18) if quick else (4096, 16384, 65536, 1 << 18, 1 << 20)
    ts, evs = [], []
    for n in sizes:
        t, r = _timed(sc, n, repeats=3)
        ts.append(t)
        evs.append(float(r.per_sample("events").sum()))
    slope, icpt = np.polyfit(sizes, ts, 1)
    out["annealed_run_seconds_by_samples"] = dict(zip(sizes, ts))
    # the fixed cost measured, not fitted: a one-sample run pays everything a run pays
    # whatever its size (scene, chunking, tallies, reduction); the fit's intercept is beside
    # it, and is noise about zero once the fixed cost is small against the largest runs
    # (negative when the runs' cost per sample rises with their size)
    out["annealed_fixed_cost_seconds"] = _timed(sc, 1, repeats=9)[0]
    out["annealed_time_against_samples_intercept_seconds"] = float(icpt)
    out["annealed_margin_collisions_per_s"] = (evs[-1] - evs[-2]) / (ts[-1] - ts[-2])
    # parallel efficiency: the same run on 1 and on 2 worker processes (process start-up,
    # pickling and the parent's reduction included)
    # (the mean field: its field's measurements on threads, then the samples on processes)
    for label, sc, n in (("annealed", _annealed(branching="sample"), 1 << (18 if quick else 20)),
                         ("frozen", load("fig4", ["geometry.height=200"]), 64 if quick else 200),
                         ("mean-field", load("confined-mean-field", ["geometry.height=200", "medium.mf_samples=128"]),
                          128)):
        t1, _ = _timed(sc, n, workers=1, repeats=1)
        t2, _ = _timed(sc, n, workers=2, repeats=1)
        out[f"{label}_parallel_seconds_1_and_2_workers"] = f"{t1:.3g} / {t2:.3g}"
        out[f"{label}_parallel_efficiency_2_workers"] = t1 / (2 * t2)
    return out


def memory(quick: bool = False) -> list[dict]:
    """Peak memory of each of :data:`MEMORY_WORKLOADS`, parent and workers together
    (``footprint.peak_memory``: each in a fresh interpreter), beside the estimate that
    ``budget`` refuses runs by (an upper bound by design)."""
    rows = []
    for label, scene, over, (n_full, n_quick), workers in MEMORY_WORKLOADS:
        n = n_quick if quick else n_full
        got = peak_memory(scene, over, n, workers)
        est = budget.estimate(load(scene, over), n, workers)["total"] / 2 ** 20
        rows.append({"workload": label, "samples": n, "workers": workers, "estimate_MB": est} | got)
    return rows


def mc_bench(quick: bool = False) -> dict:
    """Measured medians (seconds) and derived rates; one run, one machine."""
    out: dict = {}
    # annealed: collisions per second on one core (the machines are shared: the median of
    # several runs, with the lowest and highest beside it)
    sf = _annealed(branching="full", small_forces="cutoff", cutoff=1e-3)
    sf.tallies.fields = True
    for label, s, n in (("sample", _annealed(branching="sample"), 65536),
                        ("full_cutoff", _annealed(branching="full", small_forces="cutoff", cutoff=1e-3), 4096),
                        ("full_roulette", _annealed(branching="full", small_forces="roulette", cutoff=1e-3), 4096),
                        ("fields", sf, 4096)):
        run(s, 4096, seed=0)  # compile
        med, lo, hi = _rate(s, n, 5 if quick else 9)
        out[f"annealed_{label}_collisions_per_s"] = med
        out[f"annealed_{label}_collisions_per_s_low_high"] = f"{lo:.4g} / {hi:.4g}"
    # frozen with merging (Figure 4's scene, f_c = 1e-5): cost against h, and each effect
    hs = (50, 100, 200, 400)   # a factor 8
    per = {}
    for h in hs:
        sc = load("fig4", [f"geometry.height={h}"])
        run(sc, 1, seed=0)  # load the compiled network once
        k = 16 if h >= 400 else 32
        t, r = _timed(sc, k, repeats=1)
        per[h] = t / k
    out["frozen_seconds_per_sample_by_h"] = per
    hh = np.array(list(per)), np.array(list(per.values()))
    out["frozen_cost_exponent_in_h"] = float(np.polyfit(np.log(hh[0]), np.log(hh[1]), 1)[0])
    for label, extra in (("no_merging", ["effects.merging=false"]), ("cutoff_1e-4", ["effects.cutoff=1e-4"]),
                         ("fields", ["tallies.fields=true"])):
        t, _ = _timed(load("fig4", ["geometry.height=200"] + extra), 16, repeats=1)
        out[f"frozen_h200_{label}_seconds_per_sample"] = t / 16
    out["frozen_h200_seconds_per_sample"] = per[200]
    for order in ("depth", "rank", "fifo"):   # the default is staged: each of its three phases alone
        t, _ = _timed(load("fig4", ["geometry.height=200", f"effects.order={order}"]), 16, repeats=1)
        out[f"frozen_h200_{order}_order_seconds_per_sample"] = t / 16
    # periodic sides (the confined-frozen scene, 30 deg): cost against h at 2w = 500 and
    # against 2w at h = 100, with the fitted exponents (each over a factor 8)
    out.update(_cost_by_size("periodic_frozen", "confined-frozen", (50, 100, 200, 400), (125, 250, 500, 1000),
                             100, lambda v: 8))
    # 3-D frozen (the frozen3d scene, periodic in x and y): cost against h at 2w = 100 and
    # against 2w at h = 50 (compiled once, outside the timing; from 2w = 50: in a 2w = 25
    # layer 1 sample of 4 cycles to the work cap)
    run(load("frozen3d", ["geometry.height=25", "geometry.width=50"]), 1, seed=0)
    out.update(_cost_by_size("frozen3d", "frozen3d", (25, 50, 100, 200), (50, 100, 200, 400), 50,
                             lambda v: 2 if v >= 200 else 4))
    if not quick:
        # the paper's Figure 4 workload itself: h = 400, 1000 samples, 2 workers
        t, r = _timed(load("fig4"), 1000, workers=2, repeats=1)
        out["fig4_h400_1000_samples_2_workers_seconds"] = t
        out["fig4_h400_unsettled_of_1000"] = int(np.sum(r.per_sample("unsettled")))
        # Figure 5's box (2w = 2400, h = 400): seconds a sample on 2 workers, the default order
        # and first in, first out (the default before version 0.6) in the same run
        for label, extra in (("", []), ("_fifo_order", ["effects.order=fifo"])):
            t, r = _timed(load("fig5", extra), 32, workers=2, repeats=1)
            out[f"fig5_h400_seconds_per_sample_2_workers{label}"] = t / 32
            out[f"fig5_h400_unsettled_of_32{label}"] = int(np.sum(r.per_sample("unsettled")))
    out.update(scaling(quick))
    out["memory"] = memory(quick)
    out["max_rss_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out["max_rss_children_MB"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return out


def write_report(res: dict, path) -> None:
    lines = ["# Monte Carlo throughput (medians, this run)", "", "| measure | value |", "|---|---|"]
    scal = [("annealed (branch sampling)", "h", "annealed_cost_exponent_in_h", "annealed_seconds_per_sample_by_h"),
            ("annealed (branch sampling)", "2w", "annealed_cost_exponent_in_2w", "annealed_seconds_per_sample_by_2w"),
            ("frozen, absorbing (fig4)", "h", "frozen_cost_exponent_in_h", "frozen_seconds_per_sample_by_h"),
            ("frozen, absorbing (fig4, h = 100)", "2w", "frozen_cost_exponent_in_2w", "frozen_seconds_per_sample_by_2w"),
            ("frozen, periodic (confined-frozen)", "h", "periodic_frozen_cost_exponent_in_h",
             "periodic_frozen_seconds_per_sample_by_h"),
            ("frozen, periodic (confined-frozen, h = 100)", "2w", "periodic_frozen_cost_exponent_in_2w",
             "periodic_frozen_seconds_per_sample_by_2w"),
            ("frozen 3-D, periodic (frozen3d, 2w = 100)", "h", "frozen3d_cost_exponent_in_h",
             "frozen3d_seconds_per_sample_by_h"),
            ("frozen 3-D, periodic (frozen3d, h = 50)", "2w", "frozen3d_cost_exponent_in_2w",
             "frozen3d_seconds_per_sample_by_2w")]
    table = ["", "## Scaling (cost per sample against size, fitted exponent)", "",
             "| engine | size | range | exponent |", "|---|---|---|---|"]
    for name, var, ek, pk in scal:
        if ek in res and pk in res:
            lo, hi = min(res[pk]), max(res[pk])
            table.append(f"| {name} | {var} | {lo:g} to {hi:g} (x{hi / lo:g}) | {res[ek]:.3g} |")
    table += ["", "| engine | seconds on 1 / 2 workers | parallel efficiency t1 / (2 t2) |", "|---|---|---|"]
    for eng in ("annealed", "frozen", "mean-field"):
        if f"{eng}_parallel_efficiency_2_workers" in res:
            table.append(f"| {eng} | {res[eng + '_parallel_seconds_1_and_2_workers']} | "
                         f"{res[eng + '_parallel_efficiency_2_workers']:.2f} |")
    if res.get("memory"):
        table += ["", "## Memory per workload (peak, parent and workers together)", "",
                  "PSS: the largest sum sampled (every 0.25 s) of the processes' proportional set sizes, which "
                  "count each page shared between them once (the physical memory the run holds); HWM sum: the "
                  "processes' RSS high-water marks added up (exact per process, an upper bound of the peak: "
                  "shared pages once per process); the estimate is the one runs are refused by "
                  "(`numerics/mc/budget.py`, an upper bound by design). Each workload in a fresh interpreter; "
                  "its seconds with the sampler beside it.", "",
                  "| workload | samples | workers | PSS (MB) | HWM sum (MB) | processes | run (s) | estimate (MB) |",
                  "|---|---|---|---|---|---|---|---|"]
        for m in res["memory"]:
            if "unavailable" in m:
                table.append(f"| {m['workload']} | {m['samples']} | {m['workers']} | {m['unavailable']} | | | | "
                             f"{m['estimate_MB']:.0f} |")
            else:
                table.append(f"| {m['workload']} | {m['samples']} | {m['workers']} | {m['pss_MB']:.0f} | "
                             f"{m['hwm_sum_MB']:.0f} | {m['processes']} | {m['seconds']:.1f} | "
                             f"{m['estimate_MB']:.0f} |")
    for k, v in res.items():
        if k == "memory":
            continue
        if isinstance(v, dict):
            var = "2w" if k.endswith("_2w") else ("samples" if k.endswith("_samples") else "h")
            v = ", ".join(f"{var}={a}: {b:.3g} s" for a, b in v.items())
        elif isinstance(v, float):
            v = f"{v:.4g}"
        lines.append(f"| {k} | {v} |")
    path.write_text("\n".join(lines + table) + "\n")
