"""'The final network of force chains is independent of the order in which defects are chosen.'

The paper's Section 2 says it checked this.  Every sample of Figure 4's scene (h = 400,
2w = 500, f_c = 1e-5) is settled in the scene's order (the default: shallowest first, then by
rank, then first in, first out), then again from scratch in a shuffled first-in-first-out
order (``tallies.order_check``), and the two networks are compared: a single sample whose two
networks differ refutes the claim as stated, with no statistics involved; how much the
difference moves the averages is measured beside it.
"""
from __future__ import annotations

import math

import numpy as np

from .common import Check
from .simulations import Context

SEED = 4300


def run(ctx: Context) -> list[Check]:
    n = 40 if ctx.quick else 300
    r = ctx.runs.run(_scene(), n, SEED, workers=2)
    d = r.data
    settled = ~d["unsettled"].astype(bool)
    differs = d["order_differs"].astype(bool) & settled
    delta = d["order_delta_integral"][settled]
    delta = delta[np.isfinite(delta)]
    mean = float(delta.mean()) if delta.size else float("nan")
    se = float(delta.std(ddof=1) / math.sqrt(delta.size)) if delta.size > 1 else float("nan")
    worst = float(np.max(np.abs(delta))) if delta.size else float("nan")
    k, m = int(differs.sum()), int(settled.sum())
    detail = (f"{k} of {m} settled samples reach another network in a shuffled order (seed {SEED}; "
              f"{n - m} did not settle); bottom integral, shuffled minus the {_scene().effects.order} order: {mean:+.5f} +- "
              f"{se:.5f} on average, {worst:.4f} at most in one sample")
    return [Check(
        "order independence of the network (h=400)", "the final network is independent of the order in which "
        "defects are chosen at each step", "independent of the order (checked by the authors)", k, "",
        "PASS" if k == 0 else "FAIL",
        "any settled sample whose two networks differ refutes it (exact, no statistics); PASS only means "
        f"that none of these {m} differ",
        detail, extra={"differs": k, "settled": m, "delta_mean": mean, "delta_se": se},
        finding=(f"{k} of {m} samples reach a different network in another order: the procedure's fixed point is "
                 f"not unique, although the average bottom integral moves by only {mean:+.5f} +- {se:.5f}")
        if k else "")]


def _scene():
    from chainsplit.numerics.mc.scene import load
    return load("fig4", ["geometry.height=400", "tallies.order_check=true"])
