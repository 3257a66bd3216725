"""The mean-field merging theory against sums and roots computed here independently."""
import math

import mpmath as mp
import numpy as np
import pytest
import sympy as sp

from chainsplit.theory import merging as mg


def _poisson(k, mu):
    return math.exp(-mu) * mu ** k / math.factorial(k)


def _g_direct(mu):
    # outputs per defect summed term by term: none for m = 0, two for m = 1, one for m >= 2
    return sum(_poisson(k, mu) * (0 if k == 0 else 2 if k == 1 else 1) for k in range(80))


@pytest.mark.parametrize("mu", [0.05, 0.4, 1.0, 2.7, 6.0])
def test_outputs_against_the_series(mu):
    assert float(mg.outputs().subs(mg.mu, mu)) == pytest.approx(_g_direct(mu), rel=1e-12)


def test_fixed_point_is_the_root_of_the_direct_balance():
    # the nonzero root of g(mu) - mu, found numerically from the series
    root = mp.findroot(lambda m: _g_direct(float(m)) - float(m), 0.7)
    assert float(mg.fixed_point()) == pytest.approx(float(root), abs=1e-12)
    # and it is stable: the balance changes sign from + to - across it
    assert _g_direct(0.9) - 0.9 > 0 > _g_direct(1.1) - 1.1
    slope = (_g_direct(1 + 1e-6) - (1 + 1e-6) - (_g_direct(1 - 1e-6) - (1 - 1e-6))) / 2e-6
    assert float(mg.stability()) == pytest.approx(slope, rel=1e-6)


def test_fractions_and_mean_incoming():
    free, split, merge = (float(v) for v in mg.fractions())
    assert (free, split) == pytest.approx((_poisson(0, 1.0), _poisson(1, 1.0)), rel=1e-14)
    assert merge == pytest.approx(1 - free - split, rel=1e-14)
    num = sum(k * _poisson(k, 1.0) for k in range(2, 80))
    den = sum(_poisson(k, 1.0) for k in range(2, 80))
    assert float(mg.mean_incoming()) == pytest.approx(num / den, rel=1e-12)


def test_cross_section_and_density():
    assert sp.simplify(mg.cross_section(2) - 2 * mg.a) == 0
    assert sp.simplify(mg.cross_section(3) - sp.pi * mg.a ** 2) == 0
    assert sp.simplify(mg.chain_density().subs(mg.D, 2) - 1 / (2 * mg.a)) == 0


def test_relaxation_length_against_the_ode():
    # integrate d mu/dz = (g - mu)/(c_z lam) from near mu* and read the decay length
    from scipy.integrate import solve_ivp
    cz, lam = 0.9, 17.9
    sol = solve_ivp(lambda z, y: [(_g_direct(y[0]) - y[0]) / (cz * lam)], (0, 200), [1.001], rtol=1e-11, atol=1e-14,
                    dense_output=True)
    d0, d1 = sol.sol(50)[0] - 1, sol.sol(150)[0] - 1
    measured = 100 / math.log(d0 / d1)
    assert float(mg.relaxation_length().subs({mg.c_z: cz, mg.lam: lam})) == pytest.approx(measured, rel=1e-3)


def test_growth_vanishes_at_the_bounded_efficiency():
    for a0 in (1.0, 1.036, 1.5):
        eta = float(mg.bounded_efficiency().subs(mg.a0, a0))
        assert float(mg.growth().subs({mg.mu: 1, mg.a0: a0, mg.eta: eta})) == pytest.approx(0, abs=1e-14)
    # no gain (a0 = 1) needs no loss; without merging partners (mu = 0) it is the linear growth
    assert float(mg.bounded_efficiency().subs(mg.a0, 1)) == pytest.approx(1.0)
    assert sp.simplify(mg.growth().subs(mg.mu, 0) - (mg.a0 - 1)) == 0


def test_derivation_carries_the_merging_steps():
    from chainsplit.theory import derive
    d = derive(2)
    assert d.step("merge_fixed_point").rhs == 1
    assert sp.simplify(d.step("merge_density").rhs - 1 / (2 * mg.a)) == 0


def test_a_state_without_gradients_has_isotropic_stress():
    # by hand, from the closed second moment with grad J = 0:
    # sigma_ab [D (1 - a2) + a0 - 1] / (D (D - 1)) = (a0 - a2) p delta_ab / (D - 1)
    from chainsplit.theory.hierarchy import S
    from chainsplit.theory.indices import D
    from chainsplit.theory.kernel import a0, a2
    coef = sp.simplify(mg.uniform_stress() / S("delta_ab"))
    assert S("delta_ab") not in coef.free_symbols      # isotropic: sigma_xx = sigma_zz, no shear
    rng = np.random.default_rng(8)
    for d, x0, x2 in zip(rng.integers(2, 6, 10), rng.uniform(1.0, 3.0, 10), rng.uniform(0.2, 0.99, 10)):
        want = d * (x0 - x2) / (d * (1 - x2) + x0 - 1)
        assert float(coef.subs({D: int(d), a0: x0, a2: x2})) == pytest.approx(want, rel=1e-12)
