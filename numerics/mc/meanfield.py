"""The mean-field medium: a direct-simulation Monte Carlo of the kinetic theory with merging.

The equation simulated is the one of ``theory.merging`` (docs/physics.md §9): chains fly
free paths of mean lambda as in the annealed medium; at the end of each flight the chain
reaches a defect, and the number K of *other* chains reaching the same defect is Poisson
with the local mean ``mu(r) = sigma Lambda(r)`` (size-biased: the defect of a chain that
arrives holds 1 + K chains).  K = 0: the chain splits with the scene's law.  K >= 1: the
1 + K chains merge into one along their resultant; the partners' forces are drawn from
the local population of arriving chains (in the manner of Bird's DSMC, which draws
collision partners from a cell's population), and the arriving chain carries the merged
chain on with probability 1/(1 + K), else it ends there: so each merging defect emits one
chain on average, as in the frozen network, and the expected force is conserved.

The local population is a *mean field*: ``mu`` and the partners' force vectors per cell
of a grid are fixed before the samples run, made self-consistent row by row from the
top down (:func:`prepare`): each measurement runs ``medium.mf_samples`` samples with the
current field and measures a row (``mu`` per cell from the arrivals, of which there are
``rho mu`` per unit area; partners from the arrivals recorded in that row).  The samples
of a run are then independent given the field, so seeds, chunks, workers and resume
behave as for the other engines (a run's error bars are therefore its samples' on one
field, not the field's own sampling error); the field comes from its own stream
of the run's seed, and its iteration history goes into the run's record.  Each
measurement's samples are cut into ``FIELD_PARTS`` parts, each with its own stream of
that seed (by iteration, row and part), run on the run's workers as threads (the walk
releases the GIL) and combined in part order: the field does not depend on the number of
workers.

In 3-D the walk is the same with one more coordinate (spheres: mu = pi a^2 Lambda, and the
children's plane at a uniform azimuth, as in the annealed medium), for a laterally uniform
layer only (periodic sides, a uniform load): its field is then one column of cells in
depth, which the scene enforces.  The merging statistics are per unit area of the top
there, and their angle histogram is of the direction's projection on the x-z plane.

The force ledger of a sample has one more term, the *exchange*: force handed on by chains
that end in a merge minus force received from partners.  It vanishes on average exactly
when the field is self-consistent; its mean and error are reported.
"""
from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np
from numba.np.random.random_methods import buffered_bounded_lemire_uint32

from ..bins import overlap
from ..jit import kernel
from ..sampling import W1, W2, child_dirs
from .geometry import Box, source_chains, wall_distance
from .network_stats import ANGLE_BINS, FORCE_EDGES, MAX_INCOMING, bottom_force_histogram
from .scene import Scene
from .tallies import ChunkTally, score_exit

__all__ = ["FIELD_STREAM", "UNIT", "MeanField", "cells", "field_from_grid", "prepare", "simulate_chunk"]

UNIT = 64            # samples per random stream
FIELD_STREAM = 2 ** 40   # spawn key of the field's random stream (far from any unit's)
FIELD_PARTS = 4      # parts of a field measurement (their own streams; run in parallel)
DONE, NEED = 0, 1
# the stack's columns, and the flight buffer's (fields); y and n_y last (0 in 2-D)
SX, SZ, SNX, SNZ, SF, SY, SNY = range(7)
FL_F, FL_L, FL_X, FL_Z, FL_NX, FL_NZ, FL_Y, FL_NY = range(8)
# scalar state of a call of _walk
STACK, POOL_AT, FLIGHTS, RECORDED, EVENTS, BOTTOM_N = range(6)


class MeanField(NamedTuple):
    """The field a run is built on: per cell (row-major, nz rows of nx cells) the mean
    number ``mu`` of other chains at a defect, and the force vectors of the arrivals
    measured there (all of them: a subsample's mean is biased low for a skewed force
    distribution, and that bias does not average out over a run on one field)."""

    nx: int
    nz: int
    mu: np.ndarray            # (nx nz,)
    partners: np.ndarray      # (arrivals, 3): f n_x, f n_z, f n_y (0 in 2-D), grouped by cell
    start: np.ndarray         # (nx nz + 1,) int64: cell c's are partners[start[c]:start[c+1]];
                              # none: partners copy the arriving chain
    history: tuple            # per measurement: dict of convergence numbers

    def data(self) -> dict:
        return {"mf_mu": self.mu.reshape(self.nz, self.nx),
                "mf_partners": np.diff(self.start).reshape(self.nz, self.nx)}


class Grid(NamedTuple):
    w: float
    h: float
    periodic: bool
    lam: float
    nx: int
    nz: int
    fc: float           # cutoff (0: none)
    cap: int
    slabs: int          # depth slabs of the merging statistics (0: off)
    fields_on: bool
    record: bool        # record arrivals (the measurements that build the field) ...
    rec_lo: int         # ... in cells rec_lo <= cell < rec_hi (the row being measured)
    rec_hi: int


class Scores(NamedTuple):
    walls: np.ndarray       # (walls, D) of the sample
    row: np.ndarray
    dropped: np.ndarray     # (D + 2,) of the sample: vector (x, [y,] z), chains, |f|
    exchange: np.ndarray    # (2 D,): given (x, [y,] z); received (x, [y,] z)
    capped: np.ndarray      # (D,) of the sample: force of the chains stopped by the work cap
    arrivals: np.ndarray    # (cells,) of the chunk
    ms: np.ndarray          # (8, slabs): crossing, force, split, merge, merge in, merge out, split in, -
    incoming: np.ndarray    # (MAX_INCOMING - 1,)
    angles: np.ndarray      # (2, ANGLE_BINS)
    bottom_f: np.ndarray    # forces reaching the bottom (buffer) ...
    flights: np.ndarray     # (BLOCK, 8): the FL_ columns
    rec: np.ndarray         # (cap, 4): cell, f n_x, f n_z, f n_y


def cells(scene: Scene) -> tuple[int, int]:
    """The field grid: ``medium.mf_cells`` or, at [0, 0], cells about lambda wide, one
    column when the layer is laterally uniform (periodic sides under a uniform load)."""
    nx, nz = scene.medium.mf_cells
    lam = scene.mean_free_path
    if nx == 0:
        uniform = scene.geometry.sides == "periodic" and scene.source.kind == "uniform"
        nx = 1 if uniform else max(1, round(scene.geometry.width / lam))
    if nz == 0:
        nz = max(1, round(scene.geometry.height / lam))
    return int(nx), int(nz)


def _grid(scene: Scene, nx: int, nz: int, record: range | None) -> Grid:
    box, e = Box.from_scene(scene), scene.effects
    # a field measurement keeps only its arrivals: no merging statistics (they draw no numbers)
    slabs = scene.tallies.field_cells[1] if scene.tallies.merging_stats and record is None else 0
    lo, hi = (record.start, record.stop) if record is not None else (0, 0)
    return Grid(box.half_width, box.height, box.periodic, scene.mean_free_path, nx, nz,
                e.cutoff if e.small_forces == "cutoff" else 0.0, e.max_events, slabs,
                bool(scene.tallies.fields) and record is None, record is not None, lo, hi)


def prepare(scene: Scene, seed: int, workers: int = 1) -> MeanField:
    """The self-consistent field of ``scene``, row by row in depth (module docstring).

    A plain Picard iteration of the whole field diverges: at a fixed ``mu`` the chain
    population is a linear branching process, and a field a little too low anywhere
    makes it grow exponentially with depth (too high, it dies out), so the next field
    swings the other way.  The rows are therefore made self-consistent from the top
    down: rows not yet reached keep ``mu = 1`` with partners copying the arriving chain
    (the derived fixed point, where the population neither grows nor dies and the force
    is conserved), and row i is measured ``medium.mf_iterations`` times with the rows
    above it final; from the second measurement on, ``medium.mf_damping`` of the row's last
    mu is kept (an under-relaxation: under a point load in a wide box the undamped rows
    swing between a population that grows unchecked where mu is low and one that merges
    away where it is high, docs/physics.md §9).  Each measurement's numbers go into
    ``history``: the row, the change of its measured mu from the last, the measured mu,
    and the exchange per sample (z component) with its error.

    ``workers`` threads run a measurement's ``FIELD_PARTS`` parts; the field is the same
    for any number of them.
    """
    nx, nz = cells(scene)
    n_cells = nx * nz
    mu = np.ones(n_cells)
    groups = [np.zeros((0, 3))] * n_cells
    if not scene.effects.merging:   # no partners ever: the annealed process, chain by chain
        return MeanField(nx, nz, np.zeros(n_cells), *_pack(groups), ())
    box = Box.from_scene(scene)
    dim = scene.geometry.dim
    area = (2 * box.half_width) ** (dim - 1) * box.height / n_cells   # a cell's area (3-D: volume)
    rho = scene.medium.defect_density
    history = []
    n, damping = scene.medium.mf_samples, float(scene.medium.mf_damping)
    sizes = [s for s in (n // FIELD_PARTS + (p < n % FIELD_PARTS) for p in range(FIELD_PARTS)) if s]
    # a user law's sampler is built on its first draw: build it here, not in the threads
    scene.law.pool(np.random.default_rng(0), 1, scene.theta_max, 2)
    pool = ThreadPoolExecutor(max_workers=min(workers, len(sizes))) if workers > 1 else None
    try:
        for it in range(scene.medium.mf_iterations):
            for row in range(nz):
                cols = slice(row * nx, (row + 1) * nx)
                field = MeanField(nx, nz, mu, *_pack(groups), ())
                rngs = [np.random.Generator(np.random.SFC64(np.random.SeedSequence(
                    seed, spawn_key=(FIELD_STREAM, it, row, p)))) for p in range(len(sizes))]
                args = [(scene, [r], m, field, range(cols.start, cols.stop)) for r, m in zip(rngs, sizes)]
                parts = list(pool.map(lambda a: _run(*a), args)) if pool else [_run(*a) for a in args]
                arrivals = sum(o["arrivals"] for o in parts)
                measured = arrivals[cols] / (rho * area * n)
                new_mu = measured if it == 0 else damping * mu[cols] + (1 - damping) * measured
                ex = np.concatenate([o["exchange"][:, dim - 1] for o in parts])   # z
                history.append({"row": row, "iteration": it,
                                "max_change_mu": float(np.max(np.abs(measured - mu[cols]))),
                                "mu_row_mean": float(measured.mean()), "exchange_z": float(ex.mean()),
                                "exchange_z_error": float(ex.std(ddof=1) / math.sqrt(n))})
                mu = mu.copy()
                mu[cols] = new_mu
                rec = np.concatenate([o["recorded"] for o in parts])
                cell = rec[:, 0].astype(np.int64)
                order = np.argsort(cell, kind="stable")   # stable: each cell's arrivals keep their order
                cuts = np.searchsorted(cell[order], np.arange(cols.start, cols.stop + 1))
                for c in range(cols.start, cols.stop):
                    groups[c] = rec[order[cuts[c - cols.start]:cuts[c - cols.start + 1]], 1:]
    finally:
        if pool:
            pool.shutdown()
    return MeanField(nx, nz, mu, *_pack(groups), tuple(history))


def field_from_grid(scene: Scene, x_edges: np.ndarray, z_edges: np.ndarray, mu: np.ndarray, arrivals: np.ndarray,
                    theta: np.ndarray, f: np.ndarray, partners: int = 4096, seed: int = 0) -> MeanField:
    """The field of a 2-D scene's cells taken from another solution of the same equation
    (the deterministic box's, ``numerics.transport.merging_box``), to run the DSMC on it:
    if that solution is self-consistent, so is the field, and the DSMC's exchange vanishes.

    Parameters
    ----------
    scene : a 2-D mean-field scene; its field cells (:func:`cells`) are the field's
    x_edges, z_edges : the solution's column edges (units of a, x from -w to w) and row edges
        (from the top), increasing, covering the box
    mu : (rows, columns), the mean number of other chains at a defect in each cell
    arrivals : (rows, columns, angles, force bins), the chains arriving in each cell by bin
        (any normalization: only each cell's shares are used)
    theta : angle bins (radians from the vertical, down positive, x to the right);  f : force bins
    partners : force vectors drawn per field cell from its arrivals (an integer >= 1)
    seed : the draws' seed (an integer >= 0)

    Each field cell's mu is the area average of the solution's cells over it, and its
    partners are drawn from the arrivals of the solution's cells it overlaps, weighted by
    the overlap, each at its bin's force vector: ``f sin(theta)`` along x, ``f cos(theta)`` down.
    """
    if scene.medium.kind != "mean-field" or scene.geometry.dim != 2:
        raise ValueError(f"field_from_grid takes a 2-D mean-field scene (got medium.kind = {scene.medium.kind!r}, "
                         f"geometry.dim = {scene.geometry.dim})")
    if isinstance(partners, bool) or not isinstance(partners, int) or partners < 1:
        raise ValueError(f"partners = {partners!r} is not allowed: an integer >= 1")
    x_edges, z_edges = np.asarray(x_edges, float), np.asarray(z_edges, float)
    mu, arrivals = np.asarray(mu, float), np.asarray(arrivals, float)
    shape = (z_edges.size - 1, x_edges.size - 1)
    if mu.shape != shape or arrivals.shape != shape + (len(theta), len(f)):
        raise ValueError(f"mu {mu.shape} and arrivals {arrivals.shape} are not allowed: the edges give {shape} cells, "
                         f"so {shape} and {shape + (len(theta), len(f))}")
    nx, nz = cells(scene)
    box = Box.from_scene(scene)

    ox = overlap(np.linspace(-box.half_width, box.half_width, nx + 1), x_edges[:-1], x_edges[1:])
    oz = overlap(np.linspace(0.0, box.height, nz + 1), z_edges[:-1], z_edges[1:])
    field_mu = (oz @ mu @ ox.T) / np.outer(oz.sum(axis=1), ox.sum(axis=1))
    weights = np.einsum("ab,cd,bdtf->actf", oz, ox, arrivals).reshape(nz * nx, -1)
    th = np.asarray(theta, float)[:, None]
    vec = np.stack([np.sin(th) * f, np.cos(th) * f, np.zeros((th.size, len(f)))], axis=-1).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    groups = []
    for w in weights:
        tot = w.sum()
        groups.append(vec[rng.choice(w.size, size=partners, p=w / tot)] if tot > 0 else np.zeros((0, 3)))
    return MeanField(nx, nz, field_mu.ravel(), *_pack(groups), ())


def _pack(groups: list) -> tuple[np.ndarray, np.ndarray]:
    """Per-cell arrays of force vectors as one array and the cells' offsets into it."""
    start = np.zeros(len(groups) + 1, np.int64)
    start[1:] = np.cumsum([g.shape[0] for g in groups])
    return np.concatenate(groups) if start[-1] else np.zeros((0, 3)), start


def _stack_sources(stack: np.ndarray, pos: np.ndarray, dirs: np.ndarray, f: np.ndarray) -> None:
    """A sample's source chains into the walk's stack (columns SX ... SNY; y, n_y 0 in 2-D)."""
    n, last = f.shape[0], pos.shape[1] - 1
    stack[:n, SX], stack[:n, SZ], stack[:n, SNX], stack[:n, SNZ], stack[:n, SF] = \
        pos[:, 0], pos[:, last], dirs[:, 0], dirs[:, last], f
    stack[:n, SY], stack[:n, SNY] = (pos[:, 1], dirs[:, 1]) if last == 2 else (0.0, 0.0)


def simulate_chunk(scene: Scene, rngs: list, n_samples: int, field: MeanField) -> dict:
    """``n_samples`` samples on the given field; ``rngs`` one generator per UNIT samples."""
    return _run(scene, rngs, n_samples, field, record=None)


def _run(scene: Scene, rngs: list, n_samples: int, field: MeanField, record: range | None) -> dict:
    """The samples' walks; ``record`` the cells whose arrivals are recorded (a field
    measurement, all samples as one unit) or None (a run's chunk, one stream a unit)."""
    grid = _grid(scene, field.nx, field.nz, record)
    recording = record is not None   # (an empty range is falsy: test for None)
    tally = ChunkTally(scene, n_samples, UNIT if not recording else n_samples)
    n_cells = field.nx * field.nz
    arrivals = np.zeros(n_cells)
    dim = scene.geometry.dim
    exchange = np.zeros((n_samples, 2 * dim))
    dropped = np.zeros((n_samples, dim + 2))
    slabs = max(grid.slabs, 1)
    ms = np.zeros((n_samples, 8, slabs))
    incoming = np.zeros((n_samples, MAX_INCOMING - 1))
    angles = np.zeros((n_samples, 2, ANGLE_BINS))
    bottom_hist = np.zeros((n_samples, FORCE_EDGES.size - 1))
    stack = np.empty((1024, 7))
    flights = np.empty((1 << 14 if grid.fields_on else 1, 8))
    rec = np.empty((1 << 16 if recording else 1, 4))
    bottom_f = np.empty(1 << 12)
    recorded = []
    law, thm = scene.law, scene.theta_max
    st = np.zeros(6, np.int64)
    en_mu = _exp_neg(field.mu)
    dim_tag = np.empty((0,) * dim)
    for b, rng in enumerate(rngs):
        k0 = b * UNIT if not recording else 0
        nb = min(UNIT, n_samples - k0) if not recording else n_samples
        sid, pos, dirs, f = source_chains(scene, rng, nb)
        tally.applied(sid + k0, f[:, None] * dirs)
        starts = np.searchsorted(sid, np.arange(nb + 1))
        splits = law.pool(rng, 4096, thm, dim)
        for j in range(nb):
            k = k0 + j
            c = slice(starts[j], starts[j + 1])
            if c.stop - c.start > stack.shape[0]:
                stack = np.empty((2 * (c.stop - c.start), 7))
            _stack_sources(stack, pos[c], dirs[c], f[c])
            st[:] = 0
            st[STACK] = c.stop - c.start
            while True:
                sc = Scores(tally.walls[k], tally.row, dropped[k], exchange[k], tally.vec["capped"][k], arrivals,
                            ms[k], incoming[k], angles[k], bottom_f, flights, rec)
                status = _walk(rng, st, stack, splits, field.mu, en_mu, field.partners, field.start, grid, sc,
                               dim_tag)
                if grid.fields_on and st[FLIGHTS]:
                    fl = flights[:st[FLIGHTS]]
                    xs, ns_ = ([FL_X, FL_Z], [FL_NX, FL_NZ]) if dim == 2 else ([FL_X, FL_Y, FL_Z], [FL_NX, FL_NY, FL_NZ])
                    tally.track(np.full(fl.shape[0], k), fl[:, xs], fl[:, ns_], fl[:, FL_F], fl[:, FL_L], rng)
                    st[FLIGHTS] = 0
                if recording and st[RECORDED]:
                    recorded.append(rec[:st[RECORDED]].copy())
                    st[RECORDED] = 0
                if status == DONE:
                    break
                if st[POOL_AT] >= splits.shape[1]:
                    splits = law.pool(rng, 16384, thm, dim)
                    st[POOL_AT] = 0
                if st[STACK] + 2 > stack.shape[0]:
                    stack = np.concatenate([stack, np.empty_like(stack)])
                if st[BOTTOM_N] >= bottom_f.shape[0]:
                    bottom_f = np.concatenate([bottom_f, np.empty_like(bottom_f)])
            if grid.slabs:
                bottom_hist[k] = bottom_force_histogram(bottom_f[:st[BOTTOM_N]])
            tally.n_events[k] = st[EVENTS]
            tally.capped_flag[k] = st[EVENTS] > grid.cap
            tally.close(k)
        if recording:
            break
    tally.vec["dropped"] += dropped[:, :dim]
    tally.dropped_abs += dropped[:, dim + 1]
    # the exchange closes the ledger: force handed on in merges minus force received
    tally.vec["exchange"] += exchange[:, :dim] - exchange[:, dim:]
    out = tally.result()
    out["exchange_parts"] = exchange
    out["dropped_chains"] = dropped[:, dim]
    if recording:
        out["arrivals"] = arrivals
        out["recorded"] = np.concatenate(recorded) if recorded else np.zeros((0, 4))
        return out
    out["mf_arrivals"] = arrivals[None, :]
    if grid.slabs:
        _merging_stats(out, ms, incoming, angles, bottom_hist, scene)
    return out


def _merging_stats(out, ms, incoming, angles, bottom_hist, scene) -> None:
    """The frozen engine's merging statistics (``network_stats``), per unit width or area."""
    width, h = scene.geometry.width ** (scene.geometry.dim - 1), scene.geometry.height   # 3-D: the top's area
    area = width * h / ms.shape[2]
    out["ms_crossing"], out["ms_force"] = ms[:, 0] / width, ms[:, 1] / width
    out["ms_split"], out["ms_merge"] = ms[:, 2] / area, ms[:, 3] / area
    out["ms_merge_in"], out["ms_merge_out"], out["ms_split_in"] = ms[:, 4] / area, ms[:, 5] / area, ms[:, 6] / area
    out["ms_incoming"] = incoming
    out["ms_angle_number"], out["ms_angle_force"] = angles[:, 0], angles[:, 1]
    out["ms_bottom_f"] = bottom_hist


@kernel(nogil=True)   # the field's measurements run it in threads
def _walk(rng, st, stack, splits, mu, en_mu, partners, start, g, sc, dim_tag):  # pragma: no cover - compiled
    """Run one sample's chains from the stack until it is empty (DONE) or a resource runs
    out (NEED: the chain in flight is pushed back; the caller refills and calls again).
    ``en_mu`` is exp(-mu) per cell (:func:`_exp_neg`).  In 2-D y and n_y stay 0;
    ``dim_tag`` is an empty array with D dimensions: its ndim is part of its type, so
    that 2-D is a constant of the compiled walk and its 3-D branches cost it nothing (as
    run-time tests they cost the 2-D walk 12 %)."""
    planar = dim_tag.ndim == 2
    w, h, periodic, lam, fc = g.w, g.h, g.periodic, g.lam, g.fc
    ns, pi, nf, nr, ev, nb = st[STACK], st[POOL_AT], st[FLIGHTS], st[RECORDED], st[EVENTS], st[BOTTOM_N]
    npool, nfl, nstack, nrec, nbot = splits.shape[1], sc.flights.shape[0], stack.shape[0], sc.rec.shape[0], \
        sc.bottom_f.shape[0]
    slabs = g.slabs
    last = 1 if planar else 2   # the index of z in a force vector
    status = DONE
    while ns > 0:
        ns -= 1
        x, z, nx, nz, f = stack[ns, SX], stack[ns, SZ], stack[ns, SNX], stack[ns, SNZ], stack[ns, SF]
        y, ny = stack[ns, SY], stack[ns, SNY]
        need = False
        while True:
            if pi >= npool or nf >= nfl or ns + 2 > nstack or (g.record and nr >= nrec) or nb >= nbot:
                need = True
                break
            ell = lam * rng.standard_exponential()
            xe, ye, ze = x + ell * nx, y + ell * ny, z + ell * nz
            inside = 0.0 <= ze <= h and (periodic or (-w <= xe <= w and (planar or -w <= ye <= w)))
            wall = -1
            if not inside:
                tw, wall = wall_distance(x, y, z, nx, ny, nz, w, h, planar, periodic)
                ell = min(ell, tw)
                xe, ye, ze = x + ell * nx, y + ell * ny, z + ell * nz
            if g.fields_on:
                fl = sc.flights
                fl[nf, FL_F], fl[nf, FL_L], fl[nf, FL_X], fl[nf, FL_Z], fl[nf, FL_NX], fl[nf, FL_NZ] = \
                    f, ell, x, z, nx, nz
                fl[nf, FL_Y], fl[nf, FL_NY] = y, ny
                nf += 1
            if slabs:
                _crossings(sc, z, ze, nx, nz, f, h, slabs)
            if periodic:
                xe = _wrap(xe, w)
                if not planar:
                    ye = _wrap(ye, w)
            if not inside:
                score_exit(sc.walls, sc.row, wall, xe, ye, nx, ny, nz, f, w, planar)
                if wall == 1 and slabs:
                    sc.bottom_f[nb] = f
                    nb += 1
                break
            x, y, z = xe, ye, ze
            ev += 1
            if ev > g.cap:   # over the work cap: the chain stops here, its force booked as capped
                sc.capped[0] += f * nx
                sc.capped[last] += f * nz
                if not planar:
                    sc.capped[1] += f * ny
                break
            ix = min(max(int((x + w) / (2 * w) * g.nx), 0), g.nx - 1)
            iz = min(max(int(z / h * g.nz), 0), g.nz - 1)
            cell = iz * g.nx + ix
            sc.arrivals[cell] += 1.0
            if g.record and g.rec_lo <= cell < g.rec_hi:
                sc.rec[nr, 0], sc.rec[nr, 1], sc.rec[nr, 2], sc.rec[nr, 3] = cell, f * nx, f * nz, f * ny
                nr += 1
            k = _poisson(rng, mu[cell], en_mu[cell])
            js = min(max(int(z / h * slabs), 0), slabs - 1) if slabs else 0
            if k == 0:
                if slabs:
                    sc.ms[2, js] += 1.0
                    sc.ms[6, js] += f
                ax, ay, az, bx, by, bz = child_dirs(nx, ny, nz, splits, pi, planar)
                w1, w2 = splits[W1, pi], splits[W2, pi]
                pi += 1
                f2 = f * w2
                if f2 >= fc:
                    stack[ns, SX], stack[ns, SZ], stack[ns, SNX], stack[ns, SNZ], stack[ns, SF] = x, z, bx, bz, f2
                    stack[ns, SY], stack[ns, SNY] = y, by
                    ns += 1
                else:
                    _drop(sc.dropped, f2, bx, by, bz, last)
                nx, ny, nz, f = ax, ay, az, f * w1
            else:
                if slabs:   # this arrival stands for 1/(1 + k) of a merging defect
                    share = 1.0 / (k + 1)
                    sc.ms[3, js] += share
                    sc.incoming[min(k + 1, MAX_INCOMING) - 2] += share
                if rng.random() * (k + 1) >= 1.0:
                    sc.exchange[0] += f * nx    # handed on to the defect's carrier
                    sc.exchange[last] += f * nz
                    if not planar:
                        sc.exchange[1] += f * ny
                    break
                rx, ry, rz, tot = f * nx, f * ny, f * nz, f
                p0, npart = start[cell], start[cell + 1] - start[cell]
                for _ in range(k):
                    if npart > 0:
                        j = p0 + _pick(rng, npart)
                        px, pz, py = partners[j, 0], partners[j, 1], partners[j, 2]
                    else:   # no population measured yet: a copy of the arriving chain
                        px, py, pz = f * nx, f * ny, f * nz
                    rx += px
                    rz += pz
                    sc.exchange[last + 1] += px
                    sc.exchange[2 * last + 1] += pz
                    if planar:
                        tot += math.hypot(px, pz)
                    else:
                        ry += py
                        tot += math.sqrt(px * px + py * py + pz * pz)
                        sc.exchange[4] += py
                f = math.hypot(rx, rz) if planar else math.sqrt(rx * rx + ry * ry + rz * rz)
                if slabs:   # the carrier books its defect: what arrived, what leaves
                    sc.ms[4, js] += tot
                    sc.ms[5, js] += f
                if f <= 0.0:
                    break
                nx, ny, nz = rx / f, ry / f, rz / f
            if f < fc:
                _drop(sc.dropped, f, nx, ny, nz, last)
                break
        if need:
            stack[ns, SX], stack[ns, SZ], stack[ns, SNX], stack[ns, SNZ], stack[ns, SF] = x, z, nx, nz, f
            stack[ns, SY], stack[ns, SNY] = y, ny
            ns += 1
            status = NEED
            break
    st[STACK], st[POOL_AT], st[FLIGHTS], st[RECORDED], st[EVENTS], st[BOTTOM_N] = ns, pi, nf, nr, ev, nb
    return status


@kernel
def _exp_neg(mu):  # pragma: no cover - compiled
    """exp(-mu) elementwise, by the compiled exp that numpy's Poisson draw in a kernel uses
    (numpy's own vectorized exp may differ from it in the last bit)."""
    out = np.empty(mu.shape[0])
    for i in range(mu.shape[0]):
        out[i] = np.exp(-mu[i])
    return out


@kernel(inline="always")
def _poisson(rng, m, en):  # pragma: no cover - compiled
    """``rng.poisson(m)`` (0 for m <= 0), draw for draw, given ``en`` = exp(-m): below
    m = 10 numpy's multiplication method, whose exp(-m) is otherwise recomputed per draw."""
    if m >= 10.0:
        return rng.poisson(m)
    if not m > 0.0:
        return 0
    k, prod = 0, rng.random()
    while prod > en:
        k += 1
        prod *= rng.random()
    return k


@kernel(inline="always")
def _pick(rng, n):  # pragma: no cover - compiled
    """``rng.integers(0, n)``, draw for draw, without its one-element array (a heap
    allocation per draw, 8 times the cost): numpy's bounded Lemire draw, called directly."""
    if n == 1:
        return 0
    if n - 1 >= 0xFFFFFFFF:
        return rng.integers(0, n)
    return np.int64(buffered_bounded_lemire_uint32(rng.bit_generator, np.uint32(n - 1)))


@kernel(inline="always")
def _wrap(v, w):  # pragma: no cover - compiled
    """v brought back into [-w, w) across a periodic side; % calls a helper, so only for
    a flight that crosses one."""
    u = v + w
    if u < 0.0 or u >= 2 * w:
        u = u % (2 * w)
    return u - w


@kernel(inline="always")
def _drop(dropped, f, nx, ny, nz, last):  # pragma: no cover - compiled
    """Book a chain dropped by the cutoff: its force vector, one chain, its |f| (``last``:
    the index of z, 1 in 2-D, 2 in 3-D)."""
    dropped[0] += f * nx
    if last == 2:
        dropped[1] += f * ny
    dropped[last] += f * nz
    dropped[last + 1] += 1.0
    dropped[last + 2] += f


@kernel
def _crossings(sc, z0, z1, nx, nz, f, h, slabs):  # pragma: no cover - compiled
    """Book a flight from depth z0 to z1 on the mid-planes of the depth slabs it crosses
    (and, at the middle plane, its direction)."""
    lo, hi = min(z0, z1), max(z0, z1)
    j = int(math.floor(lo * slabs / h - 0.5)) + 1
    j = max(j, 0)
    while j < slabs:
        plane = (j + 0.5) * h / slabs
        if plane > hi:
            break
        if plane > lo:
            sc.ms[0, j] += 1.0
            sc.ms[1, j] += f
            if j == slabs // 2:
                b = min(int((math.atan2(nx, nz) + math.pi) / (2 * math.pi) * ANGLE_BINS), ANGLE_BINS - 1)
                sc.angles[0, b] += 1.0
                sc.angles[1, b] += f
        j += 1
