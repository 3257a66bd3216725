"""The frozen medium in 3-D: spheres placed without overlap (across the seams too), the ray
cast against a brute-force search over every sphere and its periodic images, and the
network's force balance at every defect and in the ledger."""
import numpy as np
import pytest

from chainsplit.numerics.mc.defects import Medium, place_defects, ray_cast
from chainsplit.numerics.mc.frozen import C_FORCE, C_ORIGIN, C_TARGET, DROPPED, Network, chain_slices
from chainsplit.numerics.mc.geometry import Box
from chainsplit.numerics.mc.run import run
from chainsplit.numerics.mc.scene import SceneError, load

DIRS, START, END = chain_slices(3)


def _min_image_distances(d, w, periodic):
    diff = d[:, None, :] - d[None, :, :]
    if periodic:
        diff[..., :2] -= 2 * w * np.round(diff[..., :2] / (2 * w))
    return np.linalg.norm(diff, axis=2) + np.eye(len(d)) * 1e9


@pytest.mark.parametrize("periodic", [False, True])
def test_rsa_spheres_do_not_overlap(periodic):
    w, h, a = 8.0, 12.0, 1.0
    d = place_defects(np.random.default_rng(5), w, h, 0.06, a, periodic=periodic, dim=3)   # volume fraction 0.25
    assert d.shape[1] == 3 and len(d) > 150
    assert np.all(np.abs(d[:, :2]) <= w) and np.all((d[:, 2] >= 0) & (d[:, 2] <= h))
    assert _min_image_distances(d, w, periodic).min() >= 2 * a - 1e-12
    if periodic:   # without the periodic test the same draw overlaps across a seam
        plain = place_defects(np.random.default_rng(5), w, h, 0.06, a, dim=3)
        assert _min_image_distances(plain, w, True).min() < 2 * a


def test_rsa_spheres_inside_keep_clear_of_the_walls():
    w, h, a = 8.0, 12.0, 1.0
    d = place_defects(np.random.default_rng(6), w, h, 0.06, a, inside=True, dim=3)   # 118 expected
    assert len(d) > 80
    assert np.all(np.abs(d[:, :2]) <= w - a) and np.all((d[:, 2] >= a) & (d[:, 2] <= h - a))


def _brute_cast(d, a, w, h, periodic, o, n):
    """The first sphere (any periodic image within two periods) whose entry point lies
    ahead of o - n (tmin = -1, as the settle casts), before the first wall."""
    tw = (h - o[2]) / n[2] if n[2] > 0 else -o[2] / n[2]
    if not periodic:
        for ax in (0, 1):
            if n[ax] != 0:
                tw = min(tw, ((w if n[ax] > 0 else -w) - o[ax]) / n[ax])
    shifts = [(i, k) for i in range(-2, 3) for k in range(-2, 3)] if periodic else [(0, 0)]
    best, bt = -1, np.inf
    for sx, sy in shifts:
        c = d + [2 * w * sx, 2 * w * sy, 0.0]
        r = c - o
        tc = r @ n
        d2 = (r * r).sum(axis=1) - tc * tc
        ok = (d2 < a * a) & (tc > 0)
        te = np.where(ok, tc - np.sqrt(np.maximum(a * a - d2, 0)), np.inf)
        te[te <= -1.0] = np.inf
        j = int(np.argmin(te))
        if te[j] < bt:
            best, bt = j, te[j]
    return (best, bt) if bt < tw else (-1, tw)


@pytest.mark.parametrize("periodic", [False, True])
def test_ray_cast_3d_finds_what_a_brute_force_search_finds(periodic):
    w, h, a = 10.0, 10.0, 1.0
    rng = np.random.default_rng(11)
    d = place_defects(rng, w, h, 0.03, a, periodic=periodic, dim=3)
    med = Medium.build(d, a, Box(3, w, h, periodic), np.zeros((8, len(d))))
    hits = 0
    for _ in range(600):
        o = rng.uniform([-w, -w, 0.0], [w, w, h])
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        if abs(n[2]) < 0.3:
            continue   # a flat ray may wrap beyond the two periods the brute force holds
        j, te, tw, wall = ray_cast(med, o[0], o[1], o[2], n[0], n[1], n[2], -1.0, -1)
        jb, tb = _brute_cast(d, a, w, h, periodic, o, n)
        assert j == jb
        assert (te if j >= 0 else tw) == pytest.approx(tb, abs=1e-9)
        hits += j >= 0
    assert hits > 100


def _frozen3d(extra=()):
    return load("frozen3d", ["geometry.height=40.0", "geometry.width=40.0", *extra])


def test_the_3d_network_balances_the_force_at_every_defect():
    s = _frozen3d()
    box = Box.from_scene(s)
    rng = np.random.default_rng(3)
    d = place_defects(rng, box.half_width, box.height, s.medium.defect_density, s.medium.defect_radius, True,
                      dim=3)
    net = Network(s, rng, d)
    ok, _ = net.settle()
    assert ok
    ch = net.chains()
    assert ch.shape[1] == 12
    assert np.allclose(np.linalg.norm(ch[:, DIRS], axis=1), 1.0, atol=1e-12)
    load_ = ch[ch[:, C_ORIGIN] == net.src, C_FORCE].sum()
    splits = merges = 0
    for k in range(net.m):
        into, out = ch[ch[:, C_TARGET] == k], ch[ch[:, C_ORIGIN] == k]
        f_in = (into[:, C_FORCE, None] * into[:, DIRS]).sum(axis=0)
        f_out = (out[:, C_FORCE, None] * out[:, DIRS]).sum(axis=0)
        assert np.all(np.abs(f_in - f_out) <= 1e-12 * load_), k
        # the paper's rule: one input splits in two, two or more merge into one
        assert out.shape[0] == (0 if len(into) == 0 else 2 if len(into) == 1 else 1)
        if len(into) == 1:
            splits += 1
            # children within theta_M = 30 deg of their parent, and out of the parent's line
            cos = out[:, DIRS] @ into[0, DIRS]
            assert np.all(cos >= np.cos(np.radians(30)) - 1e-12)
        merges += len(into) >= 2
    assert splits > 100 and merges > 10
    # chains start where their origin sits and end on their target (a periodic image of it)
    on = ch[(ch[:, C_TARGET] >= 0) & (ch[:, C_TARGET] != DROPPED)]
    tgt = d[on[:, C_TARGET].astype(int)]
    gap = on[:, END] - tgt
    gap[:, :2] -= 2 * box.half_width * np.round(gap[:, :2] / (2 * box.half_width))
    assert np.abs(gap).max() < 1e-9


def test_the_3d_ledger_closes_and_seeds_repeat():
    s = _frozen3d()
    a, b = run(s, 3, seed=21), run(s, 3, seed=21)
    sm = a.summary()
    assert sm["unsettled"] == 0
    assert np.all(np.abs(a.per_sample("ledger_residual")) < 1e-12)
    bottom = sm["walls_mean_force"]["bottom"][2]
    assert bottom + sm["dropped_mean_force"][2] + sm["walls_mean_force"]["top"][2] == pytest.approx(1.0, abs=1e-12)
    assert np.array_equal(a.data["row_sigma"], b.data["row_sigma"])
    assert "stress_ratio_mid" in sm


def test_3d_frozen_media_refuse_what_they_cannot_do():
    with pytest.raises(SceneError, match=r"medium.defect_density = 0.1 .*volume fraction .*0.384"):
        _frozen3d(["medium.defect_density=0.1"])


def test_a_3d_box_with_absorbing_sides_books_the_force_on_its_walls():
    # a vertical chain at the centre of a narrow 3-D box: the force that reaches the four
    # sides and the bottom (and the cutoff's share) adds up to the load, sample by sample
    s = _frozen3d(["geometry.sides='absorbing'", "source.kind='vertical'", "geometry.width=20.0",
                   "effects.cutoff=1e-6"])
    r = run(s, 6, seed=8)
    sm = r.summary()
    assert sm["unsettled"] == 0
    assert np.all(np.abs(r.per_sample("ledger_residual")) < 1e-12)
    walls = sm["walls_mean_force"]
    side = sum(np.linalg.norm(walls[k]) for k in ("left", "right", "front", "back"))
    assert side > 0.05 and walls["bottom"][2] > 0.3
    total = sum(walls[k][2] for k in walls) + sm["dropped_mean_force"][2]
    assert total == pytest.approx(1.0, abs=1e-12)


def test_3d_merging_statistics_recount_the_kept_network():
    # the first sample's network is kept whole: its chains crossing each depth plane, its
    # splitting and merging defects and the force into and out of the merges, recounted here
    # by a loop over the chain table, are the tallied statistics of that sample
    s = _frozen3d(["tallies.merging_stats=true", "tallies.network=true", "tallies.field_cells=[1, 8]"])
    r = run(s, 2, seed=12)
    ch, d = r.data["network_chains"], r.data["network_defects"]
    w2, h, slabs = s.geometry.width ** 2, s.geometry.height, 8
    planes = (np.arange(slabs) + 0.5) * h / slabs
    crossing = np.zeros(slabs)
    for row in ch:
        z0, z1 = sorted((row[START][2], row[END][2]))
        crossing += (z0 < planes) & (planes <= z1)
    np.testing.assert_allclose(r.data["ms_crossing"][0], crossing / w2, rtol=0, atol=1e-12)
    n_in = np.zeros(len(d), int)
    f_in, f_out = np.zeros(len(d)), np.zeros(len(d))
    for row in ch:
        t, o = int(row[C_TARGET]), int(row[C_ORIGIN])
        if 0 <= t < len(d):
            n_in[t] += 1
            f_in[t] += row[C_FORCE]
        if 0 <= o < len(d):
            f_out[o] += row[C_FORCE]
    iz = np.minimum((d[:, 2] / h * slabs).astype(int), slabs - 1)
    vol = w2 * h / slabs
    for key, sel in (("ms_split", n_in == 1), ("ms_merge", n_in >= 2)):
        np.testing.assert_allclose(r.data[key][0], np.bincount(iz[sel], minlength=slabs) / vol, atol=1e-15)
    assert (n_in >= 2).sum() > 20   # merges there are, to be recounted
    merge = n_in >= 2
    np.testing.assert_allclose(r.data["ms_merge_in"][0], np.bincount(iz[merge], f_in[merge], slabs) / vol, rtol=1e-12)
    np.testing.assert_allclose(r.data["ms_merge_out"][0], np.bincount(iz[merge], f_out[merge], slabs) / vol,
                               rtol=1e-12)
    # a merge's resultant is shorter than the sum of its parts (the triangle inequality), and
    # every chain crossing the mid-plane is in the angle histogram
    assert np.all(f_out[merge] <= f_in[merge] * (1 + 1e-12))
    assert r.data["ms_angle_number"][0].sum() == crossing[slabs // 2]
