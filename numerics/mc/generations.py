"""The multiplication eigenvalue k of an annealed geometry by Monte Carlo power iteration.

Generation by generation: a bank of collision sites (position, incoming direction,
force); each site splits with the scene's law (``SplitLaw.children``, the object the
quadrature integrates), one child is kept with probability proportional to its force and
carries the total force of the children (branch sampling, unbiased for the force), and it
flies an exponential free path; if it stays in the box its next collision is a site of the
next generation, otherwise it is absorbed.  k_n = (force of generation n+1) / (force of
generation n); after ``skip`` generations the bank has converged to the fundamental mode
and the k_n are averaged, with the error from batches of generations (successive
generations are correlated).  The bank is resampled to a fixed size each generation
(systematic resampling by force).  This is the eigenvalue the deterministic solver computes:
the generation operator from one collision to the next.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .scene import Scene

__all__ = ["GenerationsResult", "multiplication_mc"]


@dataclass
class GenerationsResult:
    k: float
    error: float
    k_history: np.ndarray
    sites: int
    generations: int
    skip: int
    seed: int


def _inside(scene: Scene, pos: np.ndarray) -> np.ndarray:
    g = scene.geometry
    ok = (pos[:, -1] >= 0) & (pos[:, -1] <= g.height)
    if g.sides != "periodic":
        ok &= np.all(np.abs(pos[:, :-1]) <= g.width / 2, axis=1)
    return ok


def multiplication_mc(scene: Scene, sites: int = 20000, generations: int = 120, skip: int = 40,
                      batches: int = 10, seed: int = 1) -> GenerationsResult:
    """k of the scene's box or slab by power iteration (see the module docstring)."""
    if scene.medium.kind != "annealed":
        raise ValueError(f"medium.kind = {scene.medium.kind!r}: power iteration runs on the annealed medium")
    if not 0 <= skip < generations or (generations - skip) < batches:
        raise ValueError(f"generations = {generations}, skip = {skip}: need skip < generations and at least "
                         f"{batches} active generations")
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    dim, law, thm, lam = scene.geometry.dim, scene.law, scene.theta_max, scene.mean_free_path
    g = scene.geometry
    # the first bank: uniform in the box, isotropic incoming directions (any start converges)
    pos = np.empty((sites, dim))
    pos[:, :-1] = rng.uniform(-g.width / 2, g.width / 2, (sites, dim - 1))
    pos[:, -1] = rng.uniform(0, g.height, sites)
    dirs = rng.standard_normal((sites, dim))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    ks = []
    for _ in range(generations):
        w, kids = law.children(rng, dirs, thm, dim)
        tot = w.sum(axis=1)
        pick = rng.random(sites) * tot > w[:, 0]
        new_dirs = kids[np.arange(sites), pick.astype(int)]
        new_pos = pos + lam * rng.standard_exponential(sites)[:, None] * new_dirs
        if g.sides == "periodic":
            new_pos[:, :-1] = (new_pos[:, :-1] + g.width / 2) % g.width - g.width / 2
        alive = _inside(scene, new_pos)
        force = tot * alive   # the bank's force is 1 per site: k_n is the mean force carried on
        ks.append(float(force.mean()))
        # systematic resampling of the survivors by force, back to ``sites`` sites
        cdf = np.cumsum(force)
        if cdf[-1] <= 0:
            raise ArithmeticError("every chain left the box: k is 0 to the precision of this bank")
        idx = np.searchsorted(cdf, (rng.random() + np.arange(sites)) * cdf[-1] / sites, side="right")
        pos, dirs = new_pos[idx], new_dirs[idx]
    active = np.array(ks[skip:])
    means = np.array([b.mean() for b in np.array_split(active, batches)])
    return GenerationsResult(float(active.mean()), float(means.std(ddof=1) / math.sqrt(batches)), np.array(ks),
                             sites, generations, skip, seed)
