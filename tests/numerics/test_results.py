"""Run results read by name, and the storage of a run's chunks."""
import json
import math

import numpy as np
import pytest

from chainsplit.numerics.mc.run import run
from chainsplit.numerics.mc.scene import from_dict
from chainsplit.numerics.mc.store import RunStore


def slab(**tallies):
    return from_dict({"geometry": {"width": 100.0, "height": 40.0, "sides": "periodic"},
                      "source": {"kind": "uniform"},
                      "medium": {"kind": "annealed", "defect_density": 0.028},
                      "splitting": {"law": "independent-angles", "theta_max": "30deg"},
                      "effects": {"merging": False, "small_forces": "none", "cutoff": 0.0, "branching": "sample"},
                      "tallies": {"fields": True, "field_cells": [1, 4]} | tallies}, "slab")


def test_sigma_zz_of_a_confined_slab_equals_the_bottom_force():
    # Equilibrium in a laterally uniform slab: d sigma_zz / dz = 0, and at the bottom
    # (nothing comes back up from below) sigma_zz is the bottom force per unit width.  The
    # track-length field and the wall tally are different estimators of the same number.
    # Tolerance: 4 combined standard errors (they come from the same samples and are
    # positively correlated, so the combined error is conservative).
    r = run(slab(), 8192, seed=3)
    szz = r.field("sigma_zz")
    assert szz.mean.shape == (4, 1)
    bottom = r.wall_force("bottom")
    target, terr = bottom.mean[-1] / 100.0, bottom.error[-1] / 100.0
    for m, e in zip(szz.mean[:, 0], szz.error[:, 0]):
        assert abs(m - target) < 4 * math.hypot(e, terr), (m, target, e, terr)
    # the applied force is all accounted for by the two walls (periodic sides)
    top = r.wall_force("top")
    ledger = top.mean[-1] + bottom.mean[-1] - 1.0   # exact per sample only on average (branch sampling)
    assert abs(ledger) < 4 * math.hypot(top.error[-1], bottom.error[-1])
    assert r.wall_force("left").mean.tolist() == [0.0, 0.0]   # periodic sides absorb nothing
    with pytest.raises(ValueError, match="wall must be one of"):
        r.wall_force("front")   # a 2-D box has four walls
    with pytest.raises(ValueError, match="field must be one of"):
        r.field("sigma_yy")
    assert r.dropped_force().mean.tolist() == [0.0, 0.0]


def test_store_resume_and_refusal(tmp_path):
    st = RunStore(tmp_path / "run")
    meta = {"scene": {"a": 1}, "seed": 1, "chunk": 4, "version": "x"}
    assert st.open(meta, [4, 2], resume=False) == {}
    st.save_chunk(0, {"n": np.array([4]), "v": np.arange(4.0)}, 1.5)
    done = st.open(meta, [4, 2], resume=True)
    assert list(done) == [0] and done[0][1] == 1.5 and done[0][0]["v"].tolist() == [0, 1, 2, 3]
    # a chunk of the wrong size (another chunking of the samples) is not reused
    assert st.open(meta, [2, 2, 2], resume=True) == {}
    with pytest.raises(ValueError, match="another scene, seed"):
        st.open(meta | {"seed": 2}, [4, 2], resume=True)
    st.open(meta, [4, 2], resume=False)
    assert not list((tmp_path / "run" / "chunks").glob("chunk_*.npz"))   # a new run clears old chunks
    assert json.loads((tmp_path / "run" / "chunks" / "meta.json").read_text()) == meta | {"checksums": {}}


def test_stress_ratio_mid_leaves_unsettled_samples_out():
    from chainsplit.numerics.mc.tallies import stress_ratio_mid
    rng = np.random.default_rng(1)
    a = rng.normal(2.0, 0.1, 400)
    b = rng.normal(4.0, 0.1, 400) + 0.5 * (a - 2.0)   # correlated with a
    mid = np.stack([a, b], axis=1)
    mid_bad = mid.copy()
    mid_bad[7] = [500.0, 1.0]                          # an unsettled sample's garbage
    unsettled = np.zeros(400, bool)
    unsettled[7] = True
    est = stress_ratio_mid({"mid_sigma": mid_bad, "unsettled": unsettled})
    keep = ~unsettled
    assert est.mean == pytest.approx(a[keep].mean() / b[keep].mean(), rel=1e-12)
    # the delta-method error against the spread of the ratio over bootstrap resamples
    boot = [a[keep][i].mean() / b[keep][i].mean() for i in (rng.integers(0, 399, 399) for _ in range(2000))]
    assert est.error == pytest.approx(np.std(boot), rel=0.1)
    # none settled: no network, so no ratio
    none = stress_ratio_mid({"mid_sigma": mid_bad, "unsettled": np.ones(400, bool)})
    assert np.isnan(none.mean) and np.isnan(none.error)
