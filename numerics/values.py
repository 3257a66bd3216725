"""Numbers computed with mpmath that print with the digits that were asked for.

An ``mpf`` prints with mpmath's global precision (15 digits by default), whatever
precision it was computed at: ``nu(..., digits=50).nu`` would show 16 digits of a number
known to 50.  :class:`Value` is an ``mpf`` (arithmetic, comparisons and ``float`` as usual;
the result of arithmetic is a plain ``mpf``) that remembers its digits and prints them.
"""
from __future__ import annotations

import mpmath as mp


class Value(mp.mpf):
    """An mpf that prints with ``digits`` significant digits.

    Parameters
    ----------
    x : number or mpf
        The value, kept at its full working precision.
    digits : int >= 1
        Significant digits shown by ``str`` and ``repr``.
    """

    digits: int = 15

    def __new__(cls, x, digits: int = 15):
        with mp.workdps(max(mp.mp.dps, digits + 5)):
            v = super().__new__(cls, x)
        v.digits = int(digits)
        return v

    def __reduce__(self):
        return (_rebuild, (self._mpf_, self.digits))

    def __repr__(self) -> str:
        return mp.nstr(self, self.digits, min_fixed=-4, max_fixed=max(self.digits, 1), strip_zeros=False)

    __str__ = __repr__


def _rebuild(mpf_tuple, digits):
    with mp.workdps(digits + 10):   # unpickled at its own precision, not the global one
        return Value(mp.mpf(mpf_tuple), digits)


def shown(x, digits: int):
    """``x`` as a :class:`Value` of ``digits`` digits when it is a finite or infinite mpf,
    unchanged otherwise (None, NaN markers, plain numbers the caller chose)."""
    if isinstance(x, mp.mpf):
        return Value(x, digits)
    return x
