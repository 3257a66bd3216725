"""The radial-stress measurement: its window sums and its errors against closed forms."""
import math

import numpy as np
import pytest
import sympy as sp

from chainsplit.paper_checks.radial_stress import jackknife, window_sums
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
