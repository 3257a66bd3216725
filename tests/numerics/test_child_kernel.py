"""The single-child kernel K(n.n') of every law against the law's moments by quadrature.

The moments come from ``moments()`` (their own changes of variable and integrands); the
kernel's integrals are done here by plain mpmath quadrature over the sphere, so the two
computations share nothing but the law's density.
"""
import math

import mpmath as mp
import numpy as np
import pytest

from chainsplit.numerics.child_kernel import sphere_area
from chainsplit.numerics.laws import LAWS, get_law
from chainsplit.numerics.user_laws import symmetric_law
from chainsplit.numerics.moments import moments


def _kernel_moments(kern, thm, digits=12):
    """int K (n.n')^k dn for k = 0, 1, 2 at ``digits`` digits (polar density k(gamma))."""
    with mp.workdps(digits + 5):
        t = mp.mpf(thm)
        return [mp.quad(lambda g: kern.polar_mp(g) * mp.cos(g) ** k, [0, t]) for k in range(3)]


CASES = [(name, dim, th) for name in sorted(LAWS) for dim in (2, 3) for th in ("20deg", "60deg")]


@pytest.mark.parametrize("name,dim,th", CASES)
def test_kernel_moments_are_a0_a1_a2(name, dim, th):
    law = get_law(name)
    kern = law.kernel(th, dim)
    m = moments(law, th, dim, 15)
    k0, k1, k2 = _kernel_moments(kern, float(kern.theta_max))
    # tolerance 1e-9: far above both quadratures' error estimates (1e-15 and below)
    assert abs(k0 - m.a0) < 1e-9 and abs(k1 - 1) < 1e-9 and abs(k2 - m.a2) < 1e-9


@pytest.mark.parametrize("dim", [2, 3])
def test_solid_angle_form_integrates_over_the_sphere(dim):
    # K per unit solid angle, integrated with the measure |S^(D-2)| sin^(D-2) g dg, in
    # double precision (the numpy path), against the mpmath moments
    law = get_law("symmetric-uniform-cap")
    kern = law.kernel("50deg", dim)
    x, w = np.polynomial.legendre.leggauss(200)
    thm = math.radians(50)
    g = (x + 1) / 2 * thm
    meas = sphere_area(dim - 2) * np.sin(g) ** (dim - 2) * w * thm / 2
    m = moments(law, "50deg", dim, 15)
    assert abs(np.sum(kern.solid(g) * meas) - float(m.a0)) < 1e-12
    assert abs(np.sum(kern.solid(g) * np.cos(g) ** 2 * meas) - float(m.a2)) < 1e-12


def test_closed_forms_of_the_built_in_kernels():
    # 2-D uniform angle: K(d) = 1/(2 theta_M cos d) per unit angle, on d in [-theta_M, theta_M];
    # independent angles: k(g) = (2 / theta_M^2) (theta_M cos g - sin g log(sin(g + theta_M) / sin g))
    # (from sin t = sin(g + t) cos g - cos(g + t) sin g, integrated by hand)
    thm = math.radians(40)
    g = np.linspace(0.01, thm - 0.01, 7)
    ua = get_law("symmetric-uniform-angle").kernel("40deg", 2)
    np.testing.assert_allclose(ua.solid(g), 1 / (2 * thm * np.cos(g)), rtol=1e-13)
    ia = get_law("independent-angles").kernel("40deg", 2)
    exact = 2 / thm ** 2 * (thm * np.cos(g) - np.sin(g) * np.log(np.sin(g + thm) / np.sin(g)))
    np.testing.assert_allclose(ia.polar(g), exact, rtol=1e-12)
    with mp.workdps(30):
        ex = 2 / mp.radians(40) ** 2 * (mp.radians(40) * mp.cos(mp.mpf("0.3"))
                                        - mp.sin(mp.mpf("0.3")) * mp.log(mp.sin(mp.mpf("0.3") + mp.radians(40))
                                                                         / mp.sin(mp.mpf("0.3"))))
        assert abs(ia.polar_mp(mp.mpf("0.3")) - ex) < mp.mpf(10) ** -25
    # 3-D uniform angle: K = 1/(2 pi theta_M sin g cos g) per unit solid angle
    u3 = get_law("symmetric-uniform-angle").kernel("40deg", 3)
    np.testing.assert_allclose(u3.solid(g), 1 / (2 * math.pi * thm * np.sin(g) * np.cos(g)), rtol=1e-13)
    assert ua.polar(np.array([-0.1, thm + 1e-9])).tolist() == [0.0, 0.0]


def test_user_law_kernel():
    law = symmetric_law("cosine", "cos(theta)")
    kern = law.kernel("1.2", 2)
    m = moments(law, "1.2", 2, 15)
    k0, k1, k2 = _kernel_moments(kern, 1.2)
    assert abs(k0 - m.a0) < 1e-9 and abs(k1 - 1) < 1e-9 and abs(k2 - m.a2) < 1e-9
