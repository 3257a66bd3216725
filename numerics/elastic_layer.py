"""The base profile of an elastic layer on a rigid base under a point load, by quadrature.

``theory.elastic_layer`` derives the transfer function T(q, nu) of a layer of thickness h
(q = k h); a vertical point load P at x = 0 gives the base pressure

    G(x) = (P / (pi h)) int_0^inf T(q, nu) cos(q x / h) dq.

T is taken through ``lambdify``. It decays like 4 q e^{-q} / (3 - nu) (the bonded base) or
2 q e^{-q} (the smooth one), so the integral is cut at ``Q_MAX`` = 60, where the integrand is
about 1e-24 / (3 - nu), and done by Gauss-Legendre panels of width 1/2 (16 nodes each): the
tests hold it to 1e-10 / h against an adaptive quadrature.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

from chainsplit.theory import elastic_layer as theory

from .gauss import np_nodes

__all__ = ["BASES", "NU_RANGE", "Q_MAX", "base_profile", "transfer"]

BASES = theory.BASES
#: the planar Poisson ratios the bonded base is evaluated for: its T has a pole at q -> inf
#: where (3 - nu)(1 + nu) = 0 (a positive strain energy needs -1 < nu < 1; the paper's
#: nu(theta_M) reaches past 1, so its values are allowed up to 3)
NU_RANGE = (-1.0, 3.0)
Q_MAX = 60.0
_PANEL, _NODES = 0.5, 16


@lru_cache(maxsize=None)
def _transfer(base: str):
    return sp.lambdify((theory.q, theory.nu), theory.transfer(base), "numpy")


def _check(base: str, nu: float) -> None:
    if base not in BASES:
        raise ValueError(f"base = {base!r} is not allowed: one of {', '.join(BASES)}")
    if not (isinstance(nu, (int, float)) and NU_RANGE[0] < nu < NU_RANGE[1]):
        raise ValueError(f"nu = {nu!r} is not allowed: a planar Poisson ratio in ({NU_RANGE[0]:g}, "
                         f"{NU_RANGE[1]:g}) (where the bonded layer's transfer function is finite)")


def transfer(q: np.ndarray, nu: float, base: str = "bonded") -> np.ndarray:
    """T(q, nu): the base pressure per unit surface pressure cos(q x / h); q >= 0 (T(0) = 1)."""
    _check(base, nu)
    q = np.asarray(q, float)
    if np.any(q < 0):
        raise ValueError("q must be >= 0 (k h of the load's wavenumber)")
    # the derived form is 0/0 at q = 0, where the load reaches the base whole: T = 1
    safe = np.where(q > 1e-8, q, 1e-8)
    return np.where(q > 1e-8, _transfer(base)(safe, float(nu)), 1.0)


@lru_cache(maxsize=None)
def _nodes() -> tuple[np.ndarray, np.ndarray]:
    t, w = np_nodes(_NODES)   # on [0, 1]
    starts = np.arange(0.0, Q_MAX, _PANEL)
    return (starts[:, None] + t[None, :] * _PANEL).ravel(), np.tile(w * _PANEL, starts.size)


def base_profile(x: np.ndarray, h: float, nu: float, base: str = "bonded") -> np.ndarray:
    """G(x) / P on the base of a layer of thickness ``h`` (same length unit as ``x``) under a
    unit vertical point load at x = 0; unit area over the whole line. Negative values are
    tension, which an elastic base can carry and a chain medium cannot."""
    _check(base, nu)
    if not h > 0:
        raise ValueError(f"h = {h!r} is not allowed: a thickness > 0")
    qs, ws = _nodes()
    t = transfer(qs, nu, base) * ws
    u = np.asarray(x, float) / h
    return (np.cos(np.multiply.outer(u, qs)) @ t) / (np.pi * h)
