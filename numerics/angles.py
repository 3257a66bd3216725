"""Parsing and validating angles: ``"30deg"``, radians, expressions such as ``"pi/2 - 1e-15"``.

An :class:`Angle` keeps the exact value it was given (a SymPy expression with decimal
literals read as exact rationals), so that it can be evaluated at any precision and its
distance to pi/2 computed without cancellation.  Floats and mpf values are taken as the
exact binary numbers they are.
"""
from __future__ import annotations

from functools import cached_property, lru_cache

import math
from dataclasses import dataclass

import mpmath as mp
import sympy as sp

from .validate import parse_expression

_HALF_PI = sp.pi / 2


@dataclass(frozen=True)
class Angle:
    """An angle in radians, exact as given.

    Attributes
    ----------
    expr : sympy.Expr
        The exact value in radians.
    text : str
        How it was given (for messages and output).
    """

    expr: sp.Expr
    text: str

    def mpf(self, dps: int) -> mp.mpf:
        """Value in radians at ``dps`` significant digits."""
        with mp.workdps(dps):
            return mp.mpf(sp.N(self.expr, dps + 5))

    def complement(self, dps: int) -> mp.mpf:
        """``pi/2 - angle`` to ``dps`` significant digits (relative), no cancellation."""
        d = _HALF_PI - self.expr
        if d == 0:
            return mp.mpf(0)
        with mp.workdps(dps):
            # sympy's evalf raises the working precision until the difference is resolved
            return mp.mpf(sp.N(d, dps + 5, maxn=10 ** 6))

    def __float__(self) -> float:
        return self._float

    @cached_property
    def _float(self) -> float:
        # evaluated once: the Monte Carlo engines read their angles in every block
        return float(sp.N(self.expr, 20))


def parse_angle(value, name: str = "theta_max", lo=0, hi=_HALF_PI) -> Angle:
    """Read an angle (strings and numbers are parsed once: SymPy's checks cost ~1 ms,
    and every Monte Carlo chunk re-reads its scene's angles) and check ``lo <= angle <= hi`` (radians).

    Parameters
    ----------
    value : str, int, float, mpmath.mpf, sympy.Expr or Angle
        ``"30deg"``, ``"0.5"`` (radians), ``"pi/2 - 1e-12"``, ``"1e-300"``, ``0.5``.
    name : str
        Parameter name used in error messages.
    lo, hi : sympy-compatible numbers
        Allowed closed range in radians.

    Raises
    ------
    ValueError
        Unparsable, NaN, infinite or out of range, with the name, value and range.
    """
    if isinstance(value, (str, int, float)) and not isinstance(value, bool):
        return _parse_cached(value, type(value).__name__, name, lo, hi)
    return _parse(value, name, lo, hi)


@lru_cache(maxsize=4096)
def _parse_cached(value, _type: str, name, lo, hi) -> Angle:
    return _parse(value, name, lo, hi)  # the type is in the key: 1 and 1.0 print differently


def _parse(value, name, lo, hi) -> Angle:
    if isinstance(value, Angle):
        ang = value
    else:
        text = str(value).strip() if not isinstance(value, mp.mpf) else mp.nstr(value, 40)
        ang = Angle(_to_expr(value, name), text)
    rng = f"[{_fmt(lo)}, {_fmt(hi)}] rad"
    if not ang.expr.is_real or ang.expr.is_infinite:
        raise ValueError(f"{name} must be a finite angle in {rng}, got {ang.text!r}")
    if (ang.expr - lo).is_negative or (hi - ang.expr).is_negative:
        raise ValueError(f"{name} = {ang.text} ({float(ang):.6g} rad) is outside the allowed range {rng}")
    return ang


def _fmt(x) -> str:
    return "pi/2" if sp.simplify(x - _HALF_PI) == 0 else str(x)


def _to_expr(value, name: str) -> sp.Expr:
    if isinstance(value, bool):
        raise ValueError(f"{name} must be an angle, got {value!r}")
    if isinstance(value, (int, sp.Integer)):
        return sp.Integer(value)
    if isinstance(value, float):
        if math.isnan(value) or math.isinf(value):
            raise ValueError(f"{name} must be a finite angle, got {value!r}")
        return sp.Rational(value)  # the exact binary value
    if isinstance(value, mp.mpf):
        if mp.isnan(value) or mp.isinf(value):
            raise ValueError(f"{name} must be a finite angle, got {value!r}")
        m, e = mp.frexp(value)
        return sp.Rational(int(mp.ldexp(m, mp.mp.prec))) * sp.Integer(2) ** (int(e) - mp.mp.prec)
    if isinstance(value, sp.Basic):
        return value
    if not isinstance(value, str):
        raise ValueError(f"{name} must be an angle, got {value!r}")
    s = value.strip().lower().replace("°", "deg")
    scale = sp.S.One
    for suffix in ("degrees", "degree", "deg"):
        if s.endswith(suffix):
            s, scale = s[: -len(suffix)].strip(), sp.pi / 180
            break
    else:
        for suffix in ("radians", "radian", "rad"):
            if s.endswith(suffix):
                s = s[: -len(suffix)].strip()
                break
    if not s or any(c not in "0123456789.eE+-*/() pi" for c in s):
        raise ValueError(f"{name} must look like '30deg', '0.5' or 'pi/2 - 1e-12', got {value!r}")
    try:
        e = parse_expression(s, name, {"pi": sp.pi}, rational=True) * scale
    except ValueError as err:
        raise ValueError(f"{name} must look like '30deg', '0.5' or 'pi/2 - 1e-12' ({err}), got {value!r}") from None
    if e.free_symbols or e.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
        raise ValueError(f"{name} must be a finite angle, got {value!r}")
    return e
