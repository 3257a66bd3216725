"""The Monte Carlo runs of one check session, saved as they go and resumed.

A :class:`Runs` belongs to one session of checks (``report.run_all`` makes one per
results folder): every run keeps its chunk files in ``<folder>/<scene>-<hash>``, the
hash of its scene, sample count, seed and package version, so a session that is killed
loses at most the chunks in flight and the next one resumes where it stopped
(``numerics.mc.run`` guarantees identical numbers); within a session, a run asked for
twice (checks share runs) is made once.
"""
from __future__ import annotations

import hashlib
import json
import pickle
from dataclasses import dataclass, field
from pathlib import Path

from chainsplit import __version__
from chainsplit.numerics.mc.run import RunResult, run
from chainsplit.numerics.mc.scene import Scene, load

__all__ = ["BASE_SEED", "Context", "Runs"]

BASE_SEED = 20011


class Runs:
    """Runs of a session, saved under ``folder`` (None: in memory only)."""

    def __init__(self, folder: str | Path | None = None):
        self.folder = Path(folder) if folder is not None else None
        self._memo: dict[str, RunResult] = {}

    def run(self, scene: Scene, samples: int, seed: int, workers: int = 1) -> RunResult:
        """``numerics.mc.run.run`` of ``scene``, saved and resumed (the numbers do not
        depend on ``workers``)."""
        key = json.dumps([scene.to_dict(), samples, seed, __version__], sort_keys=True, default=str)
        if key not in self._memo:
            out = None
            if self.folder is not None:
                out = self.folder / f"{scene.name}-{hashlib.sha1(key.encode()).hexdigest()[:12]}"
            self._memo[key] = run(scene, samples, seed=seed, workers=workers, out=out, resume=True)
        return self._memo[key]

    def solved(self, name: str, params: dict, solve):
        """A deterministic solution, ``solve()``, of the JSON-able ``params``: made once a
        session and saved under the folder (``<name>-<hash>.pkl``, the hash of ``params``
        and the package version), since the mean-field box solver takes minutes."""
        key = json.dumps([name, params, __version__], sort_keys=True, default=str)
        if key not in self._memo:
            path = None if self.folder is None else \
                self.folder / f"{name}-{hashlib.sha1(key.encode()).hexdigest()[:12]}.pkl"
            if path is not None and path.exists():
                obj = pickle.loads(path.read_bytes())
            else:
                obj = solve()
                if path is not None:
                    path.parent.mkdir(parents=True, exist_ok=True)
                    tmp = path.with_suffix(".tmp")
                    tmp.write_bytes(pickle.dumps(obj))
                    tmp.replace(path)   # whole or absent: a killed session leaves no half file
            self._memo[key] = obj
        return self._memo[key]

    def shipped(self, scene: str, samples: int, overrides: tuple = (), seed: int = BASE_SEED,
                workers: int = 2) -> RunResult:
        """A shipped scene with ``SECTION.KEY=VALUE`` overrides, every sample's bottom
        profile kept (the checks' error bars are bootstrapped over samples)."""
        return self.run(load(scene, list(overrides) + ["tallies.bottom_samples=true"]), samples, seed, workers)


@dataclass
class Context:
    """What every check is given: the mode, the results folder and the session's runs."""

    quick: bool
    out: Path
    runs: Runs = field(default_factory=Runs)
