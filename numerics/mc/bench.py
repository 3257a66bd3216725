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


def _annealed(**eff):
    return from_dict({"geometry": {"width": 400.0, "height": 200.0},
                      "medium": {"kind": "annealed"},
                      "effects": {"merging": False, "small_forces": "none", "cutoff": 0.0} | eff}, "bench-annealed")


def mc_bench(quick: bool = False) -> dict:
    """Measured medians (seconds) and derived rates; one run, one machine."""
    out: dict = {}
    # annealed, branch sampled: collisions per second per core
    n = 16384
    s = _annealed(branching="sample")
    run(s, 1024, seed=0)
    t, r = _timed(s, n, chunk=n)
    out["annealed_sample_collisions_per_s"] = float(r.data["events"].sum() / t)
    t, r = _timed(_annealed(branching="full", small_forces="cutoff", cutoff=1e-3), 4096, chunk=4096)
    out["annealed_full_cutoff_collisions_per_s"] = float(r.data["events"].sum() / t)
    t2, r2 = _timed(_annealed(branching="full", small_forces="roulette", cutoff=1e-3), 4096, chunk=4096)
    out["annealed_full_roulette_collisions_per_s"] = float(r2.data["events"].sum() / t2)
    sf = _annealed(branching="full", small_forces="cutoff", cutoff=1e-3)
    sf.tallies.fields = True
    t3, r3 = _timed(sf, 4096, chunk=4096)
    out["annealed_fields_collisions_per_s"] = float(r3.data["events"].sum() / t3)
    # frozen with merging: cost against h, and with / without merging
    hs = (50, 100, 200) if quick else (50, 100, 200, 400)
    per = {}
    for h in hs:
        sc = load("fig4", [f"geometry.height={h}"])
        k = 4 if h >= 400 else 8
        t, r = _timed(sc, k, repeats=1)
        per[h] = t / k
    out["frozen_seconds_per_sample_by_h"] = per
    hh = np.array(list(per)), np.array(list(per.values()))
    out["frozen_cost_exponent_in_h"] = float(np.polyfit(np.log(hh[0]), np.log(hh[1]), 1)[0])
    sc = load("fig4", ["geometry.height=200", "effects.merging=false"])
    t, _ = _timed(sc, 8, repeats=1)
    out["frozen_h200_no_merging_seconds_per_sample"] = t / 8
    if not quick:
        sc = load("fig4")
        t, r = _timed(sc, 16, workers=2, repeats=1)
        out["fig4_h400_seconds_per_sample_2_workers"] = t / 16
        out["fig4_1000_samples_estimate_minutes"] = t / 16 * 1000 / 60
    out["max_rss_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out["max_rss_children_MB"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return out


def write_report(res: dict, path) -> None:
    lines = ["# Monte Carlo throughput (medians, this run)", "", "| measure | value |", "|---|---|"]
    for k, v in res.items():
        if isinstance(v, dict):
            v = ", ".join(f"h={a}: {b:.3g} s" for a, b in v.items())
        elif isinstance(v, float):
            v = f"{v:.4g}"
        lines.append(f"| {k} | {v} |")
    path.write_text("\n".join(lines) + "\n")
