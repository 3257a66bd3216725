"""Where a run keeps what it has computed: chunk files, the resume test, the final files.

A :class:`RunStore` owns one folder::

    chunks/meta.json         the scene, seed, chunk size and package version of the run,
                             and the SHA-256 of every chunk file saved so far
    chunks/chunk_NNNNNN.npz  one finished chunk each, written atomically
    results.npz, run.json    the combined tallies and the JSON record

``run()`` and the paper checks use it alike; nothing else reads or writes these files.

What survives what: a chunk is written to a temporary file and renamed into place, then
its checksum is recorded in ``meta.json`` (itself rewritten atomically).  A run killed at
any point therefore leaves every chunk file either absent, or complete with its checksum,
or complete without one (killed between the two steps).  On resume a chunk is reused only
if its file's checksum is the one recorded; any other chunk (missing, truncated, a byte
flipped, unrecorded) is recomputed from its seed, and the reason is reported.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

__all__ = ["RunStore", "StoreError"]

#: what a run's identity is made of (the checksums are not part of it)
_IDENTITY = ("scene", "seed", "chunk", "version")


class StoreError(ValueError):
    """The run folder cannot be resumed (another run's, or its metadata is garbled)."""


class RunStore:
    """The files of one run in ``folder``.

    After :meth:`open`, ``recomputed`` maps each chunk index that was on disk but could
    not be reused to the reason (an empty dict for a fresh run).
    """

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.chunks = self.folder / "chunks"
        self._meta: dict = {}
        self.recomputed: dict[int, str] = {}

    def _chunk(self, i: int) -> Path:
        return self.chunks / f"chunk_{i:06d}.npz"

    def open(self, meta: dict, sizes: list[int], resume: bool) -> dict[int, tuple[dict, float]]:
        """Start (or resume) the run described by ``meta`` with chunks of ``sizes`` samples.

        With ``resume`` the chunks already saved for the same ``meta`` whose checksums
        match are returned ({index: (tallies, engine seconds)}); a folder holding another
        run, or a garbled ``meta.json``, is refused with a StoreError.  Without it, old
        chunks are removed.
        """
        self.chunks.mkdir(parents=True, exist_ok=True)
        mfile = self.chunks / "meta.json"
        done: dict[int, tuple[dict, float]] = {}
        self.recomputed = {}
        sums: dict[str, str] = {}
        if resume and mfile.exists():
            old = self._read_meta(mfile)
            if {k: old.get(k) for k in _IDENTITY} != {k: meta.get(k) for k in _IDENTITY}:
                raise StoreError(f"--resume: {self.folder} holds a run with another scene, seed, chunk size "
                                 f"or package version ({old.get('version')}; this is {meta.get('version')})")
            recorded = old.get("checksums", {})
            for i, size in enumerate(sizes):
                f = self._chunk(i)
                if not f.exists():
                    continue
                got, why = self._load(f, recorded.get(str(i)), size)
                if got is None:
                    self.recomputed[i] = why
                else:
                    done[i] = got
                    sums[str(i)] = recorded[str(i)]
        else:
            for f in self.chunks.glob("chunk_*.npz"):
                f.unlink()
        for f in self.chunks.glob(".chunk_*.tmp.npz"):   # left by a run killed while writing
            f.unlink()
        # the sample count is recorded (so that --resume can reuse it) but not part of the
        # identity: a run may be resumed to more samples
        self._meta = {k: meta[k] for k in _IDENTITY + ("samples",) if k in meta} | {"checksums": sums}
        self._write_meta()
        return done

    def stored_chunk(self) -> int | None:
        """The chunk size of the run saved here, or None (no run, or unreadable metadata:
        :meth:`open` reports that)."""
        try:
            old = json.loads((self.chunks / "meta.json").read_text())
        except (OSError, ValueError, UnicodeDecodeError):
            return None
        chunk = old.get("chunk") if isinstance(old, dict) else None
        return chunk if isinstance(chunk, int) and not isinstance(chunk, bool) else None

    def _read_meta(self, mfile: Path) -> dict:
        n = len(list(self.chunks.glob("chunk_*.npz")))
        try:
            old = json.loads(mfile.read_text())
            if not isinstance(old, dict):
                raise ValueError("not a JSON object")
        except (ValueError, UnicodeDecodeError) as e:
            raise StoreError(f"--resume: {mfile} is garbled ({e}), so its {n} chunk file(s) cannot be matched "
                             "to a scene and seed. Run again without --resume to start over (this deletes "
                             "them), or restore meta.json from a copy") from None
        return old

    @staticmethod
    def _load(f: Path, checksum: str | None, size: int):
        """(tallies, seconds) of a chunk file, or (None, why it cannot be reused)."""
        if checksum is None:
            return None, "no checksum was recorded for it (the run stopped while saving it)"
        blob = f.read_bytes()
        if hashlib.sha256(blob).hexdigest() != checksum:
            kind = "empty" if not blob else "corrupt or truncated"
            return None, f"it is {kind} (its SHA-256 is not the one recorded)"
        with np.load(f) as z:
            res = {k: z[k] for k in z.files if k != "_seconds"}
            seconds = float(z["_seconds"])
        if int(np.sum(res["n"])) != size:
            return None, f"it holds {int(np.sum(res['n']))} samples, not {size}"
        return (res, seconds), ""

    def save_chunk(self, i: int, res: dict, seconds: float) -> None:
        """Write chunk ``i`` atomically (a killed run leaves no half-written chunk), then
        record its checksum."""
        tmp = self.chunks / f".chunk_{i:06d}.tmp.npz"
        np.savez(tmp, _seconds=np.array(seconds), **res)
        _fault("CHAINSPLIT_FAULT_KILL_PARENT_WRITING", i)
        digest = hashlib.sha256(tmp.read_bytes()).hexdigest()
        os.replace(tmp, self._chunk(i))
        _fault("CHAINSPLIT_FAULT_KILL_PARENT_SAVED", i)
        self._meta["checksums"][str(i)] = digest
        self._write_meta()

    def saved(self) -> int:
        """How many chunks are saved with their checksums."""
        return len(self._meta.get("checksums", {}))

    def _write_meta(self) -> None:
        tmp = self.chunks / ".meta.json.tmp"
        tmp.write_text(json.dumps(self._meta))
        os.replace(tmp, self.chunks / "meta.json")

    def finish(self, data: dict, summary: dict) -> None:
        """Write the combined tallies and the run's JSON record."""
        np.savez(self.folder / "results.npz", **data)
        (self.folder / "run.json").write_text(json.dumps(summary, indent=2, default=_json_default))

    def summary(self) -> dict:
        """The run's JSON record, as written by :meth:`finish`."""
        return json.loads((self.folder / "run.json").read_text())


def _fault(var: str, i: int) -> None:
    """Fault injection for the reliability tests: die here, like ``kill -9``, when the
    environment variable ``var`` names chunk ``i``.  Unset in normal use (one lookup)."""
    if os.environ.get(var) == str(i):
        os._exit(70)


def _json_default(o):
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)
