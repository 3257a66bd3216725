"""The force-weighted single-child kernel K(n.n') of a split law.

The linear transport equation behind the annealed medium scatters the force flux with
the kernel K: the force carried by the children of a unit force along n', per unit solid
angle around n, averaged over the law.  It depends only on the angle gamma between n and
n' (the laws are isotropic on average), and its first moments are the law's moments:

    int K dn = a0,   int K (n.n') dn = a1 = 1,   int K (n.n')^2 dn = a2.

With k(gamma) the force-weighted density of one child's polar angle (so that
int_0^theta_M k dgamma = a0), K = k / (``|S^(D-2)|`` sin^(D-2) gamma), ``|S^(D-2)|`` the area of
the unit (D-2)-sphere (2 in 2-D: a child at +gamma or -gamma; 2 pi in 3-D).

* symmetric law, normalized density rho of theta: both children at theta with weight
  1/(2 cos theta), so k(gamma) = rho(gamma) / cos(gamma);
* planar law, normalized joint density rho(theta_1, theta_2), weights w_1, w_2 from force
  balance: k(gamma) = int rho(gamma, t) w_1(gamma, t) dt + int rho(t, gamma) w_2(t, gamma) dt
  (for the paper's rule, w_1(gamma, t) = sin t / sin(gamma + t)).

All expressions come from ``theory.kernel`` through lambdify; the one-dimensional
integrals (normalizations, the planar inner integral) are done numerically.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import mpmath as mp
import numpy as np
import sympy as sp

from chainsplit.theory import kernel

from .angles import Angle
from .gauss import np_nodes

__all__ = ["ChildKernel", "sphere_area"]

_INNER_NODES = 96  # Gauss-Legendre nodes of the planar inner integral (double precision)


def sphere_area(n: int) -> float:
    """Area of the unit n-sphere S^n (n = 0: the two points +-1, area 2)."""
    return float(2 * mp.pi ** ((n + 1) / mp.mpf(2)) / mp.gamma((n + 1) / mp.mpf(2)))


@lru_cache(maxsize=None)
def _symmetric_k(rho: sp.Expr):
    """(mpmath, numpy) callables of the unnormalized k = 2 w rho = rho / cos."""
    w = kernel.symmetric_split().weights[0]
    expr = 2 * w * rho
    return (sp.lambdify(kernel.theta, expr, "mpmath"), sp.lambdify(kernel.theta, expr, "numpy"),
            sp.lambdify(kernel.theta, rho, "mpmath"), sp.lambdify(kernel.theta, rho, "numpy"))


@lru_cache(maxsize=None)
def _planar_k(rho: sp.Expr):
    """(mpmath, numpy) callables of the planar inner integrand and of the density."""
    s = kernel.independent_split()
    g, t = sp.symbols("gamma t", nonnegative=True)
    th1, th2 = kernel.theta1, kernel.theta2
    inner = (rho * s.weights[0]).subs({th1: g, th2: t}, simultaneous=True) \
        + (rho * s.weights[1]).subs({th1: t, th2: g}, simultaneous=True)
    return (sp.lambdify((g, t), inner, "mpmath"), sp.lambdify((g, t), inner, "numpy"),
            sp.lambdify((th1, th2), rho, "mpmath"), sp.lambdify((th1, th2), rho, "numpy"))


@lru_cache(maxsize=None)
def _norm_mp(rho: sp.Expr, planar: bool, theta_max: Angle, dps: int):
    thm = theta_max.mpf(dps)
    if planar:
        return mp.quad(_planar_k(rho)[2], [0, thm], [0, thm])
    return mp.quad(_symmetric_k(rho)[2], [0, thm])


@dataclass(frozen=True)
class ChildKernel:
    """K(gamma) of ``law`` at ``theta_max`` in dimension ``dim`` (see the module docstring).

    Parameters
    ----------
    law : SplitLaw
    theta_max : Angle, radians in [0, pi/2]
    dim : int >= 2
    """

    law: object
    theta_max: Angle
    dim: int

    @property
    def planar(self) -> bool:
        return self.law.family == "planar"

    @cached_property
    def _rho(self) -> sp.Expr:
        return self.law.density_at(self.dim)

    def _z_mp(self):
        """The law's normalization at the current mpmath precision."""
        return _norm_mp(self._rho, self.planar, self.theta_max, mp.mp.dps)

    @cached_property
    def _z_np(self) -> float:
        thm = float(self.theta_max)
        x, w = np_nodes(_INNER_NODES)
        if self.planar:
            rho = _planar_k(self._rho)[3]
            X, Y = np.meshgrid(thm * x, thm * x, indexing="ij")
            return float(np.sum(np.broadcast_to(rho(X, Y), X.shape) * np.outer(w, w)) * thm * thm)
        rho = _symmetric_k(self._rho)[3]
        return float(np.sum(np.broadcast_to(rho(thm * x), x.shape) * w) * thm)

    def polar_mp(self, gamma) -> mp.mpf:
        """k(gamma) at the current mpmath precision (0 outside [0, theta_M])."""
        thm = self.theta_max.mpf(mp.mp.dps)
        gamma = mp.mpf(gamma)
        if gamma < 0 or gamma > thm:
            return mp.mpf(0)
        if self.planar:
            inner = _planar_k(self._rho)[0]
            return mp.quad(lambda t: inner(gamma, t), [0, thm]) / self._z_mp()
        return _symmetric_k(self._rho)[0](gamma) / self._z_mp()

    def polar(self, gamma) -> np.ndarray:
        """k(gamma) in double precision, vectorized (0 outside [0, theta_M])."""
        g = np.asarray(gamma, dtype=float)
        thm = float(self.theta_max)
        inside = (g >= 0) & (g <= thm)
        gi = np.where(inside, g, 0.0)
        if self.planar:
            inner = _planar_k(self._rho)[1]
            x, w = np_nodes(_INNER_NODES)
            t = thm * x
            with np.errstate(invalid="ignore", divide="ignore"):
                vals = np.broadcast_to(inner(gi[..., None], t), gi.shape + t.shape)
            k = np.sum(vals * w, axis=-1) * thm
        else:
            with np.errstate(invalid="ignore", divide="ignore"):
                k = np.broadcast_to(_symmetric_k(self._rho)[1](gi), gi.shape)
        return np.where(inside, k / self._z_np, 0.0)

    def solid(self, gamma) -> np.ndarray:
        """K(gamma) per unit solid angle (per unit angle in 2-D), double precision."""
        g = np.asarray(gamma, dtype=float)
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.polar(g) / (sphere_area(self.dim - 2) * np.sin(g) ** (self.dim - 2))
