"""The elastic layer on a rigid base, derived in Fourier space."""
import math

import numpy as np
import pytest
import sympy as sp
from scipy import integrate

from chainsplit.theory import elastic_layer as el
from chainsplit.theory import flamant as fl

RNG = np.random.default_rng(17)
POINTS = list(zip(RNG.uniform(0.05, 8.0, 6), RNG.uniform(-0.9, 0.95, 6)))


def test_the_derivation_checks_vanish():
    # displacements compatible with Hooke's law for every mode; T(0) = 1 on both bases;
    # the smooth base's T free of nu
    for name, expr in el.checks().items():
        assert sp.simplify(expr) == 0, name


@pytest.mark.parametrize("base, below", [("bonded", ("u_x", "u_z")), ("smooth", ("u_z", "s_xz"))])
def test_the_solved_layer_meets_its_boundary_conditions(base, below):
    # substituted back at random (q, nu): the surface pressure 1 without shear, and the
    # base's two conditions (units of h: the surface at z = 0, the base at z = 1)
    fields = {n: sp.lambdify((el.q, el.z, el.nu), el.field(base, n)) for n in ("s_zz", "s_xz") + below}
    for qv, nv in POINTS:
        assert fields["s_zz"](qv, 1e-12, nv) == pytest.approx(1.0, abs=1e-9)
        assert fields["s_xz"](qv, 1e-12, nv) == pytest.approx(0.0, abs=1e-9)
        for n in below:
            assert fields[n](qv, 1.0, nv) == pytest.approx(0.0, abs=1e-9 * max(1.0, abs(fields[n](qv, 0.5, nv))))


def test_the_smooth_base_transfer_is_the_textbook_one():
    # the classical form for a layer on a frictionless rigid base (independent of nu):
    # T = 2 (sinh q + q cosh q) / (sinh 2q + 2 q)
    T = sp.lambdify((el.q, el.nu), el.transfer("smooth"))
    for qv, nv in POINTS:
        ref = 2 * (math.sinh(qv) + qv * math.cosh(qv)) / (math.sinh(2 * qv) + 2 * qv)
        assert T(qv, nv) == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize("base", el.BASES)
def test_near_the_surface_of_a_thick_layer_the_stress_is_flamants(base):
    # at depth z = h/50 the base is far: s_zz's transfer must be the cosine transform of
    # Flamant's sigma_zz at that depth, G_e(x, z), computed here by quadrature
    s_zz = sp.lambdify((el.q, el.z, el.nu), el.field(base, "s_zz"))
    G = sp.lambdify((fl.x, fl.h), fl.bottom_profile())
    depth = 0.02
    for kz in (0.3, 1.0, 3.0):
        ft, _ = integrate.quad(lambda xv: G(xv, depth), 0, np.inf, weight="cos", wvar=kz / depth)
        for nv in (-0.5, 0.2, 0.9):
            assert s_zz(kz / depth, depth, nv) == pytest.approx(2 * ft, rel=1e-7)


def test_only_the_bonded_base_depends_on_nu():
    T = sp.lambdify((el.q, el.nu), el.transfer("bonded"))
    assert abs(T(1.5, 0.0) - T(1.5, 0.5)) > 1e-3
