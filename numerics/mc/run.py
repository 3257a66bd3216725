"""Runs: chunks, seeds, executors and checkpoints; the engines hold no I/O.

Randomness is fixed per *unit* of samples, not per chunk: unit ``j`` (one sample of a
frozen medium, ``annealed.UNIT`` = 4096 samples of an annealed one) draws from
``SeedSequence(seed, spawn_key=(j,))`` (bit generator SFC64); a chunk (the unit of
work and of checkpoints) is a whole number of units, and chunk results are reduced in
order.  So the same seed gives the same numbers bit for bit whatever the number of
workers and the chunk size.  Each finished chunk is saved at once with its checksum
(``store.RunStore``), and ``resume`` runs only the chunks that are missing or damaged.

A worker process that dies (killed, out of memory) breaks a ``ProcessPoolExecutor``; the
chunks it had not finished are then resubmitted on a fresh pool, at most
``POOL_RESTARTS`` times, and the result is the same as an uninterrupted run's (the
randomness belongs to the chunk, not to the worker).  After that the run stops with a
:class:`WorkerLost` error that says how many chunks are saved and that ``--resume``
finishes it.
"""
from __future__ import annotations

import math
import multiprocessing
import os
import sys
import time
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chainsplit import __version__

from . import network_stats, tallies
from .scene import Scene, from_dict
from .store import RunStore

__all__ = ["DEFAULT_CHUNK", "POOL_RESTARTS", "RunResult", "WorkerLost", "default_chunk", "run"]

#: samples per chunk (the unit of work and of checkpoints), by medium, at most
DEFAULT_CHUNK = {"annealed": 16384, "frozen": 4, "mean-field": 256}
#: how many times a broken process pool is replaced before the run gives up
POOL_RESTARTS = 2


class WorkerLost(RuntimeError):
    """Worker processes kept dying; what was finished is saved and ``--resume`` goes on."""


def engine(scene: Scene):
    """The engine module of the scene's medium (``simulate_chunk`` and ``UNIT``)."""
    if scene.medium.kind == "annealed":
        from . import annealed
        return annealed
    if scene.medium.kind == "mean-field":
        from . import meanfield
        return meanfield
    from . import frozen
    return frozen


def default_chunk(kind: str, unit: int, samples: int, workers: int) -> int:
    """Samples per chunk: ``DEFAULT_CHUNK[kind]``, or fewer (whole units) when a run has
    fewer chunks than workers, so that every worker gets one (8192 annealed samples on 2
    workers were one chunk of 16384, run by one of them).  The chunk changes how the work
    is cut and saved, never the numbers (module docstring)."""
    chunk = DEFAULT_CHUNK[kind]
    if samples < workers * chunk:
        units = math.ceil(samples / unit)
        chunk = unit * max(1, math.ceil(units / workers))
    return min(chunk, DEFAULT_CHUNK[kind])


def _chunk_task(scene_dict: dict, entropy: int, index: int, n: int, chunk: int,
                field=None) -> tuple[int, dict, float]:
    """Chunk ``index`` (samples index*chunk ...) in a worker process (top level, so it pickles);
    ``field``: what the engine prepared for the whole run (the mean-field medium's field)."""
    _fault_in_worker(index)
    scene = from_dict(scene_dict, scene_dict.get("name", "scene"))
    eng = engine(scene)
    first = index * chunk // eng.UNIT
    # SFC64: the fastest of numpy's bit generators here; its 64-bit counter keeps distinct
    # streams apart for at least 2^64 draws (numpy's documentation), far beyond any run
    rngs = [np.random.Generator(np.random.SFC64(np.random.SeedSequence(entropy, spawn_key=(j,))))
            for j in range(first, first + math.ceil(n / eng.UNIT))]
    t0 = time.perf_counter()
    res = eng.simulate_chunk(scene, rngs, n) if field is None else eng.simulate_chunk(scene, rngs, n, field)
    return index, res, time.perf_counter() - t0


def _fault_in_worker(index: int) -> None:
    """Fault injection for the reliability tests: ``CHAINSPLIT_FAULT_KILL_WORKER = "i"``
    kills the worker process that starts chunk i (every time), ``"i,marker"`` only while
    the file ``marker`` does not exist (so only once).  Never set in normal use."""
    spec = os.environ.get("CHAINSPLIT_FAULT_KILL_WORKER")
    if not spec or multiprocessing.parent_process() is None:   # only in a worker process
        return
    i, _, marker = spec.partition(",")
    if int(i) == index and not (marker and os.path.exists(marker)):
        if marker:
            Path(marker).touch()
        os._exit(70)



@dataclass
class RunResult:
    """A finished run: its scene, seed and sizes, and the tallies, read by name.

    ``data`` holds the raw tallies (their layout is ``tallies``' business); use the
    methods to read them.
    """

    scene: Scene
    seed: int
    samples: int
    chunk: int
    data: dict
    wall_seconds: float
    cpu_seconds: float
    #: chunks found on disk but recomputed on resume, with the reason ({index: why})
    recomputed: dict | None = None
    #: how many times a broken process pool was replaced
    pool_restarts: int = 0
    #: the mean-field medium's field measurements, row by row (one dict each), else None
    field_history: tuple | None = None

    def summary(self) -> dict:
        """The JSON record of the run (the CLI prints it with --json)."""
        out = {"scene": self.scene.to_dict(), "seed": self.seed, "samples": self.samples,
               "chunk": self.chunk, "version": __version__,
               "wall_seconds": round(self.wall_seconds, 4),
               "engine_seconds": round(self.cpu_seconds, 4)}
        if self.recomputed:
            out["recomputed_chunks"] = {str(i): why for i, why in sorted(self.recomputed.items())}
        if self.pool_restarts:
            out["pool_restarts"] = self.pool_restarts
        if self.field_history:
            out["mean_field_iterations"] = list(self.field_history)
        return out | tallies.summarize(self.data, self.samples, self.cpu_seconds,
                                       uniform_load=self.scene.source.kind == "uniform") \
            | network_stats.summarize(self.data)

    def stress_ratio_mid(self) -> tallies.Estimate:
        """sigma_xx / sigma_zz over the middle fifth of the depth, with its standard error
        from the samples (field tallies on)."""
        if "mid_sigma" not in self.data:
            raise ValueError("this run has no field tallies (tallies.fields = false)")
        return tallies.stress_ratio_mid(self.data)

    def profile(self) -> dict:
        """The bottom response G(x, h) per bin (see ``tallies.bottom_profile``)."""
        return tallies.bottom_profile(self.data, self.scene)

    def bottom_integral(self) -> tallies.Estimate:
        return tallies.bottom_integral(self.data)

    def bottom_samples(self) -> np.ndarray:
        """Every sample's bottom stress per bin, shape (samples, bins) (the scene must keep
        them: ``tallies.bottom_samples = true``)."""
        if "bottom_samples" not in self.data:
            raise ValueError("this run did not keep the samples' profiles (tallies.bottom_samples = false)")
        return self.data["bottom_samples"]

    def wall_force(self, wall: str, per_sample: bool = False):
        """Mean force vector on a wall per sample ('top', 'bottom', 'left', 'right', ...),
        an Estimate; with ``per_sample``, every sample's force vector, shape (samples, dim)."""
        return tallies.wall_force(self.data, wall, per_sample)

    def dropped_force(self) -> tallies.Estimate:
        """Mean force vector dropped by the cutoff per sample."""
        return tallies.dropped_force(self.data)

    def dropped_magnitude(self) -> tallies.Estimate:
        """Mean sum of the forces ``|f|`` dropped by the cutoff per sample (never negative)."""
        return tallies.dropped_magnitude(self.data)

    def field(self, name: str) -> tallies.Estimate:
        """A field tally per cell, shape (nz, nx) (one of ``tallies.FIELDS``)."""
        return tallies.field(self.data, self.scene, name)

    def per_sample(self, name: str) -> np.ndarray:
        """A per-sample record: 'ledger_residual', 'events', 'unsettled', 'retried', ..."""
        if name in tallies.SUMMED or name not in self.data:
            raise ValueError(f"{name!r} is not a per-sample record of this run")
        return self.data[name]

    def network(self) -> dict:
        """The first sample's network (``tallies.network = true``): chains by column name
        (see ``frozen.CHAIN_COLUMNS``, in 3-D ``CHAIN_COLUMNS_3D``), defect centres and types
        (0 free, 1 split, 2 merge)."""
        from .frozen import chain_columns
        ch = self.data["network_chains"]
        return {"chains": {c: ch[:, k] for k, c in enumerate(chain_columns(self.scene.geometry.dim))},
                "defects": self.data["network_defects"], "types": self.data["network_types"]}


def run(scene: Scene, samples: int, seed: int | None = None, workers: int = 1,
        out: str | Path | None = None, resume: bool = False, chunk: int | None = None,
        executor: Executor | None = None, progress: bool = False, field=None) -> RunResult:
    """Simulate ``samples`` samples of ``scene``.

    Parameters
    ----------
    scene : Scene (validated)
    samples : int >= 1
    seed : int >= 0 or None (a fresh seed is drawn and recorded)
    workers : int >= 1; processes when no ``executor`` is given
    out : folder for chunk files, ``results.npz`` and ``run.json`` (None: in memory)
    resume : reuse the chunk files already in ``out`` (must match scene and seed)
    chunk : samples per chunk (a multiple of the unit of randomness); default :func:`default_chunk`
        (on resume: the stored run's)
    executor : any ``concurrent.futures.Executor`` (e.g. a dask client's executor)
    progress : show a tqdm progress bar on stderr
    field : a mean-field scene's field to run on instead of the one the engine prepares from
        the seed (a ``meanfield.MeanField``, e.g. a deterministic solution's,
        ``meanfield.field_from_grid``); such a run is not saved (``out`` must be None), since
        its seed alone does not remake it
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ValueError(f"samples must be an integer >= 1, got {samples!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if seed is None:
        seed = int(np.random.SeedSequence().entropy % (2 ** 63))
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    if field is not None and (scene.medium.kind != "mean-field" or out is not None):
        raise ValueError(f"field is not allowed here (medium.kind = {scene.medium.kind!r}, out = {out!r}): a given "
                         "field runs a mean-field scene in memory only (out = None)")
    if scene.kernel.kind != "law":
        raise ValueError(f"kernel.kind = {scene.kernel.kind!r} is for the transport solver only: the Monte Carlo "
                         "engines split chains with the law of [splitting]")
    unit = engine(scene).UNIT
    store = RunStore(out) if out else None
    if chunk is None:
        # a resumed run keeps the chunks it was saved with, whatever the workers now
        chunk = (store.stored_chunk() if store and resume else None) or \
            default_chunk(scene.medium.kind, unit, samples, workers)
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1 or chunk % unit:
        raise ValueError(f"chunk must be a positive multiple of {unit} (samples per random stream "
                         f"of a {scene.medium.kind} medium), got {chunk!r}")
    n_chunks = math.ceil(samples / chunk)
    sizes = [min(chunk, samples - i * chunk) for i in range(n_chunks)]
    sdict = scene.to_dict()
    done: dict[int, tuple[dict, float]] = {}
    if store:
        done = store.open({"scene": sdict, "seed": seed, "chunk": chunk, "version": __version__,
                           "samples": samples}, sizes, resume)
    todo = [i for i in range(n_chunks) if i not in done]
    bar = None
    if progress and todo:
        from tqdm import tqdm
        bar = tqdm(total=samples, initial=sum(sizes[i] for i in done), unit="sample", file=sys.stderr)
    t0 = time.perf_counter()
    # what every chunk shares (the mean field), made once from the seed: a resumed run
    # remakes the same one
    eng = engine(scene)
    if field is None:
        field = eng.prepare(scene, seed, workers) if hasattr(eng, "prepare") else None
    elif (field.nx, field.nz) != eng.cells(scene):
        raise ValueError(f"the field's cells ({field.nx}, {field.nz}) are not allowed: the scene's field grid is "
                         f"{eng.cells(scene)} (medium.mf_cells)")

    def finish(i, res, sec):
        done[i] = (res, sec)
        if store:
            store.save_chunk(i, res, sec)
        if bar:
            bar.update(sizes[i])

    restarts = 0
    if executor is None and workers == 1:
        for i in todo:
            finish(*_chunk_task(sdict, seed, i, sizes[i], chunk, field))
    elif executor is not None:
        # a user's executor (dask, ...) has its own policy for lost workers
        futs = [executor.submit(_chunk_task, sdict, seed, i, sizes[i], chunk, field) for i in todo]
        for fu in as_completed(futs):
            finish(*fu.result())
    else:
        pending = list(todo)
        while pending:
            ex = ProcessPoolExecutor(max_workers=workers)
            broken = False
            try:
                futs = [ex.submit(_chunk_task, sdict, seed, i, sizes[i], chunk, field) for i in pending]
                for fu in as_completed(futs):
                    try:
                        got = fu.result()
                    except BrokenProcessPool:
                        broken = True   # harvest the chunks that did finish, then replace the pool
                        continue
                    finish(*got)
            finally:
                ex.shutdown(cancel_futures=True)
            pending = [i for i in pending if i not in done]
            if broken and pending:
                if restarts == POOL_RESTARTS:
                    if bar:
                        bar.close()
                    raise WorkerLost(_lost_message(restarts + 1, len(done), n_chunks, out))
                restarts += 1
                print(f"chainsplit: a worker process died; resubmitting the {len(pending)} unfinished chunk(s) "
                      f"on a fresh pool (restart {restarts} of {POOL_RESTARTS})", file=sys.stderr)
    if bar:
        bar.close()
    wall = time.perf_counter() - t0
    data = tallies.combine([done[i][0] for i in range(n_chunks)])
    if field is not None:
        data.update(field.data())
    result = RunResult(scene, seed, samples, chunk, data, wall, sum(done[i][1] for i in range(n_chunks)),
                       recomputed=dict(store.recomputed) if store else None, pool_restarts=restarts,
                       field_history=field.history if field is not None else None)
    if store:
        store.finish(data, result.summary())
    return result


def _lost_message(deaths: int, saved: int, total: int, out) -> str:
    where = (f"{saved} of {total} chunks are saved in {out}; run the same command with --resume to finish it"
             if out else f"{saved} of {total} chunks were finished but not saved (no output folder)")
    return f"worker processes died {deaths} times, so the run stopped: {where}"
