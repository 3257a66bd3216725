"""Monte Carlo runs of the checks: cached per session, saved as they go, resumed.

When ``STORE["dir"]`` is set (``report.run_all`` sets it to ``<out>/runs``), every run
keeps its chunk files in a folder named by a hash of its scene, sample count and seed,
so a check session that is killed loses at most the chunks in flight and the next one
resumes where it stopped (``numerics.mc.run`` guarantees identical numbers).
"""
from __future__ import annotations

import hashlib
import json
from functools import lru_cache
from pathlib import Path

from chainsplit.numerics.mc.run import RunResult, run
from chainsplit.numerics.mc.scene import Scene, load

BASE_SEED = 20011
STORE: dict = {"dir": None}


def run_saved(scene: Scene, samples: int, seed: int, workers: int = 1) -> RunResult:
    """``numerics.mc.run.run`` with the chunks kept under ``STORE["dir"]`` (if set)."""
    if STORE["dir"] is None:
        return run(scene, samples, seed=seed, workers=workers)
    key = json.dumps([scene.to_dict(), samples, seed], sort_keys=True, default=str)
    out = Path(STORE["dir"]) / f"{scene.name}-{hashlib.sha1(key.encode()).hexdigest()[:12]}"
    return run(scene, samples, seed=seed, workers=workers, out=out, resume=True)


@lru_cache(maxsize=None)
def _simulate(scene: str, samples: int, overrides: tuple, seed: int, workers: int):
    s = load(scene, list(overrides) + ["tallies.bottom_samples=true"])
    return run_saved(s, samples, seed, workers)


def simulate(scene: str, samples: int, overrides: tuple = (), seed: int = BASE_SEED, workers: int = 2):
    """Run a shipped scene with overrides (cached); returns the RunResult."""
    return _simulate(scene, samples, tuple(overrides), seed, workers)
