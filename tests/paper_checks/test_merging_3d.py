"""The 3-D mean-field check's combination of grid refinements (paper_checks.merging_3d)."""
import numpy as np
import pytest

from chainsplit.paper_checks.merging_3d import ANGLES_3D, BINS_3D, BOTH_3D, deterministic_estimate


def test_refinements_that_add_are_extrapolated_to_their_common_limit():
    # v(n, b) = v_inf + A (n - 1)^-p + B b^-q, the two errors adding: the estimate is v_inf,
    # with an error no larger than the extrapolations' (the interaction term is zero)
    v_inf = np.array([0.06, 0.066, 0.0707])
    A, p, B, q = np.array([3.0, 4.0, 5.0]), 1.9, np.array([0.05, 0.09, 0.14]), 2.1
    keys = {(k, BINS_3D[0]) for k in ANGLES_3D} | {(ANGLES_3D[0], b) for b in BINS_3D} | {BOTH_3D}
    vals = {(n, b): v_inf + A * (n - 1.0) ** -p + B * float(b) ** -q for n, b in keys}
    est, err, parts = deterministic_estimate(vals)
    np.testing.assert_allclose(est, v_inf, atol=1e-12)
    assert np.all(np.abs(parts["interaction"]) < 1e-15)
    for ea, eb in zip(parts["angles"], parts["bins"]):
        assert ea.order == pytest.approx(p) and eb.order == pytest.approx(q)
    # an interaction (the bins' change differs on the finer nodes) is counted in the error
    vals[BOTH_3D] = vals[BOTH_3D] + 0.001
    est2, err2, _ = deterministic_estimate(vals)
    np.testing.assert_allclose(est2, est)
    assert np.all(err2 >= 0.001)
