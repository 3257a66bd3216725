"""chainsplit.numerics.mc: Monte Carlo of force-chain splitting.

A :class:`Scene` (``scene``) says what to simulate and what to tally; :func:`run` (``run``)
simulates it with the engine of its medium (``annealed``: free flights, the exact process
of the linear Boltzmann equation; ``frozen``: the paper's Psi-Y network on the defects of
``defects``), the box and sources of ``geometry``, the tallies of ``tallies`` and the
checkpoints of ``store``, and returns a :class:`RunResult` whose quantities are read by name.
"""
from .run import RunResult, run
from .scene import Scene, SceneError, from_dict, load

__all__ = ["RunResult", "Scene", "SceneError", "from_dict", "load", "run"]
