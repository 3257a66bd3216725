"""Is a law's density a probability density on [0, theta_M]?  Refuse it, clearly, if not.

A split law's density (of theta for a symmetric law, of (theta_1, theta_2) for a planar
one) must be real, finite, nonnegative and integrable on the range, and not zero
everywhere; otherwise every moment computed from it is meaningless (a negative density
gives a nu outside the model's bounds, a complex one a complex nu).  Each property is
decided symbolically where SymPy can (and the message says so), and otherwise
numerically, on a grid of the range and by the behaviour at the ends.

What a grid cannot see: a negative dip narrower than its spacing (theta_M / 4096 for a
symmetric law, theta_M / 256 for a planar one) in a density SymPy cannot prove
nonnegative.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

__all__ = ["DensityError", "check_density"]

_GRID_1D, _GRID_2D = 4097, 257


class DensityError(ValueError):
    """A law's density is not a probability density on its range."""


def check_density(name: str, rho: sp.Expr, variables: tuple, theta_max: float) -> None:
    """Raise DensityError (naming the law, the range and the problem) unless ``rho`` is a
    probability density of ``variables`` on [0, theta_max] (each variable)."""
    problem = _problem(sp.sympify(rho), tuple(variables), float(theta_max))
    if problem:
        where = " x ".join(["[0, %.6g] rad" % theta_max] * len(variables))
        raise DensityError(f"law {name!r}: its density {rho} is not a probability density on {where}: {problem}")


@lru_cache(maxsize=256)
def _problem(rho: sp.Expr, variables: tuple, thm: float) -> str | None:
    if rho.free_symbols - set(variables):
        return f"it has free symbols {sorted(map(str, rho.free_symbols - set(variables)))} (decided symbolically)"
    if rho.is_zero:
        return "it is zero everywhere (decided symbolically)"
    if rho.is_number:
        if not rho.is_extended_real or not rho.is_finite:
            return f"it is the constant {rho}, not a finite real number (decided symbolically)"
        return None if rho.is_positive else f"it is the constant {rho} <= 0 (decided symbolically)"
    problem = _ends_1d(rho, variables[0], thm) if len(variables) == 1 else _ends_2d(rho, variables, thm)
    if problem:
        return problem
    vals = _grid_values(rho, variables, thm)
    if vals is None:
        return "it cannot be evaluated numerically (decided numerically)"
    v, pts = vals
    if np.any(np.abs(v.imag) > 1e-12 * np.maximum(1.0, np.abs(v.real))):
        i = np.flatnonzero(np.abs(v.imag) > 0)[0]
        return f"it is complex, e.g. {complex(v[i]):.4g} at {_at(pts, i, variables)} (decided numerically)"
    v = v.real
    bad = ~np.isfinite(v)
    if np.any(bad):
        i = np.flatnonzero(bad)[0]
        return f"it is NaN or infinite at {_at(pts, i, variables)} (decided numerically)"
    if rho.is_nonnegative is not True and np.any(v < 0):
        i = int(np.argmin(v))
        return f"it is negative, {v[i]:.4g} at {_at(pts, i, variables)} (decided numerically)"
    if not np.any(v > 0):
        return "it is zero everywhere on the range (decided numerically)"
    return None


def _ends_1d(rho: sp.Expr, th: sp.Symbol, thm: float) -> str | None:
    """Integrability at the two ends: rho ~ x^k at an end is integrable iff k > -1 (the
    exponent k = lim x rho'/rho, decided by SymPy's limit)."""
    x = sp.Symbol("x", positive=True)
    for end, expr in ((0, rho.subs(th, x)), (thm, rho.subs(th, sp.Float(thm, 30) - x))):
        k = _exponent(expr, x)   # None: the grid below still looks at the values near this end
        if k is not None and bool(k <= -1):
            return (f"it is not integrable at theta = {end:.6g} (it grows like |theta - {end:.6g}|^{k}; "
                    "decided symbolically)")
    return None


def _exponent(expr, x):
    """k with expr ~ x^k as x -> 0+ (lim x d/dx log expr), or None when SymPy cannot say."""
    try:
        k = sp.limit(x * sp.diff(sp.log(expr), x), x, 0, "+")
    except (RuntimeError, ValueError, TypeError, NotImplementedError):  # pragma: no cover - SymPy gave up
        return None
    return k if (k.is_real and k.is_finite) else None


def _ends_2d(rho: sp.Expr, variables: tuple, thm: float) -> str | None:
    """Integrability of a joint density at the edges and corners of the square: along an
    edge (the other angle at a generic interior value) rho ~ d^k must have k > -1, towards
    a corner along the diagonal k > -2 (a power of the distance r is integrable in two
    dimensions iff k > -2)."""
    x = sp.Symbol("x", positive=True)
    t1, t2 = variables
    top, mid = sp.Float(thm, 30), sp.Float(0.6180339887498949 * thm, 30)
    edges = [(f"{a} = {e:.6g}", {a: (x if e == 0 else top - x), b: mid}, -1)
             for a, b in ((t1, t2), (t2, t1)) for e in (0.0, thm)]
    corners = [(f"the corner ({c1:.6g}, {c2:.6g})", {t1: x if c1 == 0 else top - x, t2: x if c2 == 0 else top - x}, -2)
               for c1 in (0.0, thm) for c2 in (0.0, thm)]
    for where, sub, limit in edges + corners:
        k = _exponent(rho.subs(sub, simultaneous=True), x)
        if k is not None and bool(k <= limit):
            return f"it is not integrable at {where} (it grows like distance^{k}; decided symbolically)"
    return None


def _grid_values(rho, variables, thm):
    f = sp.lambdify(variables, rho, "numpy")
    n = _GRID_1D if len(variables) == 1 else _GRID_2D
    # the open interior plus points just inside the ends (an end may be an integrable
    # singularity, which is allowed)
    t = np.linspace(0.0, thm, n)
    t[0], t[-1] = thm * 1e-9, thm * (1 - 1e-9)
    pts = np.meshgrid(*([t] * len(variables)), indexing="ij")
    try:
        with np.errstate(all="ignore"):
            v = np.asarray(f(*[p.astype(complex) for p in pts]), dtype=complex)
    except (TypeError, ValueError, ZeroDivisionError):
        return None
    v = np.broadcast_to(v, pts[0].shape).ravel()
    return v, [p.ravel() for p in pts]


def _at(pts, i, variables) -> str:
    return ", ".join(f"{v} = {p[i]:.6g}" for v, p in zip(variables, pts))
