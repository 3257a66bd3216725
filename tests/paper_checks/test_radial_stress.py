"""The radial-stress measurement: its window sums and its errors against closed forms."""
import math

import numpy as np
import pytest
import sympy as sp

from chainsplit.paper_checks.radial_stress import jackknife, shape_sums, window_sums
from chainsplit.theory import flamant as fl

X = -600 + (np.arange(120) + 0.5) * 10.0
Z = (np.arange(30) + 0.5) * 10.0
LAM = 17.86
WINDOWS = ((1, 2), (2, 4), (4, 8))


def _field(expr):
    f = sp.lambdify((fl.x, fl.z), expr.subs(fl.P, 1), "numpy")
    XX, ZZ = np.meshgrid(X, Z)
    return np.broadcast_to(f(XX, ZZ), XX.shape).astype(float)


def test_flamants_field_has_no_stress_across_the_radius():
    fields = {k: _field(v) for k, v in fl.stress().items()}
    t = window_sums(fields, X, Z, LAM, WINDOWS)
    assert np.all(np.abs(t[:, 0] / t[:, 1]) < 1e-12)     # sigma_thetatheta / sigma_rr = 0
    # the two columns astride the axis sit at x = +-5: sigma_xx / sigma_zz = (x / z)^2 exactly
    for j, (lo, hi) in enumerate(WINDOWS):
        rows = (Z >= lo * LAM) & (Z < hi * LAM)
        zz = np.sum(2 * Z[rows] ** 3 / (math.pi * (25 + Z[rows] ** 2) ** 2))
        xx = np.sum(2 * 25 * Z[rows] / (math.pi * (25 + Z[rows] ** 2) ** 2))
        assert t[j, 2] / t[j, 3] == pytest.approx(xx / zz, rel=1e-12)


def test_an_isotropic_stress_has_ratio_one():
    one = np.ones((Z.size, X.size))
    t = window_sums({"sigma_xx": one, "sigma_zz": one, "sigma_xz": 0 * one}, X, Z, LAM, WINDOWS)
    assert np.allclose(t[:, 0] / t[:, 1], 1.0, rtol=1e-12)


def test_jackknife_of_a_mean_is_its_standard_error():
    # with the denominator one per run, the statistic is the mean of the runs, whose jackknife
    # error is exactly the sample standard deviation over sqrt(k)
    a = np.random.default_rng(5).normal(3.0, 0.7, 9)
    per = np.stack([a, np.ones_like(a)], axis=1)
    m, e = jackknife(per, lambda t: t[0] / t[1])
    assert m == pytest.approx(a.mean(), rel=1e-14)
    assert e == pytest.approx(a.std(ddof=1) / math.sqrt(a.size), rel=1e-12)


def _shape(sums):
    return sums[:, 0] / sums[:, 1], sums[:, 2] / sums[:, 1]


def test_flamants_shape_in_the_fan_is_its_closed_form_on_fine_cells():
    # the closed forms: Flamant's z sigma_zz = 2 / (pi (1 + u^2)^2) at x = u z, integrated over u
    u = sp.symbols("u", real=True)
    g = (sp.simplify(fl.stress()["sigma_zz"].subs({fl.P: 1, fl.x: u * fl.z}) * fl.z))
    whole = sp.integrate(g, (u, -1, 1))
    mean_u2 = float(sp.integrate(u ** 2 * g, (u, -1, 1)) / whole)
    core = float(sp.integrate(g, (u, -sp.Rational(1, 4), sp.Rational(1, 4))) / whole)
    assert mean_u2 == pytest.approx(0.2220, abs=1e-4) and core == pytest.approx(0.3736, abs=1e-4)
    # cells of 1 a at 143-286 a: the fan's and the core's edges fall within half a cell of |u| = 1
    # and 1/4, an error of order dx / z < 1e-2 relative, shrinking as the cells do
    errs = []
    for dx in (2.0, 1.0):
        x = -400 + (np.arange(int(800 / dx)) + 0.5) * dx
        z = (np.arange(int(300 / dx)) + 0.5) * dx
        XX, ZZ = np.meshgrid(x, z)
        szz = 2 * ZZ ** 3 / (math.pi * (XX ** 2 + ZZ ** 2) ** 2)
        m, c = _shape(shape_sums(szz, x, z, LAM, ((8, 16),)))
        errs.append(max(abs(m[0] - mean_u2), abs(c[0] - core)))
    assert errs[1] < 3e-3 and errs[1] < errs[0]


def test_a_flat_profile_has_mean_square_one_third_and_core_share_one_quarter():
    # sigma_zz = 1 / z on |x| < 1.5 z: over the fan |u| <= 1 a flat weight, <u^2> = 1/3, share 1/4.
    # A row's edge cells (centres within the fan) add at most one cell on each side of its 2 z / dx,
    # so a ratio moves by at most about 2 dx / z: the tolerance at each window's top
    dx = 0.5
    x = -450 + (np.arange(1800) + 0.5) * dx
    z = (np.arange(580) + 0.5) * dx
    XX, ZZ = np.meshgrid(x, z)
    szz = np.where(np.abs(XX) < 1.5 * ZZ, 1 / ZZ, 0.0)
    windows = ((4, 8), (8, 16))
    m, c = _shape(shape_sums(szz, x, z, LAM, windows))
    tol = np.array([2 * dx / (lo * LAM) for lo, _ in windows])
    assert np.all(np.abs(m - 1 / 3) < tol) and np.all(np.abs(c - 0.25) < tol)
