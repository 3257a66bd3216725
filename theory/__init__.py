"""chainsplit.theory: the symbolic hydrodynamic limit of force-chain splitting.

The public entry point is :func:`derive`; see README.md for a tour.
"""
from .derivation import Derivation, Step, derive, parse_dim
from .indices import D

__all__ = ["D", "Derivation", "Step", "derive", "parse_dim"]
