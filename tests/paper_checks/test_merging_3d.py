"""The 3-D mean-field check's combination of grid refinements (paper_checks.merging_3d)."""
import numpy as np
import pytest

from chainsplit.paper_checks.merging_3d import ANGLES_3D, BINS_3D, GRIDS_3D, NODES_3D, deterministic_estimate

V_INF = np.array([0.06, 0.066, 0.0707])


def grid_values(A, p, B, q, C):
    """v(n, b) = v_inf + A (n - 1)^-p + B (1 + C (n - 1)^-p) b^-q on GRIDS_3D: the bins' error
    shrinks as the nodes are refined, at the nodes' own order (C = 0: the two errors add)."""
    return {(n, b): V_INF + A * (n - 1.0) ** -p + B * (1 + C * (n - 1.0) ** -p) * float(b) ** -q
            for n, b in GRIDS_3D}


def test_the_grids_are_the_nodes_at_two_bin_counts_and_the_bins_on_the_coarsest_nodes():
    assert set(GRIDS_3D) == ({(k, b) for k in ANGLES_3D for b in BINS_3D[:2]}
                             | {(ANGLES_3D[0], b) for b in BINS_3D} | {(k, BINS_3D[0]) for k in NODES_3D})
    assert NODES_3D[-1] == 97 and len(GRIDS_3D) == 8


def test_refinements_that_add_are_extrapolated_to_their_common_limit():
    A, p, B, q = np.array([3.0, 4.0, 5.0]), 1.9, np.array([0.05, 0.09, 0.14]), 2.1
    est, err, parts = deterministic_estimate(grid_values(A, p, B, q, 0.0))
    np.testing.assert_allclose(est, V_INF, atol=1e-12)
    np.testing.assert_allclose(parts["scale"], 1.0, atol=1e-12)
    for ea, eb in zip(parts["angles"], parts["bins"]):
        assert ea.order == pytest.approx(p) and eb.order == pytest.approx(q)


def test_a_bins_error_that_shrinks_with_the_nodes_is_carried_to_the_nodes_limit():
    # B (1 + C (n-1)^-p): on 17 nodes the bins' error is 1 + 16^-1.9 C = 1.26 times its limit
    A, p, B, q, C = np.array([3.0, 4.0, 5.0]), 1.9, np.array([0.05, 0.09, 0.14]), 2.1, 50.0
    vals = grid_values(A, p, B, q, C)
    est, err, parts = deterministic_estimate(vals)
    np.testing.assert_allclose(est, V_INF, atol=1e-12)
    np.testing.assert_allclose(parts["scale"], 1 / (1 + C * 16.0 ** -p), rtol=1e-10)
    # adding the coarsest nodes' bins correction unscaled misses the limit by the difference
    unscaled = np.array([ea.value + eb.value - vals[(ANGLES_3D[0], BINS_3D[0])][w]
                         for w, (ea, eb) in enumerate(zip(parts["angles"], parts["bins"]))])
    assert np.all(np.abs(unscaled - V_INF) > 1e-4)


def test_a_bins_step_that_does_not_converge_in_the_nodes_is_counted_in_the_error():
    A, p, B, q = np.array([3.0, 4.0, 5.0]), 1.9, np.array([0.05, 0.09, 0.14]), 2.1
    vals = grid_values(A, p, B, q, 0.0)
    _, err0, _ = deterministic_estimate(vals)
    # the first step on 65 nodes moved by 0.001: the steps 17 -> 33 -> 65 no longer converge
    vals[(65, BINS_3D[1])] = vals[(65, BINS_3D[1])] + 0.001
    _, err, parts = deterministic_estimate(vals)
    assert np.all(err - err0 > 3e-4)   # the scaled bins correction times the step's relative error
    assert all(abs(es.error) >= 1e-3 for es in parts["step"])
