"""Runs: chunks, seeds, executors and checkpoints; the engines hold no I/O.

Randomness is fixed per *unit* of samples, not per chunk: unit ``j`` (one sample of a
frozen medium, ``annealed.UNIT`` = 4096 samples of an annealed one) draws from
``SeedSequence(seed, spawn_key=(j,))`` (bit generator SFC64); a chunk (the unit of
work and of checkpoints) is a whole number of units, and chunk results are reduced in
order.  So the same seed gives the same numbers bit for bit whatever the number of
workers and the chunk size.  Each finished chunk is saved at once (``store.RunStore``),
and ``resume`` runs only the chunks that are missing.
"""
from __future__ import annotations

import math
import sys
import time
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chainsplit import __version__

from . import tallies
from .scene import Scene, from_dict
from .store import RunStore

__all__ = ["DEFAULT_CHUNK", "RunResult", "run"]

#: samples per chunk (the unit of work and of checkpoints), by medium
DEFAULT_CHUNK = {"annealed": 16384, "frozen": 4}


def engine(scene: Scene):
    """The engine module of the scene's medium (``simulate_chunk`` and ``UNIT``)."""
    if scene.medium.kind == "annealed":
        from . import annealed
        return annealed
    from . import frozen
    return frozen


def _chunk_task(scene_dict: dict, entropy: int, index: int, n: int, chunk: int) -> tuple[int, dict, float]:
    """Chunk ``index`` (samples index*chunk ...) in a worker process (top level, so it pickles)."""
    scene = from_dict(scene_dict, scene_dict.get("name", "scene"))
    eng = engine(scene)
    first = index * chunk // eng.UNIT
    # SFC64: the fastest of numpy's bit generators here; its 64-bit counter keeps distinct
    # streams apart for at least 2^64 draws (numpy's documentation), far beyond any run
    rngs = [np.random.Generator(np.random.SFC64(np.random.SeedSequence(entropy, spawn_key=(j,))))
            for j in range(first, first + math.ceil(n / eng.UNIT))]
    t0 = time.perf_counter()
    res = eng.simulate_chunk(scene, rngs, n)
    return index, res, time.perf_counter() - t0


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

    def summary(self) -> dict:
        """The JSON record of the run (the CLI prints it with --json)."""
        return {"scene": self.scene.to_dict(), "seed": self.seed, "samples": self.samples,
                "chunk": self.chunk, "version": __version__,
                "wall_seconds": round(self.wall_seconds, 4),
                "engine_seconds": round(self.cpu_seconds, 4)} | tallies.summarize(self.data, self.samples,
                                                                                   self.cpu_seconds)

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
        (see ``frozen.CHAIN_COLUMNS``), defect centres and types (0 free, 1 split, 2 merge)."""
        from .frozen import CHAIN_COLUMNS
        ch = self.data["network_chains"]
        return {"chains": {c: ch[:, k] for k, c in enumerate(CHAIN_COLUMNS)},
                "defects": self.data["network_defects"], "types": self.data["network_types"]}


def run(scene: Scene, samples: int, seed: int | None = None, workers: int = 1,
        out: str | Path | None = None, resume: bool = False, chunk: int | None = None,
        executor: Executor | None = None, progress: bool = False) -> RunResult:
    """Simulate ``samples`` samples of ``scene``.

    Parameters
    ----------
    scene : Scene (validated)
    samples : int >= 1
    seed : int >= 0 or None (a fresh seed is drawn and recorded)
    workers : int >= 1; processes when no ``executor`` is given
    out : folder for chunk files, ``results.npz`` and ``run.json`` (None: in memory)
    resume : reuse the chunk files already in ``out`` (must match scene and seed)
    chunk : samples per chunk (a multiple of the unit of randomness); default by medium
    executor : any ``concurrent.futures.Executor`` (e.g. a dask client's executor)
    progress : show a tqdm progress bar on stderr
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ValueError(f"samples must be an integer >= 1, got {samples!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if seed is None:
        seed = int(np.random.SeedSequence().entropy % (2 ** 63))
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    if scene.kernel.kind != "law":
        raise ValueError(f"kernel.kind = {scene.kernel.kind!r} is for the transport solver only: the Monte Carlo "
                         "engines split chains with the law of [splitting]")
    chunk = chunk or DEFAULT_CHUNK[scene.medium.kind]
    unit = engine(scene).UNIT
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1 or chunk % unit:
        raise ValueError(f"chunk must be a positive multiple of {unit} (samples per random stream "
                         f"of a {scene.medium.kind} medium), got {chunk!r}")
    n_chunks = math.ceil(samples / chunk)
    sizes = [min(chunk, samples - i * chunk) for i in range(n_chunks)]
    sdict = scene.to_dict()
    store = RunStore(out) if out else None
    done: dict[int, tuple[dict, float]] = {}
    if store:
        done = store.open({"scene": sdict, "seed": seed, "chunk": chunk, "version": __version__}, sizes, resume)
    todo = [i for i in range(n_chunks) if i not in done]
    bar = None
    if progress and todo:
        from tqdm import tqdm
        bar = tqdm(total=samples, initial=sum(sizes[i] for i in done), unit="sample", file=sys.stderr)
    t0 = time.perf_counter()

    def finish(i, res, sec):
        done[i] = (res, sec)
        if store:
            store.save_chunk(i, res, sec)
        if bar:
            bar.update(sizes[i])

    if executor is None and workers == 1:
        for i in todo:
            finish(*_chunk_task(sdict, seed, i, sizes[i], chunk))
    else:
        own = executor is None
        ex = executor or ProcessPoolExecutor(max_workers=workers)
        try:
            futs = [ex.submit(_chunk_task, sdict, seed, i, sizes[i], chunk) for i in todo]
            for fu in as_completed(futs):
                finish(*fu.result())
        finally:
            if own:
                ex.shutdown(cancel_futures=True)
    if bar:
        bar.close()
    wall = time.perf_counter() - t0
    data = tallies.combine([done[i][0] for i in range(n_chunks)])
    result = RunResult(scene, seed, samples, chunk, data, wall, sum(done[i][1] for i in range(n_chunks)))
    if store:
        store.finish(data, result.summary())
    return result
