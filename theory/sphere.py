"""Isotropic moment tensors of the normalized measure on the unit sphere S^(D-1).

The rank-2k moment ``<n_i1 ... n_i2k>`` is derived, not typed in: it is isotropic and
fully symmetric, so it is ``c_k`` times the sum over pairings of Kronecker deltas; the
normalization ``<(n.n)^k> = 1`` fixes ``c_k`` by contracting every pair, which the index
algebra evaluates for symbolic D.  Odd moments vanish by the symmetry n -> -n.
"""
from __future__ import annotations

from functools import lru_cache

import sympy as sp

from .indices import IExpr, component, const, delta, pairing_sum, reduce


@lru_cache(maxsize=None)
def normalization(k: int) -> sp.Expr:
    """Full contraction of the rank-2k pairing sum, a polynomial in D.

    Parameters
    ----------
    k : int, >= 0
        Half the rank.

    Returns
    -------
    sympy.Expr
        ``sum over pairings`` contracted with ``delta_{i1 i2} ... delta_{i2k-1 i2k}``;
        factors as D (D+2) ... (D+2k-2).
    """
    if k < 0:
        raise ValueError(f"k must be >= 0, got {k}")
    idx = tuple(f"i{j}" for j in range(2 * k))
    contractor = const(1)
    for j in range(k):
        contractor = contractor * delta(idx[2 * j], idx[2 * j + 1])
    full = reduce(pairing_sum(idx) * contractor).to_sympy()
    return sp.factor(full)


def moment(idx: tuple[str, ...]) -> IExpr:
    """The sphere average of the product of the n_a over the indices ``idx``, as an index expression.

    Parameters
    ----------
    idx : tuple of str
        Index labels (may repeat: repeated labels are summed after reduction).
    """
    if len(idx) % 2:
        return IExpr()
    k = len(idx) // 2
    return pairing_sum(tuple(idx)).scale(1 / normalization(k))


def moment_coefficient(k: int) -> sp.Expr:
    """``c_k``: the coefficient of each pairing in the rank-2k moment."""
    return sp.factor(1 / normalization(k))


@lru_cache(maxsize=None)
def gamma_tensor() -> dict[str, sp.Expr]:
    """The paper's Gamma_{abcd} = <n_a n_b n_c n_d>, K1 and K2, for symbolic D.

    Returns
    -------
    dict
        ``K1``: coefficient of each pairing (component Gamma_1122 = Gamma_1212);
        ``K2``: the component Gamma_1111 = 3 K1 (the three pairings coincide);
        ``trace``: Gamma_aacd as a multiple of delta_cd.
    """
    g = moment(("a", "b", "c", "d"))
    k1 = sp.factor(component(g, dict(a=1, b=1, c=2, d=2)))
    k2 = sp.factor(component(g, dict(a=1, b=1, c=1, d=1)))
    trace = reduce(moment(("a", "a", "c", "d"))).to_sympy()
    return {"K1": k1, "K2": k2, "trace": trace}


def paper_gamma_component(a: int, b: int, c: int, d: int, K1, K2) -> sp.Expr:
    """The paper's written form of Gamma with (1 - delta) factors, one component.

    Indices are explicit integers; the paper says repeated indices are not summed here.
    """
    dl = lambda i, j: 1 if i == j else 0  # noqa: E731
    return (K1 * (dl(a, b) * dl(c, d) * (1 - dl(a, c))
                  + (1 - dl(a, b)) * (dl(a, c) * dl(b, d) + dl(a, d) * dl(b, c)))
            + K2 * dl(a, b) * dl(a, c) * dl(a, d))
