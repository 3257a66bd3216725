"""The integrands of a law's moments in each chart, lambdified once for mpmath and numpy.

A moment integral is evaluated in one of a few *charts* (changes of variable, chosen by
``panels.py``); here each chart's integrand is derived from ``theory.kernel`` (small where
it should be: ``1/cos - 1`` and ``1 - cos`` written with half-angle sines) and turned into
a :class:`Pair` of callables, one for mpmath and one for numpy, which compute the same
expression.  Every quadrature path of the package takes its integrands from here.

Charts of a symmetric law (one angle theta, density rho):

* ``scaled``: theta = theta_M t, t in [0, 1], alpha and beta divided by theta_M^2 and the
  density by its leading power of theta_M (finite at theta_M = 0, no underflow at 1e-300);
* ``theta``: the plain angle;
* ``u``: theta = pi/2 - u, so that cos theta = sin u is exact near pi/2.

Charts of a planar law (angles theta_1, theta_2, joint density rho): ``scaled`` as above
in (t1, t2), and ``u`` with theta_i = pi/2 - u_i; each returns (rho, rho alpha, rho beta)
at once, sharing their trigonometry.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import mpmath as mp
import numpy as np
import sympy as sp

from chainsplit.theory import kernel
from chainsplit.theory.indices import D as D_SYM

__all__ = ["Pair", "PlanarIntegrands", "SymmetricIntegrands", "planar_integrands", "symmetric_integrands"]

THETA, T, T1, T2, U, THM = kernel.theta, kernel.t, kernel.t1, kernel.t2, kernel.u, kernel.theta_M
_MODULES_NP = ["numpy", {"sinc": lambda x: np.sinc(x / np.pi)}]
_MODULES_MP = ["mpmath", {"sinc": mp.sinc}]


@dataclass(frozen=True)
class Pair:
    """One integrand as an mpmath callable (``mp``) and a numpy callable (``np``)."""

    mp: Callable
    np: Callable

    @classmethod
    def of(cls, args: tuple, expr, cse: bool = False) -> "Pair":
        return cls(sp.lambdify(args, expr, modules=_MODULES_MP, cse=cse),
                   sp.lambdify(args, expr, modules=_MODULES_NP, cse=cse))


@dataclass(frozen=True)
class SymmetricIntegrands:
    """A symmetric law's integrands (see the module docstring for the charts).

    Attributes
    ----------
    rho, alpha, beta : Pair of theta
        Density, and the alpha and beta integrands (their means are alpha and beta).
    rho_s, alpha_s, beta_s : Pair of (t, theta_M)
        The scaled chart.
    alpha_beta_s : Pair of (t, theta_M)
        (alpha_s, beta_s) in one call (they share sinc(theta_M t / 2)).
    rho_u, alpha_u, beta_u : Pair of u
        The chart theta = pi/2 - u.
    """

    rho: Pair
    alpha: Pair
    beta: Pair
    rho_s: Pair
    alpha_s: Pair
    beta_s: Pair
    alpha_beta_s: Pair
    rho_u: Pair
    alpha_u: Pair
    beta_u: Pair


@dataclass(frozen=True)
class PlanarIntegrands:
    """A planar law's integrands: each returns [rho, rho alpha, rho beta].

    Attributes
    ----------
    rho : Pair of (theta1, theta2)
    all_s : Pair of (t1, t2, theta_M)
        The scaled chart (alpha and beta divided by theta_M^2).
    all_u : Pair of (u1, u2)
        The chart theta_i = pi/2 - u_i.
    """

    rho: Pair
    all_s: Pair
    all_u: Pair


def _leading_power(expr: sp.Expr, var: sp.Symbol) -> sp.Expr:
    """The exponent k with expr ~ var^k as var -> 0+ (for scaling densities)."""
    return sp.limit(var * sp.diff(sp.log(expr), var), var, 0, "+")


@lru_cache(maxsize=None)
def symmetric_integrands(rho: sp.Expr) -> SymmetricIntegrands:
    """The integrands of a symmetric law of density ``rho`` (in theta, D already set)."""
    s = kernel.symmetric_split()
    ga, gb = s.alpha_integrand(), s.beta_integrand()
    rho_t = rho.subs(THETA, THM * T)
    k = _leading_power(rho_t.subs(T, 1), THM) if rho_t.has(THM) else 0
    rho_s = sp.powsimp(sp.expand_power_base(
        rho_t.replace(sp.sin, lambda x: x * sp.sinc(x)) / THM ** k, force=True), force=True)
    sa, sb = kernel.scaled(ga, (THETA,), (T,)), kernel.scaled(gb, (THETA,), (T,))
    return SymmetricIntegrands(
        rho=Pair.of((THETA,), rho), alpha=Pair.of((THETA,), ga), beta=Pair.of((THETA,), gb),
        rho_s=Pair.of((T, THM), rho_s), alpha_s=Pair.of((T, THM), sa), beta_s=Pair.of((T, THM), sb),
        alpha_beta_s=Pair.of((T, THM), [sa, sb], cse=True),
        rho_u=Pair.of((U,), kernel.near_half_pi(rho, THETA)),
        alpha_u=Pair.of((U,), kernel.near_half_pi(ga, THETA)),
        beta_u=Pair.of((U,), kernel.near_half_pi(gb, THETA)))


@lru_cache(maxsize=None)
def planar_integrands(rho: sp.Expr) -> PlanarIntegrands:
    """The integrands of a planar law of joint density ``rho`` in (theta1, theta2)."""
    th = (kernel.theta1, kernel.theta2)
    ga = kernel.independent_alpha_product()
    gb = kernel.independent_split().beta_integrand()
    uu = sp.symbols("u1 u2", nonnegative=True)
    to_u = {th[0]: sp.pi / 2 - uu[0], th[1]: sp.pi / 2 - uu[1]}
    rs = rho.subs({th[0]: THM * T1, th[1]: THM * T2})
    sa, sb = kernel.scaled(ga, th, (T1, T2)), kernel.scaled(gb, th, (T1, T2))
    # substitution only: simplify() would recombine the non-cancelling form of beta
    ru, au, bu = rho.subs(to_u), ga.subs(to_u), gb.subs(to_u)
    return PlanarIntegrands(rho=Pair.of(th, rho),
                            all_s=Pair.of((T1, T2, THM), [rs, rs * sa, rs * sb], cse=True),
                            all_u=Pair.of(uu, [ru, ru * au, ru * bu], cse=True))


def density_in_dim(density: sp.Expr, dim: int) -> sp.Expr:
    """A density with the dimension symbol D set to ``dim``."""
    return sp.sympify(density).subs(D_SYM, dim)
