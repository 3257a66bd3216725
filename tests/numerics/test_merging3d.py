"""The deterministic mean-field solver of the 3-D laterally uniform layer (merging3d)."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from chainsplit.numerics.laws import get_law
from chainsplit.numerics.mc.scene import from_dict
from chainsplit.numerics.transport import transport
from chainsplit.numerics.transport.merging import PairMatrix
from chainsplit.numerics.transport.merging3d import (SphereGrid, _pair_rows, pair_table, solve_merging_layer,
                                                     solve_scene_3d)

from .test_meanfield import assert_same_solution, flat_chain_start

LAW = get_law("independent-angles")


def _convolve(c, idx, pw, start, node, shift, wt, fbin, n, nf):
    """The sum of a chain from ``c`` and a partner from bins ``idx`` (weights ``pw``), as the
    solver computes it: the partners' matrix applied to ``c``."""
    return PairMatrix(_pair_rows, n * nf, (idx, pw, start, node, shift, wt, fbin, n, nf))(c)


def _layer(h: float):
    """The 3-D annealed layer (the linear equation) of frozen3d's medium and law."""
    return from_dict({"geometry": {"dim": 3, "width": 100.0, "height": h, "sides": "periodic"},
                      "source": {"kind": "uniform"}, "medium": {"kind": "annealed", "defect_density": 0.028},
                      "splitting": {"law": "independent-angles", "theta_max": "30deg"},
                      "effects": {"merging": False, "small_forces": "none", "cutoff": 0.0},
                      "tallies": {"fields": True, "field_cells": [1, 10], "bottom_bins": 10}}, "layer3d")


def test_without_merging_it_is_the_linear_equation():
    # every arrival split: the linear Boltzmann equation of the annealed medium, whose exact
    # solution is the discrete-ordinates slab (32 Gauss points, linear discontinuous in
    # depth: its own error is far below this one's).  The polar nodes are the grid's main
    # error and converge at second order (measured on 17, 33, 65 nodes: changes in the
    # deepest window's ratio -0.0186, -0.0047), so 17 and 33 nodes extrapolated at order 2
    # must remove nine tenths of the 17-node error in the stress ratio of each fifth of the
    # depth and in the bottom integral (measured: they remove 95-99 % of it)
    sc = _layer(40.0)
    exact = transport(sc, angles=32)
    lam = sc.mean_free_path
    nz = int(round(40.0 / (0.25 * lam)))
    edges = 40.0 / nz * np.round(np.linspace(0, nz, 6))   # on the solver's cell faces
    want = exact.slab_average("sigma_xx", edges) / exact.slab_average("sigma_zz", edges)
    want_bottom = exact.wall_forces["bottom"][-1] / sc.source.force
    got = []
    for n in (17, 33):
        s = solve_merging_layer(LAW, sc.theta_max, 40.0, lam, 0.028, 4.0, 1 / 625, 1e-12,
                                SphereGrid(n, f_max=0.01), merging=False)
        assert s.merge.max() == 0.0 and s.split.min() > 0.0
        ratio = [s.sigma_xx[(s.z > a) & (s.z < b)].sum() / s.sigma_zz[(s.z > a) & (s.z < b)].sum()
                 for a, b in zip(edges[:-1], edges[1:])]
        got.append(np.array(ratio + [s.bottom_integral]))
    want = np.append(want, want_bottom)
    ext = got[1] + (got[1] - got[0]) / 3
    assert np.all(np.abs(ext - want) < 0.1 * np.abs(got[0] - want)), (got, ext, want)


def _resultant(t1, t2, ratio, phi):
    """Polar angle and length of f_1 + f_2, |f_2| = 1 at polar angle t2 and azimuth 0, |f_1| =
    ``ratio`` at polar angle t1 and azimuth ``phi``."""
    v = (ratio * np.array([math.sin(t1) * math.cos(phi), math.sin(t1) * math.sin(phi), math.cos(t1)])
         + np.array([math.sin(t2), 0.0, math.cos(t2)]))
    r = float(np.linalg.norm(v))
    return math.acos(max(-1.0, min(1.0, v[2] / r))), r


@pytest.mark.parametrize("p1,p2,d", [(0, 0, 0), (1, 7, -2), (4, 4, 3), (6, 2, 0), (3, 8, 5)])
def test_pair_table_keeps_the_mean_force_and_polar_angle_of_the_sum(p1, p2, d):
    # a carrier in one bin, a partner in another: the table's output force (the bins'
    # centres, weighted, with the force dropped below the grid) is the resultant's mean
    # length over a uniform azimuth, its mean node the mean polar angle over the node
    # spacing (both shares are exact in the mean; the azimuth's midpoint rule is spectrally
    # accurate for these smooth resultants), against quadrature of the resultant written
    # out here
    g = SphereGrid(9, n_azimuth=64, per_decade=3)
    nf, jf = 12, 5
    th = g.theta()
    table = pair_table(g, nf)
    f = 10.0 ** ((np.arange(nf) + 0.5) / g.per_decade)
    c = np.zeros(g.n_polar * nf)
    c[p1 * nf + jf + d] = 1.0
    idx = np.array([p2 * nf + jf])
    fbin = 10.0 ** ((-0.5 - np.arange(40)) / g.per_decade)
    out, lost = _convolve(c, idx, np.array([1.0]), *table, fbin, g.n_polar, nf)
    out = out.reshape(g.n_polar, nf)
    ratio = f[jf + d] / f[jf]
    r_mean = quad(lambda p: _resultant(th[p1], th[p2], ratio, p)[1], 0, math.pi, epsabs=1e-13)[0] / math.pi
    t_mean = quad(lambda p: _resultant(th[p1], th[p2], ratio, p)[0], 0, math.pi, epsabs=1e-13)[0] / math.pi
    # (6, 2, 0): antiparallel and equal at one azimuth, where the sum falls below the grid;
    # there |sum| has a kink in the azimuth and the midpoint rule is second order only
    # (measured 2.5e-5 on 64 points)
    kink = (p1, p2, d) == (6, 2, 0)
    assert (out * f).sum() + lost == pytest.approx(f[jf] * r_mean, rel=1e-4 if kink else 1e-6)
    assert (lost > 0) == kink
    if lost == 0:
        assert out.sum() == pytest.approx(1.0, abs=1e-12)
        assert (out.sum(axis=1) * th).sum() / (th[1] - th[0]) == pytest.approx(t_mean / (th[1] - th[0]), abs=1e-6)


def test_convolution_is_the_same_on_any_number_of_threads():
    import numba
    g = SphereGrid(9, per_decade=2)
    nf = 8
    table = pair_table(g, nf)
    rng = np.random.default_rng(3)
    c = rng.random(g.n_polar * nf) ** 4
    idx = np.sort(rng.choice(c.size, 30, replace=False))
    pw = rng.random(idx.size)
    fbin = 10.0 ** ((-0.5 - np.arange(40)) / g.per_decade)
    got = _convolve(c, idx, pw, *table, fbin, g.n_polar, nf)
    assert got[1] > 0   # sums below the grid occur
    n0 = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = _convolve(c, idx, pw, *table, fbin, g.n_polar, nf)
    finally:
        numba.set_num_threads(n0)
    assert np.array_equal(one[0], got[0]) and one[1] == got[1]


def _merge_written_out(c, idx, pw, table, fbin, n, nf):
    """Every (chain bin, partner) pair through its table row, summed by plain Python: a sum at
    or above the top bin is kept in it, one below the grid dropped with its force."""
    start, node, shift, wt = table
    out, lost = np.zeros(c.size), 0.0
    for i in np.flatnonzero(c):
        p1, f1 = divmod(int(i), nf)
        for j, w in zip(idx, pw):
            p2, f2 = divmod(int(j), nf)
            row = (p1 * n + p2) * (2 * nf - 1) + f1 - f2 + nf - 1
            for e in range(start[row], start[row + 1]):
                b = f2 + shift[e]
                if b < 0:
                    lost += c[i] * w * wt[e] * fbin[-1 - b]
                else:
                    out[node[e] * nf + min(b, nf - 1)] += c[i] * w * wt[e]
    return out, lost


def test_the_partners_matrix_is_the_sum_over_the_table_written_out():
    # one matrix applied twice, as a cell's series does: first to a distribution with empty
    # bins (their rows not built), then to one that fills them (built then)
    g = SphereGrid(7, per_decade=2)
    nf = 6
    table = pair_table(g, nf)
    rng = np.random.default_rng(11)
    idx = np.sort(rng.choice(g.n_polar * nf, 12, replace=False))
    pw = rng.random(idx.size)
    fbin = 10.0 ** ((-0.5 - np.arange(40)) / g.per_decade)
    merge = PairMatrix(_pair_rows, g.n_polar * nf, (idx, pw, *table, fbin, g.n_polar, nf))
    first = rng.random(g.n_polar * nf)
    first[rng.random(first.size) < 0.3] = 0.0
    for c in (first, rng.random(g.n_polar * nf)):
        want, want_lost = _merge_written_out(c, idx, pw, table, fbin, g.n_polar, nf)
        got, lost = merge(c)
        assert want_lost > 0 and want[nf - 1::nf].sum() > 0   # both edges of the grid are reached
        assert got == pytest.approx(want, rel=1e-13, abs=1e-15 * want.max())
        assert lost == pytest.approx(want_lost, rel=1e-13)
    assert merge.built.all()


def test_bad_grids_and_scenes_are_refused_by_name():
    with pytest.raises(ValueError, match="n_polar"):
        SphereGrid(4)
    with pytest.raises(ValueError, match="n_azimuth"):
        SphereGrid(9, n_azimuth=1)
    with pytest.raises(ValueError, match="geometry.dim = 3"):
        solve_scene_3d(from_dict({"geometry": {"width": 100.0, "height": 50.0, "sides": "periodic"},
                                  "source": {"kind": "uniform", "spacing": 4.0}, "medium": {"kind": "mean-field"},
                                  "effects": {"merging": True, "small_forces": "cutoff", "cutoff": 1e-5}}, "x"))
    with pytest.raises(ValueError, match="cutoff"):
        solve_merging_layer(LAW, 0.5, 50.0, 11.4, 0.028, 4.0, 1e-3, 1e-2)


def test_the_3d_passes_reach_one_solution_from_a_population_of_flat_chains():
    # as the 2-D slab's test (test_meanfield): horizontal chains of large force in every cell
    # below 0.2 h (those the DSMC's outlying 3-D fields were rich in; each node stands for all
    # azimuths, so the start has no net lateral force) end in the solution reached from no
    # population, and the start is used
    lam, rho, chain_f = 11.4, 0.028, 1 / 625
    args = (LAW, math.radians(30), 40.0, lam, rho, 4.0, chain_f, 1e-4, SphereGrid(9, per_decade=2))
    kw = {"tol": 1e-6, "tol_force": 1e-6, "max_passes": 200}
    base = solve_merging_layer(*args, **kw)
    flat = solve_merging_layer(*args, **kw, start=flat_chain_start(8 * base.mu.max() * rho, 40.0, 100 * chain_f))
    assert_same_solution(base, flat, base.z > 16.0)
