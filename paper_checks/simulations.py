"""Shared, cached Monte Carlo runs of the paper's scenes (each run once per check session)."""
from __future__ import annotations

from functools import lru_cache

from numerics.mc.run import run
from numerics.mc.scene import load

BASE_SEED = 20011


#: quick checks run the frozen scenes at f_c = 1e-4 (the shipped 1e-5 costs about twice
#: as much); the dropped share is reported with every result
QUICK_OVERRIDES = ("effects.cutoff=1e-4",)
QUICK = {"on": False}


@lru_cache(maxsize=None)
def _simulate(scene: str, samples: int, overrides: tuple, seed: int, workers: int):
    s = load(scene, list(overrides) + ["tallies.bottom_samples=true"])
    return run(s, samples, seed=seed, workers=workers)


def simulate(scene: str, samples: int, overrides: tuple = (), seed: int = BASE_SEED, workers: int = 2):
    """Run a shipped scene with overrides (cached); returns the RunResult."""
    if QUICK["on"] and scene.startswith("fig") and not any(o.startswith("effects.cutoff") for o in overrides):
        overrides = QUICK_OVERRIDES + tuple(overrides)
    return _simulate(scene, samples, tuple(overrides), seed, workers)
