"""The linear transport equation in a laterally uniform slab, solved deterministically.

    lambda mu dpsi/dz = -psi + int K(n.n') psi(n') dn',   0 <= z <= H,

with nothing entering through either face (vacuum) except the load: a uniform vertical
force F per unit width (2-D) or area (3-D) at the top.  The load's uncollided part
F delta(n - e_z) e^(-z/lambda) is handled exactly; its first collisions are the source
of the discrete problem.  Angles: ``angular.py`` (discrete ordinates with the kernel's
exact angular moments).  Depth: linear discontinuous finite elements (two moments per
cell and direction; third-order accurate, exact cell balance, so the force ledger closes
to the solver's tolerance).  The fixed-source problem is solved by BiCGSTAB on the
scattering source, each application one compiled transport sweep; the multiplication
eigenvalue k (the generation eigenvalue: the source of the next generation of collisions
is k times this one's) by Arnoldi iteration on the same sweep; the critical thickness by
a secant search on k(H) = 1.

Units: depths in units of lambda unless ``mean_free_path`` is given.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq
from scipy.sparse.linalg import LinearOperator, bicgstab, eigs, gmres

from ..jit import kernel
from ..threads import serial_blas
from .angular import AngularGrid

__all__ = ["SlabSolution", "SupercriticalError", "critical_thickness", "extrapolation_length", "multiplication",
           "relaxation_length", "solve_slab"]


class SupercriticalError(ValueError):
    """A fixed-source problem in a multiplying geometry with k >= 1 has no steady state."""


@kernel
def _sweep(mu, sig, h, qa, qx, top_in, bottom_in, pa, px, out_top, out_bottom):  # pragma: no cover
    """Linear discontinuous sweep of every direction through the cells of widths ``h``.

    qa, qx: source moments per cell and direction (mean and (3/2) int xi q over the cell,
    xi in [-1, 1] from top to bottom); pa, px: the flux's moments (written); out_top,
    out_bottom: the outgoing face fluxes (directions going up, going down)."""
    nz, n = qa.shape
    for i in range(n):
        m = mu[i]
        am = abs(m)
        if m > 0:
            psi = top_in[i]
            for c in range(nz):
                t = sig * h[c] / am
                a = h[c] / am * qa[c, i]
                b = h[c] / am * qx[c, i]
                det = t * t + 4 * t + 6
                A = ((a + psi) * (3 + t) - (b - 3 * psi)) / det
                X = ((1 + t) * (b - 3 * psi) + 3 * (a + psi)) / det
                pa[c, i], px[c, i] = A, X
                psi = A + X
            out_bottom[i] = psi
        else:
            psi = bottom_in[i]
            for c in range(nz - 1, -1, -1):
                # the mirror image: xi runs from bottom to top, so the slope changes sign
                t = sig * h[c] / am
                a = h[c] / am * qa[c, i]
                b = -h[c] / am * qx[c, i]
                det = t * t + 4 * t + 6
                A = ((a + psi) * (3 + t) - (b - 3 * psi)) / det
                X = ((1 + t) * (b - 3 * psi) + 3 * (a + psi)) / det
                pa[c, i], px[c, i] = A, -X
                psi = A + X
            out_top[i] = psi


@dataclass
class SlabSolution:
    """A solved slab: fields against depth (per unit width in 2-D, area in 3-D).

    Attributes
    ----------
    z : array (nz,)
        Cell centres.
    sigma_zz, sigma_xx : arrays (nz,)
        Cell-averaged stresses, uncollided load included.
    p, J_z : arrays (nz,)
        The paper's p = int psi / D and J_z = int psi n_z / D, uncollided load included.
    walls : dict
        Force vector (x, z) absorbed at the top and at the bottom.
    applied : float
        The load F.
    ledger_residual : float
        ``|applied - sum over walls|`` / F (z components; x vanishes by symmetry).
    k : float
        Multiplication eigenvalue of the slab.
    iterations : int
    wall_seconds : float
    """

    z: np.ndarray
    sigma_zz: np.ndarray
    sigma_xx: np.ndarray
    walls: dict
    applied: float
    ledger_residual: float
    k: float
    iterations: int
    wall_seconds: float
    psi: np.ndarray = field(repr=False, default=None)
    p: np.ndarray = field(repr=False, default=None)
    J_z: np.ndarray = field(repr=False, default=None)


class _Slab:
    """The discretized operator of one slab: sweeps, scattering, sources."""

    def __init__(self, ang: AngularGrid, height: float, cells: int, lam: float):
        self.ang, self.H, self.lam = ang, float(height), float(lam)
        self.sig = 1.0 / self.lam
        self.edges = np.linspace(0.0, self.H, cells + 1)
        self.h = np.diff(self.edges)
        self.n, self.nz = ang.mu.size, cells
        self.ST = np.ascontiguousarray((ang.scatter * ang.weight[None, :]).T)   # (j, i): psi @ ST
        self.applications = 0

    def sweep(self, qa, qx, top_in=None, bottom_in=None):
        n, nz = self.n, self.nz
        pa, px = np.empty((nz, n)), np.empty((nz, n))
        ot, ob = np.zeros(n), np.zeros(n)
        zero = np.zeros(n)
        _sweep(self.ang.mu, self.sig, self.h, np.ascontiguousarray(qa), np.ascontiguousarray(qx),
               zero if top_in is None else top_in, zero if bottom_in is None else bottom_in, pa, px, ot, ob)
        self.applications += 1
        return pa, px, ot, ob

    def scatter(self, pa, px):
        """sigma * (S psi), moment by moment (scattering is local in depth)."""
        return self.sig * (pa @ self.ST), self.sig * (px @ self.ST)

    def split(self, x):
        half = self.nz * self.n
        return x[:half].reshape(self.nz, self.n), x[half:].reshape(self.nz, self.n)

    def attenuation(self):
        """The mean of e^(-sigma z) over each cell and its slope moment (3/2) int xi
        e^(-sigma z), exactly (series where the cell is optically thin)."""
        u = self.sig * self.h / 2
        e = np.exp(-self.sig * (self.edges[1:] + self.edges[:-1]) / 2)
        small = u < 1e-3
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(small, 1 + u * u / 6, np.sinh(u) / u)
            slope = np.where(small, -u / 3 - u ** 3 / 30, (np.sinh(u) - u * np.cosh(u)) / u ** 2)
        return e * mean, 3 * e * slope

    def first_collision(self, F: float):
        """Source moments of the first collisions of a vertical load F: sigma F
        e^(-sigma z) S(n, e_z), its mean and slope moment over each cell exactly."""
        mean, slope = self.attenuation()
        return ((self.sig * F * mean)[:, None] * self.ang.first[None, :],
                (self.sig * F * slope)[:, None] * self.ang.first[None, :])

    def operator(self):
        """x -> x - T sigma S x (x: the flux moments stacked), T the sweep."""
        size = 2 * self.nz * self.n

        def apply(x):
            pa, px = self.split(np.asarray(x).ravel())
            qa, qx = self.scatter(pa, px)
            ta, tx, _, _ = self.sweep(qa, qx)
            return np.concatenate([(pa - ta).ravel(), (px - tx).ravel()])
        return LinearOperator((size, size), matvec=apply, dtype=float)

    def generation(self):
        """x -> T sigma S x: one generation of collisions."""
        size = 2 * self.nz * self.n

        def apply(x):
            pa, px = self.split(np.asarray(x).ravel())
            ta, tx, _, _ = self.sweep(*self.scatter(pa, px))
            return np.concatenate([ta.ravel(), tx.ravel()])
        return LinearOperator((size, size), matvec=apply, dtype=float)


@serial_blas
def multiplication(ang: AngularGrid, height: float, cells: int = 200, lam: float = 1.0,
                   tol: float = 1e-10, start: np.ndarray | None = None, vector: bool = False):
    """The multiplication eigenvalue k of a slab of thickness ``height``.

    ``start``: a guess of the eigenvector, the flux moments (2, nz', n) on any number of
    cells nz' (interpolated in depth to this grid); Arnoldi starts from it instead of a
    flat vector, which changes how fast it converges, not what it converges to.  With
    ``vector`` the result is (k, the eigenvector as (2, nz, n)) for the next guess.
    """
    sl = _Slab(ang, height, cells, lam)
    v0 = np.ones(2 * sl.nz * sl.n) if start is None else _regrid(start, sl.nz).ravel()
    if not vector:
        val = eigs(sl.generation(), k=1, which="LM", tol=tol, maxiter=2000, v0=v0, return_eigenvectors=False)
        return float(val[0].real)
    val, vec = eigs(sl.generation(), k=1, which="LM", tol=tol, maxiter=2000, v0=v0)
    v = vec[:, 0].real
    v = v if v.sum() >= 0 else -v   # the dominant mode is positive: fix its sign
    return float(val[0].real), v.reshape(2, sl.nz, sl.n)


def _regrid(moments: np.ndarray, nz: int) -> np.ndarray:
    """Flux moments (2, nz', n) on nz' equal cells, interpolated to nz equal cells of the
    same depth (cell centres; a guess, so accuracy does not matter)."""
    old = moments.shape[1]
    if old == nz:
        return moments
    zo, zn = (np.arange(old) + 0.5) / old, (np.arange(nz) + 0.5) / nz
    out = np.empty((2, nz, moments.shape[2]))
    for a in range(2):
        for j in range(moments.shape[2]):
            out[a, :, j] = np.interp(zn, zo, moments[a, :, j])
    out[1] *= old / nz   # the slope moment scales with the cell width
    return out


@serial_blas
def solve_slab(ang: AngularGrid, height: float, cells: int = 200, lam: float = 1.0, force: float = 1.0,
               tol: float = 1e-12) -> SlabSolution:
    """The fixed-source problem of a vertical load ``force`` on a slab (see the module
    docstring); refused with a SupercriticalError when the slab's k >= 1."""
    t0 = time.perf_counter()
    # k to 1e-8 decides the refusal and is reported; 1e-10 costs half as much again (the
    # frozen_confined layer: 4.0 s against 2.75 s, the two k the same to 2e-10)
    k = multiplication(ang, height, cells, lam, tol=1e-8)
    if k >= 1:
        raise SupercriticalError(f"the slab (H = {height:g}, lambda = {lam:g}) multiplies: k = {k:.6f} >= 1, "
                                 "so a fixed source has no steady solution (make it thinner)")
    sl = _Slab(ang, height, cells, lam)
    qa, qx = sl.first_collision(force)
    ba, bx, _, _ = sl.sweep(qa, qx)
    b = np.concatenate([ba.ravel(), bx.ravel()])
    its = [0]
    # BiCGSTAB, not GMRES, as in the box solver: scipy runs GMRES's Gram-Schmidt in Python over
    # vectors of 2 nz n entries (frozen_confined's layer, 896 cells x 264 angles near k = 0.989:
    # 7.13 s against 2.13 s, 114 and 113 sweeps, the two solutions the same to 5e-13)
    x, info = bicgstab(sl.operator(), b, x0=b, rtol=tol, atol=0.0, maxiter=3000,
                       callback=lambda xk: its.__setitem__(0, its[0] + 1))
    if info:
        raise ArithmeticError(f"BiCGSTAB did not converge to {tol} (info {info})")
    pa, px = sl.split(x)
    # the outgoing fluxes from one more sweep with the converged source
    sa, sx = sl.scatter(pa, px)
    pa, px, ot, ob = sl.sweep(sa + qa, sx + qx)
    a = ang
    unc = force * np.exp(-sl.sig * sl.edges)
    unc_mean = force * sl.attenuation()[0]   # the uncollided load's stress, cell by cell
    szz = pa @ (a.weight * a.mu ** 2) + unc_mean
    sxx = pa @ (a.weight * a.nx2)
    up, down = a.mu < 0, a.mu > 0
    top = np.array([np.sum((a.weight * np.abs(a.mu) * ot * a.nx)[up]), np.sum((a.weight * np.abs(a.mu) * ot * a.mu)[up])])
    bottom = np.array([np.sum((a.weight * a.mu * ob * a.nx)[down]),
                       np.sum((a.weight * a.mu * ob * a.mu)[down]) + unc[-1]])
    ledger = abs(force - top[1] - bottom[1]) / force
    z = (sl.edges[1:] + sl.edges[:-1]) / 2
    p = (pa @ a.weight + unc_mean) / a.dim
    jz = (pa @ (a.weight * a.mu) + unc_mean) / a.dim
    return SlabSolution(z, szz, sxx, {"top": top, "bottom": bottom}, force, float(ledger), k, its[0],
                        time.perf_counter() - t0, psi=pa, p=p, J_z=jz)


#: the secant steps :func:`critical_thickness` takes before it falls back to bracketing
SECANT_STEPS = 40


def critical_thickness(ang: AngularGrid, lam: float = 1.0, cells_per_lambda: int = 50, rtol: float = 1e-7,
                       bracket: tuple[float, float] | None = None) -> tuple[float, float]:
    """The thickness H_c with k(H_c) = 1 (units of ``lam``), and the k tolerance reached.

    Each k is an Arnoldi solve on a grid of ``cells_per_lambda`` cells per mean free path
    (at least 40 cells), started from the last eigenvector.  The root is found by the secant
    method on u(H) = (1/k - 1/c_0)^(-1/2), which diffusion theory makes linear in H
    (1/k = (1 + (pi L / (H + 2 z_0))^2) / c_0, L the diffusion length, z_0 the extrapolation
    length), from H = lam and 2 lam (or the two ends of ``bracket``), until a step is below
    ``rtol`` H: measured on the independent-angles law, 8 solves at 30 deg where bracketing
    by doubling and Brent's method took 14 (the same H_c to 1e-8).  Should the secant not
    converge in :data:`SECANT_STEPS` steps, the root is bracketed by doubling from one mean
    free path (or within ``bracket``) and found by Brent's method."""
    guess, seen = [None], {}   # the last eigenvector (same answer, fewer steps); k by H

    def k_of(H):
        if H not in seen:
            seen[H], guess[0] = multiplication(ang, H, max(40, int(math.ceil(cells_per_lambda * H / lam))), lam,
                                               start=guess[0], vector=True)
        return seen[H]

    H0, H1 = bracket or (lam, 2 * lam)
    return critical_size(k_of, float(ang.moments[0]), H0, H1, rtol, bracket=bracket, unit=lam)


def critical_size(k_of, c0: float, x0: float, x1: float, rtol: float,
                  bracket: tuple[float, float] | None = None, unit: float = 1.0) -> tuple[float, float]:
    """The size x > 0 with k(x) = 1, and the k tolerance reached, for a geometry whose k
    grows with its size x (a slab's thickness, a box's scale).

    Secant steps from ``x0`` and ``x1`` on u(x) = (1/k - 1/c_0)^(-1/2), which diffusion
    theory makes linear in x (1/k = (1 + (L B)^2) / c_0 with the buckling B proportional to
    1/(x + 2 z_0): L the diffusion length, z_0 the extrapolation length), until a step is
    below ``rtol`` x; should they not converge in :data:`SECANT_STEPS` steps, the root is
    bracketed by doubling from ``unit`` (or taken within ``bracket``) and found by Brent's
    method.  ``k_of`` should cache its values: the last one is asked for again.  ``c0``: the
    kernel's a0 (a kernel with c0 <= 1 does not multiply: refused, before any solve)."""
    if c0 <= 1:
        raise ValueError(f"the kernel does not multiply (c_0 = {c0:.6g} <= 1): no critical size")

    def u(k):
        return (1 / k - 1 / c0) ** -0.5 if 0 < k < c0 else math.nan

    target = u(1.0)
    u0, u1 = u(k_of(x0)), u(k_of(x1))
    for _ in range(SECANT_STEPS):
        if not (math.isfinite(u0) and math.isfinite(u1)) or u1 == u0:
            break
        # at most a factor 4 a step: far from the root u is not yet linear
        x0, x1 = x1, min(max(x1 + (target - u1) * (x1 - x0) / (u1 - u0), x1 / 4), 4 * x1)
        u0, u1 = u1, u(k_of(x1))
        if abs(x1 - x0) <= rtol * x1 and math.isfinite(u1):
            return x1, abs(k_of(x1) - 1.0)

    def f(x):
        return k_of(x) - 1.0

    lo, hi = bracket or (0.0, unit)
    if bracket is None:
        while f(hi) < 0:
            lo, hi = hi, 2 * hi
            if hi > 1e6 * unit:
                raise ValueError("no critical size below 1e6 times the unit")
    xc = brentq(f, max(lo, 1e-6 * unit), hi, rtol=rtol, xtol=1e-14 * unit)
    return xc, abs(f(xc))


@serial_blas
def extrapolation_length(ang: AngularGrid, thickness: float = 40.0, cells: int = 4000) -> float:
    """Milne's extrapolation length of a non-multiplying kernel (c_0 = 1), in mean free paths.

    A slab of ``thickness`` lit isotropically from below: away from both faces the flux is
    exactly linear (for c_0 = 1 the only non-decaying modes are 1 and z), phi = A (z + z0),
    and z0 is read from a fit over the middle two fifths."""
    sl = _Slab(ang, thickness, cells, 1.0)
    qa = np.zeros((sl.nz, sl.n))
    ba, bx, _, _ = sl.sweep(qa, qa, bottom_in=np.where(ang.mu < 0, 1.0, 0.0))
    b = np.concatenate([ba.ravel(), bx.ravel()])
    x, info = gmres(sl.operator(), b, rtol=1e-13, atol=0.0, restart=80, maxiter=500)
    if info:
        raise ArithmeticError(f"GMRES did not converge (info {info})")
    phi = sl.split(x)[0] @ ang.weight
    z = (sl.edges[1:] + sl.edges[:-1]) / 2
    mid = np.abs(z - thickness / 2) <= thickness / 5
    A, B = np.polyfit(z[mid], phi[mid], 1)
    return float(B / A)


@serial_blas
def relaxation_length(ang: AngularGrid, lam: float = 1.0) -> tuple[float, int]:
    """The decay length of the slowest non-hydrodynamic mode of an infinite laterally uniform
    medium, and the number of hydrodynamic (zero) modes set aside.

    Modes psi = e^(-s z / lambda) chi(n) solve (I - S W) chi = s mu chi.  Force balance makes
    the force flux through a horizontal plane conserved, which gives the zero eigenvalues (in
    2-D, x and z: 4 with their Jordan partners, i.e. the constant and linear solutions; in a
    3-D slab, z only: 2); every other mode relaxes over lambda / ``|Re s|``.  The slowest of these
    sets the thickness beyond which a layer's middle is hydrodynamic."""
    A = (np.eye(ang.mu.size) - ang.scatter * ang.weight[None, :]) / ang.mu[:, None]
    ev = np.linalg.eigvals(A)
    scale = np.max(np.abs(ev))
    zero = np.abs(ev) < 1e-7 * scale
    rest = np.abs(ev[~zero].real)
    rest = rest[rest > 1e-7 * scale]
    return float(lam / rest.min()), int(zero.sum())
