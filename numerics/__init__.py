"""chainsplit.numerics: split laws, their moments to any precision, nu(theta_M), and the
Monte Carlo of the force-chain model (``chainsplit.numerics.mc``).

Modules: ``angles`` (parsing), ``validate`` (argument checks), ``laws`` (the law objects), ``user_laws`` (laws from a density text),
``integrands`` and ``panels`` (what the quadratures integrate, and on which panels),
``moments`` (mpmath), ``fastpath`` (numpy, whole curves), ``poisson`` (nu from the derived
expression), ``child_kernel`` (K(n.n') of a law), ``sampling`` (splits drawn in blocks),
``gauss`` (Gauss-Legendre rules), ``jit`` (compiled kernels and their cache), ``bench``.
"""
from .angles import Angle, parse_angle
from .fastpath import nu_curve
from .laws import LAWS, PlanarLaw, SplitLaw, SymmetricLaw, get_law
from .user_laws import planar_law, symmetric_law
from .moments import Moments, moments
from .poisson import PoissonResult, confined_ratio, nu

__all__ = ["LAWS", "Angle", "Moments", "PlanarLaw", "PoissonResult", "SplitLaw", "SymmetricLaw", "confined_ratio",
           "get_law", "moments", "nu", "nu_curve", "parse_angle", "planar_law", "symmetric_law"]
