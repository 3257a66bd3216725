"""The annealed medium: the exact stochastic process behind the Boltzmann equation.

No defect positions: each chain flies an exponential free path of mean lambda, then
splits with the scene's law (``numerics.laws``, the object the quadrature integrates).
Branching keeps every child; branch sampling keeps one child, chosen with probability
proportional to its force, and gives it the total force of the children (unbiased for
every force-weighted tally).  A chunk of samples is advanced together, generation by
generation, in numpy.  The engine returns raw sums (``tallies.ChunkTally.result()``); it never
prints.
"""
from __future__ import annotations

import numpy as np

from .geometry import Box, source_chains
from .scene import Scene
from .tallies import ChunkTally


def simulate_chunk(scene: Scene, rng: np.random.Generator, n_samples: int) -> dict:
    """Run ``n_samples`` independent samples of the annealed medium.

    Returns
    -------
    dict of numpy arrays: the chunk's raw sums (see ``tallies.ChunkTally.result``).
    """
    box = Box.from_scene(scene)
    law, thm, dim = scene.law, scene.theta_max, scene.geometry.dim
    lam = scene.mean_free_path
    eff = scene.effects
    tally = ChunkTally(scene, n_samples)
    sid, pos, dirs, f = source_chains(scene, rng, n_samples)
    tally.applied(sid, f[:, None] * dirs)
    events = np.zeros(n_samples, np.int64)
    while sid.size:
        ell = lam * rng.standard_exponential(sid.size)
        t_wall, wall = box.distance_to_wall(pos, dirs)
        hit = ell >= t_wall
        if tally.fields_on:
            tally.track(sid, pos, dirs, f, np.minimum(ell, t_wall), rng)
        if np.any(hit):
            end = pos[hit] + t_wall[hit, None] * dirs[hit]
            tally.absorbed(sid[hit], wall[hit], end, dirs[hit], f[hit])
        keep = ~hit
        sid, pos, dirs, f, ell = sid[keep], pos[keep], dirs[keep], f[keep], ell[keep]
        if not sid.size:
            break
        pos = box.wrap(pos + ell[:, None] * dirs)
        events += np.bincount(sid, minlength=n_samples)
        over = events[sid] > eff.max_events
        if np.any(over):
            tally.capped(sid[over], f[over, None] * dirs[over])
            ok = ~over
            sid, pos, dirs, f = sid[ok], pos[ok], dirs[ok], f[ok]
            if not sid.size:
                break
        w, kids = law.children(rng, dirs, thm, dim)
        if eff.branching == "full":
            sid = np.repeat(sid, 2)
            pos = np.repeat(pos, 2, axis=0)
            f = (f[:, None] * w).reshape(-1)
            dirs = kids.reshape(-1, dim)
        else:
            tot = w.sum(axis=1)
            pick = (rng.random(sid.size) * tot > w[:, 0]).astype(np.intp)
            dirs = kids[np.arange(sid.size), pick]
            f = f * tot
        sid, pos, dirs, f = _small_forces(scene, rng, tally, sid, pos, dirs, f)
    tally.events(events)
    return tally.result()


def _small_forces(scene, rng, tally, sid, pos, dirs, f):
    """Cutoff (drop, biased) or Russian roulette (unbiased) below the threshold."""
    eff = scene.effects
    if eff.small_forces == "none":
        return sid, pos, dirs, f
    low = f < eff.cutoff
    if not np.any(low):
        return sid, pos, dirs, f
    if eff.small_forces == "cutoff":
        tally.dropped(sid[low], f[low, None] * dirs[low])
        keep = ~low
        return sid[keep], pos[keep], dirs[keep], f[keep]
    q = eff.roulette_survival
    survive = rng.random(sid.size) < q
    killed = low & ~survive
    boosted = low & survive
    tally.roulette(sid[killed], f[killed, None] * dirs[killed],
                   sid[boosted], (f[boosted] * (1 / q - 1))[:, None] * dirs[boosted])
    f = np.where(boosted, f / q, f)
    keep = ~killed
    return sid[keep], pos[keep], dirs[keep], f[keep]
