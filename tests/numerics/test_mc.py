"""The Monte Carlo: scenes, ledger, unbiasedness, error bars, convergence checks, seeds."""
import json
import math

import numpy as np
import pytest

from chainsplit.cli import main
from chainsplit.numerics.mc.run import run
from chainsplit.numerics.mc.scene import SceneError, from_dict, load
from chainsplit.numerics.mc.tallies import convergence


def annealed(**sections):
    base = {"geometry": {"dim": 2, "width": 100.0, "height": 40.0},
            "medium": {"kind": "annealed", "defect_density": 0.028},
            "splitting": {"law": "independent-angles", "theta_max": "30deg"},
            "effects": {"merging": False, "small_forces": "none", "cutoff": 0.0}}
    for k, v in sections.items():
        base.setdefault(k, {}).update(v)
    return from_dict(base, "test")


def frozen(h=60.0, **effects):
    return from_dict({"geometry": {"width": 120.0, "height": h},
                      "effects": {"merging": True, "small_forces": "cutoff", "cutoff": 1e-4} | effects},
                     "frozen-test")


# scenes ----------------------------------------------------------------------------
@pytest.mark.parametrize("data,word", [
    ({"geometry": {"hieght": 3}}, "geometry.hieght"),
    ({"colour": {}}, "colour"),
    ({"medium": {"kind": "annealed"}, "effects": {"merging": True}}, "effects.merging"),
    ({"medium": {"defect_density": 0.3}}, "medium.defect_density"),
    ({"splitting": {"theta_max": "100deg"}}, "theta_max"),
    ({"geometry": {"width": -5}}, "geometry.width"),
    ({"splitting": {"law": "nope"}}, "law"),
    ({"effects": {"branching": "sample"}}, "effects.branching"),
    ({"source": {"kind": "uniform", "spacing": 5000.0}}, "source.spacing"),
    ({"effects": {"small_forces": "roulette"}}, "effects.small_forces"),
    ({"geometry": {"sides": "open"}}, "geometry.sides"),
    ({"tallies": {"fields": True, "field_cells": [0, 5]}}, "tallies.field_cells"),
])
def test_scene_errors(data, word):
    with pytest.raises(SceneError, match=word.replace(".", r"\.")):
        from_dict(data)


def test_shipped_scenes_and_overrides():
    for name in ("fig3", "fig4", "fig5", "annealed", "annealed3d"):
        load(name)
    s = load("fig4", ["geometry.height=100", "splitting.theta_max=20deg"])
    assert s.geometry.height == 100 and s.splitting.theta_max == "20deg"
    assert s.mean_free_path == pytest.approx(1 / (2 * 0.028))
    with pytest.raises(SceneError, match="SECTION.KEY=VALUE"):
        load("fig4", ["height=3"])


# ledger ----------------------------------------------------------------------------
def test_ledger_closes_frozen_with_merging():
    r = run(frozen(), 6, seed=4)
    assert np.max(r.data["ledger_residual"]) < 1e-12


def test_unsettled_samples_are_scored_and_counted():
    # a work cap far below what a settle needs: no sample can settle, and every one of
    # them is still scored (its bottom integral recorded) and counted, never dropped
    s = frozen(h=80.0)
    s.source.kind = "uniform"   # 30 chains: a settle needs thousands of updates
    s.effects.max_events, s.effects.retries = 100, 1
    r = run(s, 4, seed=4)
    sm = r.summary()
    assert sm["unsettled"] == 4 and np.all(r.per_sample("retried") == 1)
    assert np.all(r.per_sample("events") == 101)   # stopped at the cap + 1st update over it
    assert r.per_sample("bottom_integral").shape == (4,) and "ledger_residual_unsettled" in sm


def test_ledger_closes_annealed_full_branching_with_cutoff():
    r = run(annealed(effects={"small_forces": "cutoff", "cutoff": 1e-3}), 64, seed=5)
    assert np.max(r.data["ledger_residual"]) < 1e-12
    assert np.any(np.linalg.norm(r.data["dropped"], axis=1) > 0)  # the cutoff did drop force


def test_ledger_closes_in_expectation_with_branch_sampling():
    r = run(annealed(effects={"branching": "sample"}), 4000, seed=6)
    res = r.data["ledger_residual_vec"]
    se = res.std(axis=0, ddof=1) / math.sqrt(res.shape[0])
    assert np.all(np.abs(res.mean(axis=0)) < 4 * se)   # 4 standard errors
    assert np.max(r.data["ledger_residual"]) > 1e-3     # but not per sample


def _compare(r1, r2, key="bottom_integral"):
    a, b = r1.data[key], r2.data[key]
    d = a.mean() - b.mean()
    se = math.hypot(a.std(ddof=1) / math.sqrt(a.size), b.std(ddof=1) / math.sqrt(b.size))
    return d, se


def test_branch_sampling_agrees_with_branching():
    d, se = _compare(run(annealed(), 400, seed=7), run(annealed(effects={"branching": "sample"}), 6000, seed=8))
    assert abs(d) < 4 * se, (d, se)


def test_roulette_unbiased_cutoff_biased():
    none = run(annealed(), 600, seed=9)
    roul = run(annealed(effects={"small_forces": "roulette", "cutoff": 0.05, "roulette_survival": 0.3}), 3000, seed=10)
    d, se = _compare(none, roul)
    assert abs(d) < 4 * se, (d, se)
    cut = run(annealed(effects={"small_forces": "cutoff", "cutoff": 0.05}), 600, seed=11)
    d, se = _compare(none, cut)
    assert d > 6 * se, (d, se)   # dropping forces below 0.05 loses a measurable share


def test_error_bars_cover_truth_at_stated_rate():
    # With periodic sides and no cutoff, the vertical force leaving through the top and
    # bottom is 1 in expectation (force balance); branch sampling makes it random.
    scene = annealed(geometry={"sides": "periodic", "height": 20.0}, effects={"branching": "sample"})
    inside1 = inside2 = 0
    runs = 120
    for k in range(runs):
        r = run(scene, 40, seed=100 + k)
        z = r.wall_force("top", per_sample=True)[:, -1] + r.wall_force("bottom", per_sample=True)[:, -1]
        st = convergence(z)
        inside1 += abs(st["mean"] - 1) < st["se"]
        inside2 += abs(st["mean"] - 1) < 2 * st["se"]
    # binomial 99.9% bands around 68.3% and 95.4% for 120 runs
    assert 0.683 - 3.3 * math.sqrt(0.683 * 0.317 / runs) < inside1 / runs < 0.683 + 3.3 * math.sqrt(0.683 * 0.317 / runs)
    assert inside2 / runs > 0.954 - 3.3 * math.sqrt(0.954 * 0.046 / runs)


def test_supercritical_scene_is_flagged():
    # a deep periodic slab: chains wander for ~(h/lambda)^2 collisions, each multiplying
    # the sampled weight by sum(w) > 1 on average: the weights' distribution is heavy tailed
    scene = annealed(geometry={"sides": "periodic", "height": 400.0},
                     splitting={"theta_max": "60deg"}, effects={"branching": "sample", "max_events": 20000})
    r = run(scene, 400, seed=12)
    st = r.summary()["bottom_integral_stats"]
    assert not st["trustworthy"], st
    assert any("tail" in p or "variance" in p or "R " in p or "relative" in p for p in st["problems"])


def test_convergence_statistics_on_a_benign_case():
    x = np.random.default_rng(0).normal(5, 1, 20000)
    st = convergence(x, seconds=1.0)
    assert st["trustworthy"] and abs(st["mean"] - 5) < 4 * st["se"]


# seeds, workers, resume -------------------------------------------------------------
def test_same_seed_same_numbers_any_workers_and_chunks(tmp_path):
    # annealed: random streams are per 4096 samples, so chunks of 4096 on one worker and
    # of 8192 on two workers must give the same numbers bit for bit
    s = annealed(effects={"branching": "sample"})
    a = run(s, 10000, seed=21, chunk=4096)
    b = run(s, 10000, seed=21, chunk=8192, workers=2)
    for k in a.data:
        np.testing.assert_array_equal(a.data[k], b.data[k])
    # frozen: one stream per sample
    f = frozen(h=40.0)
    a = run(f, 6, seed=22, chunk=2)
    b = run(f, 6, seed=22, chunk=3, workers=2)
    for k in a.data:
        np.testing.assert_array_equal(a.data[k], b.data[k])
    with pytest.raises(ValueError, match="chunk must be a positive multiple of 4096"):
        run(s, 3000, seed=21, chunk=50)


def test_a_run_smaller_than_its_chunk_is_shared_by_the_workers_and_resumes_as_saved(tmp_path):
    # 8192 annealed samples (two streams of 4096) were one chunk of 16384, which one of two
    # workers ran alone: the default chunk now gives each worker one; a resume keeps the
    # chunk the run was saved with, whatever the workers now, and the numbers stay the same
    s = annealed(effects={"branching": "sample"})
    two = run(s, 8192, seed=31, workers=2, out=tmp_path / "r")
    assert two.chunk == 4096 and len(list((tmp_path / "r" / "chunks").glob("chunk_*.npz"))) == 2
    (tmp_path / "r" / "chunks" / "chunk_000001.npz").unlink()
    again = run(s, 8192, seed=31, workers=1, out=tmp_path / "r", resume=True)
    one = run(s, 8192, seed=31, workers=1)
    assert again.chunk == 4096 and one.chunk == 8192
    for k in one.data:
        np.testing.assert_array_equal(one.data[k], two.data[k])
        np.testing.assert_array_equal(one.data[k], again.data[k])


def test_resume_identical(tmp_path):
    s = frozen(h=40.0)
    full = run(s, 12, seed=3, out=tmp_path / "a")
    part = tmp_path / "b"
    run(s, 12, seed=3, out=part)
    (part / "chunks" / "chunk_000001.npz").unlink()   # as if killed during chunk 1
    again = run(s, 12, seed=3, out=part, resume=True)
    for k in full.data:
        np.testing.assert_array_equal(full.data[k], again.data[k])
    with pytest.raises(ValueError, match="resume"):
        run(s, 12, seed=4, out=part, resume=True)


def test_frozen_network_types_and_order_report():
    s = frozen(h=80.0)
    s.tallies.network = True
    s.tallies.order_check = True
    r = run(s, 4, seed=2)
    types = r.data["network_types"]
    assert np.sum(types == 1) > 10 and np.sum(types == 2) >= 1   # splits and merges occur
    sm = r.summary()
    assert "order_differs" in sm and "unsettled" in sm


def test_frozen_uniform_load_and_fields():
    from chainsplit.numerics.mc.defects import place_defects
    from chainsplit.numerics.mc.frozen import C_DIR, C_END, C_FORCE, C_START, Network
    from chainsplit.numerics.mc.geometry import source_chains
    s = frozen(h=40.0)
    s.source.kind, s.source.spacing = "uniform", 6.0
    s.tallies.fields = True
    sid, pos, dirs, f = source_chains(s, np.random.default_rng(0), 2)
    # per sample, a comb across the full width 120, 6 apart, sharing the unit force
    assert np.sum(sid == 0) == 20 and np.sum(f[sid == 1]) == pytest.approx(1.0, abs=1e-15)
    x = pos[sid == 0, 0]
    assert np.allclose(np.diff(x), 6.0) and np.all(np.abs(x) <= 60) and np.all(dirs[:, -1] == 1)
    r = run(s, 3, seed=8)
    assert np.max(r.data["ledger_residual"]) < 1e-12
    # the track-length field puts each segment's f * length in one cell: the grid total
    # equals the sum over the network's segments, recomputed here from the chains
    rng = np.random.default_rng(1)
    d = place_defects(rng, 60.0, 40.0, 0.028, 1.0)
    net = Network(s, rng, d)
    assert net.settle()[0]
    ch = net.chains()
    seg = ch[:, C_END] - ch[:, C_START]
    fl = np.sum(ch[:, C_FORCE] * np.hypot(seg[:, 0], seg[:, 1]))
    from chainsplit.numerics.mc.tallies import ChunkTally
    t = ChunkTally(s, 1)
    t.track(np.zeros(ch.shape[0], int), ch[:, C_START], ch[:, C_DIR], ch[:, C_FORCE], np.hypot(seg[:, 0], seg[:, 1]),
            rng)
    assert t.fields[0, 0].sum() == pytest.approx(fl, rel=1e-12) and fl > 40.0


@pytest.mark.parametrize("dim, periodic", [(2, True), (2, False), (3, True)])
def test_field_track_scores_each_flight_at_its_drawn_point(dim, periodic):
    # the compiled track-length tally against the estimator written out in numpy: the
    # point u l along the flight, wrapped across a periodic seam, in its (x, z) cell,
    # f l g(n) added for the six fields by np.add.at (another order of the sums: allclose)
    from chainsplit.numerics.mc.tallies import FIELDS, ChunkTally
    s = annealed(geometry={"dim": dim, "sides": "periodic" if periodic else "absorbing"},
                 tallies={"fields": True, "field_cells": [7, 9]})
    g = np.random.default_rng(3)
    n, w, h = 5000, 50.0, 40.0
    sid = g.integers(0, 6, n)
    pos = np.column_stack([g.uniform(-w, w, (n, dim - 1)), g.uniform(0, h, n)])
    d = g.normal(size=(n, dim))
    d /= np.linalg.norm(d, axis=1)[:, None]
    f, ell = g.exponential(size=n), g.exponential(30.0, n)
    t = ChunkTally(s, 6)
    t.track(sid, pos, d, f, ell, np.random.default_rng(9))
    u = np.random.default_rng(9).random(n)
    p = pos + (u * ell)[:, None] * d
    x = (p[:, 0] + w) % (2 * w) - w if periodic else p[:, 0]
    assert np.any(np.abs(p[:, 0]) > w)   # points beyond the sides: wrapped, or clipped to the side's cells
    cell = np.clip((p[:, -1] / h * 9).astype(int), 0, 8) * 7 + np.clip(((x + w) / (2 * w) * 7).astype(int), 0, 6)
    want = np.zeros((6, 6, 63))
    a, b = d[:, 0], d[:, -1]
    for k, gk in enumerate((np.ones(n), a, b, a * a, a * b, b * b)):   # the order of FIELDS
        np.add.at(want, (sid, k, cell), f * ell * gk)
    assert len(FIELDS) == 6
    np.testing.assert_allclose(t.fields, want, rtol=1e-12, atol=1e-12)


def test_cli_simulate_json(tmp_path, capsys):
    assert main(["simulate", "annealed", "--samples", "20", "--seed", "1", "--out", str(tmp_path), "--json",
                 "--set", "geometry.height=30"]) == 0
    rec = json.loads(capsys.readouterr().out)
    for key in ("samples", "seed", "bottom_integral", "bottom_integral_error", "ledger_residual", "wall_seconds"):
        assert key in rec
    assert rec["seed"] == 1 and rec["scene"]["geometry"]["height"] == 30
    assert main(["simulate", "annealed", "--set", "medium.kind=plasma"]) == 2


def test_dask_cluster_gives_the_local_numbers_bit_for_bit(tmp_path):
    # a LocalCluster with 2 worker processes, reached as a user reaches a real cluster:
    # by its scheduler address on the command line; every tally must equal the local run's
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        for scene, n, extra in (("annealed", "12000", ["--set", "geometry.height=40"]),
                                ("fig4", "8", ["--set", "geometry.height=60"])):
            # one folder per path for both scenes: the second run replaces the first (--force)
            common = ["simulate", scene, "--samples", n, "--seed", "11", "--json", "--force"] + extra
            assert main(common + ["--scheduler", cluster.scheduler_address, "--out", str(tmp_path / "c")]) == 0
            assert main(common + ["--out", str(tmp_path / "l")]) == 0
            with np.load(tmp_path / "c" / "results.npz") as a, np.load(tmp_path / "l" / "results.npz") as b:
                assert a.files == b.files
                for k in a.files:
                    np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert main(["simulate", "fig4", "--samples", "2", "--scheduler", "tcp://127.0.0.1:9", "--out",
                 str(tmp_path / "x")]) == 2


# frozen media with periodic sides --------------------------------------------------
def periodic_frozen(h=60.0, w=120.0, tallies=None):
    return from_dict({"geometry": {"width": w, "height": h, "sides": "periodic"},
                      "source": {"kind": "uniform", "spacing": 4.0},
                      "effects": {"merging": True, "small_forces": "cutoff", "cutoff": 1e-4},
                      "tallies": {"fields": True, "field_cells": [1, 6]} | (tallies or {})}, "periodic-frozen")


def test_periodic_rsa_has_no_overlap_across_the_seam():
    from chainsplit.numerics.mc.defects import place_defects
    w = 20.0
    d = place_defects(np.random.default_rng(4), w, 30.0, 0.12, 1.0, periodic=True)   # coverage 0.38
    dx = d[:, None, 0] - d[None, :, 0]
    dx -= 2 * w * np.round(dx / (2 * w))
    r = np.hypot(dx, d[:, None, 1] - d[None, :, 1]) + np.eye(len(d)) * 10
    assert len(d) > 100 and r.min() >= 2.0 - 1e-12
    plain = place_defects(np.random.default_rng(4), w, 30.0, 0.12, 1.0)
    dxp = plain[:, None, 0] - plain[None, :, 0]
    dxp -= 2 * w * np.round(dxp / (2 * w))
    rp = np.hypot(dxp, plain[:, None, 1] - plain[None, :, 1]) + np.eye(len(plain)) * 10
    assert rp.min() < 2.0   # without the periodic test, discs do overlap across the seam


@pytest.mark.parametrize("dim", [2, 3])
def test_the_cell_grid_lists_each_disc_once_in_every_cell_its_box_overlaps(dim):
    # brute force: cell by cell, the discs whose bounding box (clipped to the grid) covers it,
    # in increasing index (the order the ray cast reads them in)
    from chainsplit.numerics.mc.defects import Grid
    w, h, a, cell = 10.0, 14.0, 1.0, 2.5
    rng = np.random.default_rng(4)
    pos = rng.uniform([-w] * (dim - 1) + [0.0], [w] * (dim - 1) + [h], size=(60, dim))
    g = Grid(pos, a, w, h, cell)
    n = (g.nx, g.ny, g.nz)
    lo = [np.clip(((pos[:, k] - a + (0 if k == dim - 1 else w)) / cell).astype(int), 0, nk - 1)
          for k, nk in zip(range(dim), (g.nx, g.ny, g.nz) if dim == 3 else (g.nx, g.nz))]
    hi = [np.clip(((pos[:, k] + a + (0 if k == dim - 1 else w)) / cell).astype(int), 0, nk - 1)
          for k, nk in zip(range(dim), (g.nx, g.ny, g.nz) if dim == 3 else (g.nx, g.nz))]
    if dim == 2:   # (x, z) -> (x, y = 0, z)
        lo, hi = [lo[0], np.zeros(60, int), lo[1]], [hi[0], np.zeros(60, int), hi[1]]
    for c in range(n[0] * n[1] * n[2]):
        ix, iy, iz = c % n[0], (c // n[0]) % n[1], c // (n[0] * n[1])
        want = [i for i in range(60) if lo[0][i] <= ix <= hi[0][i] and lo[1][i] <= iy <= hi[1][i]
                and lo[2][i] <= iz <= hi[2][i]]
        assert list(g.items[g.start[c]:g.start[c + 1]]) == want


def test_the_room_a_sample_grew_to_changes_nothing_for_the_next(monkeypatch):
    # Without merging these samples outgrow the first room (803 chain rows; they grow to 1606
    # and 3212): one chunk of four, where each sample starts with the room the last one grew
    # to, against each sample in a chunk of its own in a fresh process (no room remembered),
    # bit for bit; and a second chunk of the scene in the same process starts with the room
    # the first one grew to
    from chainsplit.numerics.mc import frozen
    sc = load("fig4", ("effects.merging=false", "geometry.height=120.0", "geometry.width=100.0",
                       "effects.max_events=400"))

    def rngs(js):
        return [np.random.Generator(np.random.SFC64(np.random.SeedSequence(2, spawn_key=(j,)))) for j in js]

    monkeypatch.setattr(frozen, "_ROOM", {})
    together = frozen.simulate_chunk(sc, rngs(range(4)), 4)
    (key, grown), = frozen._ROOM.items()
    assert grown > 803
    alone = []
    for j in range(4):
        monkeypatch.setattr(frozen, "_ROOM", {})
        alone.append(frozen.simulate_chunk(sc, rngs([j]), 1))
    assert not together["unsettled"].any()
    starts = []
    monkeypatch.setattr(frozen, "Network", lambda *a, _n=frozen.Network: starts.append(a[3]) or _n(*a))
    monkeypatch.setattr(frozen, "_ROOM", {key: grown})
    frozen.simulate_chunk(sc, rngs([0]), 1)
    assert starts == [grown]
    for key, v in together.items():
        if isinstance(v, np.ndarray) and v.ndim and v.shape[0] == 4:
            np.testing.assert_array_equal(v, np.concatenate([a[key] for a in alone]), err_msg=key)


def test_periodic_ray_cast_equals_a_cast_in_the_tiled_medium():
    # the periodic box against an absorbing box three periods wide holding three copies of
    # the discs: a ray from the middle copy must meet the same disc at the same distance
    # (or reach the same top/bottom wall) while it stays within the middle three periods
    from chainsplit.numerics.mc.defects import Medium, place_defects, ray_cast
    from chainsplit.numerics.mc.geometry import Box
    w, h = 15.0, 40.0
    rng = np.random.default_rng(9)
    d = place_defects(rng, w, h, 0.05, 1.0, periodic=True)
    m = d.shape[0]
    per = Medium.build(d, 1.0, Box(2, w, h, True), np.zeros((8, m)))
    tiles = np.concatenate([d + [s * 2 * w, 0.0] for s in (-1, 0, 1)])
    big = Medium.build(tiles, 1.0, Box(2, 3 * w, h, False), np.zeros((8, 3 * m)))
    checked = 0
    for _ in range(400):
        o = rng.uniform([-w, 0.0], [w, h])
        ang = rng.uniform(-np.pi, np.pi)
        nx_, nz_ = np.sin(ang), np.cos(ang)
        j, te, tw, wall = ray_cast(per, o[0], 0.0, o[1], nx_, 0.0, nz_, -1.0, -1)
        jb, teb, twb, wallb = ray_cast(big, o[0], 0.0, o[1], nx_, 0.0, nz_, -1.0, -1)
        t_end = te if j >= 0 else tw
        if abs(o[0] + t_end * nx_) > 3 * w - 1e-9:
            continue   # beyond the tiled copies: the two media differ there
        checked += 1
        assert (j >= 0) == (jb >= 0)
        if j >= 0:
            assert j == jb % m and te == pytest.approx(teb, abs=1e-9)
        else:
            assert wall == wallb and tw == pytest.approx(twb, abs=1e-9)
    assert checked > 300


def test_periodic_frozen_run_closes_its_ledger_and_crosses_the_seam():
    r = run(periodic_frozen(tallies={"network": True}), 6, seed=5)
    sm = r.summary()
    assert sm["unsettled"] == 0 and sm["ledger_residual"] < 1e-12
    assert r.wall_force("left").mean.tolist() == [0.0, 0.0] and r.wall_force("right").mean.tolist() == [0.0, 0.0]
    ch = r.network()["chains"]
    assert np.any(np.abs(ch["x1"]) > 60.0)            # segments drawn across the seam
    prof = r.profile()
    assert np.all(np.isfinite(prof["G"])) and prof["x"].min() > -60 and prof["x"].max() < 60
    # sigma_zz is the vertical force per unit width: F / 2w in every slab (force balance at
    # every node), up to what the cutoff drops and upward chains take to the top (below 1 %
    # here); the track-length tally scores one random point per segment: 4 standard errors
    zz = r.field("sigma_zz")
    assert np.all(np.abs(zz.mean[:, 0] - 1 / 120) < 4 * zz.error[:, 0] + 0.01 / 120), (zz.mean, zz.error)
    # the mid-layer ratio (per-sample sums) against the field tally's means (another path):
    # of six slabs, the two whose centres lie in [0.4 h, 0.6 h]
    est = r.stress_ratio_mid()
    xx = r.field("sigma_xx").mean[:, 0]
    assert "stress_ratio_mid" in sm and np.isfinite(est.error) and est.error > 0
    assert est.mean == pytest.approx(xx[[2, 3]].sum() / zz.mean[[2, 3], 0].sum(), rel=1e-9)


def test_depth_order_reaches_a_settled_network_with_fewer_updates():
    fifo = run(frozen(h=60.0, order="fifo"), 12, seed=8)
    depth = run(frozen(h=60.0, order="depth"), 12, seed=8)
    assert depth.summary()["unsettled"] == 0 and depth.summary()["ledger_residual"] < 1e-12
    same = np.isclose(fifo.data["bottom_integral"], depth.data["bottom_integral"], rtol=0, atol=1e-12)
    assert same.sum() >= 8   # the fixed point is not always unique: most samples reach the same one
    assert depth.data["events"].sum() < fifo.data["events"].sum()
    # the default, shallowest first, then by rank, then first in, first out: where shallowest
    # first settles within its DEPTH_UPDATES per defect, it is that network, update for update
    both = run(frozen(h=60.0), 12, seed=8)
    assert frozen(h=60.0).effects.order == "depth-rank-fifo"
    assert np.array_equal(both.data["events"], depth.data["events"])
    assert np.array_equal(both.data["bottom_integral"], depth.data["bottom_integral"])
    with pytest.raises(SceneError, match="effects.order"):
        frozen(order="random")


def _has_no_closed_loop(ch: np.ndarray, m: int) -> bool:
    """Kahn's algorithm on the defects, the chains (origin -> target) as edges: True if every
    defect can be taken off in topological order, i.e. no chain path returns to its start."""
    from chainsplit.numerics.mc.frozen import C_ORIGIN, C_TARGET
    o, t = ch[:, C_ORIGIN].astype(int), ch[:, C_TARGET].astype(int)
    inner = (o < m) & (t >= 0) & (t < m)           # defect to defect (not the source, walls, dropped)
    o, t = o[inner], t[inner]
    indeg = np.bincount(t, minlength=m)
    order = np.argsort(o, kind="stable")
    start = np.searchsorted(o[order], np.arange(m + 1))
    ready = list(np.flatnonzero(indeg == 0))
    done = 0
    while ready:
        k = ready.pop()
        done += 1
        for j in t[order[start[k]:start[k + 1]]]:
            indeg[j] -= 1
            if indeg[j] == 0:
                ready.append(j)
    return done == m


@pytest.mark.parametrize("scene,order", [
    (("fig4", ["geometry.height=200"]), "depth-rank-fifo"), (("fig4", ["geometry.height=200"]), "fifo"),
    (("fig4", ["geometry.height=200"]), "rank"),
    (("frozen3d", ["geometry.height=100", "geometry.width=40"]), "depth-rank-fifo"),
    (("frozen3d", ["geometry.height=100", "geometry.width=40"]), "fifo")])
def test_a_settled_network_has_no_closed_loop_of_chains(scene, order):
    # the loop test of a new chain (is its target upstream of its emitter?) is what keeps the
    # network free of loops; checked here from the chains alone, not from the ranks
    from chainsplit.numerics.mc.defects import place_defects
    from chainsplit.numerics.mc.frozen import C_ORIGIN, C_TARGET, Network
    from chainsplit.numerics.mc.geometry import Box
    s = load(scene[0], scene[1] + [f"effects.order={order}"])
    box = Box.from_scene(s)
    for k in range(3):
        rng = np.random.default_rng(40 + k)
        d = place_defects(rng, box.half_width, box.height, s.medium.defect_density, s.medium.defect_radius,
                          box.periodic, s.medium.discs == "inside", box.dim)
        net = Network(s, rng, d)
        ok, _ = net.settle()
        assert ok
        ch = net.chains()
        assert _has_no_closed_loop(ch, net.m)
        # the check can fail: a chain from a defect back to one of its forebears closes a loop
        inner = ch[(ch[:, C_ORIGIN] < net.m) & (ch[:, C_TARGET] >= 0)]
        a = inner[0]
        back = a.copy()
        back[C_ORIGIN], back[C_TARGET] = a[C_TARGET], a[C_ORIGIN]
        assert not _has_no_closed_loop(np.vstack([ch, back]), net.m)


def test_the_staged_order_goes_on_by_rank_where_shallowest_first_does_not_settle():
    from chainsplit.numerics.mc.frozen import DEPTH_UPDATES
    # a point load in Figure 5's 2400-wide box, h = 100 (6 800 defects): shallowest first does
    # not settle in 400 000 updates; first in, first out does in about 145 000, by rank in about
    # 14 000 (measured, 8 samples)
    over = ["geometry.height=100", "effects.retries=0", "effects.max_events=400000"]
    got = {o: run(load("fig5", over + [f"effects.order={o}"]), 2, seed=4300) for o in ("depth", "fifo", "rank",
                                                                                     "depth-rank-fifo")}
    assert got["depth"].data["unsettled"].all()
    for o in ("fifo", "rank", "depth-rank-fifo"):
        assert not got[o].data["unsettled"].any() and got[o].summary()["ledger_residual"] < 1e-12
    assert (got["rank"].data["events"] < got["fifo"].data["events"] / 4).all()
    staged = got["depth-rank-fifo"].data["events"]
    m = 0.028 * 2400 * 100   # the expected number of defects, within a few per cent
    assert (staged > 1.2 * DEPTH_UPDATES * m).all()                 # the first switch was passed
    assert (staged < got["fifo"].data["events"] / 2).all()          # and by rank it settled


# conventions the paper leaves open -----------------------------------------------
def test_discs_inside_keep_a_radius_from_every_wall():
    from chainsplit.numerics.mc.defects import place_defects
    d = place_defects(np.random.default_rng(3), 30.0, 40.0, 0.05, 1.5, inside=True)
    assert d[:, 0].min() >= -30 + 1.5 and d[:, 0].max() <= 30 - 1.5
    assert d[:, 1].min() >= 1.5 and d[:, 1].max() <= 40 - 1.5
    # the same density: 0.05 per unit area of the box the centres may occupy (Poisson count)
    expect = 0.05 * 57 * 37
    assert abs(len(d) - expect) < 4 * math.sqrt(expect)
    p = place_defects(np.random.default_rng(3), 30.0, 40.0, 0.05, 1.5, periodic=True, inside=True)
    assert p[:, 1].min() >= 1.5 and p[:, 0].min() < -28.5   # the sides are no walls when periodic


@pytest.mark.parametrize("rule,hit", [("hit", True), ("ignore", False)])
def test_a_source_chain_starting_inside_a_disc(rule, hit):
    from chainsplit.numerics.mc.frozen import C_ORIGIN, C_TARGET, Network
    s = from_dict({"geometry": {"width": 40.0, "height": 20.0}, "source": {"kind": "vertical"},
                   "effects": {"merging": True, "small_forces": "cutoff", "cutoff": 1e-4, "start_in_disc": rule}})
    # one disc whose centre is 0.5 below the source point (0, 0): the chain starts inside it
    net = Network(s, np.random.default_rng(0), np.array([[0.0, 0.5], [0.0, 10.0]]))
    ok, _ = net.settle()
    ch = net.chains()
    first = ch[ch[:, C_ORIGIN] == net.src]
    assert ok and first.shape[0] == 1
    assert (first[0, C_TARGET] == 0) == hit
    if not hit:
        assert first[0, C_TARGET] == 1   # it goes on to the next disc below


def test_frozen_only_keys_are_refused_for_an_annealed_medium():
    from chainsplit.numerics.mc.scene import load as load_scene
    for key, value in (("effects.order", "depth"), ("effects.start_in_disc", "ignore"), ("medium.discs", "inside")):
        with pytest.raises(SceneError, match=f"{key} = '{value}' is not allowed: only for a frozen medium"):
            load_scene("annealed", [f"{key}={value}"])
        load_scene("fig4", [f"{key}={value}"])   # a frozen medium takes it


def _cycling_fig4_sample():
    """A Figure 4 sample (h = 400) whose first-in-first-out settle never ends: it enters an
    exact cycle of states after about 62 000 updates (period 93, measured)."""
    from chainsplit.numerics.mc import frozen
    from chainsplit.numerics.mc.defects import place_defects
    from chainsplit.numerics.mc.frozen import Network
    from chainsplit.numerics.mc.geometry import Box
    s = load("fig4")
    box = Box.from_scene(s)
    rng = np.random.default_rng(1133)
    d = place_defects(rng, box.half_width, box.height, s.medium.defect_density, s.medium.defect_radius)
    return frozen, s, Network(s, rng, d)


def _raw_settle(frozen, net, cap, resolve=False, search_from=None):
    nt = frozen._new_net(net.m, 2 * cap + net.source.shape[0] + 1, net.medium.pz, False, False)
    m = net.m
    locks = frozen.Locks(np.zeros(m, np.int64), np.zeros(m, np.int8), np.zeros(m, np.bool_))
    status, events, period = frozen._settle(net.medium, nt, locks, net.source, net.fc, True, cap, -1, resolve,
                                            cap + 1 if search_from is None else search_from, 0)
    return status, events, period, nt


def test_cycle_search_ends_in_the_state_of_the_work_cap():
    # the reference runs all the way to the cap with no search; the search must stop early
    # in the same state, chain for chain, bit for bit
    frozen, s, net = _cycling_fig4_sample()
    cap = 150_000
    ref = _raw_settle(frozen, net, cap)
    got = _raw_settle(frozen, net, cap, search_from=cap // 4)
    assert ref[0] == got[0] == frozen.UNSETTLED and ref[1] == got[1] == cap + 1
    assert ref[2] == 0 and got[2] > 0
    n_ref, n_got = ref[3].st[frozen.N_CHAINS], got[3].st[frozen.N_CHAINS]
    assert n_got < n_ref   # fewer updates were made
    a_ref, a_got = np.flatnonzero(ref[3].alive[:n_ref]), np.flatnonzero(got[3].alive[:n_got])
    assert a_ref.size == a_got.size
    # chain ids differ (fewer were ever made): compare the alive chains' contents, sorted
    key = lambda nt, a: np.lexsort(np.column_stack([nt.ci[a, :2], nt.cf[a]]).T)   # noqa: E731
    cr = np.column_stack([ref[3].ci[a_ref, :2], ref[3].cf[a_ref]])[key(ref[3], a_ref)]
    cg = np.column_stack([got[3].ci[a_got, :2], got[3].cf[a_got]])[key(got[3], a_got)]
    assert np.array_equal(cr, cg)
    assert np.array_equal(ref[3].n_in, got[3].n_in) and np.array_equal(ref[3].rank, got[3].rank)


def test_resolved_cycle_state_has_the_fewest_queued_defects_of_its_period():
    # independent check: plain runs (no search) to every update count of one period after
    # the resolved one; none has a shorter queue, and the one at the same count is the same
    frozen, s, net = _cycling_fig4_sample()
    cap = 150_000
    status, events, period, nt = _raw_settle(frozen, net, cap, resolve=True, search_from=cap // 4)
    assert status == frozen.CYCLE and period > 0 and events < cap
    q = nt.st[frozen.Q_LEN]
    lengths = []
    for e in range(events, events + period):
        # a plain run capped at e returns after popping update e + 1: its queue lacks that node
        _, _, _, ref = _raw_settle(frozen, net, e)
        lengths.append(ref.st[frozen.Q_LEN] + 1)
        if e == events:
            assert np.array_equal(ref.n_in, nt.n_in)
    assert q == min(lengths) == lengths[0]


def test_cycles_key_in_a_run():
    s = load("fig4", ["geometry.height=200", "effects.cycles=resolve"])
    r = run(s, 2, seed=3)
    assert set(r.data) >= {"cycle_period", "resolved"}
    assert not np.any(r.data["resolved"] & ~r.data["unsettled"])   # a resolved state is not settled
    with pytest.raises(SceneError, match="effects.cycles"):
        load("fig4", ["effects.cycles=maybe"])
    with pytest.raises(SceneError, match="effects.cycles"):
        load("annealed", ["effects.cycles=resolve"])
