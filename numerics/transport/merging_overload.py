"""The linearized mean-field equation's whole response to a point overload in the uniform
state: every mode, not only the hydrodynamic pair (docs/physics.md §9, "The large-scale
limit").

``merging_modes`` measures the pair ``s = s0 +- i c k - D_h k^2`` and, through
``theory.merging_hydro``, the depth ``z* = 2 D_h / c^2`` at which two Gaussians at ``+-c z``
of variance ``2 D_h z`` part.  That assumes the overload is in local equilibrium from the
start and feeds the pair alone.  This module solves the linearized equation itself for a
source at one point of an infinite uniform medium and reads the depth where the response's
centre turns from a maximum into a minimum.

For a lateral wavenumber k the disturbance ``v`` (chain length per unit area, per bin of
direction and force, flattened angle-major as in ``merging_modes``) obeys

    C dv/dz + i k S v = (J - 1) v + q delta(z),     C = diag(cos theta), S = diag(sin theta),

lengths in lam, ``J`` the Jacobian of a cell's births.  Chains run both down (cos theta > 0)
and up, so the solution is two-sided: below the source it is the sum of the modes with
Re s < 0, above it of those with Re s > 0, and the source sets the jump
``v(0+) - v(0-) = C^-1 q``.  With ``M = C^-1 (J - 1 - i k S) = W diag(s) W^-1`` the jump's
coefficients on every mode are ``W^-1 C^-1 q``, and

    v(k, z > 0) = sum over Re s_j < 0 of  (W^-1 C^-1 q)_j  exp(s_j z) w_j.

The number of modes with Re s < 0 equals the number of downward directions on the grids
used (checked: the problem is well posed).  The vertical stress is ``sum v f cos^2 theta``;
the profile in x is its cosine transform over k, by Gauss-Legendre panels on [0, kmax]
(the source and the state are symmetric about the vertical, so the transform is real and
even).  The whole solution is checked against a finite-difference solution of the same
two-sided problem that uses no eigenvectors (tests).

Two sources:

* ``"chain"``: one more vertical chain of the load's chain force (``state.load_bin``; the
  vertical chains of the state are mostly one bin lighter), the overload a point load adds
  to a loaded layer.  Its stress is uniaxial:
  sigma_xx = 0 where the uniform state has K sigma_zz;
* ``"state"``: the jump is the uniform state's own arrivals, scaled to unit vertical force
  (sigma_xx = K sigma_zz at the start).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import sympy as sp
from scipy.optimize import brentq

from ...theory import merging_hydro
from .merging_modes import UniformState, mirror_form, stress_weights

__all__ = ["SOURCES", "Overload", "overload", "stress_weights"]

SOURCES = ("chain", "state")


def _source(state: UniformState, source: str) -> np.ndarray:
    """``q`` of unit vertical force (its jump ``C^-1 q`` has sigma_zz = 1)."""
    cz, _, gzz, _ = stress_weights(state)
    nth, nf = state.A.shape
    if source == "chain":
        if not 0 <= state.load_bin < nf:
            raise ValueError(f"the state's load_bin = {state.load_bin!r} is not a force bin: a state made by "
                             "merging_modes.uniform_state has it")
        vertical = int(np.argmin(np.abs(state.theta)))     # the angle bin about theta = 0
        q = np.zeros(cz.size)
        q[vertical * nf + state.load_bin] = 1.0 / state.f[state.load_bin]
        return q
    a = state.A.ravel()
    return cz * a / float(gzz @ a)


@dataclass
class Overload:
    """The response below a unit vertical overload: on the wavenumbers ``ks`` (1/lam, with
    quadrature weights ``wk``), the decaying modes' rates ``rates[i]`` (1/lam) and their
    amplitudes in sigma_zz and sigma_xx, ``amp_zz[i]``, ``amp_xx[i]``; ``source``; ``K`` the
    state's; ``downward`` the number of downward bins and ``decaying`` the smallest number of
    decaying modes met (equal when the problem is well posed); at k = 0 the lateral-stress
    deficit's integral ``I1`` (lam) and first moment ``M1`` (lam^2) against ``ratio``, the
    slowest mode's sigma_xx / sigma_zz (K but for the grid's conservation error); ``seconds``."""

    ks: np.ndarray
    wk: np.ndarray
    rates: list
    amp_zz: list
    amp_xx: list
    source: str
    K: float
    downward: int
    decaying: int
    I1: float
    M1: float
    ratio: float
    seconds: float

    def delay(self) -> tuple[float, float]:
        """``(z0, V0)``: the peaks' delay (lam) and variance at the source (lam^2) that
        ``theory.merging_hydro.relaxation_delay`` derives from the k = 0 deficit, with
        c^2 = ``ratio`` (the first order's c = sqrt(K))."""
        rd = merging_hydro.relaxation_delay()
        args = (merging_hydro.I1, merging_hydro.M1, merging_hydro.c)
        vals = (self.I1, self.M1, math.sqrt(self.ratio))
        return float(sp.lambdify(args, rd["z0"])(*vals)), float(sp.lambdify(args, rd["V0"])(*vals))

    def predicted_split(self, c: float, D_h: float) -> float:
        """The depth (lam) where two Gaussians at ``+-c (z - z0)`` of variance ``2 D_h z + V0``
        part (``merging_hydro.delayed_crossover_depth``), for the pair's measured ``c`` and
        ``D_h`` (lam; ``merging_modes.modes``) and this response's :meth:`delay`."""
        h = merging_hydro
        z0, v0 = self.delay()
        return float(sp.lambdify((h.c, h.Dh, h.z0, h.V0), h.delayed_crossover_depth())(c, D_h, z0, v0))

    def transform(self, z: float, comp: str = "zz") -> np.ndarray:
        """The stress's Fourier transform at depth z (lam, > 0) on ``ks``: ``comp`` "zz" or "xx"."""
        if not (math.isfinite(z) and z > 0):
            raise ValueError(f"z = {z!r} is not allowed: a finite depth > 0 (units of lam)")
        if comp not in ("zz", "xx"):
            raise ValueError(f"comp = {comp!r} is not allowed: 'zz' or 'xx'")
        amps = self.amp_zz if comp == "zz" else self.amp_xx
        return np.array([np.sum(a * np.exp(r * z)) for r, a in zip(self.rates, amps)]).real

    def _smoothed(self, z: float, smooth: float) -> np.ndarray:
        if not (math.isfinite(smooth) and smooth >= 0):
            raise ValueError(f"smooth = {smooth!r} is not allowed: a finite width >= 0 (units of lam)")
        return self.wk * self.transform(z) * np.exp(-0.5 * (self.ks * smooth) ** 2)

    def profile(self, x, z: float, smooth: float = 0.0) -> np.ndarray:
        """sigma_zz at lateral positions ``x`` (lam) and depth ``z``, per unit overload, seen
        through a Gaussian of standard deviation ``smooth`` (lam)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        return np.cos(np.outer(np.abs(x), self.ks)) @ self._smoothed(z, smooth) / math.pi

    def curvature(self, z: float, smooth: float = 1.0) -> float:
        """d^2 sigma_zz / dx^2 at x = 0: negative while the centre is a maximum."""
        return float(-(self.ks ** 2) @ self._smoothed(z, smooth) / math.pi)

    def split_depth(self, z_lo: float = 2.0, z_hi: float = 200.0, step: float = 1.0,
                    smooth: float = 1.0) -> float:
        """The first depth in (z_lo, z_hi) where the centre turns from a maximum into a minimum
        (``curvature`` changes sign from - to +), seen through ``smooth``; nan if it does not."""
        zs = np.arange(z_lo, z_hi + step / 2, step)
        cv = np.array([self.curvature(z, smooth) for z in zs])
        turn = np.nonzero((cv[:-1] < 0) & (cv[1:] >= 0))[0]
        if turn.size == 0:
            return math.nan
        i = int(turn[0])
        return float(brentq(lambda z: self.curvature(z, smooth), zs[i], zs[i + 1], xtol=1e-6))


def overload(state: UniformState, J: np.ndarray, source: str = "chain", kmax: float = 3.0, panels: int = 24,
             order: int = 8) -> Overload:
    """The linearized equation's response to a unit vertical overload at one point of the
    uniform state (module docstring).

    Parameters
    ----------
    state : UniformState;  J : its Jacobian (``merging_modes.jacobian``), n x n
    source : "chain" or "state" (module docstring)
    kmax : the largest wavenumber (1/lam), > 0: the response at depths of a few lam and more
        has nothing beyond 2-3/lam;  panels, order : Gauss-Legendre panels on [0, kmax]
        (integers >= 1) and nodes per panel (2 to 40); the nodes must resolve the phases
        ``exp(i c k z)`` and ``cos(k x)``, periods ``2 pi / (c z)`` and ``2 pi / x`` in k: the split
        depth (x = 0) needs fewer than the profile's flanks (96 nodes on [0, 2] / lam fit the
        profile at 60-80 lam to 1-3 %, at 100 lam only to 10 %)

    Cost: one eigenproblem of size n per node (panels x order of them), in real arithmetic
    (``merging_modes.MirrorForm``: the state and both sources are symmetric about the vertical).
    """
    n = state.A.size
    if source not in SOURCES:
        raise ValueError(f"source = {source!r} is not allowed: one of {SOURCES}")
    if not (isinstance(kmax, (int, float)) and math.isfinite(kmax) and kmax > 0):
        raise ValueError(f"kmax = {kmax!r} is not allowed: a finite wavenumber > 0 (units of 1/lam)")
    for name, v, lo, hi in (("panels", panels, 1, 10 ** 4), ("order", order, 2, 40)):
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
            raise ValueError(f"{name} = {v!r} is not allowed: an integer in [{lo}, {hi}]")
    if J.shape != (n, n):
        raise ValueError(f"J has shape {J.shape}: the state has {n} bins, so ({n}, {n}) is needed")
    t0 = time.perf_counter()
    cz, _, gzz, gxx = stress_weights(state)
    form = mirror_form(state, J)
    jump = form.coords(_source(state, source) / cz)
    wzz, wxx = form.weights(gzz), form.weights(gxx)
    xg, wg = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0.0, kmax, panels + 1)
    half = np.diff(edges) / 2
    ks = ((edges[:-1] + half)[:, None] + half[:, None] * xg[None, :]).ravel()
    wk = (half[:, None] * wg[None, :]).ravel()

    def decaying_modes(kv):
        s, W = np.linalg.eig(form.matrix(kv))
        coef = np.linalg.solve(W, jump)
        neg = s.real < 0
        return s[neg], coef[neg] * (wzz @ W[:, neg]), coef[neg] * (wxx @ W[:, neg])

    rates, amp_zz, amp_xx, decaying = [], [], [], n
    for kv in ks:
        r, az, ax = decaying_modes(kv)
        decaying = min(decaying, r.size)
        rates.append(r)
        amp_zz.append(az)
        amp_xx.append(ax)
    # the k = 0 deficit against the slowest excited mode's own ratio: sigma_zz's fast part is
    # nil there (the force flux is conserved), so the deficit is the fast modes' sigma_xx
    r, az, ax = decaying_modes(0.0)
    order_ = np.argsort(np.abs(r))
    r, az, ax = r[order_], az[order_], ax[order_]
    slow = int(np.argmax(np.abs(az[:2])))
    ratio = float((ax[slow] / az[slow]).real)
    fast = np.ones(r.size, dtype=bool)
    fast[:2] = False
    deficit = ratio * az[fast] - ax[fast]
    i1 = float(np.sum(deficit / -r[fast]).real)          # int_0^oo exp(s z) dz = -1/s
    m1 = float(np.sum(deficit / r[fast] ** 2).real)      # int_0^oo z exp(s z) dz = 1/s^2
    return Overload(ks=ks, wk=wk, rates=rates, amp_zz=amp_zz, amp_xx=amp_xx, source=source, K=state.K,
                    downward=int((cz > 0).sum()), decaying=decaying, I1=i1, M1=m1, ratio=ratio,
                    seconds=time.perf_counter() - t0)
