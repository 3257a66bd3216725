"""Force balance, the moment integrands and the scattering tensor."""
import random

import mpmath as mp
import pytest
import sympy as sp

from chainsplit.theory import components, kernel
from chainsplit.theory.indices import D

SPLITS = [kernel.symmetric_split, kernel.independent_split]


@pytest.mark.parametrize("make", SPLITS)
def test_a1_is_one_and_transverse_balance(make):
    s = make()
    assert sp.simplify(s.moment_integrand(1) - 1) == 0
    assert sp.simplify(s.transverse_balance()) == 0


def _random_points(s, n=20, lo=0.01, hi=1.5):
    rng = random.Random(1)
    for _ in range(n):
        yield {v: sp.Float(rng.uniform(lo, hi), 30) for v in s.variables}


@pytest.mark.parametrize("make", SPLITS)
def test_alpha_beta_integrands_are_a0_minus_1_and_1_minus_a2(make):
    s = make()
    da = s.alpha_integrand() - (s.moment_integrand(0) - 1)
    db = s.beta_integrand() - (1 - s.moment_integrand(2))
    for pt in _random_points(s):
        assert abs(sp.N(da.subs(pt), 25)) < 1e-20
        assert abs(sp.N(db.subs(pt), 25)) < 1e-20


def test_independent_alpha_product_form():
    # 2 sin(t1/2) sin(t2/2) / cos((t1+t2)/2), derived by hand from sin sum identities
    s = kernel.independent_split()
    t1, t2 = s.variables
    prod = 2 * sp.sin(t1 / 2) * sp.sin(t2 / 2) / sp.cos((t1 + t2) / 2)
    for pt in _random_points(s):
        assert abs(sp.N((s.alpha_integrand() - prod).subs(pt), 25)) < 1e-20


def test_symmetric_moments_are_force_weighted():
    s = kernel.symmetric_split()
    th = s.variables[0]
    assert sp.simplify(s.moment_integrand(0) - 1 / sp.cos(th)) == 0
    assert sp.simplify(s.moment_integrand(2) - sp.cos(th)) == 0  # <cos>, not <cos^2>


@pytest.mark.parametrize("make", SPLITS)
def test_scaled_integrands_finite_at_zero_and_equal_elsewhere(make):
    s = make()
    nv = (kernel.t,) if len(s.variables) == 1 else (kernel.t1, kernel.t2)
    for integ in (s.alpha_integrand(), s.beta_integrand()):
        sc = kernel.scaled(integ, s.variables, nv)
        f = sp.lambdify((kernel.theta_M, *nv), sc, "mpmath")
        g = sp.lambdify(s.variables, integ, "mpmath")
        with mp.workdps(30):
            for th in (mp.mpf("0.7"), mp.mpf("1e-200")):
                ts = [mp.mpf("0.3"), mp.mpf("0.8")][: len(nv)]
                if th > 1e-10:
                    assert abs(f(th, *ts) - g(*[th * x for x in ts]) / th ** 2) < mp.mpf(10) ** -25
                assert mp.isfinite(f(th, *ts)) and f(th, *ts) > 0
            assert mp.isfinite(f(0, *[mp.mpf("0.5")] * len(nv)))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("make", SPLITS)
def test_scattering_tensor_against_explicit_children(dim, make):
    s = make()
    T = components.scattering_tensor_explicit(s, dim)
    st = kernel.scattering_tensor()
    a0v, a2v = s.moment_integrand(0), s.moment_integrand(2)
    A = st["A"].subs({D: dim, kernel.a0: a0v, kernel.a2: a2v})
    B = st["B"].subs({D: dim, kernel.a0: a0v, kernel.a2: a2v})
    expected = A * sp.eye(dim)
    expected[dim - 1, dim - 1] += B
    for pt in _random_points(s, n=5):
        diff = (T - expected).subs(pt)
        assert max(abs(sp.N(x, 25)) for x in diff) < 1e-20
