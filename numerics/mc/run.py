"""Runs: chunks, seeds, executors, checkpoints and resume; the engines hold no I/O.

Randomness is fixed per *unit* of samples, not per chunk: unit ``j`` (one sample of a
frozen medium, ``annealed.UNIT`` = 4096 samples of an annealed one) draws from
``SeedSequence(seed, spawn_key=(j,))`` (bit generator SFC64); a chunk (the unit of
work and of checkpoints) is a whole number of units, and chunk results are reduced in
order.  So the same seed gives the same numbers bit for bit whatever the number of
workers and the chunk size.  Each finished chunk is written at once (atomically), and
``resume`` runs only the chunks that are missing.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chainsplit import __version__

from . import annealed
from .scene import Scene, from_dict
from .tallies import bottom_profile, combine, statistics

#: samples per chunk (the unit of work and of checkpoints), by medium
DEFAULT_CHUNK = {"annealed": 16384, "frozen": 4}


def engine(scene: Scene):
    """The engine module of the scene's medium (``simulate_chunk`` and ``UNIT``)."""
    if scene.medium.kind == "annealed":
        return annealed
    from . import frozen
    return frozen


def _chunk_task(scene_dict: dict, entropy: int, index: int, n: int, chunk: int) -> tuple[int, dict, float]:
    """Chunk ``index`` (samples index*chunk ...) in a worker process (top level, so it pickles)."""
    scene = from_dict(scene_dict, scene_dict.get("name", "scene"))
    eng = engine(scene)
    first = index * chunk // eng.UNIT
    # SFC64: numpy's fastest bit generator here (about 1 ns a double less than PCG64, 5 %
    # of the annealed engine's time); its 64-bit counter keeps distinct streams apart for
    # at least 2^64 draws (numpy's documentation), far beyond any run
    rngs = [np.random.Generator(np.random.SFC64(np.random.SeedSequence(entropy, spawn_key=(j,))))
            for j in range(first, first + math.ceil(n / eng.UNIT))]
    t0 = time.perf_counter()
    res = eng.simulate_chunk(scene, rngs, n)
    return index, res, time.perf_counter() - t0


@dataclass
class RunResult:
    scene: Scene
    seed: int
    samples: int
    chunk: int
    data: dict
    wall_seconds: float
    cpu_seconds: float

    def summary(self) -> dict:
        """The JSON record of the run (the CLI prints it with --json)."""
        d = self.data
        unsettled = d["unsettled"].astype(bool) if "unsettled" in d else np.zeros(self.samples, bool)
        out = {"scene": self.scene.to_dict(), "seed": self.seed, "samples": self.samples,
               "chunk": self.chunk, "version": __version__,
               "wall_seconds": round(self.wall_seconds, 4),
               "engine_seconds": round(self.cpu_seconds, 4),
               # an unsettled network is scored as it stands, with chains still pending,
               # so its ledger need not close: reported apart
               "ledger_residual": float(np.max(d["ledger_residual"][~unsettled], initial=0.0)),
               "ledger_residual_mean_vec": [float(v) for v in d["ledger_residual_vec"].mean(axis=0)],
               "ledger_residual_mean_vec_error": [float(v) for v in
                                                  d["ledger_residual_vec"].std(axis=0, ddof=1) / math.sqrt(self.samples)]
               if self.samples > 1 else None,
               "capped_samples": int(np.sum(d["capped"])),
               "events_mean": float(np.mean(d["events"]))}
        names = ("top", "bottom", "left", "right", "front", "back")
        out["walls_mean_force"] = {names[k]: [float(v) for v in d["walls"][:, k].mean(axis=0)]
                                   for k in range(d["walls"].shape[1])}
        out["dropped_mean_force"] = [float(v) for v in d["dropped"].mean(axis=0)]
        if "bottom_integral" in d:
            st = statistics(d["bottom_integral"], self.cpu_seconds)
            out["bottom_integral"] = st["mean"]
            out["bottom_integral_error"] = st["se"]
            out["bottom_integral_stats"] = st
        for key in ("unsettled", "order_differs", "retried"):
            if key in d:
                out[key] = int(np.sum(d[key]))
        if np.any(unsettled):
            out["ledger_residual_unsettled"] = float(np.max(d["ledger_residual"][unsettled]))
            if "bottom_integral" in d and np.sum(~unsettled) > 1:
                b = d["bottom_integral"][~unsettled]
                out["bottom_integral_settled_only"] = [float(b.mean()), float(b.std(ddof=1) / math.sqrt(b.size))]
        if "order_delta_bottom" in d:
            # what the processing order does: largest change of a bin, and the change of
            # the mean bottom integral (shuffled minus first-in-first-out) with its error
            out["order_delta_bottom_max"] = float(np.nanmax(d["order_delta_bottom"], initial=0.0))
            di = d["order_delta_integral"][np.isfinite(d["order_delta_integral"])]
            if di.size > 1:
                out["order_delta_integral_mean"] = [float(di.mean()), float(di.std(ddof=1) / math.sqrt(di.size))]
        return out

    def profile(self) -> dict:
        return bottom_profile(self.data, self.scene)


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
    chunk : samples per chunk (the unit of randomness); default by medium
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
    chunk = chunk or DEFAULT_CHUNK[scene.medium.kind]
    unit = engine(scene).UNIT
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1 or chunk % unit:
        raise ValueError(f"chunk must be a positive multiple of {unit} (samples per random stream "
                         f"of a {scene.medium.kind} medium), got {chunk!r}")
    n_chunks = math.ceil(samples / chunk)
    sizes = [min(chunk, samples - i * chunk) for i in range(n_chunks)]
    sdict = scene.to_dict()
    outdir = Path(out) if out else None
    done: dict[int, dict] = {}
    times: dict[int, float] = {}
    if outdir:
        (outdir / "chunks").mkdir(parents=True, exist_ok=True)
        meta = {"scene": sdict, "seed": seed, "chunk": chunk, "version": __version__}
        mfile = outdir / "chunks" / "meta.json"
        if resume and mfile.exists():
            old = json.loads(mfile.read_text())
            if old != meta:
                raise ValueError(f"--resume: {outdir} holds a run with another scene, seed, chunk size "
                                 f"or package version ({old.get('version')}; this is {__version__})")
            for i in range(n_chunks):
                f = outdir / "chunks" / f"chunk_{i:06d}.npz"
                if f.exists():
                    with np.load(f) as z:
                        done[i] = {k: z[k] for k in z.files if k != "_seconds"}
                        times[i] = float(z["_seconds"])
                        if int(np.sum(done[i]["n"])) != sizes[i]:
                            del done[i], times[i]
        else:
            for f in (outdir / "chunks").glob("chunk_*.npz"):
                f.unlink()
        mfile.write_text(json.dumps(meta))
    todo = [i for i in range(n_chunks) if i not in done]
    bar = None
    if progress and todo:
        from tqdm import tqdm
        bar = tqdm(total=samples, initial=sum(sizes[i] for i in done), unit="sample", file=sys.stderr)
    t0 = time.perf_counter()

    def finish(i, res, sec):
        done[i], times[i] = res, sec
        if outdir:
            tmp = outdir / "chunks" / f".chunk_{i:06d}.tmp.npz"
            np.savez(tmp, _seconds=np.array(sec), **res)
            os.replace(tmp, outdir / "chunks" / f"chunk_{i:06d}.npz")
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
    data = combine([done[i] for i in range(n_chunks)])
    result = RunResult(scene, seed, samples, chunk, data, wall, sum(times.values()))
    if outdir:
        np.savez(outdir / "results.npz", **data)
        (outdir / "run.json").write_text(json.dumps(result.summary(), indent=2, default=_json_default))
    return result


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)
