"""Double-precision nu(theta_M) for whole curves: vectorized Gauss-Legendre in numpy.

The same integrands (``integrands.py``) and the same panels (``panels.py``) as the
mpmath path, each panel integrated with a fixed number of nodes; theta_M values whose
plans have the same shape are evaluated side by side.  theta_M near pi/2 is handled
through ``delta = pi/2 - theta_M`` computed in double-double (``PIO2_HI - theta +
PIO2_LO``), so that theta_M = pi/2 - 1e-15 given as a float keeps its distance to pi/2 to
full relative precision.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .gauss import np_nodes
from .laws import SymmetricLaw, get_law
from .panels import ALPHA, BETA, NORM, planar_plan, signature, symmetric_plan
from .poisson import limit_function, nu_function
from .validate import check_dim

__all__ = ["complement", "nu_curve"]

PIO2_HI = 1.5707963267948966          # float(pi/2)
PIO2_LO = 6.123233995736766e-17        # pi/2 - PIO2_HI
QUARTER = math.pi / 4
_PARTS = (NORM, ALPHA, BETA)


def complement(theta: np.ndarray) -> np.ndarray:
    """pi/2 - theta without losing the low bits of pi/2 (double-double)."""
    return (PIO2_HI - theta) + PIO2_LO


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
    delta = complement(th)
    alpha, beta = np.empty_like(th), np.empty_like(th)
    symmetric = isinstance(law, SymmetricLaw)
    diverges = symmetric and law.diverges_at_half_pi(dim)
    plans = [symmetric_plan(t, d, QUARTER, diverges) if symmetric else planar_plan(t, d)
             for t, d in zip(th, delta)]
    groups: dict = {}
    for i, p in enumerate(plans):
        groups.setdefault(signature(p), []).append(i)
    evaluate = _symmetric if symmetric else _planar
    for idx in groups.values():
        idx = np.array(idx)
        a, b = evaluate(law, dim, th[idx], delta[idx], [plans[i] for i in idx], nodes)
        alpha[idx], beta[idx] = a, b
    out = nu_function("numpy")(dim, alpha, beta)
    div = ~np.isfinite(alpha)
    if np.any(div):
        out = np.where(div, _strong(dim), out)
    return out


@lru_cache(maxsize=None)
def _strong(dim: int) -> float:
    return float(limit_function("strong")(dim))


def _gl(f, lo, hi, n):
    """sum_j w_j f(x_j) on the panels [lo_i, hi_i] (arrays of shape (m,)) with n nodes."""
    x, w = np_nodes(n)
    lo, hi = np.asarray(lo, float)[:, None], np.asarray(hi, float)[:, None]
    h = hi - lo
    return np.sum(f(lo + h * x) * (h * w), axis=1)


def _ends(plans, k):
    return np.array([p[k].lo for p in plans], float), np.array([p[k].hi for p in plans], float)


def _symmetric(law, dim, th, delta, plans, n):
    I = law.integrands(dim)
    tm = th[:, None]

    def integrand(chart, part):
        if chart == "scaled":
            rho, g = I.rho_s.np, {ALPHA: I.alpha_s.np, BETA: I.beta_s.np}.get(part)
            return (lambda t: _full(rho(t, tm), t)) if g is None else (lambda t: _full(rho(t, tm) * g(t, tm), t))
        if chart == "log_u":
            return lambda s: _full(I.rho_u.np(np.exp(s)) * I.alpha_u.np(np.exp(s)) * np.exp(s), s)
        rho, alpha, beta = (I.rho, I.alpha, I.beta) if chart == "theta" else (I.rho_u, I.alpha_u, I.beta_u)
        g = {ALPHA: alpha.np, BETA: beta.np}.get(part)
        return (lambda x: _full(rho.np(x), x)) if g is None else (lambda x: _full(rho.np(x) * g(x), x))

    tot = {p: np.zeros(th.shape) for p in _PARTS}
    for k, panel in enumerate(plans[0]):
        lo, hi = _ends(plans, k)
        for part in panel.parts:
            tot[part] += _gl(integrand(panel.chart, part), lo, hi, 4 * n if panel.singular else n)
    if not any(ALPHA in p.parts for p in plans[0]):
        tot[ALPHA][:] = np.inf  # a0 diverges at pi/2
    return tot[ALPHA] / tot[NORM], tot[BETA] / tot[NORM]


def _full(v, x):
    return np.broadcast_to(v, x.shape)


def _planar(law, dim, th, delta, plans, n):
    I = law.integrands(dim)
    x, w = np_nodes(n)
    W = np.outer(w, w)
    if plans[0][0].chart == "scaled":
        tm = th[:, None, None]
        z, a, b = (np.broadcast_to(v, (tm.shape[0], n, n))
                   for v in I.all_s.np(x[None, :, None], x[None, None, :], tm))
        z = np.sum(z * W, axis=(1, 2))
        return np.sum(a * W, axis=(1, 2)) / z, np.sum(b * W, axis=(1, 2)) / z
    d = delta[:, None, None]
    sym = law.exchangeable
    s = x[None, :, None]
    tot = [0.0, 0.0, 0.0]
    for k, panel in enumerate(plans[0]):
        lo, hi = (v[:, None, None] for v in _ends(plans, k))
        h = hi - lo
        q = lo + h * x[None, None, :]
        pts = np.exp(q) if panel.chart == "corner_log" else q
        jac = pts * (pts if panel.chart == "corner_log" else 1.0)
        uf, un = d + pts, d + pts * s
        v1 = I.all_u.np(uf, un)
        v2 = v1 if sym else I.all_u.np(un, uf)
        shape = np.broadcast_shapes(pts.shape, s.shape)
        for j in range(3):
            tot[j] = tot[j] + np.sum(np.broadcast_to(jac * (v1[j] + v2[j]), shape) * W[None] * h, axis=(1, 2))
    z, a, b = tot
    return a / z, b / z
