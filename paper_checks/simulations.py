"""Shared, cached Monte Carlo runs of the paper's scenes (each run once per check session)."""
from __future__ import annotations

from functools import lru_cache

from numerics.mc.run import run
from numerics.mc.scene import load

BASE_SEED = 20011


@lru_cache(maxsize=None)
def simulate(scene: str, samples: int, overrides: tuple = (), seed: int = BASE_SEED, workers: int = 2):
    """Run a shipped scene with overrides (cached); returns the RunResult."""
    s = load(scene, list(overrides) + ["tallies.bottom_samples=true"])
    return run(s, samples, seed=seed, workers=workers)
