"""The box and the source: its size, walls and sides, and the initial chains.

Coordinates: x (and y in 3-D) horizontal in [-w, w], z the depth in [0, h] pointing
down; the source sits at the top centre.  Walls: 0 top, 1 bottom, then the sides
(2, 3: x = -w, +w; 4, 5: y = -w, +w in 3-D).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scene import Scene

WALL_NAMES = ("top", "bottom", "left", "right", "front", "back")


@dataclass(frozen=True)
class Box:
    dim: int
    half_width: float
    height: float
    periodic: bool

    @classmethod
    def from_scene(cls, s: Scene) -> "Box":
        g = s.geometry
        return cls(g.dim, g.width / 2, g.height, g.sides == "periodic")

    @property
    def n_walls(self) -> int:
        return 2 * self.dim


def source_chains(s: Scene, rng: np.random.Generator, n_samples: int):
    """Initial chains of ``n_samples`` samples: (sample id, position, direction, force)."""
    dim, F = s.geometry.dim, s.source.force
    kind = s.source.kind
    if kind == "two-chains":
        th = s.theta0
        sid = np.repeat(np.arange(n_samples), 2)
        sign = np.tile([1.0, -1.0], n_samples)
        dirs = np.zeros((2 * n_samples, dim))
        if dim == 2:
            dirs[:, 0] = sign * np.sin(th)
        else:  # the split plane at a random azimuth per sample
            phi = np.repeat(rng.uniform(0, 2 * np.pi, n_samples), 2)
            dirs[:, 0] = sign * np.sin(th) * np.cos(phi)
            dirs[:, 1] = sign * np.sin(th) * np.sin(phi)
        dirs[:, -1] = np.cos(th)
        f = np.full(2 * n_samples, F / (2 * np.cos(th)))
        pos = np.zeros((2 * n_samples, dim))
        return sid, pos, dirs, f
    sid = np.arange(n_samples)
    dirs = np.zeros((n_samples, dim))
    dirs[:, -1] = 1.0
    pos = np.zeros((n_samples, dim))
    if kind == "uniform":
        w = s.geometry.width / 2
        pos[:, :-1] = rng.uniform(-w, w, (n_samples, dim - 1))
    return sid, pos, dirs, np.full(n_samples, float(F))
