"""Where the annealed branching becomes supercritical, as a function of width and theta_M."""
from __future__ import annotations

from chainsplit.numerics.mc.scene import from_dict

from .common import Check, verdict
from .simulations import Context


def scene(width, height, theta):
    return from_dict({"geometry": {"width": float(width), "height": float(height)},
                      "medium": {"kind": "annealed"},
                      "splitting": {"law": "independent-angles", "theta_max": theta},
                      "effects": {"merging": False, "small_forces": "none", "cutoff": 0.0,
                                  "branching": "sample", "max_events": 200000}}, "critical")


def run(ctx: Context) -> list[Check]:
    quick = ctx.quick
    n = 4096 if quick else 65536
    widths = (100, 400, 1600, 6400) if quick else (100, 200, 400, 800, 1600, 3200, 6400, 12800)
    rows = []
    for theta in ("30deg", "60deg"):
        for w in widths:
            r = ctx.runs.run(scene(w, 100, theta), n, 31)
            st = r.summary()["bottom_integral_stats"]
            rows.append((theta, w, st["mean"], st["se"], st.get("tail_slope", float("inf")), st["vov"],
                         st["trustworthy"], r.summary()["capped_samples"]))
    first_bad = {th: next((w for t, w, *_, ok, _c in rows if t == th and not ok), None) for th in ("30deg", "60deg")}
    detail = "; ".join(f"theta_M={t} 2w={w}: {m:.3g}+-{e:.2g} (tail {ts:.1f}, VOV {v:.2g}, "
                       f"{'ok' if ok else 'NOT trustworthy'}, capped {c})" for t, w, m, e, ts, v, ok, c in rows)
    return [Check("critical size of the annealed model", "(not in the paper) the P1 closure predicts no "
                  "growth; the branching process does grow in wide boxes", "no growth",
                  f"first untrustworthy width: {first_bad}", "",
                  verdict(all(ok for t, w, *_, ok, _c in rows if w <= 400 and t == "30deg")),
                  "the validation runs' boxes (theta_M = 30deg, 2w <= 400) must be trustworthy",
                  "h = 100, branch sampling, no cutoff; " + detail,
                  extra={"rows": rows})]
