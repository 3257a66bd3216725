"""The large-scale limit of the mean field (theory.merging_hydro) against numbers computed
here independently: rotated matrices, plane waves, quadrature and finite differences."""
import math

import numpy as np
import pytest
import sympy as sp
from scipy import integrate

from chainsplit.theory import merging_hydro as h

RNG = np.random.default_rng(20261224)


def _family_numeric(Kv, pv, phi):
    # p [K I + (1 - K) e e^T] with e the vertical turned by phi toward x (2-D, coordinates x, z)
    e = np.array([math.sin(phi), math.cos(phi)])
    return pv * (Kv * np.eye(2) + (1 - Kv) * np.outer(e, e))


def test_linear_stress_is_the_derivative_of_the_turned_and_scaled_state():
    Kv, pv = 0.18, 1.3
    lin = h.linear_stress(2)
    dp, phi = sp.Symbol("dp"), sp.symbols("phi_1:2", real=True)[0]
    d = 1e-6
    # central differences of the numeric family, in p and in phi
    d_dp = (_family_numeric(Kv, pv + d, 0) - _family_numeric(Kv, pv - d, 0)) / (2 * d)
    d_dphi = (_family_numeric(Kv, pv, d) - _family_numeric(Kv, pv, -d)) / (2 * d)
    got = np.array(lin.subs({h.K: Kv, h.p: pv}).applyfunc(lambda v: sp.diff(v, dp)).tolist(), float)
    np.testing.assert_allclose(got, d_dp, atol=1e-8)
    got = np.array(lin.subs({h.K: Kv, h.p: pv}).applyfunc(lambda v: sp.diff(v, phi)).tolist(), float)
    np.testing.assert_allclose(got, d_dphi, atol=1e-8)


@pytest.mark.parametrize("dim", [2, 3, 4])
def test_dispersion_is_a_travelling_pair_in_every_dimension(dim):
    roots = h.dispersion(dim)
    pair = [r for r in roots if r != 0]
    assert len(pair) == 2
    for r in pair:
        assert sp.simplify(r ** 2 + h.K * h.k ** 2) == 0      # s^2 = -K k^2
    assert roots.count(0) == (1 if dim >= 3 else 0)           # the static transverse shear


def test_dispersion_roots_solve_force_balance_numerically():
    # the 2-D balance written out by hand: s dp + i k (1 - K) p phi = 0, s (1 - K) p phi + i k K dp = 0
    Kv, pv, kv = 0.3, 2.0, 0.7
    for r in h.dispersion(2):
        sv = complex(r.subs({h.K: Kv, h.k: kv}))
        m = np.array([[sv, 1j * kv * (1 - Kv) * pv], [1j * kv * Kv, sv * (1 - Kv) * pv]])
        assert abs(np.linalg.det(m)) < 1e-12


def test_wave_equation_vanishes_on_waves_along_the_characteristics():
    we = h.wave_equation()
    szz = sp.Function("sigma_zz")(h.x, h.z)
    Kv = sp.Rational(9, 50)
    for sol in (sp.cos(3 * (h.x - sp.sqrt(Kv) * h.z)), sp.exp(-(h.x + sp.sqrt(Kv) * h.z) ** 2)):
        val = we.subs(h.K, Kv).subs(szz, sol).doit()
        assert sp.simplify(val) == 0
    # and not on a wave along another slope
    val = we.subs(h.K, Kv).subs(szz, sp.cos(h.x - h.z / 2)).doit()
    assert sp.simplify(val) != 0


@pytest.mark.parametrize("Kv", RNG.uniform(0.02, 0.95, 4))
def test_mohr_coulomb_characteristics_have_slope_sqrt_k(Kv):
    phi = math.asin(float(h.friction_angle()["sin_phi"].subs(h.K, Kv)))
    assert math.tan(math.pi / 4 - phi / 2) ** 2 == pytest.approx(Kv, rel=1e-12)
    assert float(h.friction_angle()["slope_squared"].subs(h.K, Kv)) == pytest.approx(Kv, rel=1e-12)
    assert float(h.friction_angle()["tan_half_phi"].subs(h.K, Kv)) == pytest.approx(math.tan(phi / 2), rel=1e-12)


def test_overload_profile_is_the_inverse_transform_of_the_two_modes():
    cv, dv, zv = 0.42, 1.7, 9.0
    g = sp.lambdify(h.x, h.overload_profile().subs({h.c: cv, h.Dh: dv, h.z: zv}))
    total = integrate.quad(g, -200, 200, limit=400)[0]
    assert total == pytest.approx(1.0, abs=1e-10)      # the whole vertical force
    for xv in (0.0, 2.5, -6.0):
        # (1 / 2 pi) int cos(c k z) exp(-D k^2 z) cos(k x) dk, by quadrature
        num = integrate.quad(lambda q: math.cos(cv * q * zv) * math.exp(-dv * q * q * zv) * math.cos(q * xv),
                             -40, 40, limit=400)[0] / (2 * math.pi)
        assert float(g(xv)) == pytest.approx(num, rel=1e-9)
    var = integrate.quad(lambda v: v * v * g(v), -200, 200, limit=400)[0]
    assert var == pytest.approx((cv * zv) ** 2 + 2 * dv * zv, rel=1e-9)


def test_crossover_depth_separates_one_peak_from_two():
    cv, dv = 0.45, 2.2
    zs = float(h.crossover_depth().subs({h.c: cv, h.Dh: dv}))
    prof = h.overload_profile().subs({h.c: cv, h.Dh: dv})
    for factor, sign in ((0.9, -1), (1.1, +1)):
        g = sp.lambdify(h.x, prof.subs(h.z, factor * zs))
        e = 1e-3
        curvature = (g(e) - 2 * g(0.0) + g(-e)) / e ** 2
        assert math.copysign(1, curvature) == sign    # a maximum above z*, a minimum below


def test_hoop_stress_of_the_local_state_is_at_least_k():
    """theta-hat . sigma . theta-hat of the state turned numerically (its axis at psi from the
    radius, the radius itself at a random angle alpha from the vertical), against the
    derived K + (1 - K) sin^2 psi; its least value is K, so sigma_thetatheta = 0 needs p = 0."""
    hoop, psi = h.hoop_stress()
    f = sp.lambdify((h.K, psi), hoop)
    for Kv, ps, alpha in RNG.uniform((0.05, -1.5, -1.0), (0.95, 1.5, 1.0), size=(6, 3)):
        r_hat = np.array([math.sin(alpha), math.cos(alpha)])
        t_hat = np.array([math.cos(alpha), -math.sin(alpha)])
        e = math.cos(ps) * r_hat + math.sin(ps) * t_hat
        sig = Kv * np.eye(2) + (1 - Kv) * np.outer(e, e)
        assert float(f(Kv, ps)) == pytest.approx(float(t_hat @ sig @ t_hat), rel=1e-12)
        assert float(f(Kv, ps)) >= Kv - 1e-15
    assert float(f(0.3, 0.0)) == pytest.approx(0.3)
