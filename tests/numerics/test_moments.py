"""Moments and nu against closed forms and independent integrals; hard cases."""
import math

import mpmath as mp
import numpy as np
import pytest

from chainsplit.numerics.fastpath import nu_curve
from chainsplit.numerics.user_laws import symmetric_law
from chainsplit.numerics.moments import moments
from chainsplit.numerics.poisson import nu

from . import references as ref

HARD_SMALL = ["1e-300", "1e-12", "1e-6"]
HARD_BIG = ["pi/2 - 1e-6", "pi/2 - 1e-12", "pi/2 - 1e-15"]
ORDINARY = ["5deg", "30deg", "0.9", "1.3"]


def _close(x, y, digits):
    with mp.workdps(digits + 20):
        return abs(x - y) <= abs(y) * mp.mpf(10) ** (-digits)


def _exact(text):
    # the reference needs the exact angle; sympy evaluates 'pi/2 - 1e-15' exactly
    from chainsplit.numerics.angles import parse_angle
    return parse_angle(text).mpf(400)


@pytest.mark.parametrize("th", HARD_SMALL + ORDINARY + HARD_BIG)
@pytest.mark.parametrize("dim", [2, 3])
def test_uniform_angle_closed_form(th, dim):
    a, b = ref.uniform_angle(_exact(th), 30)
    m = moments("symmetric-uniform-angle", th, dim, digits=20)
    assert _close(m.alpha, a, 20) and _close(m.beta, b, 20)
    assert _close(nu("symmetric-uniform-angle", th, dim, 20).nu, ref.nu(dim, a, b), 20)


@pytest.mark.parametrize("th", HARD_SMALL + ORDINARY + HARD_BIG)
def test_uniform_cap_3d_closed_form(th):
    a, b = ref.uniform_cap_3d(_exact(th), 30)
    m = moments("symmetric-uniform-cap", th, 3, digits=20)
    assert _close(m.alpha, a, 20) and _close(m.beta, b, 20)


@pytest.mark.parametrize("th", ["1e-6", "30deg", "1.2", "1.5", "pi/2 - 1e-6"])
def test_independent_angles_references(th):
    x = _exact(th)
    m = moments("independent-angles", th, 2, digits=15)
    assert _close(m.alpha, ref.independent_alpha(x, 20), 15)
    if x < 1.5:  # 2-D tanh-sinh in the original angles is the slow, independent check
        assert _close(m.beta, ref.independent_beta(x, 18), 15)


def test_independent_angles_finite_at_half_pi():
    m = moments("independent-angles", "pi/2", 2, digits=15)
    assert not m.diverges and mp.isfinite(m.a0)
    assert _close(m.alpha, ref.independent_alpha(_exact("pi/2"), 20), 15)
    # continuity: pi/2 - 1e-15 agrees with pi/2 to ~1e-14 (alpha moves like delta log delta)
    near = moments("independent-angles", "pi/2 - 1e-15", 2, digits=15)
    assert abs(near.alpha - m.alpha) < 1e-12


def test_high_precision_near_half_pi():
    th = "pi/2 - 1e-100"
    a, b = ref.uniform_angle(_exact(th), 60)
    r = nu("symmetric-uniform-angle", th, 2, 50)
    assert _close(r.nu, ref.nu(2, a, b), 50)


@pytest.mark.parametrize("law", ["symmetric-uniform-angle", "symmetric-uniform-cap"])
@pytest.mark.parametrize("dim", [2, 3])
def test_limits_at_ends(law, dim):
    with mp.workdps(50):
        weak, strong = mp.mpf(dim + 5) / ((dim + 3) * (dim - 1)), mp.mpf(3) / (dim - 1)
    assert _close(nu(law, 0, dim, 30).nu, weak, 30)
    r = nu(law, "pi/2", dim, 30)
    assert r.moments.diverges and _close(r.nu, strong, 30)


def test_user_law_with_finite_a0_at_half_pi():
    # density cos(theta): a0 = <1/cos> = int 1 / int cos = (pi/2)/1 finite at theta_M = pi/2
    law = symmetric_law("cosine", "cos(theta)")
    assert not law.diverges_at_half_pi(2)
    m = moments(law, "pi/2", 2, digits=20)
    with mp.workdps(40):
        half_pi, quarter_pi = mp.pi / 2, mp.pi / 4
    assert _close(m.a0, half_pi, 20)
    assert _close(m.a2, quarter_pi, 20)  # int cos^2 / int cos


@pytest.mark.parametrize("law", ["symmetric-uniform-angle", "independent-angles"])
def test_more_digits_never_change_digits_given(law):
    th = "0.7"
    ref60 = nu(law, th, 2, 40).nu
    for n in (5, 10, 15, 22, 30):
        given = mp.nstr(nu(law, th, 2, n).nu, n, strip_zeros=False)
        assert given == mp.nstr(ref60, n, strip_zeros=False), n


def test_monotone_no_wiggles_near_ends():
    for law, dim in (("symmetric-uniform-angle", 2), ("symmetric-uniform-cap", 3), ("independent-angles", 2)):
        small = np.geomspace(1e-8, 1e-1, 300)
        big = math.pi / 2 - np.geomspace(1e-1, 1e-15, 300)
        for grid in (small, big):
            v = nu_curve(law, grid, dim)
            assert np.all(np.diff(v) >= -1e-15), law


@pytest.mark.parametrize("law,dim", [("symmetric-uniform-angle", 2), ("symmetric-uniform-angle", 3),
                                     ("symmetric-uniform-cap", 3), ("independent-angles", 2)])
def test_fast_path_against_mpmath(law, dim):
    grid = np.concatenate([[0.0, 1e-300, 1e-6], np.linspace(0.01, 1.55, 9),
                           math.pi / 2 - np.array([1e-6, 1e-12, 1e-15]), [math.pi / 2]])
    fast = nu_curve(law, grid, dim)
    for x, f in zip(grid, fast):
        exact = nu(law, float(x), dim, 20).nu
        assert abs(f - exact) <= 1e-13 * exact, x


@pytest.mark.parametrize("bad,match", [(dict(theta_max=-0.1), "theta_max"), (dict(theta_max=1.6), "theta_max"),
                                       (dict(theta_max=float("nan")), "theta_max"), (dict(dim=1), "dim"),
                                       (dict(digits=0), "digits"), (dict(law="nope"), "law")])
def test_bad_input(bad, match):
    kw = dict(law="symmetric-uniform-angle", theta_max=0.5, dim=2, digits=15) | bad
    with pytest.raises(ValueError, match=match):
        nu(**kw)


def test_fast_path_bad_input():
    with pytest.raises(ValueError, match="theta_max"):
        nu_curve("symmetric-uniform-angle", [0.1, 2.0])
    with pytest.raises(ValueError, match="dim"):
        nu_curve("symmetric-uniform-angle", [0.1], dim=1)
