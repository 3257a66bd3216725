"""The linearized mean-field equation's whole response to a point overload
(numerics.transport.merging_overload) against a finite-difference solution of the same
two-sided problem that uses no eigenvectors, and the delay it derives
(theory.merging_hydro.relaxation_delay) against a numerical solution of the forced wave
equation."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.sparse as sps
import scipy.sparse.linalg as spl
import sympy as sp
from scipy.integrate import solve_ivp

from chainsplit.numerics.laws import get_law
from chainsplit.numerics.transport import merging_modes as mm
from chainsplit.numerics.transport import merging_overload as mo
from chainsplit.numerics.transport.merging import MergeGrid
from chainsplit.theory import merging_hydro as mh

LAW = get_law("independent-angles")
TH = math.radians(30)
CHAIN = 0.008
FLUX = CHAIN / 4 / (1 / (2 * 0.028) * 0.028)


@pytest.fixture(scope="module")
def coarse():
    """State, Jacobian and the chain overload's response on 11 angles x 2 bins (about 15 s)."""
    st = mm.uniform_state(LAW, TH, 1e-5, CHAIN, FLUX, MergeGrid(11, 2))
    J = mm.jacobian(st)
    return st, J, mo.overload(st, J, "chain", kmax=1.0, panels=2, order=4)


def _finite_differences(st, J, k, h=0.05, above=20.0, below=60.0):
    """sigma_zz and sigma_xx below the source at wavenumber k: the trapezoidal rule on
    ``C v' = (J - 1 - i k S) v`` over [-above, 0-] and [0+, below], no downward chains entering
    at the top, no upward ones at the bottom, the jump ``C^-1 q`` at 0; one sparse solve."""
    cz, sx, gzz, gxx = mo.stress_weights(st)
    n = cz.size
    B = J - np.eye(n) - 1j * k * np.diag(sx)
    step = sps.csr_matrix(np.diag(cz) / h - B / 2), sps.csr_matrix(-np.diag(cz) / h - B / 2)
    n1, n2 = int(round(above / h)) + 1, int(round(below / h)) + 1
    blocks, row = [], 0
    for lo, hi in ((0, n1), (n1, n1 + n2)):
        for i in range(lo, hi - 1):      # (C/h - B/2) v_{i+1} + (-C/h - B/2) v_i = 0
            blocks += [(row, (i + 1) * n, step[0]), (row, i * n, step[1])]
            row += n
    eye = np.eye(n)
    blocks.append((row, 0, sps.csr_matrix(eye[cz > 0])))
    row += int((cz > 0).sum())
    blocks.append((row, (n1 + n2 - 1) * n, sps.csr_matrix(eye[cz < 0])))
    row += int((cz < 0).sum())
    rhs = np.zeros((n1 + n2) * n, dtype=complex)
    rhs[row:row + n] = mo._source(st, "chain") / cz
    blocks += [(row, n1 * n, sps.identity(n, format="csr")), (row, (n1 - 1) * n, -sps.identity(n, format="csr"))]
    coo = [(b.tocoo(), r, c) for r, c, b in blocks]
    rows = np.concatenate([b.row + r for b, r, _ in coo])
    cols = np.concatenate([b.col + c for b, _, c in coo])
    mat = sps.csc_matrix((np.concatenate([b.data for b, _, _ in coo]), (rows, cols)), shape=(rhs.size, rhs.size))
    v = spl.spsolve(mat, rhs).reshape(n1 + n2, n)[n1:]
    return np.arange(n2) * h, (v @ gzz).real, (v @ gxx).real


def test_the_problem_is_well_posed(coarse):
    """As many decaying modes as downward directions at every wavenumber: the source and the
    two conditions at infinity fix the solution."""
    _, _, ov = coarse
    assert ov.decaying == ov.downward == 50


def test_the_mode_sum_is_the_finite_difference_solution(coarse):
    """The eigenvector sum against the trapezoidal rule at h = 0.2 lam, whose O(h^2) error is
    at most 3.0e-4 of the unit force at these depths (measured: at k = 0.97 / lam, 3.0e-4, then
    7.5e-5 at h = 0.1; at k = 0.035 / lam, 2.7e-6).  The ends are 60 lam away: the slowest mode
    growing upward has s = 0.16 / lam at small k (with 20 lam above the difference is 1.4e-4)."""
    st, J, ov = coarse
    for i in (0, ov.ks.size - 1):
        zb, szz, _ = _finite_differences(st, J, ov.ks[i], h=0.2, above=60.0, below=60.0)
        for z in (2.0, 5.0, 10.0, 20.0):
            assert ov.transform(z)[i] == pytest.approx(szz[int(round(z / 0.2))], abs=5e-4)


@pytest.mark.slow
def test_the_mode_sum_is_the_finite_difference_solution_to_1e_6(coarse):
    """The same at 3e-6: at k = 0.035 / lam the rule's error is 1.1e-6 at h = 0.1; at k = 0.97 / lam
    it falls fourfold from h = 0.1 to 0.05 lam (7.5e-5 to 1.9e-5), so the two are Richardson-
    extrapolated there, to 1e-7 (30 lam above, 40 below suffice at that k)."""
    st, J, ov = coarse
    zb, szz, _ = _finite_differences(st, J, ov.ks[0], h=0.1, above=60.0, below=60.0)
    (_, coarse_zz, _), (_, fine_zz, _) = (_finite_differences(st, J, ov.ks[-1], h=h, above=30.0, below=40.0)
                                          for h in (0.1, 0.05))
    for z in (2.0, 5.0, 10.0, 20.0):
        assert ov.transform(z)[0] == pytest.approx(szz[int(round(z / 0.1))], abs=3e-6)
        extrapolated = (4 * fine_zz[int(round(z / 0.05))] - coarse_zz[int(round(z / 0.1))]) / 3
        assert ov.transform(z)[-1] == pytest.approx(extrapolated, abs=3e-6)


def test_the_deficit_moments_against_quadrature_of_the_finite_differences(coarse):
    """I1 and M1, summed over the modes as -1/s and 1/s^2, against the trapezoidal rule over
    the finite-difference solution at k = 0 (the cutoff's leak keeps it well posed); the
    deficit is taken against the slowest mode's ratio, which the solution shows at 100 lam to
    1e-3 (the other slow mode, s = -0.040 / lam against -0.019 / lam, still adds 8e-4 there).
    Measured at h = 0.2: I1 to 9e-5, M1 to 1.1e-3."""
    st, J, ov = coarse
    h = 0.2
    zb, szz, sxx = _finite_differences(st, J, 0.0, h=h, above=60.0, below=120.0)
    j = int(round(100 / h))
    assert sxx[j] / szz[j] == pytest.approx(ov.ratio, rel=1e-3)
    d = ov.ratio * szz - sxx
    keep = zb <= 100.0
    assert np.trapezoid(d[keep], zb[keep]) == pytest.approx(ov.I1, rel=2e-3)
    assert np.trapezoid((zb * d)[keep], zb[keep]) == pytest.approx(ov.M1, rel=2e-3)


def test_the_derived_delay_against_the_forced_wave_equation():
    """sigma'' + c^2 k^2 sigma = k^2 Delta solved by scipy for an exponential deficit, its far
    field fitted to A cos(c k z) + B sin(c k z): B / A / (c k) -> z0 and the cosine term's
    loss (1 - A) / k^2 -> (V0 + c^2 z0^2) / 2, with z0 and V0 from relaxation_delay."""
    rd = mh.relaxation_delay()
    cv, ell, i1 = 0.47, 3.0, 0.8
    m1 = i1 * ell
    z0 = float(rd["z0"].subs({mh.I1: i1, mh.c: cv}))
    v0 = float(rd["V0"].subs({mh.I1: i1, mh.M1: m1, mh.c: cv}))
    assert z0 == pytest.approx(i1 / cv ** 2) and v0 == pytest.approx(2 * m1 - i1 ** 2 / cv ** 2)
    for kk in (0.002, 0.004):
        w = cv * kk

        def rhs(zz, y):
            return [y[1], -w ** 2 * y[0] + kk ** 2 * i1 / ell * math.exp(-zz / ell)]

        z_end = 60 * ell
        sol = solve_ivp(rhs, (0, z_end), [1.0, 0.0], rtol=1e-12, atol=1e-14)
        y, dy = sol.y[0, -1], sol.y[1, -1]
        a = y * math.cos(w * z_end) - dy / w * math.sin(w * z_end)
        b = y * math.sin(w * z_end) + dy / w * math.cos(w * z_end)
        assert b / a / w == pytest.approx(z0, rel=2 * kk)
        assert (1 - a) / kk ** 2 == pytest.approx((v0 + cv ** 2 * z0 ** 2) / 2, rel=2 * kk)


def test_the_delayed_crossover_is_where_the_centre_turns():
    """The derived depth reduces to z* without delay, and the lambdified profile's centre is a
    maximum just above it and a minimum just below (second differences at x = 0)."""
    d = mh.delayed_crossover_depth()
    assert sp.simplify(d.subs({mh.z0: 0, mh.V0: 0}) - mh.crossover_depth()) == 0
    vals = {mh.c: 0.47, mh.Dh: 1.2, mh.z0: 12.0, mh.V0: 8.0}
    zs = float(d.subs(vals))
    prof = sp.lambdify((mh.x, mh.z), mh.delayed_profile().subs(vals))
    for zz, sign in ((0.98 * zs, -1), (1.02 * zs, 1)):
        h = 1e-2
        curv = (prof(h, zz) - 2 * prof(0.0, zz) + prof(-h, zz)) / h ** 2
        assert math.copysign(1, curv) == sign
    # and its root: c^2 (z - z0)^2 = 2 D_h z + V0
    assert 0.47 ** 2 * (zs - 12.0) ** 2 == pytest.approx(2 * 1.2 * zs + 8.0)


def test_the_chain_is_the_load_s(coarse):
    """The chain source is one vertical chain of the load's force: the force grid puts a bin
    centre there (merging.force_bins), and the jump is that bin alone with sigma_zz = 1."""
    st, _, _ = coarse
    assert st.f[st.load_bin] == pytest.approx(CHAIN, rel=1e-12)
    cz, _, gzz, _ = mo.stress_weights(st)
    jump = mo._source(st, "chain") / cz
    (nonzero,) = np.nonzero(jump)
    assert nonzero.size == 1 and st.theta[nonzero[0] // st.f.size] == pytest.approx(0.0, abs=1e-12)
    assert float(gzz @ jump) == pytest.approx(1.0, rel=1e-12)
    assert float(gzz @ (mo._source(st, "state") / cz)) == pytest.approx(1.0, rel=1e-12)


def test_bad_input_is_refused(coarse):
    st, J, ov = coarse
    with pytest.raises(ValueError, match="load_bin"):
        mo.overload(dataclasses.replace(st, load_bin=-1), J)
    for kw, word in (({"source": "point"}, "source"), ({"kmax": 0.0}, "kmax"), ({"panels": 0}, "panels"),
                     ({"order": 1}, "order")):
        with pytest.raises(ValueError, match=word):
            mo.overload(st, J, **kw)
    with pytest.raises(ValueError, match="shape"):
        mo.overload(st, J[:-1, :-1])
    with pytest.raises(ValueError, match="z = "):
        ov.transform(0.0)
    with pytest.raises(ValueError, match="smooth"):
        ov.profile([0.0], 5.0, smooth=-1.0)
