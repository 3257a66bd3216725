"""Richardson extrapolation of a sequence of grid solutions, with the order measured.

A quantity computed on grids of ``n_1 < n_2 < n_3`` points (bins of size ``h_i``
proportional to ``1 / n_i``) behaves like ``v(h) = v_inf + C h^p`` once the grids are fine
enough (the asymptotic range).  Three grids fix the three unknowns: the observed order p
from the ratio of the two changes, then ``v_inf = v_3 + (v_3 - v_2) / ((n_3 / n_2)^p - 1)``.
The error reported is the size of that correction (the usual conservative estimate: the
extrapolated value is at least as good as the finest grid's).  Outside the asymptotic
range (the changes alternate in sign or do not shrink) nothing is extrapolated: the finest
value is returned with the larger change as its error.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq

__all__ = ["Extrapolation", "extrapolate"]


@dataclass(frozen=True)
class Extrapolation:
    """``value`` with its ``error``; ``order`` the observed p (nan outside the asymptotic
    range, where ``value`` is the finest grid's)."""

    value: float
    error: float
    order: float


def extrapolate(values, sizes) -> Extrapolation:
    """Extrapolate ``values`` (three floats, coarse to fine) computed on grids of ``sizes``
    points (three increasing positive numbers, any refinement ratios) to infinite size.

    Raises ValueError for other than three values and sizes, or sizes not increasing.
    """
    if len(values) != 3 or len(sizes) != 3:
        raise ValueError(f"extrapolate needs three values and three sizes, got {len(values)} and {len(sizes)}")
    v1, v2, v3 = (float(v) for v in values)
    n1, n2, n3 = (float(n) for n in sizes)
    if not 0 < n1 < n2 < n3:
        raise ValueError(f"sizes = {tuple(sizes)} is not allowed: three increasing positive numbers")
    d1, d2 = v2 - v1, v3 - v2
    if d2 == 0.0:
        return Extrapolation(v3, abs(d1) if d1 != 0.0 else 0.0, math.nan)
    if d1 * d2 <= 0.0 or abs(d2) >= abs(d1):
        return Extrapolation(v3, max(abs(d1), abs(d2)), math.nan)
    r1, r2 = n2 / n1, n3 / n2

    # d1 / d2 = r1^p (1 - r1^-p) / (1 - r2^-p) for v = v_inf + C n^-p: increasing in p
    def gap(p):
        return r1 ** p * (1 - r1 ** -p) / (1 - r2 ** -p) - d1 / d2
    lo, hi = 1e-3, 30.0
    if gap(lo) > 0 or gap(hi) < 0:   # a ratio no power law reaches
        return Extrapolation(v3, max(abs(d1), abs(d2)), math.nan)
    p = brentq(gap, lo, hi, xtol=1e-12)
    corr = d2 / (r2 ** p - 1)
    return Extrapolation(v3 + corr, abs(corr), p)
