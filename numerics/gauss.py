"""Tensor-product Gauss-Legendre sums with shared evaluations (mpmath and numpy).

mpmath's ``quad`` integrates one function at a time; the planar laws need three
integrals (normalization, alpha, beta) of functions that share all their trigonometry,
so one vector-valued integrand evaluated once per node is about three times cheaper.
Nodes come from mpmath's own Gauss-Legendre rule (3 * 2^(m-1) points at degree m).
"""
from __future__ import annotations

from functools import lru_cache

import mpmath as mp
import numpy as np
from mpmath.calculus.quadrature import GaussLegendre


@lru_cache(maxsize=None)
def mp_nodes(degree: int, prec: int) -> tuple[tuple[mp.mpf, mp.mpf], ...]:
    """Gauss-Legendre (node, weight) pairs on [-1, 1] at binary precision ``prec``."""
    with mp.workprec(prec):
        return tuple(GaussLegendre(mp.mp).calc_nodes(degree, prec))


def mp_tensor_sum(f, panels_x, panels_y, degree: int, ncomp: int) -> list[mp.mpf]:
    """Sum of the vector integrand ``f(x, y) -> ncomp values`` over panels x panels."""
    nodes = mp_nodes(degree, mp.mp.prec + 20)
    out = [mp.mpf(0)] * ncomp
    for (xa, xb) in panels_x:
        hx, cx = (xb - xa) / 2, (xb + xa) / 2
        xs = [(cx + hx * t, hx * w) for t, w in nodes]
        for (ya, yb) in panels_y:
            hy, cy = (yb - ya) / 2, (yb + ya) / 2
            for t, w in nodes:
                y, wy = cy + hy * t, hy * w
                for x, wx in xs:
                    vals = f(x, y)
                    ww = wx * wy
                    for k in range(ncomp):
                        out[k] += ww * vals[k]
    return out


def mp_tensor_quad(f, panels_x, panels_y, ncomp: int, tol: mp.mpf, start: int = 2,
                   maxdegree: int = 8) -> tuple[list[mp.mpf], list[mp.mpf]]:
    """Raise the degree until the estimated relative error is below ``tol``.

    With differences ``d1 = |I_m - I_(m-1)|`` and ``d2 = |I_(m-1) - I_(m-2)|`` of an
    exponentially converging rule, the error of ``I_m`` is about ``d1^2 / d2`` (the
    estimate mpmath's own quadrature uses), trusted only once ``d1 < d2`` (else ``d1``
    itself is the estimate).
    """
    sums = [mp_tensor_sum(f, panels_x, panels_y, start, ncomp)]
    for deg in range(start + 1, maxdegree + 1):
        sums.append(mp_tensor_sum(f, panels_x, panels_y, deg, ncomp))
        cur = sums[-1]
        d1 = [abs(c - p) for c, p in zip(cur, sums[-2])]
        if len(sums) >= 3:
            d2 = [abs(p - q) for p, q in zip(sums[-2], sums[-3])]
            err = [a * a / b if a < b else a for a, b in zip(d1, d2)]
        else:
            err = d1
        if len(sums) >= 3 and all(e <= tol * abs(c) for e, c in zip(err, cur)):
            return cur, err
    raise ArithmeticError(f"Gauss-Legendre did not converge to {mp.nstr(tol, 3)} by degree {maxdegree}: "
                          f"last error estimates {[mp.nstr(e, 3) for e in err]}")


@lru_cache(maxsize=None)
def leggauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    """numpy's Gauss-Legendre nodes and weights on [-1, 1] (read-only), computed once per n:
    numpy solves an n x n eigenproblem each call (0.1 s at n = 2048, which the transport
    solver's kernel moments ask for again at every angular grid)."""
    x, w = np.polynomial.legendre.leggauss(n)
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w


@lru_cache(maxsize=None)
def np_nodes(n: int) -> tuple[np.ndarray, np.ndarray]:
    """numpy Gauss-Legendre nodes and weights on [0, 1] (read-only)."""
    x, w = leggauss(n)
    x, w = (x + 1) / 2, w / 2
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w
