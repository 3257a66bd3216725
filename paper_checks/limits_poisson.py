"""Figure 6 and the limits of nu; the bound nu >= 1/(D-1) along the whole curve."""
from __future__ import annotations

import math

import mpmath as mp
import numpy as np

from chainsplit.numerics.fastpath import nu_curve
from chainsplit.numerics.poisson import nu

from .simulations import Context
from .common import Check, verdict
from .fig6_poisson import plot_nu


def _diff(a, b) -> float:
    with mp.workdps(40):
        return float(abs(a - b))


def run(ctx: Context) -> list[Check]:
    out = ctx.out
    figs = plot_nu(dims=[2, 3], laws=["symmetric-uniform-angle"], out=out / "fig6_poisson.png")
    checks = []
    for dim in (2, 3):
        with mp.workdps(40):
            weak = mp.mpf(dim + 5) / ((dim + 3) * (dim - 1))
            strong = mp.mpf(3) / (dim - 1)
        v0 = nu("symmetric-uniform-angle", "1e-12", dim, 30).nu
        v1 = nu("symmetric-uniform-angle", "pi/2", dim, 30).nu
        checks.append(Check(f"nu weak limit D={dim}", "nu -> (D+5)/((D+3)(D-1)) as theta_M -> 0",
                            f"(D+5)/((D+3)(D-1)) = {mp.nstr(weak, 10)}", float(v0), 1e-25, verdict(_diff(v0, weak) < 1e-20),
                            "1e-20", "quadrature at 30 digits, theta_M = 1e-12 (nu - limit ~ theta_M^2)",
                            figures=figs if dim == 2 else []))
        checks.append(Check(f"nu strong limit D={dim}", "nu -> 3/(D-1) as theta_M -> pi/2 (a0 -> inf)",
                            f"3/(D-1) = {mp.nstr(strong, 10)}", float(v1), 0.0, verdict(_diff(v1, strong) < 1e-25), "1e-25",
                            "a0 diverges at pi/2 for the uniform-angle law (logarithmically: "
                            f"nu(pi/2 - 1e-15) = {float(nu('symmetric-uniform-angle', 'pi/2-1e-15', dim).nu):.4f})"))
        th = np.linspace(0, math.pi / 2, 2000)
        v = nu_curve("symmetric-uniform-angle", th, dim)
        lo = float(np.min(v - 1 / (dim - 1)))
        checks.append(Check(f"nu >= 1/(D-1) D={dim}", "nu >= 1/(D-1) (above the classical bound)",
                            f"nu >= 1/(D-1) = {1 / (dim - 1):g}", float(np.min(v)), 1e-15, verdict(lo > 0),
                            "min nu - 1/(D-1) > 0 on 2000 points",
                            "the classical bound is nu <= 1/(D-1); the model lies above it"))
    ind = nu("independent-angles", "pi/2", 2, 15)
    checks.append(Check("a0 of independent-angles at theta_M = pi/2", "(not claimed by the paper) the "
                        "divergence a0 -> infinity at pi/2, said of symmetric splitting, does not carry over to "
                        "the paper's simulation rule", "a0 -> infinity, nu -> 3 (symmetric splitting)",
                        float(ind.moments.a0), float(ind.moments.error["alpha"]), verdict(mp.isfinite(ind.moments.a0)),
                        "a0 finite", "the paper's simulation rule keeps a0 finite at pi/2 (its corner singularity "
                        f"is integrable): a0 = {float(ind.moments.a0):.12f}, so nu = {float(ind.nu):.4f} stays "
                        "below 3/(D-1) = 3",
                        derived="a0 finite (integrable corner)"))
    return checks
