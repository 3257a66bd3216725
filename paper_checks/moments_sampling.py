"""a0 and a2 of each split law by sampling its children against the quadrature."""
from __future__ import annotations

import math

import numpy as np

from chainsplit.numerics.laws import LAWS
from chainsplit.numerics.moments import moments

from .simulations import Context
from .common import Check, verdict


def run(ctx: Context) -> list[Check]:
    quick = ctx.quick
    n = 200_000 if quick else 4_000_000
    rng = np.random.default_rng(2001)
    checks = []
    for name, law in LAWS.items():
        for dim in (2, 3):
            d = np.tile(np.eye(dim)[-1], (n, 1))
            w, kids = law.children(rng, d, math.radians(30), dim)
            c = kids[:, :, -1]
            m = moments(law, "30deg", dim, 15)
            for label, sample, exact in (("a0", w.sum(1), float(m.a0)), ("a2", (w * c * c).sum(1), float(m.a2))):
                se = sample.std(ddof=1) / math.sqrt(n)
                checks.append(Check(f"{label} {name} D={dim}", f"{label} by quadrature = by sampling children",
                                    "", float(sample.mean()), float(se),
                                    verdict(abs(sample.mean() - exact) < 4 * se),
                                    "/sampled - quadrature/ < 4 standard errors (the quadrature's error is "
                                    "below 1e-12)", f"{n} sampled splits at theta_M = 30deg, seed 2001",
                                    derived=f"{exact:.12f} (quadrature)"))
    return checks
