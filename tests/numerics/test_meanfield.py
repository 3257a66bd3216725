"""The mean-field medium (a DSMC of the kinetic equation with merging)."""
import math

import numpy as np
import pytest

from chainsplit.numerics.mc.run import run
from chainsplit.numerics.mc.scene import SceneError, from_dict
from chainsplit.theory import merging


def _layer(**over):
    d = {"geometry": {"width": 250.0, "height": 200.0, "sides": "periodic"},
         "source": {"kind": "uniform", "spacing": 4.0},
         "medium": {"kind": "mean-field", "mf_samples": 96},
         "effects": {"merging": True, "small_forces": "cutoff", "cutoff": 1e-8},
         "tallies": {"bottom_bins": 10, "merging_stats": True, "field_cells": [1, 10]}}
    for key, val in over.items():
        sec, k = key.split("__")
        d.setdefault(sec, {})[k] = val
    return from_dict(d, "layer")


def test_without_merging_it_is_the_annealed_process():
    # merging off: every arrival splits, as in the annealed medium; the two engines draw
    # differently, so they agree in distribution (4 combined standard errors)
    base = {"geometry": {"width": 200.0, "height": 100.0}, "source": {"kind": "two-chains"},
            "effects": {"merging": False, "small_forces": "cutoff", "cutoff": 1e-4}}
    a = run(from_dict(base | {"medium": {"kind": "annealed"}}), 4096, seed=1)
    m = run(from_dict(base | {"medium": {"kind": "mean-field"}}), 2048, seed=2)
    for wall in ("bottom", "left", "top"):
        ea, em = a.wall_force(wall), m.wall_force(wall)
        err = np.hypot(ea.error, em.error)
        assert np.all(np.abs(ea.mean - em.mean) < 4 * err + 1e-12), (wall, ea, em)
    assert m.summary()["ledger_residual"] < 1e-10


def test_3d_without_merging_it_is_the_annealed_process():
    # the 3-D walk (spheres, the split plane at a uniform azimuth, periodic in x and y)
    # with merging off is the annealed 3-D process; the mean field's uniform load is a
    # lattice of chains sharing the force, the annealed one's a chain at a random point,
    # the same mean per unit load for a linear process, if the cutoff is the same share of
    # a chain's force (the lattice's (24/4)^2 = 36 chains carry 1/36 each): 4 combined
    # standard errors
    base = {"geometry": {"dim": 3, "width": 24.0, "height": 40.0, "sides": "periodic"},
            "source": {"kind": "uniform", "spacing": 4.0}}
    a = run(from_dict(base | {"medium": {"kind": "annealed"}, "effects": {
        "merging": False, "small_forces": "cutoff", "cutoff": 1e-4}}), 8192, seed=1)
    m = run(from_dict(base | {"medium": {"kind": "mean-field"}, "effects": {
        "merging": False, "small_forces": "cutoff", "cutoff": 1e-4 / 36}}), 256, seed=2)
    for wall in ("bottom", "top"):
        ea, em = a.wall_force(wall), m.wall_force(wall)
        assert ea.mean.size == 3
        err = np.hypot(ea.error, em.error)
        assert np.all(np.abs(ea.mean - em.mean) < 4 * err + 1e-12), (wall, ea, em)
    # the test resolves what a wrong walk would change: the cutoff 1e-4 on the lattice (36
    # times the share) takes 2 % off the bottom's force, 80 of these errors
    assert np.hypot(a.wall_force("bottom").error[2], m.wall_force("bottom").error[2]) < 1e-3
    assert m.summary()["ledger_residual"] < 1e-10


def test_same_seed_same_numbers_whatever_the_chunks():
    # workers=2 also builds the field's measurements on 2 threads (their parts in order)
    sc = _layer(medium__mf_samples=16, geometry__height=100.0)
    r1 = run(sc, 128, seed=5, chunk=64)
    r2 = run(sc, 128, seed=5, chunk=128, workers=2)
    assert np.array_equal(r1.data["bottom_integral"], r2.data["bottom_integral"])
    assert np.array_equal(r1.data["mf_mu"], r2.data["mf_mu"])
    assert np.array_equal(r1.data["mf_arrivals"], r2.data["mf_arrivals"])


def test_the_walks_poisson_and_partner_draws_are_numpys_draw_for_draw():
    # the walk draws K and a partner's index by its own helpers (no exp, no array per
    # draw); the same stream must give numpy's own Generator.poisson and .integers, and
    # leave the stream where those leave it
    import numba

    from chainsplit.numerics.mc.meanfield import _exp_neg, _pick, _poisson

    @numba.njit
    def ours(rng, mus, en, ns, out):
        for i in range(out.shape[0]):
            out[i, 0] = _poisson(rng, mus[i], en[i])
            out[i, 1] = _pick(rng, ns[i])
        return rng.random()

    @numba.njit
    def numpys(rng, mus, ns, out):
        for i in range(out.shape[0]):
            out[i, 0] = rng.poisson(mus[i]) if mus[i] > 0 else 0
            out[i, 1] = rng.integers(0, ns[i])
        return rng.random()

    g = np.random.default_rng(0)
    mus = np.concatenate([[0.0, 1e-12, 9.999, 10.0, 35.0], g.uniform(0, 3, 4000)])
    ns = np.concatenate([[1, 2, 3, 2 ** 32 - 1, 2 ** 32, 2 ** 32 + 7], g.integers(1, 50_000, mus.size - 6)])
    a, b = np.empty((mus.size, 2), np.int64), np.empty((mus.size, 2), np.int64)
    ra, rb = (np.random.Generator(np.random.SFC64(42)) for _ in range(2))
    assert ours(ra, mus, _exp_neg(mus), ns, a) == numpys(rb, mus, ns, b)
    assert np.array_equal(a, b)
    assert a[:, 0].max() > 20 and len(set(a[:5, 1])) > 1   # both branches of each were taken


def test_every_arrival_of_the_measured_row_becomes_a_partner():
    # a field measurement records the arrivals of its row only; with one sweep (no
    # damping) each cell's mu is its arrivals / (rho area samples), so its partner count,
    # counted independently from the recorded forces, must be rho area samples mu exactly
    from chainsplit.numerics.mc.meanfield import cells, prepare
    sc = from_dict({"geometry": {"width": 200.0, "height": 60.0}, "source": {"kind": "two-chains"},
                    "medium": {"kind": "mean-field", "mf_samples": 24, "mf_iterations": 1},
                    "effects": {"merging": True, "small_forces": "cutoff", "cutoff": 1e-4}}, "box")
    nx, nz = cells(sc)
    assert nx > 1 and nz > 1   # several columns and rows: a row's cells among others
    f = prepare(sc, seed=3, workers=2)
    area = sc.geometry.width * sc.geometry.height / (nx * nz)
    counts = np.diff(f.start)
    assert counts.sum() > 0
    np.testing.assert_allclose(counts, f.mu * sc.medium.defect_density * area * 24, rtol=1e-12, atol=1e-9)


def test_ledger_closes_with_the_exchange():
    r = run(_layer(medium__mf_samples=16, geometry__height=100.0), 64, seed=3)
    s = r.summary()
    assert s["ledger_residual"] < 1e-10     # applied = walls + dropped + exchange, per sample
    assert "mean_field_iterations" in s and len(s["mean_field_iterations"]) == 3 * r.data["mf_mu"].shape[0]
    # the self-consistency verdict: the z exchange within 3 standard errors of zero, and
    # those errors small enough to tell (below EXCHANGE_KNOWN of the load)
    from chainsplit.numerics.mc.tallies import EXCHANGE_KNOWN, summarize
    d = dict(r.data)
    ez = d["exchange"][:, 1] - d["exchange"][:, 1].mean()
    for scale in (0.5, 1.5):   # 3 standard errors at half, then 1.5 times EXCHANGE_KNOWN
        e = ez * scale * EXCHANGE_KNOWN / (3 * ez.std(ddof=1) / math.sqrt(ez.size))
        se = e.std(ddof=1) / math.sqrt(e.size)
        within = "yes" if scale < 1 else "undecided"
        for shift, want in ((0.0, within), (2.9 * se, within), (3.1 * se, "no"), (-3.1 * se, "no")):
            d["exchange"] = np.column_stack([d["exchange"][:, 0], e + shift])
            assert summarize(d, 64, 1.0)["field_self_consistent"] == want, (scale, shift)


def test_deep_population_reaches_the_derived_fixed_point():
    # 10 mean free paths, cutoff 1e-8 (it removes no chains); the tolerance is the field
    # rows' measured scatter, 3 standard errors
    r = run(_layer(), 64, seed=7)
    rows = r.data["mf_mu"].ravel()[4:-1]      # below 0.4 h, the last row (no chains from below) left out
    se = rows.std(ddof=1) / math.sqrt(rows.size)
    assert abs(rows.mean() - float(merging.fixed_point())) < 3 * se + 1e-12, (rows, se)


def test_3d_layer_reaches_the_same_fixed_point_with_a_closed_ledger():
    # mu* = 1 whatever the dimension (theory.merging: the root of g(mu) = mu does not
    # involve D); a 3-D laterally uniform layer of 10.5 mean free paths (spheres of radius 1,
    # lambda = 1/(pi a^2 rho) = 11.4), cutoff 1e-9: the deep rows' mean within 3 standard
    # errors of their measured scatter, and the 3-component ledger closed by the exchange
    sc = _layer(geometry__dim=3, geometry__width=40.0, geometry__height=120.0, medium__mf_samples=64,
                effects__cutoff=1e-9)
    r = run(sc, 128, seed=7)
    rows = r.data["mf_mu"].ravel()
    assert rows.size == round(120.0 / sc.mean_free_path) and r.data["mf_mu"].shape[1] == 1   # one column
    deep = rows[int(0.4 * rows.size):-1]
    se = deep.std(ddof=1) / math.sqrt(deep.size)
    assert abs(deep.mean() - float(merging.fixed_point())) < 3 * se, (rows, se)
    assert r.data["exchange"].shape[1] == 3 and r.summary()["ledger_residual"] < 1e-10
    # the same numbers on 2 workers in other chunks (the field's parts on 2 threads)
    r2 = run(sc, 128, seed=7, chunk=64, workers=2)
    assert np.array_equal(r.data["mf_mu"], r2.data["mf_mu"])
    assert np.array_equal(r.data["bottom_integral"], r2.data["bottom_integral"])


@pytest.mark.parametrize("over, key", [
    ({"medium": {"kind": "mean-field"}, "geometry": {"dim": 3}}, "geometry.dim"),
    ({"medium": {"kind": "mean-field", "mf_cells": [4, 0]}, "geometry": {"dim": 3, "sides": "periodic"},
      "source": {"kind": "uniform"}}, "medium.mf_cells"),
    ({"medium": {"kind": "mean-field"}, "effects": {"small_forces": "roulette"}}, "effects.small_forces"),
    ({"medium": {"kind": "mean-field"}, "effects": {"branching": "sample"}}, "effects.branching"),
    ({"medium": {"kind": "mean-field", "mf_cells": [1]}}, "medium.mf_cells"),
    ({"medium": {"kind": "mean-field", "mf_iterations": 0}}, "medium.mf_iterations"),
    ({"medium": {"kind": "frozen", "mf_samples": 10}}, "medium.mf_samples"),
    ({"medium": {"kind": "mean-field", "mf_damping": 0.95}}, "medium.mf_damping"),
    ({"medium": {"kind": "mean-field", "mf_damping": True}}, "medium.mf_damping"),
    ({"medium": {"kind": "frozen", "mf_damping": 0.5}}, "medium.mf_damping"),
    ({"medium": {"kind": "mean-field"}, "tallies": {"network": True}}, "tallies.network"),
])
def test_bad_mean_field_scenes_are_refused_by_name(over, key):
    with pytest.raises(SceneError, match=key.replace(".", r"\.")):
        from_dict(over)


def test_damping_keeps_its_share_of_the_last_mu():
    # one column: a row's final mu is d * (its first measurement) + (1 - d) * (its second),
    # each measurement as recorded in the field's history
    from chainsplit.numerics.mc.meanfield import prepare
    d = 0.4
    f = prepare(_layer(medium__mf_samples=16, medium__mf_iterations=2, medium__mf_damping=d,
                       geometry__height=100.0), 8)
    hist = {(m["iteration"], m["row"]): m["mu_row_mean"] for m in f.history}
    want = np.array([d * hist[0, r] + (1 - d) * hist[1, r] for r in range(f.nz)])
    assert np.allclose(f.mu, want, rtol=1e-12, atol=0)
    assert not np.allclose(f.mu, [hist[1, r] for r in range(f.nz)])


def test_capped_chains_are_booked():
    # a work cap far below what a sample needs: the chains it stops keep the ledger closed
    r = run(_layer(medium__mf_samples=16, geometry__height=100.0, effects__max_events=100), 16, seed=4)
    s = r.summary()
    assert s["capped_samples"] == 16
    assert s["ledger_residual"] < 1e-10


def test_deterministic_solution_agrees_with_the_dsmc():
    # the same equation solved twice, in a layer of 2.8 lambda; the DSMC's error is the
    # scatter of runs on independent fields (each field is built from finite samples), the
    # grid's (31 angles, 4 bins a decade) is its measured change on a grid twice as fine at
    # h = 100: 0.0012 in the merging fraction, 0.004 in the chains per width
    from chainsplit.numerics.laws import get_law
    from chainsplit.numerics.transport.merging import MergeGrid, solve_merging_slab
    sc = _layer(geometry__height=50.0, effects__cutoff=1e-5, medium__mf_samples=64)
    rho = sc.medium.defect_density
    vals = []
    for seed in range(4):
        d = run(sc, 128, seed=20 + seed).data
        deep = slice(5, 10)
        vals.append([d["ms_merge"][:, deep].mean() / rho, d["ms_crossing"][:, deep].mean()])
    vals = np.array(vals)
    mc, se = vals.mean(axis=0), vals.std(axis=0, ddof=1) / math.sqrt(vals.shape[0])
    s = solve_merging_slab(get_law("independent-angles"), sc.theta_max, 50.0, sc.mean_free_path, rho, 4.0,
                           4.0 / 250.0, 1e-5, MergeGrid(31, 4))
    z = s.z > 25.0
    det = np.array([s.merge[z].mean(), s.crossing[z].mean()])
    grid = np.array([0.0012, 0.004])
    assert np.all(np.abs(det - mc) < 3 * np.hypot(se, grid)), (det, mc, se)


def test_remaining_distance_of_a_geometric_sequence_is_exact():
    # f_n = L + c r^n: three terms give r and hence the distance of the last from L
    from chainsplit.numerics.transport.merging import _remaining
    for L, c, r in ((1.0, 0.3, 0.7), (-0.2, -0.05, 0.9), (0.5, 0.01, 0.2)):
        f = [L + c * r ** n for n in range(3)]
        assert _remaining([f[0]], [f[1]], [f[2]]) == pytest.approx(abs(f[2] - L), rel=1e-9)
    assert _remaining([0.0], [1.0], [2.5]) == math.inf   # changes that grow: not converging
    assert _remaining([1.0, 0.0], [1.0, 0.1], [1.0, 0.15]) == pytest.approx(0.05)   # the largest of the forces


def test_passes_run_until_the_force_leaving_is_converged():
    # at theta_M = 60 deg mu settles many passes before the force leaving the layer does
    # (docs/physics.md section 9; the slowest is the top's, carried by chains going up): the
    # result of the default rule is within its stated force error of the limit, taken as a
    # run with tolerances 20 times tighter; a coarse grid, since the rule is the grid's own
    from chainsplit.numerics.laws import get_law
    from chainsplit.numerics.transport.merging import MergeGrid, solve_merging_slab
    args = (get_law("independent-angles"), math.radians(60), 200.0, 17.9, 0.028, 4.0, 0.008, 1e-5,
            MergeGrid(11, 2, dz_over_lambda=0.5))
    s = solve_merging_slab(*args)
    tight = solve_merging_slab(*args, tol=1e-4, tol_force=1e-4, max_passes=80)
    assert s.converged and tight.converged and tight.passes > s.passes
    mu_only = solve_merging_slab(*args, tol_force=1e3)   # the old rule: mu alone
    assert abs(mu_only.top_force - tight.top_force) > 5 * abs(s.top_force - tight.top_force)
    for key in ("bottom_integral", "top_force", "dropped_force"):
        assert abs(getattr(s, key) - getattr(tight, key)) < 2 * s.force_error + 2e-4, key


def flat_chain_start(arrivals: float, height: float, force: float):
    """A ``start`` for the mean-field solvers: every cell below 0.2 h holds ``arrivals`` per
    unit width (area in 3-D) per unit depth, in the angle bin (polar node) nearest horizontal
    (in 2-D moving +x), at the force bin nearest ``force``."""
    def start(theta, f, nz):
        s = np.zeros((nz, theta.size, f.size))
        s[nz // 5:, np.argmin(np.abs(theta - math.pi / 2)), np.argmin(np.abs(np.log(f / force)))] = (
            arrivals * height / nz)
        return s
    return start


def assert_same_solution(base, flat, deep):
    """``flat`` (a solution from another start) is ``base`` to the tolerances 1e-6 the two
    were solved to, and its start was used (its first pass moves mu by far more)."""
    assert base.converged and flat.converged
    assert flat.history[0][0] > base.history[0][0] + 0.2
    assert np.max(np.abs(flat.mu - base.mu)) < 1e-4
    for key in ("bottom_integral", "top_force", "dropped_force"):
        assert abs(getattr(flat, key) - getattr(base, key)) < 1e-5, key
    assert flat.sigma_xx[deep].sum() / flat.sigma_zz[deep].sum() == pytest.approx(
        base.sigma_xx[deep].sum() / base.sigma_zz[deep].sum(), rel=1e-4)   # the tolerances leave 1.5e-5


def test_the_passes_reach_one_solution_from_a_population_of_flat_chains():
    # the DSMC's outlying fields (docs/physics.md section 9) are rich in nearly flat chains
    # of large force that carry a net lateral force: started from such a population (every
    # cell below 0.2 h holds 8 times the deep arrivals again, in the bin nearest horizontal
    # moving +x, each with 100 times the load's chain force), the passes end in the solution
    # reached from no population, to the tolerance; and the start is used
    from chainsplit.numerics.laws import get_law
    from chainsplit.numerics.transport.merging import MergeGrid, solve_merging_slab
    rho, chain_f = 0.028, 0.008
    args = (get_law("independent-angles"), math.radians(30), 60.0, 17.9, rho, 4.0, chain_f, 1e-5,
            MergeGrid(11, 2, dz_over_lambda=0.5))
    kw = {"tol": 1e-6, "tol_force": 1e-6, "max_passes": 200}
    base = solve_merging_slab(*args, **kw)
    flat = solve_merging_slab(*args, **kw, start=flat_chain_start(8 * base.mu.max() * rho, 60.0, 100 * chain_f))
    assert_same_solution(base, flat, base.z > 24.0)
    with pytest.raises(ValueError, match="start"):
        solve_merging_slab(*args, start=lambda theta, f, nz: -np.ones((nz, theta.size, f.size)))
    with pytest.raises(ValueError, match="start"):
        solve_merging_slab(*args, start=lambda theta, f, nz: np.zeros((nz + 1, theta.size, f.size)))


def test_deterministic_solver_refuses_bad_grids():
    from chainsplit.numerics.transport.merging import MergeGrid, solve_merging_slab
    with pytest.raises(ValueError, match="n_theta"):
        MergeGrid(30, 4)
    with pytest.raises(ValueError, match="cutoff"):
        from chainsplit.numerics.laws import get_law
        solve_merging_slab(get_law("independent-angles"), 0.5, 50.0, 17.9, 0.028, 4.0, 0.008, 0.01)
    with pytest.raises(ValueError, match="tol_force"):
        solve_merging_slab(get_law("independent-angles"), 0.5, 50.0, 17.9, 0.028, 4.0, 0.008, 1e-5, tol_force=0.0)
    with pytest.raises(ValueError, match="max_passes"):
        solve_merging_slab(get_law("independent-angles"), 0.5, 50.0, 17.9, 0.028, 4.0, 0.008, 1e-5, max_passes=0)


def _direct_convolution(c, idx, pw, fx, fz, lf0, per_decade, nth, nf):
    """Every pair summed as vectors and binned from its own angle and force (no table):
    the angle shared linearly between neighbouring bins, the force so that the expected
    force is exact; what falls below the grid's lowest edge is counted as lost force
    (``partial`` counts the pairs whose lower force share alone falls below it)."""
    out, lost, partial = np.zeros(nth * nf), 0.0, 0
    dth, step = 2 * math.pi / nth, 10.0 ** (1.0 / per_decade) - 1.0
    for i in np.flatnonzero(c > 1e-10 * c.max()):
        for j, w in zip(idx, pw):
            rx, rz = fx[i] + fx[j], fz[i] + fz[j]
            r, wgt = math.hypot(rx, rz), c[i] * w
            u = (math.log10(r) - lf0) * per_decade - 0.5
            if u < -0.5:
                lost += wgt * r
                continue
            t = (math.atan2(rx, rz) + math.pi) / dth - 0.5
            it, jf = math.floor(t), math.floor(u)
            qt, pf = t - it, (10.0 ** ((u - jf) / per_decade) - 1.0) / step
            for a, wa in ((0, 1 - qt), (1, qt)):
                for b, wb in ((0, 1 - pf), (1, pf)):
                    if jf + b < 0:
                        lost += wgt * wa * wb * r * 10.0 ** ((jf + b - u) / per_decade)
                        partial += 1
                    else:
                        out[((it + a) % nth) * nf + min(jf + b, nf - 1)] += wgt * wa * wb
    return out, lost, partial


def test_tabulated_convolution_is_the_direct_binning_of_every_pair():
    # the solver bins pair sums through a table of (angle difference, force bins); on a
    # small grid with random weights it must equal summing every pair directly, and give
    # the same numbers whatever the number of threads
    import numba

    from chainsplit.numerics.transport.merging import PairMatrix, _pair_rows, _pair_table

    def _convolve(c, idx, pw, tab, nth, nf):   # as the solver merges: the partners' matrix applied to c
        return PairMatrix(_pair_rows, nth * nf, (idx, pw, tab, nth, nf))(c)

    nth, nf, per_decade, lf0 = 15, 7, 2, -2.0
    theta = -math.pi + (np.arange(nth) + 0.5) * 2 * math.pi / nth
    f = 10 ** (lf0 + (np.arange(nf) + 0.5) / per_decade)
    fx, fz = (np.sin(theta)[:, None] * f).ravel(), (np.cos(theta)[:, None] * f).ravel()
    rng = np.random.default_rng(5)
    c = rng.random(nth * nf) ** 4
    idx = np.sort(rng.choice(nth * nf, 60, replace=False))
    pw = rng.random(idx.size)
    tab = _pair_table(nth, f, lf0, per_decade)
    got, lost = _convolve(c, idx, pw, tab, nth, nf)
    ref, ref_lost, partial = _direct_convolution(c, idx, pw, fx, fz, lf0, per_decade, nth, nf)
    assert partial > 0 and ref_lost > 0 and np.count_nonzero(ref) > nth   # losses below the grid occur
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-14)
    assert math.isclose(lost, ref_lost, rel_tol=1e-12)
    n0 = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = _convolve(c, idx, pw, tab, nth, nf)
    finally:
        numba.set_num_threads(n0)
    assert np.array_equal(one[0], got) and one[1] == lost


def _given_field_scene(cells="[4, 3]"):
    medium = {"kind": "mean-field", "mf_samples": 24, "mf_cells": [int(v) for v in cells[1:-1].split(",")]}
    return from_dict({"geometry": {"width": 200.0, "height": 60.0}, "source": {"kind": "two-chains"}, "medium": medium,
                      "effects": {"merging": True, "small_forces": "cutoff", "cutoff": 1e-4}}, "box")


def test_a_given_field_is_the_solutions_cells_averaged_and_drawn():
    """``field_from_grid``: a field cell's mu is the area average of the solution's cells
    over it (here 2 x 2 finer cells, then columns that straddle the field's), and its
    partners are drawn from the bins of the solution's arrivals it overlaps, in proportion,
    each at its bin's force vector f (sin theta, cos theta)."""
    from chainsplit.numerics.mc.meanfield import field_from_grid
    sc = _given_field_scene()
    rng = np.random.default_rng(5)
    theta, f = np.array([-0.4, 0.3]), np.array([0.01, 0.1, 1.0])
    mu = rng.uniform(0.2, 1.5, (6, 8))
    arr = np.zeros((6, 8, 2, 3))
    arr[:2, :2, 1, 2] = 3.0                                  # field cell (0, 0): one bin only
    arr[2:4, 2:4] = rng.uniform(0.0, 1.0, (2, 2, 2, 3))      # field cell (1, 1): a mixture
    fld = field_from_grid(sc, np.linspace(-100, 100, 9), np.linspace(0, 60, 7), mu, arr, theta, f, 4000, seed=2)
    assert (fld.nx, fld.nz) == (4, 3)
    blocks = mu.reshape(3, 2, 4, 2).mean(axis=(1, 3))
    np.testing.assert_allclose(fld.mu.reshape(3, 4), blocks, rtol=1e-13)
    one = fld.partners[fld.start[0]:fld.start[1]]
    np.testing.assert_allclose(one, np.tile([math.sin(0.3), math.cos(0.3), 0.0], (4000, 1)), rtol=1e-13)
    assert fld.start[2] == fld.start[1]                       # a cell with no arrivals has no partners
    mixed = fld.partners[fld.start[5]:fld.start[6]]
    w = arr[2:4, 2:4].sum(axis=(0, 1)).ravel()
    p = w / w.sum()
    vec = np.stack([np.sin(theta)[:, None] * f, np.cos(theta)[:, None] * f], -1).reshape(-1, 2)
    counts = np.array([np.sum(np.all(np.isclose(mixed[:, :2], v, rtol=1e-12, atol=0), axis=1)) for v in vec])
    assert counts.sum() == 4000
    assert np.all(np.abs(counts - 4000 * p) <= 5 * np.sqrt(4000 * p * (1 - p)))   # multinomial, 5 sigma
    # columns that straddle the field's: 3 solution columns under 4 field columns
    fld3 = field_from_grid(sc, np.linspace(-100, 100, 4), np.linspace(0, 60, 2), np.array([[0.3, 0.9, 1.2]]),
                           np.ones((1, 3, 2, 3)), theta, f, 10)
    cut = -100 + 200 / 3                                      # the first solution column's right edge
    np.testing.assert_allclose(fld3.mu.reshape(3, 4)[:, 0], 0.3, rtol=1e-13)      # inside it
    np.testing.assert_allclose(fld3.mu.reshape(3, 4)[:, 1], ((cut + 50) * 0.3 - cut * 0.9) / 50, rtol=1e-13)


def test_a_run_on_a_given_field_uses_it_and_refuses_what_it_cannot_keep(tmp_path):
    from chainsplit.numerics.mc.meanfield import field_from_grid
    sc = _given_field_scene()
    fld = field_from_grid(sc, np.linspace(-100, 100, 5), np.linspace(0, 60, 4), np.full((3, 4), 0.7),
                          np.ones((3, 4, 1, 1)), np.array([0.0]), np.array([0.02]), 50)
    r = run(sc, 64, seed=4, field=fld)
    np.testing.assert_array_equal(r.data["mf_mu"], np.full((3, 4), 0.7))
    assert r.summary()["ledger_residual"] < 1e-10
    with pytest.raises(ValueError, match="field"):
        run(sc, 64, seed=4, field=fld, out=tmp_path / "r")
    with pytest.raises(ValueError, match="cells"):
        run(_given_field_scene("[2, 3]"), 64, seed=4, field=fld)
    with pytest.raises(ValueError, match="partners"):
        field_from_grid(sc, np.linspace(-100, 100, 5), np.linspace(0, 60, 4), np.ones((3, 4)), np.ones((3, 4, 1, 1)),
                        np.array([0.0]), np.array([0.02]), 0)
    with pytest.raises(ValueError, match="arrivals"):
        field_from_grid(sc, np.linspace(-100, 100, 5), np.linspace(0, 60, 4), np.ones((3, 4)), np.ones((3, 3, 1, 1)),
                        np.array([0.0]), np.array([0.02]))
