"""Angular grids and scattering matrices for the deterministic transport solver.

The scattering kernel is rotation invariant, so it is represented by its angular moments:
in 2-D the Fourier coefficients ``c_m = int K(d) cos(m d) dd`` of the kernel per unit angle,
in 3-D the Legendre coefficients ``f_l = int K P_l(n.n') dn``; for a split law they come
from the polar density k(gamma) of the law's single-child kernel (``child_kernel.py``),
``f_l = int_0^theta_M k P_l(cos gamma) dgamma``, so f_0 = a0 and f_1 = a1, which force
balance makes exactly 1: it is set to 1, so the grid conserves the force exactly.  In 2-D a
split law's kernel jumps at ``|d|`` = theta_M, where a Fourier series converges slowly, so
``cell_grid`` integrates it over pairs of angular cells instead (second order), with the
same exact first moment.  The truncated expansions are integrated
exactly by the angular grids (uniform angles in 2-D, Gauss-Legendre on each half of
[-1, 1] in 3-D), which is what makes the discrete first moment exact.

A generic kernel ``isotropic`` (K = c / ``|S^(D-1)|``: c_0 = c, f_0 = c, all others 0) serves
the textbook transport benchmarks; it does not balance forces.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import eval_legendre

from ..gauss import leggauss

__all__ = ["AngularGrid", "beam", "cell_grid", "grid", "isotropic_moments", "law_moments"]


@dataclass(frozen=True)
class AngularGrid:
    """Directions of a laterally uniform problem and the scattering matrix on them.

    Attributes
    ----------
    dim : 2 or 3
    mu : array (n,)
        n_z of each direction (depth pointing down).
    nx2 : array (n,)
        <n_x^2> of each direction (sin^2 phi in 2-D; (1 - mu^2)/2, the azimuthal mean, in 3-D).
    nx : array (n,)
        n_x (2-D; zero in 3-D, where the flux is averaged over the azimuth).
    weight : array (n,)
        Quadrature weights (2 pi / n in 2-D, per unit angle; Gauss weights in mu in 3-D).
    scatter : array (n, n)
        S[i, j]: flux scattered into direction i per unit flux in j (per unit angle in 2-D,
        per unit mu, azimuthally integrated, in 3-D); sum_i weight_i S[i, j] = c_0.
    first : array (n,)
        The kernel seen from the vertical direction, S(n_i, e_z): the first-collision
        source of a vertical load, per unit incident force.
    moments : array
        The angular moments used (c_m or f_l).
    """

    dim: int
    mu: np.ndarray
    nx2: np.ndarray
    nx: np.ndarray
    weight: np.ndarray
    scatter: np.ndarray
    first: np.ndarray
    moments: np.ndarray


def grid(dim: int, n: int, moments: np.ndarray) -> AngularGrid:
    """The angular grid of ``n`` directions and the scattering matrix of the kernel with
    angular ``moments`` (truncated to what the grid integrates exactly)."""
    if dim == 2:
        if n < 8 or n % 4:
            raise ValueError(f"angles must be a multiple of 4, at least 8, in 2-D, got {n}")
        phi = -np.pi + (np.arange(n) + 0.5) * (2 * np.pi / n)  # no direction exactly horizontal
        w = np.full(n, 2 * np.pi / n)
        m = np.arange(min(len(moments), n // 2))
        c = np.asarray(moments, float)[:m.size]
        d = phi[:, None] - phi[None, :]
        S = (c[0] + 2 * np.sum(c[1:, None, None] * np.cos(m[1:, None, None] * d), axis=0)) / (2 * np.pi)
        first = (c[0] + 2 * np.sum(c[1:, None] * np.cos(m[1:, None] * phi), axis=0)) / (2 * np.pi)
        return AngularGrid(2, np.cos(phi), np.sin(phi) ** 2, np.sin(phi), w, S, first, c)
    if dim != 3:
        raise ValueError(f"dim must be 2 or 3, got {dim}")
    if n < 4 or n % 2:
        raise ValueError(f"angles must be even, at least 4, in 3-D, got {n}")
    x, wx = leggauss(n // 2)
    mu = np.concatenate([-(x + 1) / 2, (x + 1) / 2])   # double Gauss: each half on its own
    w = np.concatenate([wx / 2, wx / 2])
    order = np.argsort(mu)
    mu, w = mu[order], w[order]
    L = min(len(moments), n - 1)    # P_l mu is integrated exactly for l <= n - 2
    f = np.asarray(moments, float)[:L]
    P = np.array([eval_legendre(l, mu) for l in range(L)])   # (L, n)
    coef = (2 * np.arange(L) + 1) / 2 * f
    S = np.einsum("l,li,lj->ij", coef, P, P)
    first = coef @ P   # P_l(1) = 1
    return AngularGrid(3, mu, (1 - mu ** 2) / 2, np.zeros(n), w, S, first, f)


def cell_grid(law, theta_max, n: int, nodes: int = 64) -> AngularGrid:
    """The 2-D grid of ``n`` equal angular cells with the law's kernel integrated exactly
    over each pair of cells (the flux piecewise constant in angle), then corrected by a
    factor A + B cos(phi_i - phi_j) so that the grid's zeroth and first moments are a0
    (from the same integrals) and exactly 1."""
    kern = law.kernel(theta_max, 2)
    thm = float(kern.theta_max)
    d = 2 * np.pi / n
    x, w = leggauss(nodes)

    def G(r):   # int_0^r (r - u) K(u) du, K = k/2 per unit angle on [0, theta_M]
        top = min(r, thm)
        if top <= 0:
            return 0.0
        u = (x + 1) / 2 * top
        return float(np.sum((r - u) * kern.polar(u) / 2 * w) * top / 2)

    C = _cumulative(kern, nodes)
    half = n // 2
    Gm = np.array([G(abs(m) * d) for m in range(-half - 1, half + 2)])
    m = np.arange(-half, half + 1)
    Sm = (Gm[m + half + 2] - 2 * Gm[m + half + 1] + Gm[m + half]) / d / d   # per unit angle
    phi = -np.pi + (np.arange(n) + 0.5) * d
    idx = (np.arange(n)[:, None] - np.arange(n)[None, :] + half) % n - half   # offsets in [-half, half)
    S = Sm[idx + half]
    first = np.array([C(p + d / 2) - C(p - d / 2) for p in phi]) / d
    a0 = np.sum(S[:, 0]) * d
    S = _balance(S, np.cos(phi[:, None] - phi[None, :]), d, a0)
    first = _balance(first, np.cos(phi), d, a0)
    return AngularGrid(2, np.cos(phi), np.sin(phi) ** 2, np.sin(phi), np.full(n, d), S, first,
                       np.array([a0, 1.0]))


def _cumulative(kern, nodes: int = 64):
    """C(r) = int_0^r K(u) du of a 2-D kernel per unit angle (K = k/2), odd in r."""
    thm = float(kern.theta_max)
    x, w = leggauss(nodes)

    def C(r):
        top = min(abs(r), thm)
        if top <= 0:
            return 0.0
        u = (x + 1) / 2 * top
        return float(np.sign(r) * np.sum(kern.polar(u) / 2 * w) * top / 2)
    return C


def beam(law, theta_max, n: int, phi0: float, nodes: int = 64) -> np.ndarray:
    """The first-collision source, per unit angle on the 2-D grid of ``n`` cells, of a unit
    force along the direction at angle ``phi0`` from the vertical: the kernel integrated
    over each angular cell, corrected by A + B cos + C sin of the angle to phi0 so that its
    moments are exactly a0, 1 (along the beam) and 0 (across it)."""
    kern = law.kernel(theta_max, 2)
    C = _cumulative(kern, nodes)
    d = 2 * np.pi / n
    phi = -np.pi + (np.arange(n) + 0.5) * d
    rel = (phi - phi0 + np.pi) % (2 * np.pi) - np.pi
    q = np.array([C(r + d / 2) - C(r - d / 2) for r in rel]) / d
    a0 = 2 * C(np.pi)
    basis = np.array([np.ones(n), np.cos(rel), np.sin(rel)])
    M = (basis[:, None, :] * basis[None, :, :] * q * d).sum(axis=2)   # M[a, b] = sum q b_a b_b d
    coef = np.linalg.solve(M, np.array([a0, 1.0, 0.0]))
    return q * (coef @ basis)


def _balance(S, cos, d, a0):
    """S (A + B cos) with A, B chosen so that sum S d = a0 and sum S cos d = 1 (per column)."""
    s0, s1, s2 = (np.sum(S * cos ** p, axis=0) * d for p in range(3))
    det = s0 * s2 - s1 * s1
    A = (a0 * s2 - s1) / det
    B = (s0 - a0 * s1) / det
    return S * (A + B * cos)


def law_moments(law, theta_max, count: int, nodes: int = 2048) -> np.ndarray:
    """The first ``count`` Legendre moments f_l of ``law``'s single-child kernel at
    ``theta_max`` in 3-D, with f_1 set to its exact value 1 (force balance).  (In 2-D the
    solver integrates the kernel over angular cells instead: ``cell_grid``.)"""
    kern = law.kernel(theta_max, 3)
    thm = float(kern.theta_max)
    x, w = leggauss(nodes)
    g = (x + 1) / 2 * thm
    kw = kern.polar(g) * w * thm / 2
    basis = np.array([eval_legendre(l, np.cos(g)) for l in range(count)])
    out = basis @ kw
    if count > 1:
        out[1] = 1.0
    return out


def isotropic_moments(c: float, count: int) -> np.ndarray:
    """Moments of the isotropic kernel with multiplication ``c``."""
    out = np.zeros(count)
    out[0] = c
    return out
