"""The mean-field equation in a 2-D box (numerics.transport.merging_box)."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from chainsplit.numerics.laws import get_law
from chainsplit.numerics.mc.scene import load
from chainsplit.numerics.transport.merging import MergeGrid, solve_merging_slab
from chainsplit.numerics.transport.merging_box import Beam, _flight, solve_merging_box, solve_scene_box

LAW = get_law("independent-angles")
RHO = 0.028
LAM = 1 / (2 * RHO)


@pytest.mark.parametrize("theta", [0.1, 0.7, 1.45, 2.2, -1.3])
@pytest.mark.parametrize("born", [False, True])
def test_row_transfers_against_closed_forms(theta, born):
    """A row's transfers hold the exact totals, and their mean sideways offset is the
    closed-form mean displacement: entering, t * lam * (1 - (1 + L/lam) E) for the
    arrivals (flights shorter than L = dz/|cos|) and t L for the exits; born uniformly over
    the row's height, the exits' mean offset is t * int_0^dz (r/c) e^(-r/(lam c)) dr/dz over
    their probability, and the arrivals' t * int_0^L s (1 - s/L) e^(-s/lam)/lam ds over theirs."""
    dz, dx = 0.5 * LAM, 10.0
    c, t = abs(math.cos(theta)), math.sin(theta) / dx
    L = dz / c
    E = math.exp(-L / LAM)
    (alo, aw), (elo, ew) = _flight(c, t, dz, LAM, born=born)
    mean = lambda lo, w: float(np.sum((lo + np.arange(w.size)) * w) / w.sum())  # noqa: E731
    if born:
        esc = LAM * c * (1 - E) / dz
        assert aw.sum() == pytest.approx(1 - esc, rel=1e-12) and ew.sum() == pytest.approx(esc, rel=1e-12)
        lc = LAM * c   # r/c e^{-r/lc}, integrated over r in [0, dz], / dz
        exit_mean = t / c * (lc * lc * (1 - (1 + dz / lc) * math.exp(-dz / lc))) / dz / esc
        # int s (1 - s/L) e^{-s/lam}/lam ds = lam (1 - (1 + x) e^-x) - (2 lam^2 / L)(1 - (1 + x + x^2/2) e^-x)
        x = L / LAM
        m1 = LAM * (1 - (1 + x) * math.exp(-x))
        m2 = 2 * LAM * LAM / L * (1 - (1 + x + x * x / 2) * math.exp(-x))
        arr_mean = t * (m1 - m2) / (1 - esc)
    else:
        assert aw.sum() == pytest.approx(1 - E, rel=1e-12) and ew.sum() == pytest.approx(E, rel=1e-12)
        exit_mean = t * L
        arr_mean = t * LAM * (1 - (1 + L / LAM) * E) / (1 - E)
    # the offset's mean is the displacement's (the shares preserve it) to the quadrature's accuracy
    assert mean(elo, ew) == pytest.approx(exit_mean, abs=2e-4 * (1 + abs(exit_mean)))
    assert mean(alo, aw) == pytest.approx(arr_mean, abs=2e-4 * (1 + abs(arr_mean)))


def test_periodic_box_under_a_uniform_load_is_the_slab():
    """The same equation in a laterally uniform problem: the box's columns must reproduce
    the slab solver (an independent code path for the transport: face fluxes, not moved
    columns) to rounding, cell by cell."""
    th, H, W, sp = math.radians(30), 25.0, 27.0, 3.0
    grid = MergeGrid(15, 2, dz_over_lambda=0.5)
    cf = sp / W
    slab = solve_merging_slab(LAW, th, H, LAM, RHO, sp, cf, 1e-4, grid)
    nx = int(round(W / (0.5 * LAM)))
    dx = W / nx
    beams = [Beam((i + 0.5) * dx, 0.0, dx / sp, cf) for i in range(nx)]
    box = solve_merging_box(LAW, th, H, W, LAM, RHO, beams, 1e-4, grid, periodic=True, floor=0.0, prune=1e-10, reuse=0.0)
    assert box.passes == slab.passes
    assert np.max(np.abs(box.mu - slab.mu[:, None])) < 1e-12
    assert box.bottom_integral == pytest.approx(slab.bottom_integral, abs=1e-12)
    assert box.top_force == pytest.approx(slab.top_force, abs=1e-12)
    assert box.dropped_force == pytest.approx(slab.dropped_force, abs=1e-12)
    assert box.side_force == 0.0
    assert box.sigma_xx.sum() / box.sigma_zz.sum() == pytest.approx(slab.sigma_xx.sum() / slab.sigma_zz.sum(), rel=1e-10)
    # the arrivals kept (per unit load) are what mu and the stress are made of
    load = sum(b.count * b.force for b in beams)
    dz = H / box.z.size
    assert box.arrivals.shape == (box.z.size, nx, box.theta.size, box.f.size)
    assert np.max(np.abs(box.arrivals.sum(axis=(2, 3)) * load / (RHO * dx * dz) - box.mu)) < 1e-12
    szz = LAM * np.einsum("jitf,t,f->ji", box.arrivals, np.cos(box.theta) ** 2, box.f) / (dx * dz)
    assert np.max(np.abs(szz - box.sigma_zz)) < 1e-12 * np.max(box.sigma_zz)


def test_point_load_in_a_thin_box_closes_its_ledger_and_loses_force_at_the_walls():
    """Two chains at +-30 deg in a narrow, thin box, solved whole: the bottom profile is
    symmetric about the load to the split kernel's sampling (its draws are not mirror
    images), the walls take force, and the forces leaving add up to the load within the
    grid's loss (each split shares its children between angle bins: about 1 % per mean free
    path on this grid)."""
    sc = load("fig5", ["geometry.height=20", "geometry.width=40", "medium.kind=mean-field"])
    box = solve_scene_box(sc, MergeGrid(15, 2, dz_over_lambda=0.5), half=False)
    assert box.converged
    total = box.bottom_integral + box.side_force + box.top_force + box.dropped_force
    assert 0.97 < total <= 1.0 + 1e-9
    assert box.side_force > 1e-3
    mid = box.x.size // 2
    left, right = box.bottom[:mid], box.bottom[mid:][::-1]
    assert np.sum(np.abs(left - right)) * (box.x[1] - box.x[0]) < 0.02
    # the stress of chains, sum f n n, is positive semi-definite in every cell (Cauchy-Schwarz),
    # and its shear changes sign across the load (chains heading right have n_x n_z > 0)
    sxx, szz, sxz = box.sigma_xx, box.sigma_zz, box.sigma_xz
    assert np.all(sxz ** 2 <= sxx * szz * (1 + 1e-12) + 1e-300)
    assert np.all(sxz[:, mid:].sum(axis=1) > 0) and np.all(sxz[:, :mid].sum(axis=1) < 0)


@pytest.mark.parametrize("source", ["two-chains", "vertical"])
def test_mirrored_half_box_is_the_whole_box(source):
    """The half box with a reflecting side at the load, unfolded, against the whole box
    solved with the same (mirror-symmetric) split kernel and the load's chains placed as the
    half's mirror images: the same equation on twice the columns by an independent path
    (chains crossing the centre line move on instead of being reflected), so every cell and
    every force leaving agrees to rounding.  Merges are evaluated in every cell (floor 0,
    reuse 0), so that no threshold can treat a cell and its mirror image differently."""
    H, W = 20.0, 40.0
    sc = load("fig5", [f"geometry.height={H}", f"geometry.width={W}", "medium.kind=mean-field",
                       f"source.kind={source}"])
    grid = MergeGrid(15, 2, dz_over_lambda=0.5)
    kw = {"floor": 0.0, "prune": 1e-10, "reuse": 0.0}
    half = solve_scene_box(sc, grid, **kw)
    F = sc.source.force
    if source == "two-chains":
        fb = F / (2 * math.cos(sc.theta0))
        beams = [Beam(W / 2, sc.theta0, 1.0, fb), Beam(W / 2, -sc.theta0, 1.0, fb)]
    else:   # the half's chain at the load and its mirror image, in the columns either side
        beams = [Beam(W / 2, 0.0, 0.5, F), Beam(W / 2 - 1e-9, 0.0, 0.5, F)]
    whole = solve_merging_box(sc.law, sc.theta_max, H, W, sc.mean_free_path, sc.medium.defect_density, beams,
                              sc.effects.cutoff, replace(grid, f_max=4.0 * F), symmetric_kernel=True, **kw)
    assert half.x.size == whole.x.size == 4 and half.passes == whole.passes
    assert np.max(np.abs(half.x - whole.x)) < 1e-12
    for key in ("mu", "merge", "sigma_xx", "sigma_zz", "sigma_xz", "bottom", "arrivals"):
        a, b = getattr(half, key), getattr(whole, key)
        assert np.max(np.abs(a - b)) < 1e-12 * np.max(np.abs(b)), key
    for key in ("bottom_integral", "side_force", "top_force", "dropped_force"):
        assert getattr(half, key) == pytest.approx(getattr(whole, key), rel=1e-11, abs=1e-15), key
    assert half.side_force > 1e-3   # the walls are reached: the unfolded right wall is the whole box's two


def test_bad_input_is_refused_by_name():
    sc = load("fig5", ["geometry.height=20", "medium.kind=mean-field"])
    with pytest.raises(ValueError, match="dx_over_lambda"):
        solve_scene_box(sc, dx_over_lambda=0.0)
    with pytest.raises(ValueError, match="prune"):
        solve_scene_box(sc, prune=0.5)
    with pytest.raises(ValueError, match="reuse"):
        solve_scene_box(sc, reuse=0.1)
    with pytest.raises(ValueError, match="floor"):
        solve_scene_box(sc, floor=-1.0)
    with pytest.raises(ValueError, match="medium.kind"):
        solve_scene_box(load("fig5", ["geometry.height=20"]))
    with pytest.raises(ValueError, match="beams"):
        solve_merging_box(LAW, 0.5, 20.0, 100.0, LAM, RHO, [], 1e-5)
    with pytest.raises(ValueError, match="mirror"):
        solve_merging_box(LAW, 0.5, 20.0, 100.0, LAM, RHO, [Beam(0.0, 0.5, 1.0, 0.5)], 1e-5, periodic=True,
                          mirror=True)
    with pytest.raises(ValueError, match="theta = -0.5"):
        solve_merging_box(LAW, 0.5, 20.0, 100.0, LAM, RHO, [Beam(0.0, -0.5, 1.0, 0.5)], 1e-5, mirror=True)
