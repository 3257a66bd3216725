"""The elastic layer's base profile by quadrature."""
import numpy as np
import pytest
from scipy import integrate

from chainsplit.numerics import elastic_layer as el


@pytest.mark.parametrize("base, nu", [("bonded", 0.18), ("bonded", 0.9), ("smooth", 0.0)])
def test_the_panels_agree_with_adaptive_quadrature(base, nu):
    # the same integral by scipy's QUADPACK with a cosine weight, to q = 100 (T(100) < 1e-40)
    h = 400.0
    for x in (0.0, 150.0, 400.0, 1000.0):
        ref, _ = integrate.quad(lambda q: el.transfer(q, nu, base), 0, 100, weight="cos", wvar=x / h,
                                epsabs=1e-14, limit=200)
        assert el.base_profile(np.array([x]), h, nu, base)[0] == pytest.approx(ref / (np.pi * h), abs=1e-10 / h)


@pytest.mark.parametrize("base, nu", [("bonded", -0.5), ("bonded", 0.5), ("smooth", 0.3)])
def test_the_whole_load_reaches_the_base(base, nu):
    # the profile decays exponentially in x / h: its integral over |x| < 30 h is the load
    h = 2.0
    x = np.linspace(-30 * h, 30 * h, 6001)
    g = el.base_profile(x, h, nu, base)
    assert integrate.trapezoid(g, x) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("kw, says", [({"nu": 3.5}, "nu = 3.5 is not allowed"),
                                      ({"nu": -1.0}, "nu = -1.0 is not allowed"),
                                      ({"base": "rough"}, "base = 'rough' is not allowed"),
                                      ({"h": 0.0}, "h = 0.0 is not allowed")])
def test_bad_input_is_named(kw, says):
    args = {"x": np.zeros(3), "h": 1.0, "nu": 0.2, "base": "bonded"} | kw
    with pytest.raises(ValueError, match=says):
        el.base_profile(**args)
