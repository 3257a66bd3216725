"""The integral of the bottom stress: 'typically 1.07 for h = 400 and theta_M = 30 deg'."""
from __future__ import annotations

from .common import Check, verdict
from .simulations import Context


def _row(res):
    st = res.summary()["bottom_integral_stats"]
    top = res.wall_force("top").mean[-1]
    side = abs(res.wall_force("left").mean[0]) + abs(res.wall_force("right").mean[0])
    dropped = res.dropped_magnitude().mean
    return st["mean"], st["se"], float(top), float(side), float(dropped)


def run(ctx: Context) -> list[Check]:
    quick = ctx.quick
    n = 24 if quick else 1000
    # overrides spelled as in the Figure 4, Figure 5 and response checks, so that the
    # cached runs are shared
    variants = [("paper's model: frozen, merging, 2w = 500", "fig4", ("geometry.height=400",), n),
                ("frozen, merging, cutoff 1e-3", "fig4", ("effects.cutoff=1e-3",), n),
                ("annealed, 2w = 500", "annealed", ("geometry.height=400", "geometry.width=500",
                                                   "splitting.law=independent-angles"), 20 * n)]
    if quick:
        variants.append(("frozen, no merging, 2w = 500, h = 200", "fig4",
                         ("effects.merging=false", "geometry.height=200"), 4))
    else:
        variants += [("frozen, merging, cutoff 1e-4", "fig4", ("effects.cutoff=1e-4",), n),
                     ("frozen, merging, 2w = 2400 (Figure 5's box)", "fig5", ("geometry.height=400",), 100),
                     ("frozen, no merging, 2w = 500", "fig4", ("effects.merging=false", "geometry.height=400"), 200),
                     # 400 samples: a sample of the 1000-wide box costs about half a second
                     ("frozen, merging, 2w = 1000", "fig4", ("geometry.width=1000", "effects.max_events=500000"), 400)]
    rows = []
    for label, scene, ov, k in variants:
        r = ctx.runs.shipped(scene, k, ov)
        rows.append((label, r.samples) + _row(r))
    m, se = rows[0][2], rows[0][3]
    detail = "; ".join(f"{lab} ({k} samples): {a:.3f}+-{e:.3f} [top n_z sum {t:.3f}, sides |f_x| {s:.3f}, "
                       f"dropped by the cutoff, sum of |f| {d:.1e}]" for lab, k, a, e, t, s, d in rows)
    return [Check("bottom integral h=400", "integral of the bottom stress ~1.07 (> 1: chains reach the top)",
                  "1.07", m, se, verdict(abs(m - 1.07) < 3 * se + 0.02), "3 standard errors + 0.02",
                  "with all four walls absorbing the side walls take a large share at 2w = 500 "
                  "(an elastic-like response of width ~h loses ~35% beyond |x| = 250); " + detail,
                  extra={"variants": rows},
                  finding=f"the paper's 1.07 is not reached in the 500-wide box with absorbing walls: there the side walls "
                  f"take |f_x| = {rows[0][5]:.2f} of the force and the bottom gets {m:.3f} +- {se:.3f}; wider boxes "
                  "come closer (the full run measures 2w = 1000 and 2400)")]
