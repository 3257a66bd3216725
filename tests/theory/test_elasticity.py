"""Constitutive relations, nu, its bounds and limits; explicit-component cross-checks."""
import random

import pytest
import sympy as sp

from chainsplit.theory import components, elasticity as el
from chainsplit.theory.hierarchy import S
from chainsplit.theory.indices import D
from chainsplit.theory.kernel import a0, a2, alpha, beta


def test_poisson_equals_paper_formula():
    assert sp.simplify(el.poisson() - el.paper_poisson()) == 0


def test_poisson_cancellation_free_form():
    # docs/physics.md §2, typed here as the independent statement to check against
    notes = (3 * alpha + (D + 2) * beta) / ((D - 1) * (alpha + (D + 2) * beta))
    assert sp.simplify(el.poisson_alpha_beta() - notes) == 0


def test_poisson_at_random_points():
    rng = random.Random(7)
    f_derived = sp.lambdify((D, a0, a2), el.poisson())
    f_paper = sp.lambdify((D, a0, a2), el.paper_poisson())
    for _ in range(50):
        d, x0, x2 = rng.choice([2, 3, 4, 7]), 1 + rng.random() * 5, rng.random()
        assert f_derived(d, x0, x2) == pytest.approx(f_paper(d, x0, x2), rel=1e-12)


def test_bounds():
    b = el.bounds()
    assert b["proven_nonnegative"]
    assert sp.simplify(b["nu_minus_lower"] - 2 * alpha / ((D - 1) * (alpha + (D + 2) * beta))) == 0
    rng = random.Random(3)
    f = sp.lambdify((D, alpha, beta), el.poisson_alpha_beta())
    for _ in range(200):
        d, x, y = rng.choice([2, 3, 5]), rng.expovariate(1), rng.expovariate(1)
        assert 1 / (d - 1) - 1e-14 <= f(d, x, y) <= 3 / (d - 1) + 1e-14


def test_limits():
    lim = el.limits()
    assert lim["homogeneous_degree_zero"]
    assert sp.simplify(lim["weak"] - (D + 5) / ((D + 3) * (D - 1))) == 0
    assert sp.simplify(lim["strong"] - 3 / (D - 1)) == 0
    assert lim["weak"].subs(D, 3) == sp.Rational(2, 3)
    assert lim["weak"].subs(D, 2) == sp.Rational(7, 5)


def test_pressure_and_paper_constitutive_forms():
    sig = el.constitutive()
    lam = sp.Symbol("lam", positive=True)
    assert sp.simplify(el.pressure() - lam * S("divJ") / (a0 - 1)) == 0
    c = el.lame()
    assert sp.simplify(c["M"] - el.paper_offdiagonal_coefficient()) == 0
    diag = sig.subs(S("gradJ_ba"), S("gradJ_ab"))
    assert sp.simplify(diag.subs(S("delta_ab"), 1) - el.paper_diagonal()) == 0


@pytest.mark.parametrize("dim", [2, 3])
def test_explicit_components(dim):
    ex = components.constitutive_explicit(dim)
    sig, J, x = ex["sigma"], ex["J"], ex["x"]
    lm = {k: v.subs(D, dim) for k, v in el.lame().items()}
    div = sum(sp.diff(J[d], x[d]) for d in range(dim))
    for a_ in range(dim):
        for b_ in range(dim):
            expected = (lm["Lambda"] * div * (1 if a_ == b_ else 0)
                        + lm["M"] * (sp.diff(J[b_], x[a_]) + sp.diff(J[a_], x[b_])))
            assert sp.simplify(sig[a_, b_] - expected) == 0, (a_, b_)
    assert sp.simplify(ex["nu"] - el.poisson().subs(D, dim)) == 0


def test_confined_ratio_is_the_classical_k0():
    # classical isotropic elasticity under uniaxial strain: K0 = nu / (1 - (D - 2) nu),
    # that is nu in 2-D and nu / (1 - nu) in 3-D
    nu = el.poisson()
    assert sp.simplify(el.confined_ratio() - nu / (1 - (D - 2) * nu)) == 0
    assert sp.simplify((el.confined_ratio() - nu).subs(D, 2)) == 0
