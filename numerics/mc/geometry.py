"""The box and the source: its size, walls and sides, the initial chains, and the
distance to the walls (compiled, shared by both engines).

Coordinates: x (and y in 3-D) horizontal in [-w, w], z the depth in [0, h] pointing
down; the source sits at the top centre.  Walls, in the order of :data:`WALL_NAMES`:
0 top, 1 bottom, then the sides (2, 3: x = -w, +w; 4, 5: y = -w, +w in 3-D).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..jit import kernel
from .scene import Scene

__all__ = ["BOTTOM", "Box", "TOP", "WALL_NAMES", "source_chains", "wall_distance"]

WALL_NAMES = ("top", "bottom", "left", "right", "front", "back")
TOP, BOTTOM = 0, 1


@dataclass(frozen=True)
class Box:
    dim: int
    half_width: float
    height: float
    periodic: bool

    def __post_init__(self) -> None:
        # The compiled kernels are specialised on the types of what they are given: a
        # height of 40 from ``--set geometry.height=40`` (an int) would compile the whole
        # settle loop a second time (about 80 s) beside the one for 40.0.
        object.__setattr__(self, "dim", int(self.dim))
        object.__setattr__(self, "half_width", float(self.half_width))
        object.__setattr__(self, "height", float(self.height))
        object.__setattr__(self, "periodic", bool(self.periodic))

    @classmethod
    def from_scene(cls, s: Scene) -> "Box":
        g = s.geometry
        return cls(g.dim, g.width / 2, g.height, g.sides == "periodic")

    @property
    def n_walls(self) -> int:
        return 2 * self.dim


@kernel(inline="always")
def wall_distance(x, y, z, nx, ny, nz, w, h, planar, periodic):  # pragma: no cover - compiled
    """Distance along n from (x, y, z) to the first absorbing wall, and which wall (index
    into :data:`WALL_NAMES`; the sides only when they are not periodic)."""
    tw, wall = 1e300, -1
    if nz < 0:
        tw, wall = -z / nz, 0
    elif nz > 0:
        tw, wall = (h - z) / nz, 1
    if not periodic:
        if nx < 0 and (-w - x) / nx < tw:
            tw, wall = (-w - x) / nx, 2
        elif nx > 0 and (w - x) / nx < tw:
            tw, wall = (w - x) / nx, 3
        if not planar:
            if ny < 0 and (-w - y) / ny < tw:
                tw, wall = (-w - y) / ny, 4
            elif ny > 0 and (w - y) / ny < tw:
                tw, wall = (w - y) / ny, 5
    return max(tw, 0.0), wall


def source_chains(s: Scene, rng: np.random.Generator, n_samples: int):
    """Initial chains of ``n_samples`` samples: (sample id, position, direction, force),
    sample ids in increasing order.

    ``two-chains``: two chains at +-theta0 carrying F/(2 cos theta0) each (in 3-D their
    plane at a random azimuth per sample); ``vertical``: one vertical chain from the top
    centre; ``uniform``: on an annealed medium one vertical chain at a uniformly random
    point of the top per sample (the process is linear, so that is the uniform load), on a
    frozen or mean-field medium a comb of vertical chains ``source.spacing`` apart at a random offset
    (in 3-D a square lattice of them), sharing the force (merging makes the frozen model
    nonlinear).
    """
    dim, F = s.geometry.dim, s.source.force
    kind = s.source.kind
    w = s.geometry.width / 2
    if kind == "two-chains":
        th = s.theta0
        sid = np.repeat(np.arange(n_samples), 2)
        sign = np.tile([1.0, -1.0], n_samples)
        dirs = np.zeros((2 * n_samples, dim))
        if dim == 2:
            dirs[:, 0] = sign * np.sin(th)
        else:
            phi = np.repeat(rng.uniform(0, 2 * np.pi, n_samples), 2)
            dirs[:, 0] = sign * np.sin(th) * np.cos(phi)
            dirs[:, 1] = sign * np.sin(th) * np.sin(phi)
        dirs[:, -1] = np.cos(th)
        return sid, np.zeros((2 * n_samples, dim)), dirs, np.full(2 * n_samples, F / (2 * np.cos(th)))
    if kind == "uniform" and s.medium.kind != "annealed":
        sp = s.source.spacing
        if dim == 2:
            combs = [np.arange(-w + sp * rng.random(), w, sp)[:, None] for _ in range(n_samples)]
        else:   # a square lattice of vertical chains at a random offset
            combs = []
            for _ in range(n_samples):
                ox, oy = sp * rng.random(2)
                gx, gy = np.meshgrid(np.arange(-w + ox, w, sp), np.arange(-w + oy, w, sp), indexing="ij")
                combs.append(np.column_stack([gx.ravel(), gy.ravel()]))
        sid = np.repeat(np.arange(n_samples), [len(c) for c in combs])
        pos = np.zeros((sid.size, dim))
        pos[:, :-1] = np.concatenate(combs)
        f = np.concatenate([np.full(len(c), F / len(c)) for c in combs])
    else:
        sid = np.arange(n_samples)
        pos = np.zeros((n_samples, dim))
        if kind == "uniform":
            pos[:, :-1] = rng.uniform(-w, w, (n_samples, dim - 1))
        f = np.full(n_samples, float(F))
    dirs = np.zeros((sid.size, dim))
    dirs[:, -1] = 1.0
    return sid, pos, dirs, f
