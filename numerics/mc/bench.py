"""Monte Carlo throughput and the cost of each effect (``chainsplit bench mc``)."""
from __future__ import annotations

import resource
import statistics
import time

import numpy as np

from .run import run
from .scene import from_dict, load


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


def _annealed(**eff):
    return from_dict({"geometry": {"width": 400.0, "height": 200.0},
                      "medium": {"kind": "annealed"},
                      "effects": {"merging": False, "small_forces": "none", "cutoff": 0.0} | eff}, "bench-annealed")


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
    hs = (50, 100, 200) if quick else (50, 100, 200, 400)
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
    t, _ = _timed(load("fig4", ["geometry.height=200", "effects.order=depth"]), 16, repeats=1)
    out["frozen_h200_depth_order_seconds_per_sample"] = t / 16
    # periodic sides (the confined-frozen scene, 30 deg): cost against h at 2w = 500 and
    # against 2w at h = 100, with the fitted exponents (each over a factor 8)
    for label, key, values in (("h", "geometry.height", (50, 100, 200, 400)),
                               ("2w", "geometry.width", (125, 250, 500, 1000))):
        fixed = ["geometry.height=100"] if label == "2w" else []
        per = {}
        for v in values:
            sc = load("confined-frozen", fixed + [f"{key}={v}", "tallies.fields=false"])
            t, r = _timed(sc, 8, repeats=1)
            per[v] = t / 8
        out[f"periodic_frozen_seconds_per_sample_by_{label}"] = per
        out[f"periodic_frozen_cost_exponent_in_{label}"] = float(
            np.polyfit(np.log(list(per)), np.log(list(per.values())), 1)[0])
    if not quick:
        # the paper's Figure 4 workload itself: h = 400, 1000 samples, 2 workers
        t, r = _timed(load("fig4"), 1000, workers=2, repeats=1)
        out["fig4_h400_1000_samples_2_workers_seconds"] = t
        out["fig4_h400_unsettled_of_1000"] = int(np.sum(r.per_sample("unsettled")))
    out["max_rss_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out["max_rss_children_MB"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return out


def write_report(res: dict, path) -> None:
    lines = ["# Monte Carlo throughput (medians, this run)", "", "| measure | value |", "|---|---|"]
    for k, v in res.items():
        if isinstance(v, dict):
            var = "2w" if k.endswith("_2w") else "h"
            v = ", ".join(f"{var}={a}: {b:.3g} s" for a, b in v.items())
        elif isinstance(v, float):
            v = f"{v:.4g}"
        lines.append(f"| {k} | {v} |")
    path.write_text("\n".join(lines) + "\n")
