"""Double-precision nu(theta_M) for whole curves: vectorized Gauss-Legendre in numpy.

The same integrands and the same changes of variable as the mpmath path
(``moments.py``), evaluated for an array of theta_M at once with fixed node counts.
theta_M near pi/2 is handled through ``delta = pi/2 - theta_M`` computed in
double-double (``PIO2_HI - theta + PIO2_LO``), so that theta_M = pi/2 - 1e-15 given as
a float keeps its distance to pi/2 to full relative precision.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from .gauss import np_nodes
from .laws import PlanarLaw, SymmetricLaw, check_dim, get_law
from .moments import CORNER_DELTA, X_LOG
from .poisson import limit_function, nu_function

PIO2_HI = 1.5707963267948966          # float(pi/2)
PIO2_LO = 6.123233995736766e-17        # pi/2 - PIO2_HI
QUARTER = np.pi / 4


def complement(theta: np.ndarray) -> np.ndarray:
    """pi/2 - theta without losing the low bits of pi/2 (double-double)."""
    return (PIO2_HI - theta) + PIO2_LO


def _gl(f, a, b, n):
    """sum_j w_j f(x_j) on panels [a_i, b_i] (arrays of shape (m,)) with n nodes."""
    x, w = np_nodes(n)
    a, b = np.asarray(a, float)[:, None], np.asarray(b, float)[:, None]
    h = b - a
    return np.sum(f(a + h * x) * (h * w), axis=1)


def nu_curve(law, theta_max, dim: int = 2, nodes: int = 24) -> np.ndarray:
    """nu at every theta_M of an array (radians, [0, pi/2]), double precision.

    Parameters
    ----------
    law : str or SplitLaw
    theta_max : array_like of float, radians in [0, pi/2]
    dim : int >= 2
    nodes : int
        Gauss-Legendre nodes per panel (24 reaches ~1e-15 for the built-in laws).
    """
    law = get_law(law)
    th = np.atleast_1d(np.asarray(theta_max, dtype=float))
    if th.size and (not np.all(np.isfinite(th)) or th.min() < 0 or th.max() > PIO2_HI):
        bad = th[~np.isfinite(th) | (th < 0) | (th > PIO2_HI)][0]
        raise ValueError(f"theta_max must be in [0, pi/2] rad, got {bad!r}")
    check_dim(dim, "dim", law.min_dim, law.max_dim)
    a, b, div = (_symmetric if isinstance(law, SymmetricLaw) else _planar)(law, th, dim, nodes)
    out = nu_function("numpy")(dim, a, b)
    if np.any(div):
        out = np.where(div, _strong(dim), out)
    return out


@lru_cache(maxsize=None)
def _strong(dim: int) -> float:
    return float(limit_function("strong")(dim))


_QUARTER_CACHE: dict = {}


def _first_quarter(law: SymmetricLaw, dim: int, n: int) -> tuple[float, float, float]:
    """Normalization, alpha and beta integrals on [0, pi/4]: the same for every
    theta_M > pi/4, so computed once per (law, dim, nodes)."""
    key = (law.name, law.density, dim, n)
    if key not in _QUARTER_CACHE:
        I = {k: v[1] for k, v in law.integrands(dim).items()}
        rho_t = lambda x: np.broadcast_to(I["rho"](x), x.shape)  # noqa: E731
        _QUARTER_CACHE[key] = tuple(float(_gl(g, [0.0], [QUARTER], n)[0]) for g in (
            rho_t, lambda x: rho_t(x) * I["alpha"](x), lambda x: rho_t(x) * I["beta"](x)))
    return _QUARTER_CACHE[key]


def _symmetric(law: SymmetricLaw, th, dim, n):
    I = {k: v[1] for k, v in law.integrands(dim).items()}
    alpha, beta = np.empty_like(th), np.empty_like(th)
    small = th <= QUARTER
    if np.any(small):
        t, w = np_nodes(n)
        tm = th[small][:, None]
        rho = np.broadcast_to(I["rho_s"](t[None, :], tm), (tm.shape[0], n))
        z = rho @ w
        ga, gb = I["alpha_beta_s"](t[None, :], tm)
        alpha[small] = (rho * ga) @ w / z
        beta[small] = (rho * gb) @ w / z
    big = ~small
    div = np.zeros(th.shape, bool)
    if np.any(big):
        d = complement(th[big])
        one = np.ones(1)
        rho_u = lambda x: np.broadcast_to(I["rho_u"](x), x.shape)  # noqa: E731
        z1, a1, b1 = _first_quarter(law, dim, n)
        z2 = _gl(rho_u, d, QUARTER * np.ones_like(d), n)
        b2 = _gl(lambda x: rho_u(x) * I["beta_u"](x), d, QUARTER * np.ones_like(d), n)
        # alpha near pi/2 in s = log u; two panels, split at s = -3, keep the zero of
        # sin(u) at u = pi (s = log pi) away from the long panel
        with np.errstate(divide="ignore"):
            ld = np.log(d)
        def g(s):
            x = np.exp(s)
            return rho_u(x) * I["alpha_u"](x) * x
        mid = np.minimum(-3.0, np.log(QUARTER))
        pos = d > 0
        a2 = np.full(d.shape, np.inf)
        if np.any(pos):
            lo = ld[pos]
            m = np.maximum(lo, mid)
            a2p = _gl(g, m, np.log(QUARTER) * one.repeat(lo.size), n)
            long_ = lo < mid
            if np.any(long_):
                a2p[long_] += _gl(g, lo[long_], mid * one.repeat(long_.sum()), n)
            a2[pos] = a2p
        zero = ~pos
        if np.any(zero) and not law.diverges_at_half_pi(dim):
            x, w = np_nodes(4 * n)
            a2[zero] = np.sum(rho_u(x * QUARTER) * I["alpha_u"](x * QUARTER) * w) * QUARTER
        div_b = ~np.isfinite(a2)
        z = z1 + z2
        alpha[big] = (a1 + a2) / z
        beta[big] = (b1 + b2) / z
        div[big] = div_b
    return alpha, beta, div


def _planar(law: PlanarLaw, th, dim, n):
    I = {k: v[1] for k, v in law.integrands(dim).items()}
    alpha, beta = np.empty_like(th), np.empty_like(th)
    x, w = np_nodes(n)
    W = np.outer(w, w)
    d_all = complement(th)
    plain = d_all >= CORNER_DELTA
    if np.any(plain):
        tm = th[plain][:, None, None]
        z, a, b = (np.broadcast_to(v, (tm.shape[0], n, n))
                   for v in I["all_s"](x[None, :, None], x[None, None, :], tm))
        z = np.sum(z * W, axis=(1, 2))
        alpha[plain] = np.sum(a * W, axis=(1, 2)) / z
        beta[plain] = np.sum(b * W, axis=(1, 2)) / z
    corner = ~plain
    if np.any(corner):
        d = d_all[corner][:, None, None]
        tm = th[corner][:, None, None]
        sym = law.is_symmetric()
        s = x[None, :, None]

        def ray(xx, jac):
            uf, un = d + xx, d + xx * s
            v1 = I["all_u"](uf, un)
            v2 = v1 if sym else I["all_u"](un, uf)
            return [np.broadcast_to(jac * (p + q), np.broadcast_shapes(xx.shape, s.shape))
                    for p, q in zip(v1, v2)]

        tot = [0.0, 0.0, 0.0]

        def add(lo, hi, logmap):
            h = (hi - lo)
            xx = lo + h * x[None, None, :]
            pts = np.exp(xx) if logmap else xx
            jac = pts * (pts if logmap else 1.0)
            vals = ray(pts, jac)
            for k in range(3):
                tot[k] = tot[k] + np.sum(vals[k] * W[None] * h, axis=(1, 2))

        xlog = np.maximum(float(X_LOG), d)
        zero = d == 0
        # [0, delta] (or [0, theta_M] when delta = 0) and [X_LOG, theta_M] linear
        add(np.zeros_like(d), np.where(zero, tm, np.minimum(d, tm)), False)
        far = (~zero) & (xlog < tm)
        add(np.where(far, xlog, tm), tm, False)
        with np.errstate(divide="ignore"):
            lo = np.where(zero, 0.0, np.log(np.where(zero, 1.0, d)))
        hi = np.log(xlog)
        # log panels of at most 3 e-folds, as many as the widest needs
        npan = int(np.ceil(np.max(np.where(zero, 0.0, hi - lo)) / 3.0)) if np.any(~zero) else 0
        for k in range(npan):
            a_ = np.where(zero, 0.0, lo + (hi - lo) * k / npan)
            b_ = np.where(zero, 0.0, lo + (hi - lo) * (k + 1) / npan)
            add(a_, b_, True)
        z, a, b = tot
        alpha[corner] = a / z
        beta[corner] = b / z
    return alpha, beta, np.zeros(th.shape, bool)
