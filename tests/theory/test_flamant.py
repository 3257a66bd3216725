"""The elastic half-plane's point-load field, derived from its Airy function."""
import math

import numpy as np
import pytest
import sympy as sp

from chainsplit.theory import flamant as fl


def test_the_airy_function_meets_every_condition_of_flamants_problem():
    for name, expr in fl.checks().items():
        assert sp.simplify(expr) == 0, name


def test_the_checks_reject_a_field_that_is_not_flamants():
    # (P / pi) r^2 theta is biharmonic too, but it loads the surface and carries no finite force
    wrong = fl.P / sp.pi * (fl.x ** 2 + fl.z ** 2) * sp.atan2(fl.x, fl.z)
    got = fl.checks(wrong)
    assert any(sp.simplify(v) != 0 for v in got.values())


def test_the_bottom_profile_is_the_papers_G_e():
    # the paper's printed form, 2 / (pi h) / (1 + (x/h)^2)^2, at random points
    G = sp.lambdify((fl.x, fl.h), fl.bottom_profile())
    rng = np.random.default_rng(3)
    for xv, hv in zip(rng.normal(0, 50, 20), rng.uniform(1, 400, 20)):
        assert G(xv, hv) == pytest.approx(2 / (math.pi * hv) / (1 + (xv / hv) ** 2) ** 2, rel=1e-13)


def test_the_stress_is_radial_with_the_cosine_law():
    pol = {k: sp.lambdify((fl.P, fl.x, fl.z), v) for k, v in fl.polar().items()}
    rng = np.random.default_rng(4)
    for xv, zv in zip(rng.normal(0, 30, 20), rng.uniform(0.1, 60, 20)):
        r, th = math.hypot(xv, zv), math.atan2(xv, zv)
        # sigma_rr = 2 P cos(theta) / (pi r): the textbook form, independent of the Airy algebra
        assert pol["sigma_rr"](1.0, xv, zv) == pytest.approx(2 * math.cos(th) / (math.pi * r), rel=1e-12)
        assert pol["sigma_thetatheta"](1.0, xv, zv) == pytest.approx(0.0, abs=1e-15)
        assert pol["sigma_rtheta"](1.0, xv, zv) == pytest.approx(0.0, abs=1e-15)
