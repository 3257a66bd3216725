"""The mean field's uniform state and hydrodynamic modes (numerics.transport.merging_modes)
against the derived theory: the fixed point's defect fractions (theory.merging), the modes'
slope sqrt(K) (theory.merging_hydro), and, in the long runs, the slab solver's deep plateau."""
from __future__ import annotations

import math

import numpy as np
import pytest

from chainsplit.numerics.laws import get_law
from chainsplit.numerics.transport import merging_modes as mm
from chainsplit.numerics.transport.merging import MergeGrid, solve_merging_slab
from chainsplit.theory import merging

LAW = get_law("independent-angles")
TH = math.radians(30)
RHO = 0.028
LAM = 1 / (2 * RHO)
CHAIN = 0.008      # the confined layer's chain force and load flux over lam rho (2 CHAIN / 4 / (lam rho))
FLUX = CHAIN / 4 / (LAM * RHO)


@pytest.fixture(scope="module")
def coarse():
    """The state and its Jacobian on 11 and 15 angles (2 force bins a decade): a few seconds each."""
    out = {}
    for nth in (11, 15):
        st = mm.uniform_state(LAW, TH, 1e-5, CHAIN, FLUX, MergeGrid(nth, 2))
        out[nth] = (st, mm.jacobian(st))
    return out


def test_the_state_is_the_derived_fixed_point_as_the_cutoff_vanishes():
    """With the number of chains conserved (the flux restored by raising forces), the fixed
    point must reach mu* = 1 and the fractions 1/e, 1/e, 1 - 2/e derived in theory.merging as
    the cutoff goes to zero: the cutoff is the only thing that removes chains.  Measured on
    11 angles: mu = 0.9765 at 1e-5 of the chain force, 0.9995 at 1e-11."""
    free, split, merge = (float(v) for v in merging.fractions())
    far = mm.uniform_state(LAW, TH, CHAIN * 1e-11, CHAIN, FLUX, MergeGrid(11, 2), restore="force", tol=1e-8)
    near = mm.uniform_state(LAW, TH, CHAIN * 1e-5, CHAIN, FLUX, MergeGrid(11, 2), restore="force", tol=1e-8)
    assert far.mu == pytest.approx(float(merging.fixed_point()), abs=1e-3)
    assert (far.free, far.split, far.merge) == pytest.approx((free, split, merge), abs=1e-3)
    assert abs(near.mu - 1) > 10 * abs(far.mu - 1)     # the cutoff's loss, not the grid's
    # and the flux is the one asked for
    c, s = np.cos(far.theta), np.sin(far.theta)
    assert float(np.sum(far.A * (c ** 2)[:, None] * far.f)) == pytest.approx(FLUX, rel=1e-12)
    assert far.K == pytest.approx(float(np.sum(far.A * (s ** 2)[:, None] * far.f)) / FLUX, rel=1e-12)


def test_two_slow_modes_at_zero_wavenumber_and_a_gap(coarse):
    """At k = 0 the force flux's two components are conserved: two rates near zero (the
    grid's conservation error and the cutoff's leak, about 0.01 to 0.04 per lam on these
    grids), then the fast relaxations, above 0.1 per lam (the chain number relaxes over
    e c_z lam / (e - 1), derived; the distribution's shape over about 8 lam)."""
    for st, J in coarse.values():
        s = mm.spectrum(st, J, 0.0)
        assert np.all(np.abs(s[:2]) < 0.05)
        assert np.abs(s[2]) > 0.1
        assert np.all(np.abs(s[:2].imag) < 1e-9)
        # the vertical force is conserved by the births up to the grid's sharing between bins
        wz = np.repeat(np.cos(st.theta), st.f.size) * np.tile(st.f, st.theta.size)
        assert np.abs(wz @ J - wz).sum() / np.abs(wz).sum() < 0.02


def test_modes_travel_at_the_closures_slope(coarse):
    """theory.merging_hydro derives c = sqrt(K) from the closure's first order; c measured on
    the kinetic operator differs from it by the grid's conservation error, and less on the finer
    grid: c / sqrt(K) = 1.037 on 11 angles and 1.014 on 15 (1.0014 on 31 x 4, in the docs)."""
    got = {nth: mm.modes(st, J) for nth, (st, J) in coarse.items()}
    for nth, tol in ((11, 0.06), (15, 0.03)):
        assert got[nth].c / got[nth].sqrt_K == pytest.approx(1.0, abs=tol)
    assert abs(got[15].c / got[15].sqrt_K - 1) < abs(got[11].c / got[11].sqrt_K - 1)
    for m in got.values():
        # damped, not growing; and the crossover depth is the derived 2 D_h / c^2
        assert m.D_h > 0
        assert m.z_star == pytest.approx(2 * m.D_h / m.c ** 2, rel=1e-12)
        # each pair is a conjugate pair of a real operator's mirror-symmetric problem
        for a, b in m.pairs:
            assert a.imag > 0
            assert (a.real, a.imag) == pytest.approx((b.real, -b.imag), abs=1e-6)


def _complex_operator(st, J, k):
    """``C^-1 (J - 1 - i k S)`` written out in complex arithmetic, on the raw Jacobian."""
    cz, sx, _, _ = mm.stress_weights(st)
    return (J - np.eye(cz.size) - 1j * k * np.diag(sx)) / cz[:, None]


@pytest.mark.parametrize("nth", [11, 15])
def test_the_real_form_is_the_complex_operator(coarse, nth):
    """The mirror-adapted real matrix has the complex operator's eigenvalues, and ``T``
    carries its eigenvectors to the complex operator's: ``M (T w) = s (T w)`` to 1e-8 of the
    spectrum's scale (the only change is the Jacobian held mirror-symmetric: its raw
    asymmetry is 4e-10 of its largest entry on 11 angles).  A sign error in the lateral
    blocks or a wrong mirror fails both."""
    st, J = coarse[nth]
    form = mm.mirror_form(st, J)
    assert form.Q.T @ form.Q == pytest.approx(np.eye(J.shape[0]), abs=1e-14)
    for k in (0.0, 0.05, 0.7):
        M = _complex_operator(st, J, k)
        ref = np.linalg.eigvals(M)
        s, W = np.linalg.eig(form.matrix(k))
        scale = np.abs(ref).max()
        # each eigenvalue against the nearest of the other set, both ways (sorting would pair
        # a conjugate pair's members crosswise where their real parts tie to rounding)
        gap = np.abs(s[:, None] - ref[None, :])
        assert max(gap.min(axis=0).max(), gap.min(axis=1).max()) < 1e-8 * scale
        ns = form.ns
        TW = form.Q[:, :ns] @ W[:ns] + 1j * (form.Q[:, ns:] @ W[ns:])
        assert np.abs(M @ TW - TW * s).max() < 1e-8 * scale * np.abs(TW).max()
    # coords and weights are T's inverse and T's transpose
    v = np.random.default_rng(7).normal(size=J.shape[0]) + 0j
    a = form.coords(v)
    g = np.random.default_rng(8).normal(size=J.shape[0])
    assert form.weights(g) @ a == pytest.approx(g @ v, rel=1e-12)


@pytest.mark.parametrize("kw, name", [({"cutoff": 0.0}, "cutoff"), ({"flux": -1.0}, "flux"),
                                      ({"chain_force": 2.0}, "chain_force"), ({"restore": "both"}, "restore"),
                                      ({"tol": 0.5}, "tol"), ({"max_iter": 0}, "max_iter")])
def test_bad_inputs_are_refused_by_name(kw, name):
    args = {"cutoff": 1e-5, "chain_force": CHAIN, "flux": FLUX}
    args.update({k: v for k, v in kw.items() if k in args})
    extra = {k: v for k, v in kw.items() if k not in args}
    with pytest.raises(ValueError, match=name):
        mm.uniform_state(LAW, TH, args["cutoff"], args["chain_force"], args["flux"], MergeGrid(11, 2), **extra)


def test_bad_wavenumbers_are_refused(coarse):
    st, J = coarse[11]
    with pytest.raises(ValueError, match="k = "):
        mm.spectrum(st, J, -0.1)
    with pytest.raises(ValueError, match="ks = "):
        mm.modes(st, J, ks=(0.1, 0.2))


@pytest.mark.slow
def test_the_two_flux_restorations_bracket_the_slabs_deep_plateau():
    """An independent solver of the same equation: the slab's depth march (flights through
    depth cells, chains going up swept back) reaches, deep in a thick layer, the plateau that
    the fixed point approximates without any depth.  The fixed point restores the flux the
    grid loses either by adding chains (it lowers K) or by raising forces (it raises K), so
    the slab must lie between them.  Measured on 31 x 4 at h = 1600 (89 lam): the slab
    0.2209 in 0.4-0.95 h, the default fixed point 0.2198 at the slab's flux (and 0.21972 and
    0.22422 for the two at the load's flux)."""
    grid = MergeGrid(31, 4)
    h = 1600.0
    slab = solve_merging_slab(LAW, TH, h, LAM, RHO, 4.0, CHAIN, 1e-5, grid)
    deep = slab.z > 0.4 * h
    deep &= slab.z < 0.95 * h
    k_slab = slab.sigma_xx[deep].sum() / slab.sigma_zz[deep].sum()
    flux = slab.sigma_zz[deep].mean() / (LAM * RHO)
    low = mm.uniform_state(LAW, TH, 1e-5, CHAIN, flux, grid, restore="number")
    high = mm.uniform_state(LAW, TH, 1e-5, CHAIN, flux, grid, restore="force")
    assert low.K < k_slab < high.K
