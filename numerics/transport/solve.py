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
from scipy.optimize import brentq

from ..mc.scene import Scene, SceneError, apply_override, from_dict
from .angular import cell_grid, grid, isotropic_moments, law_moments
from .box import box_k, solve_box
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
    c = DEFAULT_CELLS["slab" if slab else "box"] if cells is None else cells
    if isinstance(c, bool) or not isinstance(c, int) or not 1 <= c <= 10000:
        raise SceneError(f"cells = {c!r} (per mean free path) is not allowed: an integer in [1, 10000]")
    return n, c


def angular_grid(scene: Scene, n: int):
    """The scene's angular grid of ``n`` directions (see ``angular.py``)."""
    return _angular(scene, n)


def _angular(scene: Scene, n: int):
    dim = scene.geometry.dim
    count = n // 2 if dim == 2 else n - 1
    if scene.kernel.kind == "isotropic":
        return grid(dim, n, isotropic_moments(scene.kernel.c, count))
    if dim == 2:   # second order in the angular cell (the Fourier series of a kernel with a jump is not)
        return cell_grid(scene.law, scene.splitting.theta_max, n)
    return grid(dim, n, law_moments(scene.law, scene.splitting.theta_max, dim, count))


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
        over = np.clip(np.minimum(hi[None, :], edges[1:, None]) - np.maximum(lo[None, :], edges[:-1, None]), 0, None)
        return over @ self.bottom_profile / np.diff(edges)

    def cell_average(self, name: str, x_edges: np.ndarray, z_edges: np.ndarray) -> np.ndarray:
        """A box field averaged over the cells of another grid (by area of overlap), shape
        (len(z_edges) - 1, len(x_edges) - 1): how a Monte Carlo field tally bins it."""
        def overlap(centres, edges):
            d = centres[1] - centres[0]
            lo, hi = centres - d / 2, centres + d / 2
            o = np.clip(np.minimum(hi[None, :], edges[1:, None]) - np.maximum(lo[None, :], edges[:-1, None]), 0, None)
            return o / o.sum(axis=1, keepdims=True)
        return overlap(self.z, z_edges) @ self.fields[name] @ overlap(self.x, x_edges).T

    def summary(self) -> dict:
        """The JSON record (``chainsplit transport --json``)."""
        out = {"scene": self.scene.to_dict(), "bottom_integral": float(self.wall_forces["bottom"][-1]),
               "wall_forces": {k: [float(x) for x in v] for k, v in self.wall_forces.items()},
               "ledger_residual": self.ledger_residual, "k": self.k, "angles": self.angles, "cells": self.cells,
               "iterations": self.iterations, "wall_seconds": round(self.wall_seconds, 4), "depth": self.z.tolist()}
        if self.x is None:
            out["stress_ratio_mid"] = self.stress_ratio_mid()
            out |= {k: v.tolist() for k, v in self.fields.items()}
        else:
            out["x"] = self.x.tolist()
            out["bottom_profile"] = self.bottom_profile.tolist()
        return out


def transport(scene: Scene, angles: int | None = None, cells: int | None = None, tol: float = 1e-12) -> TransportResult:
    """Solve ``scene`` deterministically (``angles`` directions, ``cells`` depth cells per
    mean free path).  Raises SupercriticalError (with k) when the geometry multiplies."""
    n, c = _check(scene, angles, cells)
    t0 = time.perf_counter()
    g = scene.geometry
    ang = _angular(scene, n)
    if not is_slab(scene):
        b = solve_box(scene, ang, scene.mean_free_path / c, tol=min(tol * 100, 1e-10))
        return TransportResult(scene, b.z, b.fields, b.walls, b.ledger_residual, b.k, n, b.z.size * b.x.size,
                               b.iterations, time.perf_counter() - t0, x=b.x, bottom_profile=b.bottom)
    area = g.width ** (g.dim - 1)   # the top's width (2-D) or area (3-D)
    F = scene.source.force
    sol = solve_slab(ang, g.height, _cells(scene, c), scene.mean_free_path, force=1.0, tol=tol)
    scale = F / area    # the load per unit width (area) of the scene
    walls = {name: F * np.array(v) for name, v in sol.walls.items()}
    if g.dim == 3:   # (x, z) -> (x, y, z): the slab's flux is averaged over the azimuth
        walls = {name: np.array([v[0], 0.0, v[1]]) for name, v in walls.items()}
    # a generic kernel need not balance forces (its first moment is not 1): no ledger then
    ledger = sol.ledger_residual if scene.kernel.kind == "law" else None
    return TransportResult(scene, sol.z, {"sigma_zz": scale * sol.sigma_zz, "sigma_xx": scale * sol.sigma_xx}, walls,
                           ledger, sol.k, n, sol.z.size, sol.iterations, time.perf_counter() - t0)


def multiplication_of(scene: Scene, angles: int | None = None, cells: int | None = None) -> float:
    """The multiplication eigenvalue k of the scene's geometry."""
    n, c = _check(scene, angles, cells)
    ang = _angular(scene, n)
    if not is_slab(scene):
        return box_k(scene, ang, scene.mean_free_path / c)
    return multiplication(ang, scene.geometry.height, _cells(scene, c), scene.mean_free_path)


def critical(scene: Scene, key: str, angles: int | None = None, cells: int | None = None,
             rtol: float = 1e-7) -> dict:
    """The value of the scene key ``SECTION.KEY`` at which k = 1 (every other value as in
    the scene).  The bracket is searched by factors of 2 from the scene's value."""
    t0 = time.perf_counter()
    n, c = _check(scene, angles, cells)
    if key == "geometry.height" and is_slab(scene):
        ang = _angular(scene, n)
        Hc, ktol = critical_thickness(ang, scene.mean_free_path, c, rtol)
        return {"key": key, "critical_value": Hc, "k_tolerance": ktol, "angles": n,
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
