"""A scene solved deterministically: the exact solution of the annealed medium's equation.

The annealed Monte Carlo is the stochastic process of the linear transport equation
``lambda n.grad psi = -psi + int K psi``; this module solves the same equation for the same
scene, so the two can be compared quantity by quantity.  Geometries in this version:
laterally uniform slabs, i.e. scenes with periodic sides and a uniform load, in 2-D and
3-D (``slab.py``), and 2-D boxes with absorbing or periodic sides and the beams of the
scene's source (``box.py``).  3-D boxes are refused with a message that says so.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import sympy as sp
from scipy.optimize import brentq

from ..angles import parse_angle
from ..bins import overlap
from ..mc.scene import Scene, SceneError, apply_override, from_dict
from .angular import cell_grid, grid, isotropic_moments, law_moments
from .box import box_critical_scale, box_k, solve_box
from .slab import critical_thickness, multiplication, solve_slab

__all__ = ["TransportResult", "critical", "default_angles", "multiplication_of", "transport"]

#: default angular resolution: directions in 2-D, Gauss points on [-1, 1] in 3-D
DEFAULT_ANGLES = {2: 256, 3: 64}
#: default spatial resolution, cells per mean free path: slabs (depth), boxes (both ways)
DEFAULT_CELLS = {"slab": 40, "box": 8}
DEFAULT_BOX_ANGLES = 128


def default_angles(dim: int) -> int:
    return DEFAULT_ANGLES[dim]


def is_slab(scene: Scene) -> bool:
    """A laterally uniform problem: periodic sides and a uniform load."""
    return scene.geometry.sides == "periodic" and scene.source.kind == "uniform"


def _check(scene: Scene, angles: int | None, cells: int | None) -> tuple[int, int]:
    g = scene.geometry
    if scene.medium.kind != "annealed":
        raise SceneError(f"medium.kind = {scene.medium.kind!r}: the transport solver solves the annealed medium's "
                         "(linear) equation; use 'annealed'")
    slab = is_slab(scene)
    if not slab and g.dim != 2:
        raise SceneError(f"geometry.dim = 3 with sides = {g.sides!r} and source.kind = {scene.source.kind!r}: "
                         "in 3-D this version solves laterally uniform slabs only (sides = 'periodic', "
                         "source.kind = 'uniform')")
    if not slab and scene.kernel.kind != "law":
        raise SceneError("kernel.kind = 'isotropic': the box solver takes split laws only (slabs take both)")
    if angles is None:
        angles = default_angles(g.dim) if slab else DEFAULT_BOX_ANGLES
    n = angles
    if isinstance(n, bool) or not isinstance(n, int) or n < 8 or n > 4096 or (g.dim == 2 and n % 4):
        raise SceneError(f"angles = {n!r} is not allowed: an integer in [8, 4096]"
                         + (", a multiple of 4 in 2-D" if g.dim == 2 else ""))
    n = aligned_angles(scene, n)
    c = DEFAULT_CELLS["slab" if slab else "box"] if cells is None else cells
    if isinstance(c, bool) or not isinstance(c, int) or not 1 <= c <= 10000:
        raise SceneError(f"cells = {c!r} (per mean free path) is not allowed: an integer in [1, 10000]")
    _check_size(scene, n, c, slab)
    return n, c


#: the largest grid the solver is allowed to build: cells x directions (about 8 arrays of
#: that size are alive at once, so 2e8 is some 13 GB)
MAX_GRID = 2e8


def _check_size(scene: Scene, n: int, c: int, slab: bool) -> None:
    """Refuse, before anything is allocated, a grid that cannot fit in memory, naming the
    geometry key that makes it large and the largest value allowed."""
    g, lam = scene.geometry, scene.mean_free_path
    cell = lam / c
    if slab:
        size = _cells(scene, c) * n
        per_height = c / lam * n
        extra = ""
    else:
        size = max(2.0, g.width / cell) * max(2.0, g.height / cell) * n
        per_height = size / g.height
        extra = f" x geometry.width = {g.width:g}"
    if size > MAX_GRID:
        raise SceneError(f"geometry.height = {g.height:g}{extra} needs a grid of {size:.3g} cells x directions "
                         f"({n} directions, {c} cells per mean free path {lam:.4g}); at most {MAX_GRID:.0e} fit: "
                         f"geometry.height must be <= {MAX_GRID / per_height:.4g} here, or use fewer --angles / "
                         "--cells")


def angular_grid(scene: Scene, n: int):
    """The scene's angular grid of ``n`` directions (see ``angular.py``)."""
    return _angular(scene, n)


def aligned_angles(scene: Scene, n: int) -> int:
    """The 2-D angle count actually used for ``n`` asked: the nearest multiple of 4 at or above
    it that puts theta_M on a cell face (N theta_M / 2 pi an integer), when theta_M is a
    rational multiple of pi (30deg, 45deg, 60deg, ...).  The kernel jumps at ``|d|`` = theta_M;
    on such grids the error falls cleanly as N^-2 (measured: ratio 3.95-4.0 per doubling),
    on others it wanders at the 1e-4 level."""
    if scene.geometry.dim != 2 or scene.kernel.kind != "law":
        return n
    r = sp.nsimplify(parse_angle(scene.splitting.theta_max).expr / (2 * sp.pi))
    if not isinstance(r, sp.Rational) or r == 0:
        return n
    step = math.lcm(4, int(r.q))
    if step > 4096:
        return n
    return int(math.ceil(n / step) * step)


def _angular(scene: Scene, n: int):
    dim = scene.geometry.dim
    count = n // 2 if dim == 2 else n - 1
    if scene.kernel.kind == "isotropic":
        return grid(dim, n, isotropic_moments(scene.kernel.c, count))
    if dim == 2:   # second order in the angular cell (the Fourier series of a kernel with a jump is not)
        return cell_grid(scene.law, scene.splitting.theta_max, n)
    return grid(dim, n, law_moments(scene.law, scene.splitting.theta_max, count))


def _cells(scene: Scene, per_lambda: int) -> int:
    return max(40, int(math.ceil(per_lambda * scene.geometry.height / scene.mean_free_path)))


@dataclass
class TransportResult:
    """The deterministic solution of a scene, with the names of a Monte Carlo run.

    Forces are per sample as in the Monte Carlo (the load ``source.force`` spread over the
    top); fields are per unit area (2-D) or volume (3-D): functions of depth in a slab
    (shape (nz,)), of depth and x in a box ((nz, nx)).
    """

    scene: Scene
    z: np.ndarray
    fields: dict
    wall_forces: dict
    ledger_residual: float | None
    k: float
    angles: int
    cells: int
    iterations: int
    wall_seconds: float
    x: np.ndarray | None = None           # box: cell centres across
    extrapolation_error: float | None = None  # with extrapolate: the correction's size (mid ratio)
    bottom_hits: list | None = None       # box: (x, vertical force) where uncollided beams reach the bottom
    bottom_profile: np.ndarray | None = None   # box: G(x), vertical stress on the bottom per length

    @property
    def sigma_zz(self) -> np.ndarray:
        return self.fields["sigma_zz"]

    @property
    def sigma_xx(self) -> np.ndarray:
        return self.fields["sigma_xx"]

    def stress_ratio_mid(self) -> float | None:
        """sigma_xx / sigma_zz over the middle fifth of the depth (slabs; None for a box)."""
        if self.x is not None:
            return None
        H = self.scene.geometry.height
        mid = np.abs(self.z - H / 2) <= H / 10
        return float(np.mean(self.sigma_xx[mid]) / np.mean(self.sigma_zz[mid]))

    def slab_average(self, name: str, edges: np.ndarray) -> np.ndarray:
        """A slab's field averaged over the depth bins [edges[i], edges[i+1]] (cells are equal)."""
        f = self.fields[name]
        idx = np.searchsorted(edges, self.z) - 1
        return np.array([f[idx == i].mean() for i in range(edges.size - 1)])

    def bottom_binned(self, edges: np.ndarray) -> np.ndarray:
        """A box's bottom profile G(x) averaged over the bins [edges[i], edges[i+1]] (by
        overlap), per unit length: how the Monte Carlo's bottom tally bins it."""
        d = self.x[1] - self.x[0]
        lo, hi = self.x - d / 2, self.x + d / 2
        over = overlap(edges, lo, hi)
        collided = self.bottom_profile.copy()
        out = np.zeros(edges.size - 1)
        for x, f in self.bottom_hits or []:   # a beam's hit is a point: into the bin that holds it
            collided[min(max(int((x - lo[0]) / d), 0), self.x.size - 1)] -= f / d
            out[min(max(np.searchsorted(edges, x, side="right") - 1, 0), out.size - 1)] += f
        return (out + over @ collided) / np.diff(edges)

    def cell_average(self, name: str, x_edges: np.ndarray, z_edges: np.ndarray) -> np.ndarray:
        """A box field averaged over the cells of another grid (by area of overlap), shape
        (len(z_edges) - 1, len(x_edges) - 1): how a Monte Carlo field tally bins it."""
        def shares(centres, edges):
            d = centres[1] - centres[0]
            o = overlap(edges, centres - d / 2, centres + d / 2)
            return o / o.sum(axis=1, keepdims=True)
        return shares(self.z, z_edges) @ self.fields[name] @ shares(self.x, x_edges).T

    def summary(self) -> dict:
        """The JSON record (``chainsplit transport --json``)."""
        out = {"scene": self.scene.to_dict(), "bottom_integral": float(self.wall_forces["bottom"][-1]),
               "wall_forces": {k: [float(x) for x in v] for k, v in self.wall_forces.items()},
               "ledger_residual": self.ledger_residual, "k": self.k, "angles": self.angles, "cells": self.cells,
               "iterations": self.iterations, "wall_seconds": round(self.wall_seconds, 4), "depth": self.z.tolist()}
        if self.extrapolation_error is not None:
            out["extrapolation_error"] = self.extrapolation_error
        if self.x is None:
            out["stress_ratio_mid"] = self.stress_ratio_mid()
            out |= {k: v.tolist() for k, v in self.fields.items()}
        else:
            out["x"] = self.x.tolist()
            out["bottom_profile"] = self.bottom_profile.tolist()
        return out


def transport(scene: Scene, angles: int | None = None, cells: int | None = None, tol: float = 1e-12,
              extrapolate: bool = False) -> TransportResult:
    """Solve ``scene`` deterministically (``angles`` directions, ``cells`` depth cells per
    mean free path).  Raises SupercriticalError (with k) when the geometry multiplies.

    ``extrapolate`` (2-D slabs with theta_M a rational multiple of pi): solve with N and 2N
    angles and extrapolate every result to N -> infinity (Richardson, order 2); the result's
    ``extrapolation_error`` is the size of the correction, an upper estimate of the error
    left by the angles (the depth grid's is far smaller)."""
    if extrapolate:
        return _extrapolated(scene, angles, cells, tol)
    n, c = _check(scene, angles, cells)
    t0 = time.perf_counter()
    g = scene.geometry
    ang = _angular(scene, n)
    if not is_slab(scene):
        b = solve_box(scene, ang, scene.mean_free_path / c, tol=min(tol * 10, 1e-11))
        return TransportResult(scene, b.z, b.fields, b.walls, b.ledger_residual, b.k, n, b.z.size * b.x.size,
                               b.iterations, time.perf_counter() - t0, x=b.x, bottom_profile=b.bottom,
                               bottom_hits=b.hits)
    area = g.width ** (g.dim - 1)   # the top's width (2-D) or area (3-D)
    F = scene.source.force
    sol = solve_slab(ang, g.height, _cells(scene, c), scene.mean_free_path, force=1.0, tol=tol)
    scale = F / area    # the load per unit width (area) of the scene
    walls = {name: F * np.array(v) for name, v in sol.walls.items()}
    if g.dim == 3:   # (x, z) -> (x, y, z): the slab's flux is averaged over the azimuth
        walls = {name: np.array([v[0], 0.0, v[1]]) for name, v in walls.items()}
    # a generic kernel need not balance forces (its first moment is not 1): no ledger then
    ledger = sol.ledger_residual if scene.kernel.kind == "law" else None
    fields = {"sigma_zz": sol.sigma_zz, "sigma_xx": sol.sigma_xx, "p": sol.p, "J_z": sol.J_z}
    return TransportResult(scene, sol.z, {k: scale * v for k, v in fields.items()}, walls,
                           ledger, sol.k, n, sol.z.size, sol.iterations, time.perf_counter() - t0)


def _extrapolated(scene: Scene, angles, cells, tol) -> TransportResult:
    n, c = _check(scene, angles, cells)
    if not (is_slab(scene) and scene.geometry.dim == 2 and aligned_angles(scene, 2 * n) == 2 * n
            and scene.kernel.kind == "law" and sp.nsimplify(parse_angle(scene.splitting.theta_max).expr / sp.pi)
            .is_Rational):
        raise SceneError("--extrapolate: for 2-D slabs whose theta_max is a rational multiple of pi only (where the "
                         "angular error falls as N^-2)")
    a, b = transport(scene, n, c, tol), transport(scene, 2 * n, c, tol)

    def rich(x, y):
        return y + (y - x) / 3
    out = TransportResult(scene, b.z, {k: rich(a.fields[k], b.fields[k]) for k in b.fields},
                          {k: rich(a.wall_forces[k], b.wall_forces[k]) for k in b.wall_forces}, b.ledger_residual,
                          rich(a.k, b.k), 2 * n, b.cells, a.iterations + b.iterations, a.wall_seconds + b.wall_seconds)
    out.extrapolation_error = abs(out.stress_ratio_mid() - b.stress_ratio_mid())
    return out


def multiplication_of(scene: Scene, angles: int | None = None, cells: int | None = None) -> float:
    """The multiplication eigenvalue k of the scene's geometry."""
    n, c = _check(scene, angles, cells)
    ang = _angular(scene, n)
    if not is_slab(scene):
        return box_k(scene, ang, scene.mean_free_path / c)
    return multiplication(ang, scene.geometry.height, _cells(scene, c), scene.mean_free_path)


def critical(scene: Scene, key: str, angles: int | None = None, cells: int | None = None,
             rtol: float = 1e-7, extrapolate: bool = False) -> dict:
    """The value of the scene key ``SECTION.KEY`` at which k = 1 (every other value as in
    the scene).  The bracket is searched by factors of 2 from the scene's value.

    ``geometry.scale`` (boxes): the factor by which the box, width and height together, is
    critical, by the secant search of ``box.box_critical_scale`` from the scene's box (so
    start from a box of about the critical size), to ``rtol`` but no finer than 1e-4 (the
    box grid's own relative error of k is about that).

    ``extrapolate`` (the thickness of a 2-D slab whose theta_M is a rational multiple of pi):
    N and 2N angles, extrapolated to N -> infinity (Richardson, order 2; the second search is
    bracketed within 0.1 % of the first); ``extrapolation_error`` is the correction's size."""
    t0 = time.perf_counter()
    n, c = _check(scene, angles, cells)
    if key == "geometry.height" and is_slab(scene):
        ang = _angular(scene, n)
        Hc, ktol = critical_thickness(ang, scene.mean_free_path, c, rtol)
        out = {"key": key, "critical_value": Hc, "k_tolerance": ktol, "angles": n}
        if extrapolate:
            if scene.geometry.dim != 2 or aligned_angles(scene, 2 * n) != 2 * n:
                raise SceneError("--extrapolate: for 2-D slabs whose theta_max is a rational multiple of pi only")
            ang2 = _angular(scene, 2 * n)
            try:
                H2, ktol = critical_thickness(ang2, scene.mean_free_path, c, rtol, bracket=(Hc * 0.999, Hc * 1.001))
            except ValueError:   # the bracket did not hold a root: search afresh
                H2, ktol = critical_thickness(ang2, scene.mean_free_path, c, rtol)
            out |= {"critical_value": H2 + (H2 - Hc) / 3, "extrapolation_error": abs(H2 - Hc) / 3,
                    "k_tolerance": ktol, "angles": 2 * n}
        return out | {"wall_seconds": round(time.perf_counter() - t0, 4)}
    if key == "geometry.scale":
        if is_slab(scene):
            raise SceneError("--vary geometry.scale: for boxes; a slab's critical size is --vary geometry.height")
        f, ktol = box_critical_scale(scene, _angular(scene, n), scene.mean_free_path / c, max(rtol, 1e-4))
        return {"key": key, "critical_value": f, "k_tolerance": ktol, "angles": n,
                "wall_seconds": round(time.perf_counter() - t0, 4)}
    data = scene.to_dict()
    sec, _, name = key.partition(".")
    if sec not in data or name not in data[sec]:
        raise SceneError(f"--vary {key}: no such scene key")
    v0 = data[sec][name]
    if isinstance(v0, bool) or not isinstance(v0, (int, float)) or v0 is None:
        raise SceneError(f"--vary {key}: {v0!r} is not a number that can be varied")

    def k_minus_1(v):
        d = scene.to_dict()
        apply_override(d, f"{key}={float(v)!r}")
        return multiplication_of(from_dict(d, scene.name), n, c) - 1

    # k may grow or fall with the key: widen by factors of 2 on both sides until k - 1
    # changes sign between neighbouring points
    v0 = float(v0)
    seen: dict = {}

    def g(v):
        if v not in seen:
            seen[v] = k_minus_1(v)
        return seen[v]

    bracket = None
    for j in range(1, 41):
        for a, b in ((v0 * 2 ** (j - 1), v0 * 2 ** j), (v0 / 2 ** j, v0 / 2 ** (j - 1))):
            if g(a) * g(b) <= 0:
                bracket = (a, b)
                break
        if bracket:
            break
    if bracket is None:
        raise SceneError(f"--vary {key}: k stays on one side of 1 over factors of 2^40 around {v0}")
    vc = brentq(k_minus_1, *bracket, rtol=rtol)
    return {"key": key, "critical_value": vc, "k_tolerance": abs(k_minus_1(vc)), "angles": n,
            "wall_seconds": round(time.perf_counter() - t0, 4)}
