"""The Poisson ratio nu(theta_M; D, law) from the derived expression.

nu is taken from ``theory`` (the cancellation-free form in alpha, beta) through
``lambdify``; where a0 diverges the derived strong-scattering limit is used.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import mpmath as mp
import sympy as sp

from chainsplit.theory import result
from chainsplit.theory.indices import D
from chainsplit.theory.kernel import alpha, beta

from .moments import Moments, moments
from .values import shown


@lru_cache(maxsize=None)
def nu_function(kind: str = "mpmath"):
    """nu(D, alpha, beta) lambdified from the derivation (mpmath or numpy)."""
    expr = result("poisson_alpha_beta")
    return sp.lambdify((D, alpha, beta), expr, kind)


@lru_cache(maxsize=None)
def limit_function(which: str):
    """The weak ('weak') or strong ('strong') limit as a function of D (exact SymPy)."""
    expr = result(f"{which}_limit")
    return lambda dim: expr.subs(D, dim)


@dataclass
class PoissonResult:
    """nu with the moments it came from and an error estimate.

    ``nu`` prints with the digits asked for (a :class:`~chainsplit.numerics.values.Value`,
    an mpf that keeps its working precision).  ``error`` is an estimate of the absolute
    error of ``nu`` from the quadrature's own error estimates, propagated to first order;
    when it lies far below ``10**-digits`` the quadrature has converged and every digit
    shown is correct (the working precision carries guard digits beyond those shown), it
    does not mean that more digits than those asked for are known.
    """

    nu: mp.mpf
    error: mp.mpf
    moments: Moments

    def __post_init__(self):
        self.nu = shown(self.nu, self.moments.digits)
        self.error = shown(self.error, 3)

    def __str__(self) -> str:
        m = self.moments
        return (f"nu = {self.nu} (error estimate {mp.nstr(self.error, 3)}) for {m.law}, D = {m.dim}, "
                f"theta_M = {m.theta_max.text}")


def nu(law, theta_max, dim: int = 2, digits: int = 15) -> PoissonResult:
    """nu(theta_M) for ``law`` in ``dim`` dimensions, to ``digits`` significant digits.

    At theta_M = pi/2 for a law whose a0 diverges this is the exact strong limit
    3/(D-1); otherwise it is the derived nu at the computed alpha, beta.
    """
    m = moments(law, theta_max, dim, digits)
    with mp.workdps(digits + 12):
        if m.diverges:
            return PoissonResult(mp.mpf(sp.N(limit_function("strong")(dim), digits + 12)), mp.mpf(0), m)
        f = nu_function()
        a, b = m.alpha_scaled, m.beta_scaled
        val = f(dim, a, b)
        # first-order propagation of the quadrature errors through nu(alpha, beta)
        h = mp.mpf(10) ** (-(digits + 6))
        da = (f(dim, a * (1 + h), b) - val) / (a * h) if a else 0
        db = (f(dim, a, b * (1 + h)) - val) / (b * h) if b else 0
        err = abs(da) * m.error["alpha_scaled"] + abs(db) * m.error["beta_scaled"]
    return PoissonResult(val, err, m)


@lru_cache(maxsize=None)
def _confined_function():
    from chainsplit.theory.elasticity import confined_ratio as k0
    from chainsplit.theory.kernel import a0, a2
    return sp.lambdify((D, a0, a2), k0(), "mpmath")


def confined_ratio(law, theta_max, dim: int = 2, digits: int = 15) -> mp.mpf:
    """sigma_xx / sigma_zz of a laterally confined layer (uniaxial strain), from the
    derived constitutive law at this law's a0, a2; equal to nu in 2-D."""
    m = moments(law, theta_max, dim, digits)
    if m.diverges:
        raise ValueError(f"theta_max = {theta_max}: a0 diverges for {law}; the confined ratio is its limit")
    with mp.workdps(digits + 12):
        return _confined_function()(dim, m.a0, m.a2)
