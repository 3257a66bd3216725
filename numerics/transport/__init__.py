"""chainsplit.numerics.transport: the linear transport equation of the annealed medium,
solved deterministically (discrete ordinates with the kernel's exact angular moments,
linear discontinuous finite elements in depth, GMRES and Arnoldi on compiled sweeps).

``angular`` builds angular grids and scattering matrices from a law (or a generic
isotropic kernel); ``slab`` solves laterally uniform slabs (fixed source, multiplication
eigenvalue, critical thickness, Milne's extrapolation length); ``solve`` takes a scene.
"""
from .slab import (SupercriticalError, critical_thickness, extrapolation_length, multiplication, relaxation_length,
                   solve_slab)
from .solve import TransportResult, critical, multiplication_of, transport

__all__ = ["SupercriticalError", "TransportResult", "critical", "critical_thickness", "extrapolation_length",
           "multiplication", "multiplication_of", "relaxation_length", "solve_slab", "transport"]
