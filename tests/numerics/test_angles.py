"""Angle parsing and validation."""
import math

import mpmath as mp
import pytest

from chainsplit.numerics.angles import parse_angle


@pytest.mark.parametrize("text,value", [("30deg", math.pi / 6), ("30 deg", math.pi / 6), ("0.5", 0.5),
                                        ("0.5rad", 0.5), ("pi/4", math.pi / 4), (0.25, 0.25), (0, 0.0),
                                        ("90deg", math.pi / 2)])
def test_forms(text, value):
    assert float(parse_angle(text)) == pytest.approx(value, rel=1e-15, abs=0)


def test_exact_complement():
    a = parse_angle("pi/2 - 1e-100")
    with mp.workdps(30):
        assert abs(a.complement(30) / mp.mpf("1e-100") - 1) < mp.mpf(10) ** -28


def test_float_is_exact_binary_value():
    a = parse_angle(math.pi / 2)  # the float is below pi/2 by 6.123e-17
    with mp.workdps(80):  # the reference difference cancels 17 digits: carry 80
        exact = mp.pi / 2 - mp.mpf(math.pi / 2)
        assert abs(a.complement(30) / exact - 1) < mp.mpf(10) ** -29


@pytest.mark.parametrize("bad", ["-1deg", "91deg", -0.1, 2.0, "nan", float("nan"), float("inf"), "abc", "",
                                 "1e999999", "x+1", True])
def test_bad(bad):
    with pytest.raises(ValueError, match="theta_max"):
        parse_angle(bad)
