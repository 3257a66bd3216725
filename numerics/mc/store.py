"""Where a run keeps what it has computed: chunk files, the resume test, the final files.

A :class:`RunStore` owns one folder::

    chunks/meta.json         the scene, seed, chunk size and package version of the run
    chunks/chunk_NNNNNN.npz  one finished chunk each, written atomically
    results.npz, run.json    the combined tallies and the JSON record

``run()`` and the paper checks use it alike; nothing else reads or writes these files.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

__all__ = ["RunStore"]


class RunStore:
    """The files of one run in ``folder``."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.chunks = self.folder / "chunks"

    def _chunk(self, i: int) -> Path:
        return self.chunks / f"chunk_{i:06d}.npz"

    def open(self, meta: dict, sizes: list[int], resume: bool) -> dict[int, tuple[dict, float]]:
        """Start (or resume) the run described by ``meta`` with chunks of ``sizes`` samples.

        With ``resume`` the chunks already saved for the same ``meta`` are returned
        ({index: (tallies, engine seconds)}); a folder holding another run is refused.
        Without it, old chunks are removed.
        """
        self.chunks.mkdir(parents=True, exist_ok=True)
        mfile = self.chunks / "meta.json"
        done: dict[int, tuple[dict, float]] = {}
        if resume and mfile.exists():
            old = json.loads(mfile.read_text())
            if old != meta:
                raise ValueError(f"--resume: {self.folder} holds a run with another scene, seed, chunk size "
                                 f"or package version ({old.get('version')}; this is {meta.get('version')})")
            for i, size in enumerate(sizes):
                f = self._chunk(i)
                if f.exists():
                    with np.load(f) as z:
                        res = {k: z[k] for k in z.files if k != "_seconds"}
                        if int(np.sum(res["n"])) == size:
                            done[i] = (res, float(z["_seconds"]))
        else:
            for f in self.chunks.glob("chunk_*.npz"):
                f.unlink()
        mfile.write_text(json.dumps(meta))
        return done

    def save_chunk(self, i: int, res: dict, seconds: float) -> None:
        """Write chunk ``i`` atomically (a killed run leaves no half-written chunk)."""
        tmp = self.chunks / f".chunk_{i:06d}.tmp.npz"
        np.savez(tmp, _seconds=np.array(seconds), **res)
        os.replace(tmp, self._chunk(i))

    def finish(self, data: dict, summary: dict) -> None:
        """Write the combined tallies and the run's JSON record."""
        np.savez(self.folder / "results.npz", **data)
        (self.folder / "run.json").write_text(json.dumps(summary, indent=2, default=_json_default))

    def summary(self) -> dict:
        """The run's JSON record, as written by :meth:`finish`."""
        return json.loads((self.folder / "run.json").read_text())


def _json_default(o):
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)
