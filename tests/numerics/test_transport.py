"""The deterministic transport solver: textbook benchmarks, conservation, and the annealed
Monte Carlo of the same scenes (which is the exact stochastic process of the same equation)."""
import math

import numpy as np
import pytest

from chainsplit.numerics.mc.run import run
from chainsplit.numerics.mc.scene import SceneError, from_dict, load
from chainsplit.numerics.transport import slab as slab_module
from chainsplit.numerics.transport.angular import grid, isotropic_moments
from chainsplit.numerics.transport.slab import SupercriticalError, critical_thickness, extrapolation_length
from chainsplit.numerics.transport.solve import critical, transport


def slab(dim=2, **sections):
    base = {"geometry": {"dim": dim, "width": 100.0, "height": 40.0, "sides": "periodic"},
            "source": {"kind": "uniform"}, "medium": {"kind": "annealed", "defect_density": 0.028},
            "splitting": {"law": "independent-angles", "theta_max": "60deg"},
            "effects": {"merging": False, "small_forces": "none", "cutoff": 0.0, "branching": "sample"},
            "tallies": {"fields": True, "field_cells": [1, 10], "bottom_bins": 10}}
    for k, v in sections.items():
        base.setdefault(k, {}).update(v)
    return from_dict(base, "slab")


# textbook benchmarks ----------------------------------------------------------------
@pytest.mark.parametrize("c,half", [(1.4, 0.73660355), (1.3, 0.93772556)])
def test_critical_slab_isotropic_scattering(c, half):
    # Sood, Forster, Parsons, Prog. Nucl. Energy 42, 55 (2003), problems PUb-1-0-SL and
    # Ua-1-0-SL: one group, isotropic scattering, bare slab; critical half-thickness in
    # mean free paths, published to 8 digits.  Measured here 1.1e-8 and 1.8e-9 off (64
    # angles, 200 cells per mfp), so 2e-7 is the tolerance of the published digits.
    Hc, ktol = critical_thickness(grid(3, 32, isotropic_moments(c, 4)), cells_per_lambda=100, rtol=1e-10)
    assert abs(Hc / 2 - half) / half < 2e-7 and ktol < 1e-8


def test_critical_slab_c_1_5_against_the_published_value():
    # PUa-1-0-SL (c = 1.5): published 1.853722 cm = 0.605055 mfp.  This solver converges to
    # 0.6050566 (angles 16 to 128, 25 to 400 cells per mfp agree to 1e-8), and so does an
    # independent Peierls integral-equation solution (E1 kernel, piecewise-linear Nystrom,
    # Richardson-extrapolated: 0.6050566).  The published value is 2.6e-6 low; c = 1.3 and
    # 1.4 of the same table agree to 1e-8.  Tolerance: 5e-6.
    Hc, _ = critical_thickness(grid(3, 32, isotropic_moments(1.5, 4)), cells_per_lambda=100)
    assert abs(Hc / 2 - 0.605055) / 0.605055 < 5e-6
    assert abs(Hc / 2 - 0.6050566) < 2e-7


@pytest.mark.parametrize("how", ["bracket", "fallback"])
def test_critical_thickness_the_same_by_every_path(how, monkeypatch):
    # the secant from the two ends of a bracket far from the root, and the fallback
    # (bracketing by doubling, then Brent's method) with the secant switched off, against
    # the published c = 1.4 half-thickness 0.73660355 (Sood et al., above)
    ang = grid(3, 32, isotropic_moments(1.4, 4))
    if how == "fallback":
        monkeypatch.setattr(slab_module, "SECANT_STEPS", 0)
    Hc, ktol = critical_thickness(ang, cells_per_lambda=100, rtol=1e-10,
                                  bracket=(0.3, 0.4) if how == "bracket" else None)
    assert abs(Hc / 2 - 0.73660355) / 0.73660355 < 2e-7 and ktol < 1e-8


def test_milne_extrapolation_length():
    # c = 1: z0 = 0.7104460896 mean free paths (Case & Zweifel's half-space solution)
    z0 = extrapolation_length(grid(3, 32, isotropic_moments(1.0, 4)), thickness=30.0, cells=1500)
    assert abs(z0 - 0.7104460896) < 1e-6


def test_critical_of_a_scene_key():
    s = slab(dim=3, kernel={"kind": "isotropic", "c": 1.4}, medium={"mean_free_path": 1.0})
    rec = critical(s, "geometry.height", angles=32, cells=100)
    assert abs(rec["critical_value"] / 2 - 0.73660355) < 2e-6 and rec["k_tolerance"] < 1e-8
    # the same through another key: the mean free path at which H = 2 * 0.73660355 is critical
    s = slab(dim=3, kernel={"kind": "isotropic", "c": 1.4}, medium={"mean_free_path": 1.0},
             geometry={"height": 2 * 0.73660355})
    rec = critical(s, "medium.mean_free_path", angles=32, cells=100)
    assert abs(rec["critical_value"] - 1.0) < 2e-6


# conservation -------------------------------------------------------------------------
@pytest.mark.parametrize("dim,law", [(2, "independent-angles"), (2, "symmetric-uniform-angle"),
                                     (3, "symmetric-uniform-angle"), (3, "independent-angles")])
def test_force_ledger_and_equilibrium(dim, law):
    # a1 = 1 holds exactly on the angular grid, and the depth scheme balances each cell, so
    # the load leaves through the two faces to the solver's tolerance, and sigma_zz (the
    # vertical force flux) is the same at every depth
    r = transport(slab(dim, splitting={"law": law}, geometry={"height": 40.0 if dim == 2 else 20.0}),
                  angles=64 if dim == 2 else 32)
    assert r.ledger_residual < 1e-10
    assert abs(r.wall_forces["top"][-1] + r.wall_forces["bottom"][-1] - 1.0) < 1e-10
    area = 100.0 ** (dim - 1)
    np.testing.assert_allclose(r.sigma_zz * area, r.wall_forces["bottom"][-1], rtol=2e-3)
    assert r.k < 1


def test_refusals():
    with pytest.raises(SupercriticalError, match=r"k = 1\.0[0-9]+ >= 1"):
        transport(slab(geometry={"height": 200.0}))
    with pytest.raises(SceneError, match="in 3-D this version solves laterally uniform slabs only"):
        transport(slab(dim=3, source={"kind": "vertical"}))
    with pytest.raises(SceneError, match="angles = 30"):
        transport(slab(), angles=30)
    with pytest.raises(ValueError, match="transport solver only"):
        run(slab(kernel={"kind": "isotropic", "c": 0.5}), 10, seed=1)


# against the annealed Monte Carlo of the same scenes ------------------------------------
def test_confined_layer_against_monte_carlo_2d():
    # sigma_xx / sigma_zz in each of 10 depth slabs, the bottom integral and the force on the
    # top.  MC errors from 8 independent batches (ratios) or from the samples (forces);
    # rule: every z-score below 4 (13 comparisons: a false alarm about once in 1000 runs)
    s = slab()
    exact = transport(s)
    edges = np.linspace(0, 40.0, 11)
    ex_ratio = exact.slab_average("sigma_xx", edges) / exact.slab_average("sigma_zz", edges)
    ratios, bottoms = [], []
    for b in range(8):
        r = run(s, 65536, seed=500 + b)
        ratios.append(r.field("sigma_xx").mean[:, 0] / r.field("sigma_zz").mean[:, 0])
        bottoms.append(r.wall_force("bottom", per_sample=True)[:, -1])
    ratios = np.array(ratios)
    z = (ratios.mean(0) - ex_ratio) / (ratios.std(0, ddof=1) / math.sqrt(8))
    assert np.all(np.abs(z) < 4), z
    for name in ("p", "J_z", "sigma_zz"):   # the last batch's fields, slab by slab
        m = r.field(name)
        zf = (m.mean[:, 0] - exact.slab_average(name, edges)) / m.error[:, 0]
        assert np.all(np.abs(zf) < 4), (name, zf)
    bot = np.concatenate(bottoms)
    zb = (bot.mean() - exact.wall_forces["bottom"][-1]) / (bot.std(ddof=1) / math.sqrt(bot.size))
    assert abs(zb) < 4, zb


def test_confined_layer_against_monte_carlo_3d():
    # the same comparisons in 3-D (sigma_xx: the Monte Carlo's n_x^2, the slab's azimuthal
    # mean (1 - mu^2)/2; equal by the layer's symmetry about the vertical)
    s = slab(dim=3, splitting={"law": "symmetric-uniform-angle", "theta_max": "45deg"}, geometry={"height": 30.0})
    exact = transport(s, angles=32)
    edges = np.linspace(0, 30.0, 11)
    ex_ratio = exact.slab_average("sigma_xx", edges) / exact.slab_average("sigma_zz", edges)
    ratios, forces = [], {"top": [], "bottom": []}
    for b in range(8):
        r = run(s, 16384, seed=700 + b)
        ratios.append(r.field("sigma_xx").mean[:, 0] / r.field("sigma_zz").mean[:, 0])
        for wall in forces:
            forces[wall].append(r.wall_force(wall, per_sample=True)[:, -1])
    ratios = np.array(ratios)
    z = (ratios.mean(0) - ex_ratio) / (ratios.std(0, ddof=1) / math.sqrt(8))
    assert np.all(np.abs(z) < 4), z
    for wall, parts in forces.items():
        f = np.concatenate(parts)
        zs = (f.mean() - exact.wall_forces[wall][-1]) / (f.std(ddof=1) / math.sqrt(f.size))
        assert abs(zs) < 4, (wall, zs)


def test_cli_transport_and_critical_json(capsys):
    from chainsplit.cli import main
    import json
    assert main(["transport", "confined", "--set", "geometry.height=40", "--angles", "64", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    for key in ("bottom_integral", "wall_forces", "ledger_residual", "stress_ratio_mid", "k", "wall_seconds"):
        assert key in rec
    assert set(rec["wall_forces"]) == {"top", "bottom"}
    assert main(["critical", "confined", "--vary", "geometry.height", "--angles", "32", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert {"critical_value", "k_tolerance", "wall_seconds"} <= set(rec)
    assert main(["transport", "fig4"]) == 2          # a frozen medium
    assert load("confined3d").geometry.dim == 3


@pytest.mark.parametrize("sides", ["absorbing", "periodic"])
def test_box_against_monte_carlo(sides):
    # A 2-D box with absorbing walls (or periodic sides) and the paper's two chains at
    # +-30deg: the bottom integral, the force on each wall and the bottom profile in 10
    # bins.  Rule: each |MC - exact| < 4 sqrt(se^2 + delta^2), with delta the solver's
    # discretization error, estimated as the larger change from halving the angles or the
    # cells (measured on the shipped 'annealed' scene: about 1e-4 on the bottom integral;
    # the profile near the beams' exits needs finer cells than the integrals do).
    s = from_dict({"geometry": {"width": 100.0, "height": 60.0, "sides": sides},
                   "medium": {"kind": "annealed", "defect_density": 0.028},
                   "splitting": {"law": "independent-angles", "theta_max": "30deg"},
                   "effects": {"merging": False, "small_forces": "none", "cutoff": 0.0, "branching": "sample"},
                   "tallies": {"bottom_bins": 10}}, "box")
    fine = transport(s, angles=128, cells=8)
    half_a, half_c = transport(s, angles=64, cells=8), transport(s, angles=128, cells=4)

    class Coarse:   # the coarser of the two, quantity by quantity
        wall_forces = {w: np.where(np.abs(half_a.wall_forces[w] - fine.wall_forces[w])
                                   > np.abs(half_c.wall_forces[w] - fine.wall_forces[w]),
                                   half_a.wall_forces[w], half_c.wall_forces[w]) for w in fine.wall_forces}

        @staticmethod
        def bottom_binned(edges):
            a, c, f = half_a.bottom_binned(edges), half_c.bottom_binned(edges), fine.bottom_binned(edges)
            return np.where(np.abs(a - f) > np.abs(c - f), a, c)
    coarse = Coarse
    assert fine.ledger_residual < 1e-9 and fine.k < 1
    r = run(s, 65536, seed=41)

    def close(mc, se, a, b):
        return abs(mc - a) < 4 * math.hypot(se, abs(a - b))

    bi = r.bottom_integral()
    assert close(bi.mean, bi.error, fine.wall_forces["bottom"][-1], coarse.wall_forces["bottom"][-1])
    for wall in ("top", "left", "right") if sides == "absorbing" else ("top",):
        f = r.wall_force(wall)
        for c in (0, 1):
            assert close(f.mean[c], f.error[c], fine.wall_forces[wall][c], coarse.wall_forces[wall][c]), (wall, c)
    prof = r.profile()
    bf, bc = fine.bottom_binned(prof["edges"]), coarse.bottom_binned(prof["edges"])
    for m, e, a, b in zip(prof["G"], prof["G_error"], bf, bc):
        assert close(m, e, a, b), (m, e, a, b)


@pytest.mark.parametrize("scene,overrides", [("confined", ["geometry.height=60"]), ("annealed", []),
                                             ("confined3d", ["geometry.height=30"])])
def test_multiplication_eigenvalue_against_monte_carlo_power_iteration(scene, overrides):
    # k of the deterministic solver (Arnoldi on the sweep) against the annealed engine's
    # power iteration over generations of collisions (20000 sites, 200 active generations
    # in 10 batches).  Rule: |MC - exact| < 4 standard errors of the batch means
    # (the discretization error of k is below 1e-6 here).
    from chainsplit.numerics.mc.generations import multiplication_mc
    from chainsplit.numerics.transport import multiplication_of
    s = load(scene, overrides)
    exact = multiplication_of(s)
    mc = multiplication_mc(s, sites=20000, generations=250, skip=50, seed=7)
    assert abs(mc.k - exact) < 4 * mc.error, (mc.k, mc.error, exact)
    assert 0 < exact < 1


def test_uniform_load_on_a_box_with_absorbing_sides():
    # the uniform load as a beam per column (exact on the grid) against the annealed
    # engine's uniform load (one vertical chain at a random x per sample); rule: each wall's
    # vertical and horizontal force within 4 standard errors (the solver's error here is
    # below 1e-3 of them)
    s = load("confined", ["geometry.sides=absorbing", "geometry.height=60", "effects.branching=sample",
                          "effects.small_forces=none"])
    exact = transport(s)
    assert exact.ledger_residual < 1e-9
    r = run(s, 65536, seed=5)
    for wall in ("top", "bottom", "left", "right"):
        e = r.wall_force(wall)
        assert np.all(np.abs(e.mean - exact.wall_forces[wall]) < 4 * e.error + 1e-3 * np.abs(exact.wall_forces[wall]))


def test_relaxation_length():
    # isotropic scattering, c < 1 (3-D slab): the slowest mode is Case's discrete mode,
    # decay length nu0 with c nu0 artanh(1/nu0) = 1 (solved here by Brent, independently)
    from scipy.optimize import brentq
    from chainsplit.numerics.transport import relaxation_length
    c = 0.9
    nu0 = brentq(lambda v: c * v * math.atanh(1 / v) - 1, 1 + 1e-12, 50)
    L, zeros = relaxation_length(grid(3, 64, isotropic_moments(c, 4)))
    assert zeros == 0 and abs(L - nu0) < 1e-8 * nu0
    # a split law conserves force: the flux through a horizontal plane gives zero modes,
    # x and z in 2-D (4 with their Jordan partners), z alone in a 3-D slab (2)
    from chainsplit.numerics.transport.solve import angular_grid
    assert relaxation_length(angular_grid(slab(), 64))[1] == 4
    assert relaxation_length(angular_grid(slab(dim=3, splitting={"law": "symmetric-uniform-angle"}), 32))[1] == 2


def test_aligned_angles_and_extrapolation():
    # theta_M on a cell face: 60deg needs N a multiple of 12, 20deg of 36; 0.5 rad cannot be
    # aligned.  On aligned grids the error falls as N^-2, so N and 2N extrapolate: the result
    # at 120/240 is checked against 960/1920 extrapolated (measured 3e-7 apart; 2e-6 allowed)
    from chainsplit.numerics.transport.solve import aligned_angles
    assert aligned_angles(load("confined"), 256) == 264
    assert aligned_angles(load("confined", ["splitting.theta_max=20deg"]), 256) == 288
    assert aligned_angles(load("confined", ["splitting.theta_max=0.5"]), 256) == 256
    s = load("confined", ["geometry.height=53.68"])
    r = transport(s, angles=120, extrapolate=True)
    fine = transport(s, angles=960, cells=40, extrapolate=True)
    assert abs(r.stress_ratio_mid() - fine.stress_ratio_mid()) < 2e-6
    assert r.extrapolation_error > abs(r.stress_ratio_mid() - fine.stress_ratio_mid())
    with pytest.raises(SceneError, match="--extrapolate"):
        transport(load("confined", ["splitting.theta_max=0.5"]), extrapolate=True)


def test_a_grid_too_large_is_refused_before_anything_is_allocated():
    from chainsplit.numerics.mc.scene import SceneError, load
    from chainsplit.numerics.transport import transport as solve
    for name, h in (("confined", 1e9), ("annealed", 1e6)):
        with pytest.raises(SceneError, match=r"geometry.height = 1e\+0[69].*geometry.height must be <="):
            solve(load(name, [f"geometry.height={h}"]))


@pytest.mark.parametrize("source", ["two-chains", "vertical", "uniform"])
def test_the_half_box_with_a_reflecting_face_is_the_whole_box(source):
    # every load is symmetric about x = 0: the right half with a reflecting face at x = 0
    # must give the whole box's solution (fields, walls, bottom, k) to the solver's tolerance
    from chainsplit.numerics.transport import solve as tsolve
    from chainsplit.numerics.transport.box import box_k, solve_box
    s = from_dict({"geometry": {"width": 80.0, "height": 40.0},
                   "source": {"kind": source},
                   "medium": {"kind": "annealed", "defect_density": 0.028},
                   "splitting": {"law": "independent-angles", "theta_max": "30deg"},
                   "effects": {"merging": False, "small_forces": "none", "cutoff": 0.0}}, "box")
    ang = tsolve._angular(s, 32)
    half, whole = solve_box(s, ang, 4.0, tol=1e-12), solve_box(s, ang, 4.0, tol=1e-12, half=False)
    for name in whole.fields:
        assert np.allclose(half.fields[name], whole.fields[name], rtol=1e-8, atol=1e-12 * np.abs(
            whole.fields[name]).max()), name
    for wall in whole.walls:
        assert np.allclose(half.walls[wall], whole.walls[wall], rtol=1e-8, atol=1e-12), wall
    assert np.allclose(half.bottom, whole.bottom, rtol=1e-8, atol=1e-12)
    assert half.k == pytest.approx(whole.k, rel=1e-4)     # Arnoldi's tolerance is 1e-5
    assert box_k(s, ang, 4.0) == pytest.approx(box_k(s, ang, 4.0, half=False), rel=1e-4)
    # periodic sides are not halved (the symmetry plane would need a second reflecting face)
    from chainsplit.numerics.transport.box import _grid
    assert _grid(load("confined"), tsolve._angular(load("confined"), 16), 4.0).halved() is None


def _square(side: float):
    return from_dict({"geometry": {"width": float(side), "height": float(side)},
                      "medium": {"kind": "annealed", "defect_density": 0.028},
                      "splitting": {"law": "independent-angles", "theta_max": "60deg"},
                      "effects": {"merging": False, "small_forces": "none", "cutoff": 0.0}}, "square")


def test_critical_scale_of_a_box_is_where_k_is_one():
    # the secant search on the box's scale (warm-started Arnoldi) against Brent's method on
    # the side with a cold Arnoldi solve at every step, on the same coarse grid (32 angles,
    # 2 cells per lambda); and k at the scale found, solved afresh, is 1
    from scipy.optimize import brentq
    from chainsplit.numerics.transport import solve as tsolve
    from chainsplit.numerics.transport.box import box_k
    s0 = _square(200.0)
    lam = s0.mean_free_path
    rec = critical(s0, "geometry.scale", angles=32, cells=2)
    ang = tsolve._angular(s0, 32)
    side = brentq(lambda L: box_k(_square(L), ang, lam / 2) - 1, 100.0, 400.0, rtol=1e-7)
    assert rec["critical_value"] * 200.0 == pytest.approx(side, rel=1e-3)
    assert abs(box_k(_square(rec["critical_value"] * 200.0), ang, lam / 2) - 1) < 1e-4
    assert rec["k_tolerance"] < 1e-4
    with pytest.raises(SceneError, match="geometry.scale"):
        critical(slab(), "geometry.scale", angles=16, cells=2)


def test_box_eigenvector_regrid():
    # a flux linear in the box's normalized coordinates is reproduced exactly between the
    # old cell centres; a flux on the same grid is returned as it is
    from chainsplit.numerics.transport.box import _regrid
    def lin(nz, nx):
        z, x = (np.arange(nz) + 0.5) / nz, (np.arange(nx) + 0.5) / nx
        return (1 + 2 * z[:, None, None] + 3 * x[None, :, None]) * np.array([1.0, 2.0])[None, None, :]
    new = _regrid(lin(10, 6), 23, 17)
    z, x = (np.arange(23) + 0.5) / 23, (np.arange(17) + 0.5) / 17
    inside = ((z > 0.05) & (z < 0.95))[:, None] & ((x > 1 / 12) & (x < 11 / 12))[None, :]
    assert np.allclose(new[inside], lin(23, 17)[inside], rtol=1e-12)
    same = lin(10, 6)
    assert _regrid(same, 10, 6) is same


def test_arnoldi_from_the_coarse_mode_converges_to_the_same_k(monkeypatch):
    # the start changes how fast Arnoldi converges, not what to: k from the mode of a box
    # with cells 4 times as large against k from a flat vector (both to Arnoldi's 1e-5),
    # and against k on the whole box (no reflecting face); small boxes get no coarse start
    from chainsplit.numerics.transport import box as tbox
    from chainsplit.numerics.transport import solve as tsolve
    s = _square(150.0)
    ang = tsolve._angular(s, 32)
    bx = tbox._grid(s, ang, s.mean_free_path / 4)
    half = bx.halved()
    assert tbox.coarse_mode(half) is None          # 34 x 17 cells, below COARSE_FROM
    monkeypatch.setattr(tbox, "COARSE_FROM", 100)
    start = tbox.coarse_mode(half)
    assert start.shape == (half.nz // 4, half.nx // 4, ang.mu.size) and start.min() > -1e-12 * start.max()
    cold = tbox.box_multiplication(half)
    warm = tbox.box_multiplication(half, start=start)
    assert warm == pytest.approx(cold, rel=3e-5)
    assert warm == pytest.approx(tbox.box_multiplication(bx), rel=3e-5)


def test_a_kernel_that_does_not_multiply_has_no_critical_size():
    with pytest.raises(ValueError, match="does not multiply"):
        critical_thickness(grid(3, 16, isotropic_moments(0.9, 4)))
