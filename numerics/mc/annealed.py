"""The annealed medium: the exact stochastic process behind the Boltzmann equation.

No defect positions: each chain flies an exponential free path of mean lambda, then
splits with the scene's law (``numerics.laws``, the object the quadrature integrates;
its splits are drawn in blocks by ``SplitLaw.pool``).  Branching keeps every child;
branch sampling keeps one child, chosen with probability proportional to its force, and
gives it the total force of the children (unbiased for every force-weighted tally).

The transport itself (``_transport``) is compiled with numba: a chain's history is a
sequence of dependent steps, and a vectorized numpy version measured 1.4 million
collisions per second against the 8 million asked for.  Samples are run one after the
other, each chain of a sample from a stack (depth first), with the chunk's random
generator; absorbed chains and flights are handed back in blocks to the tallies
(``tallies.ChunkTally``), which score them with numpy.  The engine returns raw sums; it
never prints.
"""
from __future__ import annotations

import numba
import numpy as np

from ..laws import child_dirs
from .geometry import Box, source_chains
from .scene import Scene
from .tallies import ChunkTally

POOL = 1 << 16      # splits drawn per block
BLOCK = 1 << 15     # absorbed chains (and flights) handed to the tallies per block
DONE, NEED = 0, 1
SMALL = {"none": 0, "cutoff": 1, "roulette": 2}


def simulate_chunk(scene: Scene, rng: np.random.Generator, n_samples: int) -> dict:
    """Run ``n_samples`` independent samples of the annealed medium.

    Returns
    -------
    dict of numpy arrays: the chunk's raw sums (see ``tallies.ChunkTally.result``).
    """
    box = Box.from_scene(scene)
    law, thm, dim = scene.law, scene.theta_max, scene.geometry.dim
    eff = scene.effects
    tally = ChunkTally(scene, n_samples)
    sid, pos, dirs, f = source_chains(scene, rng, n_samples)
    tally.applied(sid, f[:, None] * dirs)
    starts = np.searchsorted(sid, np.arange(n_samples + 1)).astype(np.int64)
    src = np.ascontiguousarray(np.concatenate([pos, dirs, f[:, None]], axis=1))
    width = 2 * dim + 1
    stack = np.empty((1024, width))
    absorbed = np.empty((BLOCK, 3 + 2 * dim))
    flights = np.empty((BLOCK if tally.fields_on else 1, 3 + 2 * dim))
    # 0 sample, 1 stack size, 2 pool index, 3 absorbed, 4 flights, 5 sample started
    st = np.zeros(6, np.int64)
    pool = law.pool(rng, POOL, thm, dim)
    small = SMALL[eff.small_forces]
    vec = tally.vec
    while True:
        status = _transport(rng, st, stack, starts, src, pool, dim, box.half_width, box.height, box.periodic,
                            scene.mean_free_path, eff.branching == "full", small, eff.cutoff,
                            eff.roulette_survival, eff.max_events, tally.n_events, tally.capped_flag,
                            vec["dropped"], vec["roulette"], vec["capped"], absorbed, flights, tally.fields_on)
        _flush(tally, absorbed, flights, st, dim, rng)
        if status == DONE:
            break
        if st[2] >= pool.shape[0]:
            pool = law.pool(rng, POOL, thm, dim)
            st[2] = 0
        if st[1] + 2 > stack.shape[0]:
            stack = np.concatenate([stack, np.empty_like(stack)])
    return tally.result()


def _flush(tally: ChunkTally, absorbed, flights, st, dim, rng) -> None:
    """Score the absorbed chains and the flights of the last block; empty the buffers."""
    a = absorbed[:st[3]]
    if a.shape[0]:
        tally.absorbed(a[:, 0].astype(np.intp), a[:, 1].astype(np.intp), a[:, 3:3 + dim],
                       a[:, 3 + dim:], a[:, 2])
    fl = flights[:st[4]]
    if fl.shape[0]:
        tally.track(fl[:, 0].astype(np.intp), fl[:, 3:3 + dim], fl[:, 3 + dim:], fl[:, 1], fl[:, 2], rng)
    st[3] = st[4] = 0


@numba.njit(cache=True, inline="always")
def _wall(x, n, w, h, periodic):  # pragma: no cover - compiled
    """Distance along n to the first absorbing wall, and which: 0 top, 1 bottom, then
    2, 3 (x = -w, +w) and 4, 5 (y = -w, +w) unless the sides are periodic."""
    dim = x.shape[0]
    tw, wall = 1e300, -1
    nz, z = n[dim - 1], x[dim - 1]
    if nz < 0:
        tw, wall = -z / nz, 0
    elif nz > 0:
        tw, wall = (h - z) / nz, 1
    if not periodic:
        for k in range(dim - 1):
            if n[k] < 0:
                t = (-w - x[k]) / n[k]
            elif n[k] > 0:
                t = (w - x[k]) / n[k]
            else:
                continue
            if t < tw:
                tw, wall = t, 2 + 2 * k + (1 if n[k] > 0 else 0)
    return max(tw, 0.0), wall


@numba.njit(cache=True)
def _transport(rng, st, stack, starts, src, pool, dim, w, h, periodic, lam, full, small, fc, q, cap,
               events, capped_flag, dropped, roulette, capped, absorbed, flights, fields_on):  # pragma: no cover
    """Advance the chunk until it is done or a resource runs out (the pool of splits, a
    buffer, the stack); the chain in flight is then pushed back and NEED returned, and
    the caller refills and calls again.  The state lives in ``st`` and ``stack``."""
    n_samples = starts.shape[0] - 1
    x = np.empty(dim)
    n = np.empty(dim)
    kids = np.empty((2, dim))
    while True:
        k = st[0]
        if k >= n_samples:
            return DONE
        if st[1] == 0:
            if st[5] == 1:
                st[0] += 1
                st[5] = 0
                continue
            if st[1] + starts[k + 1] - starts[k] + 2 > stack.shape[0]:
                return NEED
            for i in range(starts[k], starts[k + 1]):
                for j in range(2 * dim + 1):
                    stack[st[1], j] = src[i, j]
                st[1] += 1
            st[5] = 1
            continue
        st[1] -= 1
        top = st[1]
        for j in range(dim):
            x[j], n[j] = stack[top, j], stack[top, dim + j]
        f = stack[top, 2 * dim]
        while True:
            # resources for one more step: a split, a buffer slot each, two stack slots
            if (st[2] >= pool.shape[0] or st[3] >= absorbed.shape[0] or st[4] >= flights.shape[0]
                    or st[1] + 2 > stack.shape[0]):
                _push(stack, st, x, n, f, dim)
                return NEED
            ell = lam * rng.standard_exponential()
            tw, wall = _wall(x, n, w, h, periodic)
            if fields_on:
                b = st[4]
                flights[b, 0], flights[b, 1], flights[b, 2] = k, f, min(ell, tw)
                for j in range(dim):
                    flights[b, 3 + j], flights[b, 3 + dim + j] = x[j], n[j]
                st[4] = b + 1
            if ell >= tw:
                b = st[3]
                absorbed[b, 0], absorbed[b, 1], absorbed[b, 2] = k, wall, f
                for j in range(dim):
                    absorbed[b, 3 + j], absorbed[b, 3 + dim + j] = x[j] + tw * n[j], n[j]
                st[3] = b + 1
                break
            for j in range(dim):
                x[j] += ell * n[j]
            if periodic:
                for j in range(dim - 1):
                    x[j] = (x[j] + w) % (2 * w) - w
            events[k] += 1
            if events[k] > cap:
                for j in range(dim):
                    capped[k, j] += f * n[j]
                capped_flag[k] = True
                break
            i = st[2]
            st[2] = i + 1
            child_dirs(n, pool, i, kids)
            w1, w2 = pool[i, 4], pool[i, 5]
            if full:
                f2 = _small(f * w2, kids, 1, k, small, fc, q, rng, dropped, roulette, dim)
                if f2 > 0:
                    s = st[1]
                    for j in range(dim):
                        stack[s, j], stack[s, dim + j] = x[j], kids[1, j]
                    stack[s, 2 * dim] = f2
                    st[1] = s + 1
                f = f * w1
                pick = 0
            else:
                tot = w1 + w2
                pick = 1 if rng.random() * tot > w1 else 0
                f = f * tot
            for j in range(dim):
                n[j] = kids[pick, j]
            f = _small(f, kids, pick, k, small, fc, q, rng, dropped, roulette, dim)
            if f <= 0:
                break


@numba.njit(cache=True, inline="always")
def _push(stack, st, x, n, f, dim):  # pragma: no cover - compiled
    r = stack[st[1]]
    for j in range(dim):
        r[j], r[dim + j] = x[j], n[j]
    r[2 * dim] = f
    st[1] += 1


@numba.njit(cache=True, inline="always")
def _small(f, kids, c, k, small, fc, q, rng, dropped, roulette, dim):  # pragma: no cover - compiled
    """Cutoff (drop, booked as dropped; biased) or Russian roulette (unbiased) below fc,
    for child c of ``kids``.  Returns the chain's force, 0 if it is gone."""
    if small == 0 or f >= fc:
        return f
    if small == 1:
        for j in range(dim):
            dropped[k, j] += f * kids[c, j]
        return 0.0
    if rng.random() < q:
        for j in range(dim):
            roulette[k, j] -= f * (1 / q - 1) * kids[c, j]
        return f / q
    for j in range(dim):
        roulette[k, j] += f * kids[c, j]
    return 0.0
