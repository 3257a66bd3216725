"""The same derivation with explicit components, for D = 2, 3 (and sphere checks, D = 4).

Everything here uses explicit coordinates: sphere averages by integration in
hyperspherical coordinates, the scattering tensor by averaging actual children over
the azimuth of the split plane, and the constitutive law by solving the component
equations.  It is an independent check of the symbolic-D derivation.
"""
from __future__ import annotations

from functools import lru_cache
from itertools import product

import sympy as sp

from . import kernel

_phi = sp.symbols("phi0:4", real=True)


def _hyperspherical(dim: int) -> tuple[list[sp.Expr], sp.Expr, list[tuple]]:
    """n(angles), the unnormalized measure, and the angle ranges on S^(dim-1)."""
    if dim < 2:
        raise ValueError(f"dim must be >= 2, got {dim}")
    ang = _phi[: dim - 1]
    n, s = [], sp.S.One
    for k in range(dim - 1):
        n.append(s * sp.cos(ang[k]))
        s = s * sp.sin(ang[k])
    n.append(s)
    measure = sp.Mul(*[sp.sin(ang[k]) ** (dim - 2 - k) for k in range(dim - 2)])
    ranges = [(ang[k], 0, sp.pi) for k in range(dim - 2)] + [(ang[-1], 0, 2 * sp.pi)]
    return n, measure, ranges


@lru_cache(maxsize=None)
def sphere_average(exponents: tuple[int, ...]) -> sp.Expr:
    """The sphere average of n_1^k1 n_2^k2 (one exponent per axis) on S^(D-1), by direct
    integration (D = len(exponents))."""
    dim = len(exponents)
    n, measure, ranges = _hyperspherical(dim)
    mono = sp.Mul(*[x ** k for x, k in zip(n, exponents)])

    def integrate(expr):
        # the integrand factorizes angle by angle: integrate each factor on its own
        out = sp.S.One
        for var, lo, hi in ranges:
            part = sp.Mul(*[f for f in sp.Mul.make_args(sp.powsimp(expr)) if var in f.free_symbols])
            out *= sp.integrate(part, (var, lo, hi))
        return out

    return sp.nsimplify(integrate(mono * measure) / integrate(measure))


def moment_component(indices: tuple[int, ...], dim: int) -> sp.Expr:
    """The sphere average of n_i1 n_i2 (any number of explicit indices in 0..dim-1)."""
    exps = [0] * dim
    for i in indices:
        exps[i] += 1
    return sphere_average(tuple(exps))


def gamma_array(dim: int) -> dict[tuple[int, ...], sp.Expr]:
    """All components of Gamma_abcd by direct integration."""
    return {idx: moment_component(idx, dim) for idx in product(range(dim), repeat=4)}


def scattering_tensor_explicit(split: kernel.PlanarSplit, dim: int) -> sp.Matrix:
    """``E_azimuth[sum_i w_i n_i n_i^T]`` for fixed split angles, n' = e_last.

    The split plane contains n' and a transverse unit vector averaged uniformly over
    its directions (for dim = 3, an azimuth; for dim = 2 the two sides).
    """
    if dim == 2:
        transverse = [(sp.Matrix([1, 0]), sp.Rational(1, 2)), (sp.Matrix([-1, 0]), sp.Rational(1, 2))]
    elif dim == 3:
        ph = sp.Symbol("azimuth")
        transverse = [(sp.Matrix([sp.cos(ph), sp.sin(ph), 0]), ph)]
    else:
        raise ValueError(f"dim must be 2 or 3, got {dim}")
    ez = sp.Matrix([0] * (dim - 1) + [1])
    total = sp.zeros(dim, dim)
    for tv, weight in transverse:
        for w, ang, side in zip(split.weights, split.angles, (1, -1)):
            ni = side * sp.sin(ang) * tv + sp.cos(ang) * ez
            term = w * ni * ni.T
            if dim == 3:
                term = term.applyfunc(lambda x: sp.integrate(x, (weight, 0, 2 * sp.pi)) / (2 * sp.pi))
            else:
                term = term * weight
            total += term
    return total.applyfunc(sp.simplify)


def constitutive_explicit(dim: int) -> dict[str, sp.Expr]:
    """Solve the closed second-moment equation component by component.

    ``lam D sum_{cd} Gamma_abcd d_c J_d = A p delta_ab + (B - 1) sigma_ab / D`` with
    ``lam div J = (a0 - 1) p``; J_d are arbitrary functions of the coordinates.
    Returns sigma as a matrix and nu from a uniaxial-stress displacement.
    """
    x = sp.symbols(f"x0:{dim}", real=True)
    J = [sp.Function(f"J{d}")(*x) for d in range(dim)]
    lam, a0 = sp.Symbol("lam", positive=True), kernel.a0
    G = gamma_array(dim)
    st = {k: v.subs(sp.Symbol("D", positive=True), dim) for k, v in kernel.scattering_tensor().items()}
    div = sum(sp.diff(J[d], x[d]) for d in range(dim))
    p = lam * div / (a0 - 1)
    sig = sp.zeros(dim, dim)
    for a_, b_ in product(range(dim), repeat=2):
        lhs = lam * dim * sum(G[(a_, b_, c, d)] * sp.diff(J[d], x[c]) for c in range(dim) for d in range(dim))
        s = sp.Symbol("s")
        eq = lhs - (st["A"] * p * (1 if a_ == b_ else 0) + (st["B"] - 1) * s / dim)
        sig[a_, b_] = sp.simplify(sp.solve(eq, s)[0])
    # uniaxial stress: u_0 = e x_0, u_j = -nu e x_j; require sigma_11 = 0
    e, nu = sp.symbols("e nu")
    disp = {J[0]: e * x[0], **{J[j]: -nu * e * x[j] for j in range(1, dim)}}
    s11 = sig[1, 1].subs(disp).doit()
    return {"sigma": sig, "J": J, "x": x, "nu": sp.factor(sp.solve(s11, nu)[0])}
