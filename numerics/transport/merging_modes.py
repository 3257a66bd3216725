"""The hydrodynamic modes of the mean-field equation with merging, measured on its kinetic
operator linearized about the bounded uniform state (docs/physics.md §9, "The large-scale
limit").

``theory.merging_hydro`` derives that at leading order in the gradients the uniform state's
disturbances travel along ``dx/dz = +-sqrt(K)`` (K its sigma_xx / sigma_zz) and that the
next order broadens them diffusively.  This module measures both on the same equation that
``merging`` (the slab) and ``merging_box`` solve, on the same grid of force vectors:

* **the uniform state** of an infinite medium, where arrivals and births balance in every
  bin of direction and force: the fixed point ``A = b(A)`` of a cell's births
  (``merging._births``, splits and merges) from its arrivals A per unit area, iterated
  from vertical chains and held at the requested vertical force flux: the cutoff and the
  grid's sharing between bins lose a little force every generation, restored by moving a
  share of every force bin up one bin (forces raised, the number of chains unchanged); the
  fraction kept per generation is reported.  It is the slab's deep plateau without the slab: no
  depth march, no top or bottom;
* **the linearized operator**: the Jacobian ``J = db/dA`` there, by central differences;
  a disturbance ``v exp(i k x + s z)`` of the chain length per unit area obeys
  ``(s cos(theta) + i k sin(theta)) v = (J - 1) v / lam`` (free flights of mean lam ending
  at defects, births where they end), an eigenproblem for s at each k, solved in real
  arithmetic through the state's mirror symmetry (:class:`MirrorForm`);
* **the modes**: at k = 0 two eigenvalues are zero but for the grid's conservation error
  and the cutoff's leak (the two components of the force flux; the uniform states turned
  and scaled), the rest are the fast relaxations of the chain number and of the
  distribution's shape.  For small k the pair goes as ``s = s0 +- i c k - D_h k^2``; ``c``
  and ``D_h`` are fitted on k = ``KS`` (units of 1/lam) and set the crossover depth
  ``z* = 2 D_h / c^2`` derived in ``theory.merging_hydro``.

Everything is in units of lam (s and k in 1/lam, D_h and z* in lam).  Cost: the Jacobian is
``2 n`` evaluations of a cell's births for ``n`` = angles x force bins unknowns (620 on the
31 x 4 grid: about a minute), the eigenproblems ``O(n^3)`` each.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from ...theory import merging_hydro
from .merging import MergeGrid, _births, _pair_table, _split_kernel, force_bins

__all__ = ["KS", "UniformState", "Modes", "MirrorForm", "uniform_state", "uniform_state_scene", "jacobian",
           "mirror_form", "spectrum", "hydrodynamic_pair", "modes", "stress_weights"]

#: the wavenumbers (1/lam) on which c and D_h are fitted: small against the slowest
#: non-hydrodynamic rate (about 0.12/lam at theta_M = 30 deg) divided by c, large against
#: the grid's conservation error (a few 1e-3/lam on 31 angles)
KS = (0.02, 0.04, 0.06, 0.08, 0.1)


@dataclass
class UniformState:
    """The bounded uniform state on a grid: ``theta`` (angle bins, from the vertical, down
    positive), ``f`` (force bins), ``A`` arrivals per unit area over the defect density
    (angles x force bins; its sum is mu), ``mu``, ``K`` = sigma_xx / sigma_zz, ``kept`` the
    fraction of the vertical flux kept per generation of births (1 - the cutoff's leak),
    ``free``/``split``/``merge`` fractions of the defects, ``iterations``, ``change`` (the
    last relative L1 change), ``seconds``; ``births`` the births function it balances;
    ``load_bin`` the force bin whose centre is the load's chain force."""

    theta: np.ndarray
    f: np.ndarray
    A: np.ndarray
    mu: float
    K: float
    kept: float
    split: float
    merge: float
    iterations: int
    change: float
    seconds: float
    births: object = field(repr=False, default=None)
    load_bin: int = -1

    @property
    def free(self) -> float:
        return 1.0 - self.split - self.merge


def stress_weights(state: UniformState) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(cos theta, sin theta, f cos^2 theta, f sin^2 theta)`` per flattened bin (angle-major):
    the stress sigma_zz and sigma_xx of a disturbance ``v`` are its dot products with the last two."""
    nf = state.f.size
    cz = np.repeat(np.cos(state.theta), nf)
    sx = np.repeat(np.sin(state.theta), nf)
    fw = np.tile(state.f, state.theta.size)
    return cz, sx, fw * cz ** 2, fw * sx ** 2


@dataclass
class MirrorForm:
    """The disturbances' operator ``M(k) = C^-1 (J - 1 - i k S)`` in real arithmetic.

    The uniform state is symmetric about the vertical, so ``J`` commutes with the mirror
    ``theta -> -theta``, as ``C`` does, while ``S`` changes sign under it.  A disturbance
    ``v = u_s + i u_a`` with ``u_s`` real and mirror-symmetric and ``u_a`` real and
    antisymmetric is mapped by ``M(k)`` to another such vector, by the real matrix
    ``[[A_ss, k L_sa], [-k L_as, A_aa]]`` on its coordinates in ``Q``, an orthonormal basis of
    the symmetric bins (its first ``ns`` columns) and of the antisymmetric ones.  Those vectors
    span every complex disturbance, so ``M(k)`` has that matrix's eigenvalues, and its
    eigenvectors are ``T w`` with ``T a = Q_s a_s + i Q_a a_a``.  A real eigenproblem costs a
    third to a quarter of a complex one of the same size (n = 2500: 5.8 s against 20.4 s).

    ``base`` is ``Q^T C^-1 (J - 1) Q`` (its two diagonal blocks), ``lateral`` ``Q^T C^-1 S Q``
    (its two off-diagonal blocks).
    """

    Q: np.ndarray
    ns: int
    base: np.ndarray
    lateral: np.ndarray

    def matrix(self, k: float) -> np.ndarray:
        """The real matrix of ``M(k)`` (k in 1/lam)."""
        m, ns = self.base.copy(), self.ns
        m[:ns, ns:] += k * self.lateral[:ns, ns:]
        m[ns:, :ns] -= k * self.lateral[ns:, :ns]
        return m

    def coords(self, v: np.ndarray) -> np.ndarray:
        """The coordinates ``a`` of a disturbance ``v`` (``T a = v``)."""
        return np.concatenate([self.Q[:, :self.ns].T @ v, -1j * (self.Q[:, self.ns:].T @ v)])

    def weights(self, g: np.ndarray) -> np.ndarray:
        """The row ``g_r`` with ``g_r . a = g . (T a)`` for a row ``g`` on the bins (a stress weight)."""
        return np.concatenate([self.Q[:, :self.ns].T @ g, 1j * (self.Q[:, self.ns:].T @ g)])


def mirror_form(state: UniformState, J: np.ndarray) -> MirrorForm:
    """:class:`MirrorForm` of the state's operator with the Jacobian ``J`` (n x n)."""
    nth, nf = state.A.shape
    n = nth * nf
    if J.shape != (n, n):
        raise ValueError(f"J has shape {J.shape}: the state has {n} bins, so ({n}, {n}) is needed")
    mirror = np.arange(n).reshape(nth, nf)[::-1].ravel()
    # J commutes with the mirror but for its finite differences' rounding (1e-9 of its largest
    # entry on 31 x 4), which would leave the real form: held to it
    sym = 0.5 * (J + J[np.ix_(mirror, mirror)])
    idx = np.arange(n)
    fixed, lo = idx[idx == mirror], idx[idx < mirror]
    ns = fixed.size + lo.size
    Q = np.zeros((n, n))
    Q[fixed, np.arange(fixed.size)] = 1.0
    r = math.sqrt(0.5)
    cols_s, cols_a = fixed.size + np.arange(lo.size), ns + np.arange(lo.size)
    Q[lo, cols_s] = Q[mirror[lo], cols_s] = r
    Q[lo, cols_a], Q[mirror[lo], cols_a] = r, -r
    cz, sx, _, _ = stress_weights(state)
    base = Q.T @ ((sym - np.eye(n)) / cz[:, None]) @ Q
    lateral = Q.T @ ((sx / cz)[:, None] * Q)
    # the blocks that the symmetry makes zero are zero but for rounding
    base[:ns, ns:] = base[ns:, :ns] = 0.0
    lateral[:ns, :ns] = lateral[ns:, ns:] = 0.0
    return MirrorForm(Q=Q, ns=ns, base=base, lateral=lateral)


def _flux(A: np.ndarray, theta: np.ndarray, f: np.ndarray, comp: str = "zz") -> float:
    w = np.cos(theta) ** 2 if comp == "zz" else np.sin(theta) ** 2
    return float(np.sum(A * w[:, None] * f[None, :]))


def uniform_state(law, theta_max: float, cutoff: float, chain_force: float, flux: float,
                  grid: MergeGrid = MergeGrid(), restore: str = "number", tol: float = 1e-12,
                  max_iter: int = 20000) -> UniformState:
    """The fixed point ``A = b(A)`` of a cell's births, its vertical force flux held at ``flux``.

    Parameters
    ----------
    law : SplitLaw;  theta_max : radians in (0, pi/2]
    cutoff : f_c in (0, chain_force): forces below it are dropped, as in the slab
    chain_force : > 0, the force of the load's chains: it places the force grid (a bin centre,
        as in ``merging.solve_merging_slab``), below ``grid.f_max``
    flux : > 0, sigma_zz / (lam rho): the layer's load per unit width over the mean free
        path lam and the defect density rho (the slab's plateau has the load's flux, less
        what the cutoff has dropped above it)
    grid : MergeGrid (its rows' height is not used);  tol : relative L1 change at which
        the iteration ends, in (0, 1e-3];  max_iter : int >= 1

    Raises
    ------
    ValueError
        For inputs out of range, before any work; RuntimeError if the iteration has not
        reached ``tol`` within ``max_iter``.
    """
    for name, v in {"cutoff": cutoff, "chain_force": chain_force, "flux": flux, "theta_max": theta_max}.items():
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} = {v!r} is not allowed: a finite number > 0")
    if not cutoff < chain_force < grid.f_max:
        raise ValueError(f"cutoff = {cutoff!r}, chain_force = {chain_force!r} are not allowed: "
                         f"0 < cutoff < chain_force < grid.f_max = {grid.f_max}")
    if restore not in ("number", "force"):
        raise ValueError(f"restore = {restore!r} is not allowed: 'number' or 'force'")
    if not 0 < tol <= 1e-3:
        raise ValueError(f"tol = {tol!r} is not allowed: in (0, 1e-3]")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise ValueError(f"max_iter = {max_iter!r} is not allowed: an integer >= 1")
    t0 = time.perf_counter()
    nth, pd = grid.n_theta, grid.per_decade
    dth = 2 * math.pi / nth
    theta = -math.pi + (np.arange(nth) + 0.5) * dth
    j0, lf0, f = force_bins(grid, chain_force, cutoff)
    kth, kf, kw = _split_kernel(law, theta_max, grid, dth, symmetric=True)
    tab = _pair_table(nth, f, lf0, pd)

    def births(A):
        # per unit defect density: mu is the arrivals' sum, and the split and merge
        # defects births returns are fractions of the defects
        return _births(A, A.sum(), kth, kf, kw, f, tab, pd)

    A = np.zeros((nth, f.size))
    A[nth // 2, j0] = flux / f[j0]
    step = 10 ** (1 / pd) - 1     # a chain moved up one force bin gains this fraction of its force
    change, kept, sp_, mg = math.inf, 1.0, 0.0, 0.0
    for it in range(1, max_iter + 1):
        B, sp_, mg, _ = births(A)
        B = 0.5 * (B + B[::-1])    # the state is symmetric about the vertical: hold it so
        kept = _flux(B, theta, f) / _flux(A, theta, f)
        if restore == "number":
            B *= flux / _flux(B, theta, f)
        else:
            # raise the forces, not the number of chains: the share q of every bin below the
            # top moves up one bin
            q = (flux - _flux(B, theta, f)) / (step * _flux(B[:, :-1], theta, f[:-1]))
            if not 0 <= q < 1:
                raise RuntimeError(f"the uniform state's flux cannot be restored (share {q:.3g}): "
                                   "the grid gains force")
            up = q * B[:, :-1]
            B[:, :-1] -= up
            B[:, 1:] += up
        change = float(np.abs(B - A).sum() / A.sum())
        A = B
        if change < tol:
            break
    else:
        raise RuntimeError(f"the uniform state did not converge: change {change:.3g} after {max_iter} iterations")
    return UniformState(theta=theta, f=f, A=A, mu=float(A.sum()), K=_flux(A, theta, f, "xx") / _flux(A, theta, f),
                        kept=kept, split=sp_, merge=mg, iterations=it, change=change,
                        seconds=time.perf_counter() - t0, births=births, load_bin=int(j0))


def uniform_state_scene(scene, grid: MergeGrid = MergeGrid(), **kw) -> UniformState:
    """:func:`uniform_state` of a 2-D mean-field scene with a uniform load: its law, cutoff,
    chain force and flux (load per width over lam rho)."""
    g, src = scene.geometry, scene.source
    if scene.medium.kind != "mean-field" or g.dim != 2 or src.kind != "uniform":
        raise ValueError("uniform_state_scene takes a 2-D mean-field scene under a uniform load "
                         f"(got medium.kind = {scene.medium.kind!r}, geometry.dim = {g.dim}, "
                         f"source.kind = {src.kind!r})")
    chain_force = src.force * src.spacing / g.width
    flux = src.force / g.width / (scene.mean_free_path * scene.medium.defect_density)
    return uniform_state(scene.law, scene.theta_max, scene.effects.cutoff, chain_force, flux, grid, **kw)


def jacobian(state: UniformState, rel: float = 1e-6) -> np.ndarray:
    """``J = db/dA`` at the uniform state (n x n, n = angles x force bins, flattened angle-major),
    by central differences of step ``rel`` times the largest bin (one-sided for bins smaller
    than the step)."""
    a0 = state.A.ravel()
    n = a0.size
    eps = rel * a0.max()
    base = state.births(state.A)[0].ravel()
    J = np.empty((n, n))
    for i in range(n):
        up = a0.copy()
        up[i] += eps
        bp = state.births(up.reshape(state.A.shape))[0].ravel()
        if a0[i] >= eps:
            dn = a0.copy()
            dn[i] -= eps
            J[:, i] = (bp - state.births(dn.reshape(state.A.shape))[0].ravel()) / (2 * eps)
        else:
            J[:, i] = (bp - base) / eps
    return J


def spectrum(state: UniformState, J: np.ndarray, k: float) -> np.ndarray:
    """The growth rates s (1/lam) with depth of the disturbances ``exp(i k x + s z)`` at lateral
    wavenumber ``k`` (1/lam, >= 0), sorted by magnitude."""
    if not (math.isfinite(k) and k >= 0):
        raise ValueError(f"k = {k!r} is not allowed: a finite number >= 0 (units of 1/lam)")
    return _rates(mirror_form(state, J), k)


def _rates(form: MirrorForm, k: float) -> np.ndarray:
    ev = np.linalg.eigvals(form.matrix(k))
    return ev[np.argsort(np.abs(ev))]


def hydrodynamic_pair(state: UniformState, J: np.ndarray, k: float) -> tuple[complex, complex]:
    """The two eigenvalues of :func:`spectrum` nearest zero (the force flux's modes), the one
    with Im s >= 0 first.  They are the pair only while it is slower than every other mode: up
    to k of about 0.1/lam at theta_M = 30 deg (on 11 x 2 a real mode is slower from 0.2/lam)."""
    return _pair(spectrum(state, J, k))


def _pair(rates: np.ndarray) -> tuple[complex, complex]:
    a, b = rates[:2]
    return (a, b) if a.imag >= b.imag else (b, a)


@dataclass
class Modes:
    """The measured hydrodynamic modes: at k = 0 the pair's rates ``s0`` and the slowest other
    rate's magnitude ``relax`` (1/lam); on ``ks`` the pair ``pairs``; ``c`` and ``D_h`` (lam)
    fitted on the pair's product ``P0 + c^2 k^2 + O(k^4)`` and sum ``S0 - 2 D_h k^2 + O(k^4)``;
    ``sqrt_K`` the leading order's slope from the state's stress; ``z_star`` = 2 D_h / c^2
    (lam); ``seconds`` for the Jacobian and the eigenproblems."""

    K: float
    sqrt_K: float
    s0: tuple
    relax: float
    ks: tuple
    pairs: list
    c: float
    D_h: float
    z_star: float
    seconds: float

    def summary(self) -> dict:
        return {"K": self.K, "sqrt_K": self.sqrt_K, "c": self.c, "c_over_sqrt_K": self.c / self.sqrt_K,
                "D_h_lambda": self.D_h, "z_star_lambda": self.z_star, "s0": [float(v.real) for v in self.s0],
                "slowest_other_rate": self.relax, "ks": list(self.ks),
                "pairs": [[float(p[0].real), float(p[0].imag)] for p in self.pairs],
                "seconds": round(self.seconds, 3)}


def modes(state: UniformState, J: np.ndarray | None = None, ks=KS) -> Modes:
    """The pair's ``c`` and ``D_h`` fitted on ``ks`` (1/lam, at least three, > 0: each fit has
    three terms), and z*."""
    ks = tuple(float(v) for v in ks)
    if len(ks) < 3 or any(not (math.isfinite(v) and v > 0) for v in ks):
        raise ValueError(f"ks = {ks!r} is not allowed: at least three finite wavenumbers > 0 (units of 1/lam)")
    t0 = time.perf_counter()
    if J is None:
        J = jacobian(state)
    form = mirror_form(state, J)
    at0 = _rates(form, 0.0)
    s0 = tuple(at0[:2])
    pairs = [_pair(_rates(form, k)) for k in ks]
    kk = np.array(ks)
    # the pair's sum and product are those of a 2 x 2 problem: s^2 - (S0 - 2 D_h k^2) s
    # + (P0 + c^2 k^2 + ...) = 0; S0 and P0 (the k = 0 rates, the grid's conservation error
    # and the cutoff's leak) are fitted, not imposed, so that they do not leak into c
    tot = np.array([(p[0] + p[1]).real for p in pairs])
    prod = np.array([(p[0] * p[1]).real for p in pairs])
    _, d2, _ = np.linalg.lstsq(np.c_[np.ones_like(kk), -2 * kk ** 2, kk ** 4], tot, rcond=None)[0]
    _, c2, _ = np.linalg.lstsq(np.c_[np.ones_like(kk), kk ** 2, kk ** 4], prod, rcond=None)[0]
    c, d = math.sqrt(c2) if c2 > 0 else math.nan, float(d2)
    zs = sp.lambdify((merging_hydro.Dh, merging_hydro.c), merging_hydro.crossover_depth())
    return Modes(K=state.K, sqrt_K=math.sqrt(state.K), s0=s0, relax=float(abs(at0[2].real)), ks=ks, pairs=pairs,
                 c=float(c), D_h=float(d), z_star=float(zs(d, c)), seconds=time.perf_counter() - t0)
