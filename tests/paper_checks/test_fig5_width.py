"""Figure 5's check of the base: a half-plane's depth against a layer on a rigid base."""
import numpy as np
import pytest

from chainsplit.numerics.elastic_layer import base_profile
from chainsplit.paper_checks.common import elastic
from chainsplit.paper_checks.fig5_width import LAYER_NUS, layer_shapes, rigid_base_margin

H = 400.0
X = (np.arange(240) + 0.5) * 10.0 - 1200.0   # Figure 5's bottom bins


def _margin(profile):
    win = np.abs(X) <= 3 * H
    return rigid_base_margin(profile[None, :], X, H, layer_shapes(X[win], H))


def test_a_half_plane_profile_is_nearer_g_e_than_any_layer():
    margin, key, l1_layer, l1_el = _margin(elastic(X, H))
    assert l1_el == pytest.approx(0.0, abs=1e-12) and margin > 0.1


@pytest.mark.parametrize("nu", [-0.5, 0.3, 0.8])
def test_a_bonded_layers_profile_finds_its_own_nu(nu):
    # the nearest layer of a bonded layer's own profile is that layer (on the grid of LAYER_NUS)
    margin, key, l1_layer, _ = _margin(base_profile(X, H, nu, "bonded"))
    nearest = min(LAYER_NUS, key=lambda v: abs(v - nu))
    assert key == ("bonded", nearest) and margin < -0.1
