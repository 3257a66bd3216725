"""chainsplit.theory: the symbolic hydrodynamic limit of force-chain splitting.

The public entry point is :func:`derive`; :func:`result` gives one headline result alone
(what numerical code needs), without deriving the steps only the document shows. See
README.md for a tour.
"""
from .derivation import Derivation, Step, derive, parse_dim, result, results
from .indices import D

__all__ = ["D", "Derivation", "Step", "derive", "parse_dim", "result", "results"]
