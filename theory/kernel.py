"""Split-law moments a0, a1, a2 and the scattering tensor, derived from force balance.

A chain of force ``f`` along ``n'`` splits into children ``(f_i, n_i)`` with
``f n' = sum_i f_i n_i``.  With weights ``w_i = f_i / f`` and ``c_i = n_i . n'`` the three
force-weighted moments that the hydrodynamics needs are (see docs/physics.md §1)::

    a0 = E[sum_i w_i],   a1 = E[sum_i w_i c_i] = 1,   a2 = E[sum_i w_i c_i^2].

In the paper's Schwarzschild-Milne equation these are ``int dn Psi (n.n')^(k-1)`` with
``Psi(n', n) dn = E[sum_i w_i c_i delta(n - n_i)] dn``, a force-weighted kernel.  For the
symmetric split this makes ``a2 = <cos theta>``, not the ``<cos^2 theta>`` printed in the
paper (which is only true as a force-weighted average).

All child forces here are *solved* from force balance, not typed in.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from .indices import D

theta, theta1, theta2 = sp.symbols("theta theta1 theta2", nonnegative=True)
f = sp.Symbol("f", positive=True)
a0, a1, a2 = sp.symbols("a0 a1 a2", real=True)
alpha, beta = sp.symbols("alpha beta", nonnegative=True)
theta_M, t, t1, t2, u = sp.symbols("theta_M t t1 t2 u", nonnegative=True)


def _unit(angle, side: int) -> sp.Matrix:
    """Unit vector in the split plane at ``angle`` from n' = e_z, on side +1 or -1."""
    return sp.Matrix([side * sp.sin(angle), sp.cos(angle)])


@dataclass(frozen=True)
class PlanarSplit:
    """Two children in one plane through n', at angles ``angles`` on opposite sides.

    Attributes
    ----------
    name : str
    angles : tuple of sympy symbols or expressions (theta_1, theta_2), radians in [0, pi/2]
    weights : tuple of sympy expressions, ``f_i / f`` solved from force balance
    variables : tuple of the independent random angles
    """

    name: str
    angles: tuple
    weights: tuple
    variables: tuple

    def moment_integrand(self, k: int) -> sp.Expr:
        """``sum_i w_i (n_i . n')^k`` (its expectation is a_k)."""
        return sp.Add(*[w * sp.cos(a) ** k for w, a in zip(self.weights, self.angles)])

    def transverse_balance(self) -> sp.Expr:
        """Transverse force ``sum_i w_i (n_i x n')``, zero by construction."""
        return sp.Add(*[s * w * sp.sin(a) for w, a, s in zip(self.weights, self.angles, (1, -1))])

    def alpha_integrand(self) -> sp.Expr:
        """``sum_i w_i - 1`` rewritten as ``sum_i w_i (1 - c_i)`` using a1 = 1, then with
        ``1 - cos x = 2 sin^2(x/2)``: small where it should be, no cancellation."""
        return sp.Add(*[w * 2 * sp.sin(a / 2) ** 2 for w, a in zip(self.weights, self.angles)])

    def beta_integrand(self) -> sp.Expr:
        """``1 - sum_i w_i c_i^2`` rewritten as ``sum_i w_i c_i (1 - c_i)``."""
        return sp.Add(*[w * sp.cos(a) * 2 * sp.sin(a / 2) ** 2
                        for w, a in zip(self.weights, self.angles)])


def _solve_balance(th1, th2) -> tuple[sp.Expr, sp.Expr]:
    """Solve f n' = f1 n1 + f2 n2 for (f1/f, f2/f)."""
    w1, w2 = sp.symbols("w1 w2")
    eq = w1 * _unit(th1, 1) + w2 * _unit(th2, -1) - _unit(0, 1)
    sol = sp.solve(list(eq), [w1, w2], dict=True)[0]
    return sp.simplify(sp.trigsimp(sol[w1])), sp.simplify(sp.trigsimp(sol[w2]))


@lru_cache(maxsize=None)
def symmetric_split() -> PlanarSplit:
    """The paper's Section 3 split: both children at angle theta."""
    w1, w2 = _solve_balance(theta, theta)
    return PlanarSplit("symmetric", (theta, theta), (w1, w2), (theta,))


@lru_cache(maxsize=None)
def independent_split() -> PlanarSplit:
    """The paper's Section 2 simulation rule: theta_1, theta_2 independent."""
    w1, w2 = _solve_balance(theta1, theta2)
    return PlanarSplit("independent", (theta1, theta2), (w1, w2), (theta1, theta2))


@lru_cache(maxsize=None)
def independent_alpha_product() -> sp.Expr:
    """alpha integrand of the independent split as a product, smooth at the corner.

    ``sin t1 + sin t2 - sin(t1+t2) = 4 sin(t1/2) sin(t2/2) sin((t1+t2)/2)`` turns
    ``sum_i w_i - 1`` into ``2 sin(t1/2) sin(t2/2) / cos((t1+t2)/2)``: no 0/0 at
    t1 = t2 = 0 and the only singularity, t1 + t2 = pi, explicit.  The equality with
    the force-balance form is proven here by SymPy (fu + simplify), not assumed.
    """
    s = independent_split()
    prod = 2 * sp.sin(theta1 / 2) * sp.sin(theta2 / 2) / sp.cos((theta1 + theta2) / 2)
    if sp.simplify(sp.fu(s.alpha_integrand() - prod)) != 0:
        raise ArithmeticError("product form of the independent-split alpha integrand failed")
    return prod


@lru_cache(maxsize=None)
def scattering_tensor() -> dict[str, sp.Expr]:
    """``int dn n_a n_b Psi/(n.n') = A delta_ab + B n'_a n'_b`` for symbolic D.

    Isotropy about n' allows only these two structures.  Two contractions fix A and B:
    the trace (``delta_aa = D``, ``n'.n' = 1``) gives ``D A + B = a0`` and the
    double contraction with n' gives ``A + B = a2``.
    """
    A, B = sp.symbols("A B")
    sol = sp.solve([D * A + B - a0, A + B - a2], [A, B], dict=True)[0]
    return {"A": sp.factor(sol[A]), "B": sp.factor(sol[B])}


@lru_cache(maxsize=None)
def first_moment_tensor() -> sp.Expr:
    """``int dn n_a Psi/(n.n') = C n'_a`` with C from the contraction with n': C = a1."""
    C = sp.Symbol("C")
    return sp.solve(C - a1, C)[0]


def scaled(expr: sp.Expr, variables: tuple, new_vars: tuple) -> sp.Expr:
    """``expr(theta_M * t) / theta_M**2`` with every ``sin(x)`` written ``x sinc(x)``.

    The result is finite and free of underflow as theta_M -> 0 (even at theta_M = 0),
    which is what the numerics need for theta_M = 1e-300.
    """
    e = expr.subs({v: theta_M * nv for v, nv in zip(variables, new_vars)}, simultaneous=True)
    e = e.replace(sp.sin, lambda x: x * sp.sinc(x))
    return sp.factor_terms(sp.expand_mul(e / theta_M ** 2))


def near_half_pi(expr: sp.Expr, var) -> sp.Expr:
    """``expr`` with ``var = pi/2 - u``: cos(var) becomes sin(u), exact near pi/2.

    Deliberately not simplified: simplification recombines the half-angle factors
    into differences that cancel.
    """
    return expr.subs(var, sp.pi / 2 - u)
