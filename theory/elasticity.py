"""Constitutive relations, the identification with isotropic elasticity, and nu.

From the moment hierarchy (hierarchy.py): the zeroth moment gives ``p`` in terms of
``div J``; the closed second moment, solved for ``sigma_ab``, is the constitutive
relation.  It has exactly the form of isotropic elasticity,
``sigma_ab = Lambda delta_ab div u + M (d_a u_b + d_b u_a)``, with J in place of the
displacement u up to a free factor; the Poisson ratio follows from a uniaxial-stress
state in D dimensions.  Nothing here is typed in from the paper: the paper's printed
formulas are kept separately (``paper_*``) to be compared with the derived ones.
"""
from __future__ import annotations

from functools import lru_cache

import sympy as sp

from .hierarchy import S, lam, moment_equation
from .indices import D, coefficients
from .kernel import a0, a2, alpha, beta

sigma_ab, p, divJ = S("sigma_ab"), S("p"), S("divJ")
delta_ab, gradJ_ab, gradJ_ba = S("delta_ab"), S("gradJ_ab"), S("gradJ_ba")
Lam, Mu, nu, e = sp.symbols("Lambda M nu e")


@lru_cache(maxsize=None)
def pressure() -> sp.Expr:
    """p solved from the zeroth moment: p = lam div J / (a0 - 1)."""
    eq = moment_equation(0)
    return sp.solve(eq.lhs - eq.rhs, p)[0]


@lru_cache(maxsize=None)
def constitutive() -> sp.Expr:
    """sigma_ab in terms of grad J (p eliminated), for symbolic D."""
    eq = moment_equation(2)
    sig = sp.solve(eq.lhs - eq.rhs, sigma_ab)[0]
    return sp.expand(sig.subs(p, pressure()))


@lru_cache(maxsize=None)
def lame() -> dict[str, sp.Expr]:
    """Lambda and M of ``sigma = Lambda delta div J + M (grad J + grad J^T)``."""
    c = coefficients(constitutive(), [delta_ab * divJ, gradJ_ab, gradJ_ba])
    if sp.simplify(c[gradJ_ab] - c[gradJ_ba]) != 0:
        raise ArithmeticError("constitutive relation is not symmetric in grad J")
    L, M = sp.factor(c[delta_ab * divJ]), sp.factor(c[gradJ_ab])
    return {"Lambda": L, "M": M, "ratio": sp.factor(sp.simplify(L / M))}


def poisson_from_lame(ratio: sp.Expr, dim=D) -> sp.Expr:
    """nu of isotropic elasticity in ``dim`` dimensions, from Lambda/M.

    Uniaxial stress along axis 1: strain e along it, ``-nu e`` along the other dim-1
    axes; the transverse normal stress ``Lambda tr(eps) + 2 M eps_jj`` must vanish.
    """
    r = sp.Symbol("r")
    tr = e - (dim - 1) * nu * e
    transverse = r * tr + 2 * (-nu * e)  # divided by M
    return sp.simplify(sp.solve(transverse, nu)[0].subs(r, ratio))


@lru_cache(maxsize=None)
def poisson() -> sp.Expr:
    """nu(D, a0, a2) from the identification."""
    return sp.factor(poisson_from_lame(lame()["ratio"]))


@lru_cache(maxsize=None)
def confined_ratio() -> sp.Expr:
    """K0 = sigma_xx / sigma_zz under uniaxial strain (a laterally confined layer).

    A uniform load on a layer infinite (or periodic) sideways: everything depends on the
    depth z alone, J = J_z(z) e_z, so ``div J = d_z J_z`` is the only gradient and the
    constitutive relation gives sigma_xx = Lambda e, sigma_zz = (Lambda + 2 M) e.  This
    is the observable of the simulation that tests nu: in D = 2 it equals nu itself.
    """
    r = lame()["ratio"]
    return sp.factor(sp.simplify(r / (r + 2)))


@lru_cache(maxsize=None)
def poisson_alpha_beta() -> sp.Expr:
    """nu in alpha = a0 - 1, beta = 1 - a2: no 0/0 as both vanish."""
    return sp.factor(sp.simplify(poisson().subs({a0: 1 + alpha, a2: 1 - beta})))


def paper_poisson() -> sp.Expr:
    """The paper's printed formula, kept only to compare with the derived one."""
    return (D - 1 + 3 * a0 - (D + 2) * a2) / ((D - 1) * (D + 1 + a0 - (D + 2) * a2))


@lru_cache(maxsize=None)
def bounds() -> dict[str, sp.Expr]:
    """nu - 1/(D-1) and 3/(D-1) - nu, factored; both >= 0 for alpha, beta >= 0, D > 1."""
    n = poisson_alpha_beta()
    lower = sp.factor(sp.simplify(n - 1 / (D - 1)))
    upper = sp.factor(sp.simplify(3 / (D - 1) - n))
    # Proven for alpha, beta > 0 and D > 1 by the signs of the factors; alpha = beta = 0
    # is the 0/0 point, where nu is defined by continuity (see limits()).
    Dm, ap, bp = sp.symbols("Dm1 alpha_p beta_p", positive=True)
    pos = {D: Dm + 1, alpha: ap, beta: bp}
    ok = all(sp.factor(x.subs(pos)).is_nonnegative for x in (lower, upper))
    return {"lower": 1 / (D - 1), "upper": 3 / (D - 1), "nu_minus_lower": lower,
            "upper_minus_nu": upper, "proven_nonnegative": ok}


@lru_cache(maxsize=None)
def limits() -> dict[str, sp.Expr]:
    """Weak scattering (alpha, beta -> 0 with alpha/beta -> 1) and a0 -> infinity."""
    n = poisson_alpha_beta()
    r = sp.Symbol("r", positive=True)
    homog = sp.simplify(n.subs(alpha, r * beta) - n.subs({alpha: r, beta: 1}))
    weak = sp.factor(sp.limit(n.subs({alpha: r, beta: 1}), r, 1))
    strong = sp.factor(sp.limit(n, alpha, sp.oo))
    return {"weak": weak, "strong": strong, "homogeneous_degree_zero": homog == 0}


def paper_offdiagonal_coefficient() -> sp.Expr:
    """The paper's coefficient of (grad_a J_b + grad_b J_a) for a != b."""
    K1 = 1 / (D * (D + 2))
    return lam * D ** 2 * K1 / ((D * a2 - a0) / (D - 1) - 1)


def paper_diagonal() -> sp.Expr:
    """The paper's sigma_aa (no sum) with d_a J_a written gradJ_ab at a = b."""
    K1 = 1 / (D * (D + 2))
    K2 = 3 * K1
    pref = lam * D / ((D * a2 - a0) / (D - 1) - 1)
    return pref * (D * (K2 - K1) * gradJ_ab
                   + (D * K1 - (a0 - a2) / ((D - 1) * (a0 - 1))) * divJ)
