"""Where the annealed branching becomes supercritical, as a function of width and theta_M."""
from __future__ import annotations

from chainsplit.numerics.mc.scene import from_dict
from chainsplit.numerics.transport import critical, multiplication_of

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
            side = sum(float(abs(r.wall_force(s).mean[0])) for s in ("left", "right"))
            rows.append((theta, w, st["mean"], st["se"], st.get("tail_slope", float("inf")), st["vov"],
                         st["trustworthy"], r.summary()["capped_samples"], side))
    first_bad = {th: next((w for t, w, *_, ok, _c, _s in rows if t == th and not ok), None)
                 for th in ("30deg", "60deg")}
    detail = "; ".join(f"theta_M={t} 2w={w}: {m:.3g}+-{e:.2g} (tail {ts:.1f}, VOV {v:.2g}, "
                       f"{'ok' if ok else 'NOT trustworthy'}, capped {c}, side walls {s:.2g})"
                       for t, w, m, e, ts, v, ok, c, s in rows)
    # every width runs the same seeded samples: a box whose narrower neighbour's side walls
    # received nothing runs exactly the same chains, so its numbers repeat to the last digit
    same = [f"{b[0]} 2w={b[1]} repeats 2w={a[1]}" for a, b in zip(rows, rows[1:])
            if a[0] == b[0] and a[8] == 0 and a[2] == b[2]]
    if same:
        detail += ("; identical rows (" + ", ".join(same) + ") are the same samples (one seed for every width) in "
                   "which no chain reached the narrower box's side walls (side-wall force 0), so the wider wall "
                   "changes nothing")
    # the exact eigenvalue: a box's k grows with its width towards the slab's (periodic
    # sides), so the slab's k at h = 100 bounds every width's
    exact = []
    for theta in ("30deg", "60deg"):
        sl = from_dict(scene(100, 100, theta).to_dict() | {"geometry": {"width": 100.0, "height": 100.0,
                                                                         "sides": "periodic"},
                                                           "source": {"kind": "uniform"}}, "slab")
        # coarse grids: k to about 1e-5, far below the margins measured here
        k_inf = multiplication_of(sl, angles=128, cells=20)
        Hc = critical(sl, "geometry.height", angles=128, cells=20, rtol=1e-5)["critical_value"]
        k400 = multiplication_of(scene(400, 100, theta), angles=64, cells=4)
        exact.append((theta, k400, k_inf, Hc))
    ex_text = "; ".join(f"theta_M={t}: k(2w=400) = {a:.4f}, k(2w -> infinity) = {b:.4f} (slab), critical "
                        f"thickness {c:.1f}" for t, a, b, c in exact)
    checks = [Check("annealed boxes at h=100 subcritical at every width (exact)", "(not in the paper) whether "
                    "the annealed branching process grows in wide boxes", "",
                    max(b for _, _, b, _ in exact), "", verdict(all(b < 1 for _, _, b, _ in exact)),
                    "the slab's k (the limit of wide boxes) below 1, exact transport",
                    ex_text + ". At 60deg the slab is close to critical, so branch sampling's weights become heavy "
                    "tailed in wide boxes: the Monte Carlo's loss of trust there is variance, not growth",
                    derived="k < 1 for every width (exact transport)")]
    return checks + [Check("critical size of the annealed model", "(not in the paper) the P1 closure predicts no "
                  "growth; the branching process does grow in wide boxes", "",
                  f"first untrustworthy width: {first_bad}", "",
                  verdict(all(ok for t, w, *_, ok, _c, _s in rows if w <= 400 and t == "30deg")),
                  "the validation runs' boxes (theta_M = 30deg, 2w <= 400) must be trustworthy",
                  "h = 100, branch sampling, no cutoff; " + detail + "; exact: " + ex_text,
                  extra={"rows": rows}, derived="P1 closure: no growth")]
