"""The annealed medium: the exact stochastic process behind the Boltzmann equation.

No defect positions: each chain flies an exponential free path of mean lambda, then
splits with the scene's law (``numerics.laws``, the object the quadrature integrates;
its splits are drawn in blocks by ``SplitLaw.pool``).  Branching keeps every child;
branch sampling keeps one child, chosen with probability proportional to its force, and
gives it the total force of the children (unbiased for every force-weighted tally).

The transport itself (``_transport``) is compiled: a chain's history is a sequence of
dependent steps, which a vectorized numpy version runs several times slower.  Samples are
run one after the other, each chain of a sample from a stack (depth first), each block of
``UNIT`` samples with its own random generator.  Absorbed chains are scored in the kernel
by the compiled scoring functions of ``tallies`` (the ones the frozen engine uses too);
flights, when the field tallies are on, are handed back in blocks and scored with numpy.
The engine returns raw sums; it never prints.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..jit import kernel
from ..sampling import W1, W2, child_dirs
from .geometry import Box, source_chains, wall_distance
from .scene import Scene
from .tallies import ChunkTally, close_sample, score_exit

__all__ = ["UNIT", "simulate_chunk"]

UNIT = 4096         # samples per random stream (the unit of randomness, see run.py)
# splits drawn at first for a unit; then as many as the unit's progress predicts (draws
# left over when a unit ends are wasted), at most POOL (larger pools fall out of the cache)
POOL_FIRST = 1 << 12
POOL = 1 << 14
BLOCK = 1 << 15     # flights handed to the field tallies at a time
DONE, NEED = 0, 1
SMALL = {"none": 0, "cutoff": 1, "roulette": 2}
# the scalar state of a call of _transport (an int64 array, kept between calls)
SAMPLE, STACK, POOL_AT, FLIGHTS, STARTED = range(5)
# the stack's and the source's columns: position (3), direction (3), force
SX, SY, SZ, SNX, SNY, SNZ, SF = range(7)
# the flight buffer's columns: sample, force, length, position (3), direction (3)
FL_SAMPLE, FL_FORCE, FL_LENGTH, FL_POS, FL_DIR = 0, 1, 2, 3, 6


class Walk(NamedTuple):
    """What a chain does between and at collisions."""

    planar: bool        # 2-D: directions in the x-z plane
    w: float            # half width and height of the box
    h: float
    periodic: bool      # periodic sides
    lam: float          # mean free path
    full: bool          # keep every child (else branch sampling)
    small: int          # what happens below the cutoff: SMALL
    fc: float           # cutoff, or roulette threshold
    q: float            # roulette survival probability
    cap: int            # collisions per sample at most


class Scores(NamedTuple):
    """The unit's score arrays (views into the chunk's tallies)."""

    events: np.ndarray
    capped_flag: np.ndarray
    dropped: np.ndarray
    roulette: np.ndarray
    capped: np.ndarray
    walls: np.ndarray
    row: np.ndarray
    bsum: np.ndarray
    bsumsq: np.ndarray
    integral: np.ndarray
    rows: np.ndarray
    flights: np.ndarray
    fields_on: bool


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
    flights = np.empty((BLOCK if tally.fields_on else 1, 9))
    # x, y, z of each; "dropped" has a fourth column, the sum of the dropped forces |f|
    vec = {k: np.zeros((n_samples, 4 if k == "dropped" else 3)) for k in ("dropped", "roulette", "capped")}
    walk = Walk(dim == 2, box.half_width, box.height, box.periodic, scene.mean_free_path,
                eff.branching == "full", SMALL[eff.small_forces], eff.cutoff, eff.roulette_survival, eff.max_events)
    for b, rng in enumerate(rngs):
        k0 = b * UNIT
        nb = min(UNIT, n_samples - k0)
        sid, pos, dirs, f = source_chains(scene, rng, nb)
        tally.applied(sid + k0, f[:, None] * dirs)
        starts = np.searchsorted(sid, np.arange(nb + 1)).astype(np.int64)
        src = np.zeros((sid.size, 7))
        src[:, cols], src[:, [c + SNX for c in cols]], src[:, SF] = pos, dirs, f
        st = np.zeros(5, np.int64)
        size = POOL_FIRST
        pool = law.pool(rng, size, thm, dim)
        drawn = size
        view = slice(k0, k0 + nb)
        rows = tally.bottom[view] if tally.bottom.shape[0] else tally.bottom
        scores = Scores(tally.n_events[view], tally.capped_flag[view], vec["dropped"][view], vec["roulette"][view],
                        vec["capped"][view], tally.walls[view], tally.row, tally.bottom_sum[b],
                        tally.bottom_sumsq[b], tally.bottom_integral[view], rows, flights, tally.fields_on)
        while True:
            status = _transport(rng, st, stack, starts, src, pool, walk, scores)
            _flush(tally, flights, st, cols, k0, rng)
            if status == DONE:
                break
            if st[POOL_AT] >= pool.shape[1]:
                size = _next_pool(size, drawn, int(st[SAMPLE]), nb)
                pool = law.pool(rng, size, thm, dim)
                drawn += size
                st[POOL_AT] = 0
            if st[STACK] + 2 > stack.shape[0]:
                stack = np.concatenate([stack, np.empty_like(stack)])
    for k, v in vec.items():
        tally.vec[k] += v[:, cols]
    tally.dropped_abs += vec["dropped"][:, 3]
    return tally.result()


def _next_pool(size: int, drawn: int, done: int, n: int) -> int:
    """Splits to draw next for a unit of ``n`` samples of which ``done`` are finished
    after ``drawn`` splits: 10 % over the prediction (and a little more), so that a unit
    seldom needs a further small pool; twice the last size while no sample is done."""
    if done == 0:
        return min(2 * size, POOL)
    return int(min(max(1.1 * drawn * (n - done) / done + 256, 1024), POOL))


def _flush(tally: ChunkTally, flights, st, cols, k0, rng) -> None:
    """Score the flights of the last block on the field grid; empty the buffer."""
    pc, nc = [FL_POS + c for c in cols], [FL_DIR + c for c in cols]
    fl = flights[:st[FLIGHTS]]
    if fl.shape[0]:
        tally.track(fl[:, FL_SAMPLE].astype(np.intp) + k0, fl[:, pc], fl[:, nc], fl[:, FL_FORCE],
                    fl[:, FL_LENGTH], rng)
    st[FLIGHTS] = 0


@kernel
def _transport(rng, st, stack, starts, src, pool, walk, scores):  # pragma: no cover - compiled
    """Advance the block until it is done or a resource runs out (the pool of splits, the
    flight buffer, the stack); the chain in flight is then pushed back and NEED returned,
    and the caller refills and calls again.  The state lives in ``st`` and ``stack``; it
    is kept in local variables while running (the arrays would alias every store).
    Absorbed chains are scored here (``tallies.score_exit``), each sample's bottom profile
    folded into the unit's sums when its last chain is done (``tallies.close_sample``)."""
    planar, w, h, periodic, lam, full, cap = walk.planar, walk.w, walk.h, walk.periodic, walk.lam, walk.full, walk.cap
    events, capped_flag, capped, walls, row = scores.events, scores.capped_flag, scores.capped, scores.walls, scores.row
    flights, fields_on = scores.flights, scores.fields_on
    n_samples = starts.shape[0] - 1
    k, ns, pi, nf, started = st[SAMPLE], st[STACK], st[POOL_AT], st[FLIGHTS], st[STARTED]
    npool, nfl, nstack = pool.shape[1], flights.shape[0], stack.shape[0]
    ev = events[k] if k < n_samples else 0
    status = DONE
    while k < n_samples:
        if ns == 0:
            if started:
                events[k] = ev
                close_sample(row, scores.bsum, scores.bsumsq, scores.integral, scores.rows, k)
                k += 1
                ev = 0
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
        x, y, z = stack[ns, SX], stack[ns, SY], stack[ns, SZ]
        nx, ny, nz, f = stack[ns, SNX], stack[ns, SNY], stack[ns, SNZ], stack[ns, SF]
        need = False
        while True:
            # resources for one more step: a split, a flight slot, two stack slots
            if pi >= npool or nf >= nfl or ns + 2 > nstack:
                need = True
                break
            ell = lam * rng.standard_exponential()
            xe, ye, ze = x + ell * nx, y + ell * ny, z + ell * nz
            # the distance to the wall (divisions) only for the flights that leave the box
            inside = 0.0 <= ze <= h and (periodic or (-w <= xe <= w and (planar or -w <= ye <= w)))
            if not inside:
                tw, wall = wall_distance(x, y, z, nx, ny, nz, w, h, planar, periodic)
                ell = min(ell, tw)
            if fields_on:
                flights[nf, FL_SAMPLE], flights[nf, FL_FORCE], flights[nf, FL_LENGTH] = k, f, ell
                _put3(flights, nf, FL_POS, x, y, z)
                _put3(flights, nf, FL_DIR, nx, ny, nz)
                nf += 1
            if not inside:
                xe, ye = x + ell * nx, y + ell * ny
                if periodic:   # the exit is binned where it really is, across the seam
                    xe = (xe + w) % (2 * w) - w
                    ye = (ye + w) % (2 * w) - w
                score_exit(walls[k], row, wall, xe, ye, nx, ny, nz, f, w, planar)
                break
            x, y, z = xe, ye, ze
            if periodic:
                x = (x + w) % (2 * w) - w
                y = (y + w) % (2 * w) - w
            ev += 1
            if ev > cap:
                capped[k, 0] += f * nx
                capped[k, 1] += f * ny
                capped[k, 2] += f * nz
                capped_flag[k] = True
                break
            ax, ay, az, bx, by, bz = child_dirs(nx, ny, nz, pool, pi, planar)
            w1, w2 = pool[W1, pi], pool[W2, pi]
            pi += 1
            if full:
                f2 = _small(f * w2, bx, by, bz, k, walk, rng, scores)
                if f2 > 0:
                    _push(stack, ns, x, y, z, bx, by, bz, f2)
                    ns += 1
                nx, ny, nz, f = ax, ay, az, f * w1
            else:
                tot = w1 + w2
                if rng.random() * tot > w1:
                    nx, ny, nz = bx, by, bz
                else:
                    nx, ny, nz = ax, ay, az
                f = f * tot
            f = _small(f, nx, ny, nz, k, walk, rng, scores)
            if f <= 0:
                break
        if need:
            _push(stack, ns, x, y, z, nx, ny, nz, f)
            ns += 1
            status = NEED
            break
    if k < n_samples:
        events[k] = ev
    st[SAMPLE], st[STACK], st[POOL_AT], st[FLIGHTS], st[STARTED] = k, ns, pi, nf, started
    return status


@kernel(inline="always")
def _put3(a, i, j, x, y, z):  # pragma: no cover - compiled
    a[i, j], a[i, j + 1], a[i, j + 2] = x, y, z


@kernel(inline="always")
def _push(stack, ns, x, y, z, nx, ny, nz, f):  # pragma: no cover - compiled
    _put3(stack, ns, SX, x, y, z)
    _put3(stack, ns, SNX, nx, ny, nz)
    stack[ns, SF] = f


@kernel(inline="always")
def _small(f, nx, ny, nz, k, walk, rng, scores):  # pragma: no cover - compiled
    """Cutoff (drop, booked as dropped; biased) or Russian roulette (unbiased) below fc.
    Returns the chain's force, 0 if it is gone."""
    small, fc, q, dropped, roulette = walk.small, walk.fc, walk.q, scores.dropped, scores.roulette
    if small == 0 or f >= fc:
        return f
    if small == 1:
        dropped[k, 0] += f * nx
        dropped[k, 1] += f * ny
        dropped[k, 2] += f * nz
        dropped[k, 3] += f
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
