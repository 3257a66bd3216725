"""Richardson extrapolation with the observed order."""
import math

import pytest

from chainsplit.numerics.richardson import extrapolate


@pytest.mark.parametrize("p", [1.0, 1.8, 2.0, 3.5])
def test_a_power_law_is_extrapolated_exactly(p):
    # v(n) = 0.3 + 2 n^-p on grids 31, 61, 121 (ratios near, not at, 2): the limit and the
    # order come back, and the error is the correction's size
    sizes = (31, 61, 121)
    got = extrapolate([0.3 + 2.0 * n ** -p for n in sizes], sizes)
    assert math.isclose(got.value, 0.3, rel_tol=0, abs_tol=1e-12)
    assert math.isclose(got.order, p, rel_tol=1e-9)
    assert math.isclose(got.error, abs(0.3 + 2.0 * 121 ** -p - 0.3), rel_tol=1e-9)


def test_outside_the_asymptotic_range_nothing_is_extrapolated():
    got = extrapolate([1.0, 1.1, 1.05], (10, 20, 40))   # the changes alternate
    assert got.value == 1.05 and math.isclose(got.error, 0.1) and math.isnan(got.order)
    got = extrapolate([1.0, 1.1, 1.3], (10, 20, 40))    # the changes grow
    assert got.value == 1.3 and math.isclose(got.error, 0.2) and math.isnan(got.order)


def test_bad_grids_are_refused_by_name():
    with pytest.raises(ValueError, match="sizes"):
        extrapolate([1.0, 2.0, 3.0], (10, 10, 20))
    with pytest.raises(ValueError, match="three values"):
        extrapolate([1.0, 2.0], (10, 20))
