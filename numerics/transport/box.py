"""The linear transport equation in a 2-D box, solved deterministically.

    lambda n.grad psi = -psi + int K(n.n') psi(n') dn'   on [-w, w] x [0, h],

nothing entering through absorbing walls, and the sides either absorbing or periodic.
The sources are beams from the top (the scene's chains: two at +-theta0, one vertical, or a
uniform load as a vertical beam through every column): their uncollided part is traced
exactly cell by cell (so no ray effects), and its collisions in each cell are the
first-collision source of the discrete problem (``angular.beam``).  Angles: the 2-D cell
grid of ``angular.cell_grid`` (a1 = 1 exact); space: diamond differences on a uniform
grid (second order, exact cell balance, so the force ledger closes to the solver's
tolerance); BiCGSTAB on the scattering source, each application one compiled sweep; the
multiplication eigenvalue by Arnoldi iteration on the same sweep.  Every load is symmetric
about x = 0, and so is the dominant mode of k: with absorbing sides both are solved on the
right half, whose face at x = 0 reflects each direction into its mirror image (half the
cells and half the Krylov vectors; the whole box's solution to the solver's tolerance).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse.linalg import LinearOperator, bicgstab, eigs

from ..jit import kernel
from ..mc.scene import from_dict
from ..threads import serial_blas
from .angular import AngularGrid, beam
from .slab import SupercriticalError, critical_size

__all__ = ["BoxSolution", "FIELDS", "box_k", "box_multiplication", "box_critical_scale", "coarse_mode", "solve_box"]

#: the fields of a box solution (the same names as the Monte Carlo's field tallies)
FIELDS = ("p", "J_x", "J_z", "sigma_xx", "sigma_xz", "sigma_zz")


@kernel
def _sweep_box(mx, mz, sig, dx, dz, q, periodic, mirror, psi, out_top, out_bottom, out_left,
               out_right):  # pragma: no cover
    """Diamond-difference sweep of every direction through the box.  q, psi: (nz, nx, n)
    cell averages; out_*: outgoing face fluxes (top/bottom (nx, n), left/right (nz, n)).
    ``mirror`` (the index of each direction's mirror image x -> -x, or empty): the left face
    reflects, a direction entering there carrying what its mirror image left by it; the
    directions going left are swept first, so that it is known."""
    nz, nx, n = q.shape
    zin = np.empty(nx)
    reflect = mirror.size > 0
    for ii in range(2 * n):
        # two passes over the directions: leftward (and vertical) ones, then rightward ones
        i = ii % n
        if (ii < n) == (mx[i] > 0):
            continue
        ax, az = 2 * abs(mx[i]) / dx, 2 * abs(mz[i]) / dz
        den = sig + ax + az
        down, right = mz[i] > 0, mx[i] > 0
        zin[:] = 0.0
        for r in range(nz):
            row = r if down else nz - 1 - r
            xin = 0.0
            if reflect and right:
                xin = out_left[row, mirror[i]]
            elif periodic:
                # the row's outgoing x-flux is affine in its incoming one: solve for the
                # incoming flux that comes back round
                alpha, beta = 1.0, 0.0
                for c in range(nx):
                    col = c if right else nx - 1 - c
                    pc = (q[row, col, i] + az * zin[col]) / den
                    beta = 2 * pc + (2 * ax / den - 1) * beta
                    alpha *= 2 * ax / den - 1
                xin = beta / (1 - alpha)
            for c in range(nx):
                col = c if right else nx - 1 - c
                pc = (q[row, col, i] + ax * xin + az * zin[col]) / den
                psi[row, col, i] = pc
                xin = 2 * pc - xin
                zin[col] = 2 * pc - zin[col]
            if right:
                out_right[row, i] = xin
            else:
                out_left[row, i] = xin
        for col in range(nx):
            if down:
                out_bottom[col, i] = zin[col]
            else:
                out_top[col, i] = zin[col]


@dataclass
class BoxSolution:
    """A solved box (forces per sample, fields per unit area).

    Attributes
    ----------
    x, z : arrays
        Cell centres across and down.
    fields : dict
        :data:`FIELDS` per cell (nz, nx), uncollided beams included.
    bottom : array (nx,)
        Vertical stress on the bottom per unit length (the profile G(x)), per column.
    hits : list of (x, force)
        Where the uncollided beams reach the bottom, and their vertical force (included in
        ``bottom`` in their column; kept apart so that other binnings place them exactly).
    walls : dict
        Force vector (x, z) absorbed at each wall ('top', 'bottom', 'left', 'right').
    ledger_residual, k, iterations (BiCGSTAB's, two sweeps each), wall_seconds, min_flux
    """

    x: np.ndarray
    z: np.ndarray
    fields: dict
    bottom: np.ndarray
    hits: list
    walls: dict
    ledger_residual: float
    k: float
    iterations: int
    wall_seconds: float
    min_flux: float


def _mirror(ang: AngularGrid) -> np.ndarray | None:
    """Each direction's mirror image x -> -x on the grid (index array), or None when the grid
    is not symmetric (to 1e-12)."""
    d = np.abs(ang.nx[:, None] + ang.nx[None, :]) + np.abs(ang.mu[:, None] - ang.mu[None, :])
    m = np.argmin(d, axis=1)
    ok = d[np.arange(m.size), m].max() < 1e-12 and np.allclose(ang.weight[m], ang.weight, rtol=1e-12)
    return m.astype(np.int64) if ok else None


class _Box:
    def __init__(self, ang: AngularGrid, half_width: float, height: float, nx: int, nz: int, lam: float,
                 periodic: bool, mirror: np.ndarray | None = None):
        self.ang, self.w, self.h, self.nx, self.nz = ang, half_width, height, nx, nz
        self.dx, self.dz = 2 * half_width / nx, height / nz
        self.sig, self.periodic = 1.0 / lam, periodic
        # a reflecting left face (the right half of a box symmetric about x = 0)
        self.mirror = mirror
        self._mirror_arg = np.empty(0, np.int64) if mirror is None else mirror
        self.mx, self.mz = ang.nx, ang.mu
        self.n = ang.mu.size
        # sigma S W, applied as psi @ ST direction by direction
        self.ST = np.ascontiguousarray(self.sig * (ang.scatter * ang.weight[None, :]).T)
        self.shape = (nz, nx, self.n)
        # work arrays of the Krylov applications (a box's flux is tens of MB: allocating
        # two per application cost as much as the sweep)
        self._q = np.empty(self.shape)
        self._psi = np.empty(self.shape)

    def sweep(self, q, out=None):
        psi = np.empty(self.shape) if out is None else out
        ot, ob = np.zeros((self.nx, self.n)), np.zeros((self.nx, self.n))
        ol, orr = np.zeros((self.nz, self.n)), np.zeros((self.nz, self.n))
        _sweep_box(self.mx, self.mz, self.sig, self.dx, self.dz, np.ascontiguousarray(q), self.periodic,
                   self._mirror_arg, psi, ot, ob, ol, orr)
        return psi, ot, ob, ol, orr

    def halved(self) -> "_Box | None":
        """The right half with a reflecting face at x = 0, which holds every solution that is
        symmetric about x = 0 on half the cells (the sources are, and so is the dominant mode
        of k, being positive); None for periodic sides or an asymmetric angular grid."""
        m = _mirror(self.ang)
        if self.periodic or m is None or self.mirror is not None:
            return None
        return _Box(self.ang, self.w / 2, self.h, self.nx // 2, self.nz, 1.0 / self.sig, False, m)

    def unfold(self, psi, ot, ob, orr):
        """A half box's flux and outgoing face fluxes on the whole box (the left half the
        mirror image of the right): (psi, top, bottom, left, right)."""
        m = self.mirror
        return (np.concatenate([psi[:, ::-1][:, :, m], psi], axis=1), np.concatenate([ot[::-1][:, m], ot]),
                np.concatenate([ob[::-1][:, m], ob]), orr[:, m], orr)

    def scatter(self, psi, out=None):
        res = np.matmul(psi.reshape(-1, self.n), self.ST, out=None if out is None else out.reshape(-1, self.n))
        return res.reshape(self.shape)

    def operator(self, generation=False):
        size = int(np.prod(self.shape))

        def apply(x):
            psi = np.asarray(x).reshape(self.shape)
            t = self.sweep(self.scatter(psi, self._q), self._psi)[0].ravel()
            return t.copy() if generation else psi.ravel() - t
        return LinearOperator((size, size), matvec=apply, dtype=float)

    def trace(self, x0: float, phi0: float, f: float):
        """Deposit the collisions of an uncollided beam from (x0, 0) along phi0 in the
        cells it crosses.  Returns (collided mass per cell (nz, nx), the path-integrated
        uncollided force per cell / sigma (for the stress), the wall hit, the exit x, the
        force left at the exit)."""
        sx, sz = math.sin(phi0), math.cos(phi0)
        mass = np.zeros((self.nz, self.nx))
        x, z, s = x0, 0.0, 0.0
        col = min(max(int((x + self.w) / self.dx), 0), self.nx - 1)
        row = 0
        while True:
            # distances to the next x and z cell faces
            tx = ((-self.w + (col + (1 if sx > 0 else 0)) * self.dx - x) / sx) if sx != 0 else math.inf
            tz = ((row + 1) * self.dz - z) / sz
            t = max(min(tx, tz), 0.0)
            mass[row, col] += f * (math.exp(-self.sig * s) - math.exp(-self.sig * (s + t)))
            s += t
            x, z = x + t * sx, z + t * sz
            if tz <= tx:
                row += 1
                if row >= self.nz:
                    return mass, "bottom", x, f * math.exp(-self.sig * s)
            else:
                col += 1 if sx > 0 else -1
                if col < 0 or col >= self.nx:
                    if not self.periodic:
                        return mass, ("right" if sx > 0 else "left"), x, f * math.exp(-self.sig * s)
                    col %= self.nx
                    x -= 2 * self.w if sx > 0 else -2 * self.w


def _grid(scene, ang: AngularGrid, cell: float) -> _Box:
    g = scene.geometry
    # an even number of columns: the sources sit at x = 0, which is then a cell face
    nx, nz = 2 * max(1, int(round(g.width / (2 * cell)))), max(2, int(round(g.height / cell)))
    return _Box(ang, g.width / 2, g.height, nx, nz, scene.mean_free_path, g.sides == "periodic")


def box_k(scene, ang: AngularGrid, cell: float, half: bool = True) -> float:
    """The multiplication eigenvalue of the scene's box on cells of side about ``cell``
    (``half``: on the symmetric half box where the box allows it)."""
    bx = _grid(scene, ang, cell)
    bx = (bx.halved() if half else None) or bx
    return box_multiplication(bx, start=coarse_mode(bx))


def _beams(scene, bx: _Box):
    """(x0, phi0, f) of the scene's source (phi from the vertical, towards +x).  A uniform
    load (on the annealed medium: one vertical chain at a uniformly random x) is a vertical
    beam through the middle of every column, sharing the force: on the grid that is exact,
    since a vertical beam deposits the same collisions in its column wherever it enters it."""
    F, kind = scene.source.force, scene.source.kind
    if kind == "two-chains":
        th = scene.theta0
        return [(0.0, th, F / (2 * math.cos(th))), (0.0, -th, F / (2 * math.cos(th)))]
    if kind == "vertical":
        # x = 0 is the face between two columns: the beam shares its force between them (a
        # beam on the face itself would be binned into the right one, breaking the symmetry)
        eps = 1e-9 * bx.dx
        return [(-eps, 0.0, F / 2), (eps, 0.0, F / 2)]
    xs = -bx.w + (np.arange(bx.nx) + 0.5) * bx.dx
    return [(float(x), 0.0, F / bx.nx) for x in xs]


@serial_blas
def solve_box(scene, ang: AngularGrid, cell: float, tol: float = 1e-10, half: bool = True) -> BoxSolution:
    """The scene's box with its beams, on square cells of side about ``cell``.  Every load
    is symmetric about x = 0, so with absorbing sides (and ``half``) the solves run on the
    right half with a reflecting face at x = 0: half the cells, the same solution."""
    t0 = time.perf_counter()
    g = scene.geometry
    w, h = g.width / 2, g.height
    bx = _grid(scene, ang, cell)
    nx, nz = bx.nx, bx.nz
    hb = bx.halved() if half else None
    slv = hb or bx
    k = box_multiplication(slv, start=coarse_mode(slv))
    if k >= 1:
        raise SupercriticalError(f"the box ({g.width:g} x {h:g}, lambda = {scene.mean_free_path:.4g}) multiplies: "
                                 f"k = {k:.6f} >= 1, so a fixed source has no steady solution")
    q = np.zeros(bx.shape)
    walls = {name: np.zeros(2) for name in ("top", "bottom", "left", "right")}
    bottom = np.zeros(nx)
    hits = []
    unc = {name: np.zeros((nz, nx)) for name in FIELDS}
    applied = np.zeros(2)
    n = ang.mu.size
    for x0, phi0, f in _beams(scene, bx):
        sx, sz = math.sin(phi0), math.cos(phi0)
        applied += f * np.array([sx, sz])
        mass, wall, xe, fe = bx.trace(x0, phi0, f)
        q += (mass / (bx.dx * bx.dz))[:, :, None] * beam(scene.law, scene.splitting.theta_max, n, phi0)[None, None, :]
        line = mass / bx.sig / (bx.dx * bx.dz)   # int f e^(-sigma s) ds over each cell, per area
        for name, g in zip(FIELDS, (0.5, 0.5 * sx, 0.5 * sz, sx * sx, sx * sz, sz * sz)):
            unc[name] += line * g
        walls[wall] += fe * np.array([sx, sz])
        if wall == "bottom":
            bottom[min(max(int((xe + w) / bx.dx), 0), nx - 1)] += fe * abs(sz) / bx.dx
            hits.append((xe, fe * abs(sz)))
    qs = q[:, nx // 2:] if hb else q
    b = slv.sweep(qs)[0].ravel()
    its = [0]
    # BiCGSTAB rather than GMRES: about the same number of sweeps (two an iteration), without
    # GMRES's Gram-Schmidt over vectors of millions of entries, which scipy runs in a Python
    # loop (theory_vs_mc's 90 x 180 x 132 box, whole: 12.30 s against 16.45 s, medians of 3,
    # the same 58 sweeps, the bottom integral the same to 1.5e-11)
    x, info = bicgstab(slv.operator(), b, x0=b, rtol=tol, atol=0.0, maxiter=3000,
                       callback=lambda xk: its.__setitem__(0, its[0] + 1))
    if info:
        raise ArithmeticError(f"BiCGSTAB did not converge to {tol} (info {info})")
    psi, ot, ob, ol, orr = slv.sweep(slv.scatter(x.reshape(slv.shape)) + qs)
    if hb:
        psi, ot, ob, ol, orr = hb.unfold(psi, ot, ob, orr)
    a = ang
    wt = a.weight
    up, down = a.mu < 0, a.mu > 0
    left, right = a.nx < 0, a.nx > 0
    dirs = np.stack([a.nx, a.mu])
    walls["bottom"] += bx.dx * (ob[:, down] @ (wt * a.mu * dirs)[:, down].T).sum(axis=0)
    walls["top"] += bx.dx * (ot[:, up] @ (wt * np.abs(a.mu) * dirs)[:, up].T).sum(axis=0)
    if not bx.periodic:
        walls["left"] += bx.dz * (ol[:, left] @ (wt * np.abs(a.nx) * dirs)[:, left].T).sum(axis=0)
        walls["right"] += bx.dz * (orr[:, right] @ (wt * a.nx * dirs)[:, right].T).sum(axis=0)
    bottom += ob[:, down] @ (wt * a.mu * a.mu)[down]
    # p = int psi / D, J = int psi n / D, sigma = int psi n n (the paper's normalization, D = 2)
    weights = (wt / 2, wt * a.nx / 2, wt * a.mu / 2, wt * a.nx ** 2, wt * a.nx * a.mu, wt * a.mu ** 2)
    fields = {name: psi @ g + unc[name] for name, g in zip(FIELDS, weights)}
    total = sum(walls.values())
    ledger = float(np.linalg.norm(applied - total) / np.linalg.norm(applied))
    xs = -w + (np.arange(nx) + 0.5) * bx.dx
    zs = (np.arange(nz) + 0.5) * bx.dz
    return BoxSolution(xs, zs, fields, bottom, hits, walls, ledger, k, its[0], time.perf_counter() - t0,
                       float(psi.min()))


@serial_blas
def box_multiplication(bx: _Box, tol: float = 1e-5, start: np.ndarray | None = None, vector: bool = False):
    """The generation eigenvalue k (Arnoldi to a relative tolerance ``tol``: 1e-5 is far
    below the grid's own error of k, about 1e-4).

    ``start``: a guess of the eigenvector, a flux (nz', nx', n) on a grid of the same box
    shape with any numbers of cells (interpolated to this one); Arnoldi starts from it
    instead of a flat vector, which changes how fast it converges, not what it converges
    to.  With ``vector`` the result is (k, the eigenvector as (nz, nx, n)) for the next
    guess."""
    v0 = np.ones(int(np.prod(bx.shape))) if start is None else _regrid(start, bx.nz, bx.nx).ravel()
    res = eigs(bx.operator(generation=True), k=1, which="LM", ncv=12, tol=tol, maxiter=3000, v0=v0,
               return_eigenvectors=vector)
    if not vector:
        return float(res[0].real)
    val, vec = res
    v = vec[:, 0].real
    v = v if v.sum() >= 0 else -v   # the dominant mode is positive: fix its sign
    return float(val[0].real), v.reshape(bx.shape)


#: boxes of fewer cells than this start Arnoldi from a flat vector (a coarse solve would
#: cost more than it saves)
COARSE_FROM = 20_000


def coarse_mode(bx: _Box, factor: int = 4) -> np.ndarray | None:
    """The dominant mode of the same box on cells ``factor`` times as large each way, as
    Arnoldi's start for ``bx`` (None for a box of fewer than :data:`COARSE_FROM` cells).

    The start changes how fast Arnoldi converges, not what to: on ``theory_vs_mc``'s half
    box (179 x 179 cells, 132 angles) the coarse solve took 0.5 s and the warm one 5.7 s,
    against 12.5 s from a flat vector, k the same to 6e-6 (Arnoldi's tolerance is 1e-5)."""
    if bx.nx * bx.nz < COARSE_FROM:
        return None
    coarse = _Box(bx.ang, bx.w, bx.h, max(2, bx.nx // factor), max(2, bx.nz // factor), 1.0 / bx.sig,
                  bx.periodic, bx.mirror)
    return box_multiplication(coarse, vector=True)[1]


def _regrid(psi: np.ndarray, nz: int, nx: int) -> np.ndarray:
    """A flux (nz', nx', n) of cell averages, interpolated linearly between cell centres
    (nearest at the edges) to nz x nx cells over the same rectangle (a guess, so accuracy
    does not matter)."""
    def weights(old, new):
        if old == new:
            return np.eye(new)
        xo, xn = (np.arange(old) + 0.5) / old, (np.arange(new) + 0.5) / new
        return np.stack([np.interp(xn, xo, np.eye(old)[j]) for j in range(old)], axis=1)
    if psi.shape[:2] == (nz, nx):
        return psi
    return np.einsum("ai,ijd,bj->abd", weights(psi.shape[0], nz), psi, weights(psi.shape[1], nx), optimize=True)


def box_critical_scale(scene, ang: AngularGrid, cell: float, rtol: float = 1e-4, guess: float = 1.0,
                       half: bool = True) -> tuple[float, float]:
    """The factor s by which the scene's box, width and height together, is critical (k = 1
    for the box s W x s H, the cells of side about ``cell`` throughout), and the k tolerance
    reached.

    The secant search of :func:`slab.critical_size` on the scale, from ``guess`` and 1.1
    times it, every Arnoldi solve started from the last eigenvector (on the box of the
    same shape, so its interpolated image is close): on the squares of ``transport_reach``
    about 5 solves, where Brent's method from a bracket [H_c, 4 H_c] took 7 to 8, the
    largest of them on boxes 4 times as wide."""
    g = scene.geometry
    last, seen = [None], {}

    def k_of(f):
        if f not in seen:
            d = scene.to_dict()
            d["geometry"] |= {"width": g.width * f, "height": g.height * f}
            bx = _grid(from_dict(d, scene.name), ang, cell)
            bx = (bx.halved() if half else None) or bx
            start = coarse_mode(bx) if last[0] is None else last[0]
            seen[f], last[0] = box_multiplication(bx, start=start, vector=True)
        return seen[f]

    return critical_size(k_of, float(ang.moments[0]), guess, 1.1 * guess, rtol, unit=guess)
