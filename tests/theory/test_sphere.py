"""Sphere moments for symbolic D against direct integration in hyperspherical coordinates."""
from itertools import combinations_with_replacement

import pytest
import sympy as sp

from chainsplit.theory import components, sphere
from chainsplit.theory.indices import D, component


@pytest.mark.parametrize("k", [0, 1, 2, 3, 4])
def test_normalization_is_rising_product(k):
    # closed form D (D+2) ... (D+2k-2), from docs/physics.md §3
    expected = sp.Mul(*[D + 2 * j for j in range(k)])
    assert sp.simplify(sphere.normalization(k) - expected) == 0


@pytest.mark.parametrize("dim", [2, 3, 4])
@pytest.mark.parametrize("rank", [2, 4, 6])
def test_moments_match_direct_integration(dim, rank):
    labels = tuple(f"i{j}" for j in range(rank))
    m = sphere.moment(labels)
    for combo in combinations_with_replacement(range(dim), rank):
        symbolic = component(m, dict(zip(labels, combo))).subs(D, dim)
        direct = components.moment_component(combo, dim)
        assert sp.simplify(symbolic - direct) == 0, (dim, combo)


@pytest.mark.parametrize("dim", [2, 3])
def test_odd_moments_vanish(dim):
    assert sphere.moment(("a", "b", "c")).terms == {}
    assert components.moment_component((0, 0, 1), dim) == 0
    assert components.moment_component((0,), dim) == 0


def test_gamma_constants():
    g = sphere.gamma_tensor()
    assert sp.simplify(g["K1"] - 1 / (D * (D + 2))) == 0
    assert sp.simplify(g["K2"] - 3 * g["K1"]) == 0
    # trace over the first pair: <n.n n_c n_d> = delta_cd / D
    assert sp.simplify(g["trace"] - sp.Symbol("delta_cd") / D) == 0


@pytest.mark.parametrize("dim", [2, 3, 4])
def test_paper_written_gamma_is_same_tensor(dim):
    g = sphere.gamma_tensor()
    K1, K2 = g["K1"].subs(D, dim), g["K2"].subs(D, dim)
    direct = components.gamma_array(dim)
    for idx, val in direct.items():
        assert sp.simplify(sphere.paper_gamma_component(*idx, K1, K2) - val) == 0, idx
