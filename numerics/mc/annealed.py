"""The annealed medium: the exact stochastic process behind the Boltzmann equation.

No defect positions: each chain flies an exponential free path of mean lambda, then
splits with the scene's law (``numerics.laws``, the object the quadrature integrates;
its splits are drawn in blocks by ``SplitLaw.pool``).  Branching keeps every child;
branch sampling keeps one child, chosen with probability proportional to its force, and
gives it the total force of the children (unbiased for every force-weighted tally).

The transport itself (``_transport``) is compiled with numba: a chain's history is a
sequence of dependent steps, and a vectorized numpy version measured 1.4 million
collisions per second against the 8 million asked for.  Samples are run one after the
other, each chain of a sample from a stack (depth first), each block of ``UNIT``
samples with its own random generator; absorbed chains and flights are handed back in blocks to the tallies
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

UNIT = 1024         # samples per random stream (the unit of randomness, see run.py)
POOL_FIRST = 1 << 12    # splits drawn at first for a unit; doubled at each refill ...
POOL = 1 << 16          # ... up to this
BLOCK = 1 << 15     # absorbed chains (and flights) handed to the tallies at a time
DONE, NEED = 0, 1
SMALL = {"none": 0, "cutoff": 1, "roulette": 2}


def simulate_chunk(scene: Scene, rngs: list, n_samples: int) -> dict:
    """Run ``n_samples`` independent samples of the annealed medium.

    ``rngs`` holds one generator per block of ``UNIT`` samples (the unit of randomness,
    see ``run.py``), so the numbers do not depend on how samples are grouped in chunks.

    Returns
    -------
    dict of numpy arrays: the chunk's raw sums (see ``tallies.ChunkTally.result``).
    """
    box = Box.from_scene(scene)
    law, thm, dim = scene.law, scene.theta_max, scene.geometry.dim
    eff = scene.effects
    tally = ChunkTally(scene, n_samples, UNIT)
    # the kernel works with 3-vectors (x, y, z); a 2-D chain has y = n_y = 0
    cols = [0, 2] if dim == 2 else [0, 1, 2]
    stack = np.empty((1024, 7))
    absorbed = np.empty((BLOCK, 9))
    flights = np.empty((BLOCK if tally.fields_on else 1, 9))
    vec = {k: np.zeros((n_samples, 3)) for k in ("dropped", "roulette", "capped")}
    small = SMALL[eff.small_forces]
    for b, rng in enumerate(rngs):
        k0 = b * UNIT
        nb = min(UNIT, n_samples - k0)
        sid, pos, dirs, f = source_chains(scene, rng, nb)
        tally.applied(sid + k0, f[:, None] * dirs)
        starts = np.searchsorted(sid, np.arange(nb + 1)).astype(np.int64)
        src = np.zeros((sid.size, 7))
        src[:, cols], src[:, [c + 3 for c in cols]], src[:, 6] = pos, dirs, f
        # 0 sample, 1 stack size, 2 pool index, 3 absorbed, 4 flights, 5 sample started
        st = np.zeros(6, np.int64)
        size = POOL_FIRST
        pool = law.pool(rng, size, thm, dim)
        view = slice(k0, k0 + nb)
        while True:
            status = _transport(rng, st, stack, starts, src, pool, dim == 2, box.half_width, box.height,
                                box.periodic, scene.mean_free_path, eff.branching == "full", small, eff.cutoff,
                                eff.roulette_survival, eff.max_events, tally.n_events[view],
                                tally.capped_flag[view], vec["dropped"][view], vec["roulette"][view],
                                vec["capped"][view], absorbed, flights, tally.fields_on)
            _flush(tally, absorbed, flights, st, cols, k0, rng)
            if status == DONE:
                break
            if st[2] >= pool.shape[1]:
                size = min(2 * size, POOL)
                pool = law.pool(rng, size, thm, dim)
                st[2] = 0
            if st[1] + 2 > stack.shape[0]:
                stack = np.concatenate([stack, np.empty_like(stack)])
    for k, v in vec.items():
        tally.vec[k] += v[:, cols]
    return tally.result()


def _flush(tally: ChunkTally, absorbed, flights, st, cols, k0, rng) -> None:
    """Score the absorbed chains and the flights of the last block; empty the buffers.
    Rows: sample, wall (or force), force (or length), position (3), direction (3)."""
    pc, nc = [3 + c for c in cols], [6 + c for c in cols]
    a = absorbed[:st[3]]
    if a.shape[0]:
        tally.absorbed(a[:, 0].astype(np.intp) + k0, a[:, 1].astype(np.intp), a[:, pc], a[:, nc], a[:, 2])
    fl = flights[:st[4]]
    if fl.shape[0]:
        tally.track(fl[:, 0].astype(np.intp) + k0, fl[:, pc], fl[:, nc], fl[:, 1], fl[:, 2], rng)
    st[3] = st[4] = 0


@numba.njit(cache=True, inline="always")
def _wall(x, y, z, nx, ny, nz, w, h, planar, periodic):  # pragma: no cover - compiled
    """Distance along n to the first absorbing wall, and which: 0 top, 1 bottom, then
    2, 3 (x = -w, +w) and 4, 5 (y = -w, +w) unless the sides are periodic."""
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


@numba.njit(cache=True)
def _transport(rng, st, stack, starts, src, pool, planar, w, h, periodic, lam, full, small, fc, q, cap,
               events, capped_flag, dropped, roulette, capped, absorbed, flights, fields_on):  # pragma: no cover
    """Advance the chunk until it is done or a resource runs out (the pool of splits, a
    buffer, the stack); the chain in flight is then pushed back and NEED returned, and
    the caller refills and calls again.  The state lives in ``st`` and ``stack``; it is
    kept in local variables while running (the arrays would alias every store)."""
    n_samples = starts.shape[0] - 1
    k, ns, pi, na, nf, started = st[0], st[1], st[2], st[3], st[4], st[5]
    npool, nabs, nfl, nstack = pool.shape[1], absorbed.shape[0], flights.shape[0], stack.shape[0]
    status = DONE
    while k < n_samples:
        if ns == 0:
            if started:
                k += 1
                started = 0
                continue
            if ns + starts[k + 1] - starts[k] + 2 > nstack:
                status = NEED
                break
            for i in range(starts[k], starts[k + 1]):
                for j in range(7):
                    stack[ns, j] = src[i, j]
                ns += 1
            started = 1
            continue
        ns -= 1
        x, y, z = stack[ns, 0], stack[ns, 1], stack[ns, 2]
        nx, ny, nz, f = stack[ns, 3], stack[ns, 4], stack[ns, 5], stack[ns, 6]
        need = False
        while True:
            # resources for one more step: a split, a buffer slot each, two stack slots
            if pi >= npool or na >= nabs or nf >= nfl or ns + 2 > nstack:
                need = True
                break
            ell = lam * rng.standard_exponential()
            tw, wall = _wall(x, y, z, nx, ny, nz, w, h, planar, periodic)
            if fields_on:
                flights[nf, 0], flights[nf, 1], flights[nf, 2] = k, f, min(ell, tw)
                flights[nf, 3], flights[nf, 4], flights[nf, 5] = x, y, z
                flights[nf, 6], flights[nf, 7], flights[nf, 8] = nx, ny, nz
                nf += 1
            if ell >= tw:
                absorbed[na, 0], absorbed[na, 1], absorbed[na, 2] = k, wall, f
                absorbed[na, 3], absorbed[na, 4], absorbed[na, 5] = x + tw * nx, y + tw * ny, z + tw * nz
                absorbed[na, 6], absorbed[na, 7], absorbed[na, 8] = nx, ny, nz
                na += 1
                break
            x, y, z = x + ell * nx, y + ell * ny, z + ell * nz
            if periodic:
                x = (x + w) % (2 * w) - w
                y = (y + w) % (2 * w) - w
            events[k] += 1
            if events[k] > cap:
                capped[k, 0] += f * nx
                capped[k, 1] += f * ny
                capped[k, 2] += f * nz
                capped_flag[k] = True
                break
            ax, ay, az, bx, by, bz = child_dirs(nx, ny, nz, pool, pi, planar)
            w1, w2 = pool[4, pi], pool[5, pi]
            pi += 1
            if full:
                f2 = _small(f * w2, bx, by, bz, k, small, fc, q, rng, dropped, roulette)
                if f2 > 0:
                    stack[ns, 0], stack[ns, 1], stack[ns, 2] = x, y, z
                    stack[ns, 3], stack[ns, 4], stack[ns, 5], stack[ns, 6] = bx, by, bz, f2
                    ns += 1
                nx, ny, nz, f = ax, ay, az, f * w1
            else:
                tot = w1 + w2
                if rng.random() * tot > w1:
                    nx, ny, nz = bx, by, bz
                else:
                    nx, ny, nz = ax, ay, az
                f = f * tot
            f = _small(f, nx, ny, nz, k, small, fc, q, rng, dropped, roulette)
            if f <= 0:
                break
        if need:
            stack[ns, 0], stack[ns, 1], stack[ns, 2] = x, y, z
            stack[ns, 3], stack[ns, 4], stack[ns, 5], stack[ns, 6] = nx, ny, nz, f
            ns += 1
            status = NEED
            break
    st[0], st[1], st[2], st[3], st[4], st[5] = k, ns, pi, na, nf, started
    return status


@numba.njit(cache=True, inline="always")
def _small(f, nx, ny, nz, k, small, fc, q, rng, dropped, roulette):  # pragma: no cover - compiled
    """Cutoff (drop, booked as dropped; biased) or Russian roulette (unbiased) below fc.
    Returns the chain's force, 0 if it is gone."""
    if small == 0 or f >= fc:
        return f
    if small == 1:
        dropped[k, 0] += f * nx
        dropped[k, 1] += f * ny
        dropped[k, 2] += f * nz
        return 0.0
    if rng.random() < q:
        g = f * (1 / q - 1)
        roulette[k, 0] -= g * nx
        roulette[k, 1] -= g * ny
        roulette[k, 2] -= g * nz
        return f / q
    roulette[k, 0] += f * nx
    roulette[k, 1] += f * ny
    roulette[k, 2] += f * nz
    return 0.0
