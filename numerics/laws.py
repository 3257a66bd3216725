"""Split laws: one object per law, used by the quadrature and by the Monte Carlo samplers.

A law says how the two children of a split are drawn: their angles to the incoming
direction (the force weights then follow from force balance, derived in
``theory.kernel``).  Two families cover the paper and user laws:

* :class:`SymmetricLaw`: both children at the same angle theta, theta with an
  (unnormalized) density on [0, theta_M] given as a SymPy expression in ``theta``
  (and possibly ``D``).  Built in: ``symmetric-uniform-angle`` (density 1) and
  ``symmetric-uniform-cap`` (density sin^(D-2) theta: n_i uniform on the cap of
  half-angle theta_M).
* :class:`PlanarLaw`: two angles theta_1, theta_2 on opposite sides of n' in one
  plane, with a joint density on [0, theta_M]^2.  Built in: ``independent-angles``,
  the paper's simulation rule (density 1).

Every view of a law comes from the same object: its integrands in each chart
(:meth:`SplitLaw.integrands`, what the quadrature integrates), its splits drawn in blocks
(:meth:`SplitLaw.pool`, what both Monte Carlo engines draw), and its single-child kernel
K(n.n') (:meth:`SplitLaw.kernel`, what the transport equation scatters with).  So theory,
quadrature and simulation cannot drift apart.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import ClassVar

import numpy as np
import sympy as sp

from chainsplit.theory import kernel
from chainsplit.theory.indices import D as D_SYM

from . import sampling
from .angles import Angle, parse_angle
from .child_kernel import ChildKernel
from .density_check import check_density
from .integrands import PlanarIntegrands, SymmetricIntegrands, planar_integrands, symmetric_integrands
from .validate import check_dim

__all__ = ["INDEPENDENT", "LAWS", "PlanarLaw", "SplitLaw", "SymmetricLaw", "UNIFORM_ANGLE", "UNIFORM_CAP",
           "get_law"]

THETA, U = kernel.theta, kernel.u


@dataclass(frozen=True)
class SplitLaw(ABC):
    """Common interface of split laws.

    Attributes
    ----------
    name : str
    description : str
    min_dim, max_dim : int
        Allowed dimensions (max_dim None: any).
    """

    name: str
    description: str = ""
    min_dim: int = 2
    max_dim: int | None = None
    #: the built-in laws are known to be probability densities; user laws are checked
    trusted: bool = field(default=False, compare=False, kw_only=True)
    family: ClassVar[str] = ""
    variables: ClassVar[tuple] = ()

    def check(self, theta_max, dim: int = 2) -> Angle:
        """Validate (theta_max, dim) for this law, and (for a user law) that its density is
        a probability density on [0, theta_max]; returns the parsed angle."""
        check_dim(dim, "dim", self.min_dim, self.max_dim)
        ang = parse_angle(theta_max, "theta_max", 0, sp.pi / 2)
        if not self.trusted and float(ang) > 0:
            check_density(self.name, self.density_at(dim), self.variables, float(ang))
        return ang

    @abstractmethod
    def density_at(self, dim: int) -> sp.Expr:
        """The (unnormalized) density of the split angles with D set to ``dim``."""

    @abstractmethod
    def sample_angles(self, rng: np.random.Generator, n: int, theta_max: float, dim: int):
        """Angles (theta_1, theta_2) of the two children, arrays of shape (n,) (the same
        array twice for a symmetric law)."""

    @abstractmethod
    def integrands(self, dim: int):
        """The integrands of the moments in each chart (``integrands.py``)."""

    @abstractmethod
    def diverges_at_half_pi(self, dim: int) -> bool:
        """Whether a0 -> infinity as theta_M -> pi/2."""

    @property
    def exchangeable(self) -> bool:
        """Is the law unchanged by swapping the two children (theta_1 <-> theta_2)?"""
        return True

    @cached_property
    def weights_trig(self):
        """The force weights (f_1/f, f_2/f) as a numpy function of (cos theta_1,
        sin theta_1, cos theta_2, sin theta_2), from the split's force balance."""
        return _weights_in_trig(self._split)

    def pool(self, rng: np.random.Generator, n: int, theta_max: float, dim: int) -> np.ndarray:
        """``n`` independent splits, shape (8, n): see ``sampling.draw_pool``."""
        return sampling.draw_pool(self, rng, n, theta_max, dim)

    def children(self, rng: np.random.Generator, dirs: np.ndarray, theta_max: float,
                 dim: int) -> tuple[np.ndarray, np.ndarray]:
        """Weights (n, 2) and unit directions (n, 2, dim) of the children of a batch of
        chains with unit directions ``dirs`` (n, dim): see ``sampling.children``."""
        return sampling.children(self, rng, dirs, theta_max, dim)

    def kernel(self, theta_max, dim: int = 2) -> ChildKernel:
        """The force-weighted single-child kernel K(n.n') at ``theta_max`` (``child_kernel.py``)."""
        return ChildKernel(self, self.check(theta_max, dim), dim)


@lru_cache(maxsize=None)
def _weights_in_trig(split):
    """Lambdify the split's weights in c_i = cos theta_i, s_i = sin theta_i (expand_trig,
    then substitution); both splits of ``theory.kernel`` are rational in them."""
    a1, a2 = split.angles
    c1, s1, c2, s2 = sp.symbols("c1 s1 c2 s2")
    rep = {sp.sin(a1): s1, sp.cos(a1): c1, sp.sin(a2): s2, sp.cos(a2): c2}
    ws = [sp.expand_trig(sp.sympify(w)).subs(rep) for w in split.weights]
    if any(w.free_symbols & {a1, a2} for w in ws):
        raise ArithmeticError(f"the weights of the {split.name} split are not rational in cos and sin")
    return sp.lambdify((c1, s1, c2, s2), ws, "numpy", cse=True)


@dataclass(frozen=True)
class SymmetricLaw(SplitLaw):
    """Symmetric split, theta with unnormalized density ``density`` on [0, theta_M].

    Parameters
    ----------
    density : sympy expression in ``chainsplit.theory.kernel.theta`` (and optionally ``D``)
        Unnormalized, nonnegative, integrable on [0, pi/2].
    """

    density: sp.Expr = sp.S.One
    family: ClassVar[str] = "symmetric"
    variables: ClassVar[tuple] = (kernel.theta,)

    def density_at(self, dim: int) -> sp.Expr:
        return sp.sympify(self.density).subs(D_SYM, dim)

    def diverges_at_half_pi(self, dim: int) -> bool:
        """Does a0 diverge as theta_M -> pi/2?

        a0 = <1/cos theta> is finite iff ``density(pi/2 - u) / u`` is integrable at
        u = 0.  Decided analytically by SymPy: it diverges if the density does not
        vanish at pi/2, or vanishes as slowly as 1/log(1/u) (limit of
        density * log(1/u) nonzero); a density vanishing like a power of u converges.
        """
        return _symmetric_diverges(self.density_at(dim))

    @cached_property
    def _split(self):
        return kernel.symmetric_split()

    def integrands(self, dim: int) -> SymmetricIntegrands:
        return symmetric_integrands(self.density_at(dim))

    def sample_angles(self, rng, n, theta_max, dim):
        th = self._inverse_cdf(dim, theta_max)(rng.random(n))
        return th, th

    def _inverse_cdf(self, dim: int, theta_max: float):
        rho = self.density_at(dim)
        kind = _cdf_kind(rho)
        if kind == "uniform":
            return lambda x: theta_max * x
        if kind == "sine":
            # cos theta uniform on [cos theta_M, 1]; 1 - cos written without cancellation
            h = 2 * np.sin(theta_max / 2) ** 2
            return lambda x: 2 * np.arcsin(np.sqrt(np.clip(x * h / 2, 0, 1)))
        return _tabulated_inverse_cdf(rho, float(theta_max))


@lru_cache(maxsize=None)
def _symmetric_diverges(rho: sp.Expr) -> bool:
    r = rho.subs(THETA, sp.pi / 2 - U)
    if sp.limit(r, U, 0, "+") != 0:
        return True
    return bool(sp.limit(r * sp.log(1 / U), U, 0, "+") != 0)


@lru_cache(maxsize=None)
def _cdf_kind(rho: sp.Expr) -> str:
    """How to sample theta from this density (decided once per density: the engines
    draw every step)."""
    if rho == 1:
        return "uniform"
    if sp.simplify(rho - sp.sin(THETA)) == 0:
        return "sine"
    return "table"


@lru_cache(maxsize=64)
def _tabulated_inverse_cdf(rho: sp.Expr, theta_max: float, n: int = 4097):
    """Inverse CDF by interpolation of a fine trapezoid table (general user densities).

    Approximate (about 1e-7 in theta for smooth densities): the built-in laws are
    sampled exactly.
    """
    grid = np.linspace(0.0, theta_max, n)
    vals = np.broadcast_to(np.asarray(sp.lambdify(THETA, rho, "numpy")(grid), dtype=float), grid.shape)
    cdf = np.concatenate([[0.0], np.cumsum((vals[1:] + vals[:-1]) / 2 * np.diff(grid))])
    cdf /= cdf[-1]
    return lambda x: np.interp(x, cdf, grid)


@dataclass(frozen=True)
class PlanarLaw(SplitLaw):
    """Two children in one plane at angles theta_1, theta_2 (opposite sides of n').

    Parameters
    ----------
    density : sympy expression in ``chainsplit.theory.kernel.theta1, theta2``
        Unnormalized joint density on [0, theta_M]^2 (1: independent and uniform).
    sampler : callable (rng, n, theta_max) -> (th1, th2), optional
        Needed for a non-uniform density (the built-in law samples directly).
    """

    density: sp.Expr = sp.S.One
    sampler: object = field(default=None, compare=False)
    family: ClassVar[str] = "planar"
    variables: ClassVar[tuple] = (kernel.theta1, kernel.theta2)

    def density_at(self, dim: int) -> sp.Expr:
        return sp.sympify(self.density)

    def diverges_at_half_pi(self, dim: int) -> bool:
        """With a bounded density the only singularity of a0 is the corner
        theta_1 = theta_2 = pi/2 where 1/cos((t1+t2)/2) ~ 2/(u1+u2); in two dimensions
        that is integrable (the Duffy map turns it into a bounded integrand), so a0 stays
        finite at theta_M = pi/2.  A density unbounded at the corner is reported as
        divergent, conservatively."""
        return _planar_diverges(sp.sympify(self.density))

    @cached_property
    def _split(self):
        return kernel.independent_split()

    @cached_property
    def exchangeable(self) -> bool:
        """Is the joint density symmetric under theta_1 <-> theta_2?  (The integrands of
        alpha and beta always are: they sum over both children.)"""
        rho = sp.sympify(self.density)
        swapped = rho.subs({kernel.theta1: kernel.theta2, kernel.theta2: kernel.theta1}, simultaneous=True)
        return sp.simplify(rho - swapped) == 0

    def integrands(self, dim: int) -> PlanarIntegrands:
        return planar_integrands(sp.sympify(self.density))

    def sample_angles(self, rng, n, theta_max, dim):
        if self.sampler is not None:
            return self.sampler(rng, n, theta_max)
        if not self._uniform:
            raise ValueError(f"law {self.name!r} has a non-uniform density and no sampler")
        # (1 - U) in (0, 1]: the corner theta_1 = theta_2 = 0 (0/0 weights) is never drawn
        th = rng.random((2, n))
        np.subtract(1.0, th, out=th)
        th *= theta_max
        return th[0], th[1]

    @cached_property
    def _uniform(self) -> bool:
        return sp.sympify(self.density) == 1


@lru_cache(maxsize=None)
def _planar_diverges(rho: sp.Expr) -> bool:
    corner = sp.limit(rho.subs({kernel.theta1: sp.pi / 2 - U, kernel.theta2: sp.pi / 2 - U}), U, 0, "+")
    return bool(corner.is_infinite)


UNIFORM_ANGLE = SymmetricLaw("symmetric-uniform-angle",
                             "symmetric split, theta uniform in [0, theta_M]", density=sp.S.One, trusted=True)
UNIFORM_CAP = SymmetricLaw("symmetric-uniform-cap",
                           "symmetric split, n_i uniform on the cap of half-angle theta_M "
                           "(density sin^(D-2) theta)", density=sp.sin(THETA) ** (D_SYM - 2), trusted=True)
INDEPENDENT = PlanarLaw("independent-angles",
                        "the paper's simulation rule: theta_1, theta_2 independent, uniform in "
                        "[0, theta_M], on opposite sides of n' in one plane, forces from balance",
                        density=sp.S.One, trusted=True)

LAWS: dict[str, SplitLaw] = {law.name: law for law in (UNIFORM_ANGLE, UNIFORM_CAP, INDEPENDENT)}


def get_law(name) -> SplitLaw:
    """A law by name, by a user spec ``symmetric:<density>`` or ``planar:<density>``
    (``user_laws``), or the law itself."""
    if isinstance(name, SplitLaw):
        return name
    if isinstance(name, str) and ":" in name:
        from .user_laws import law_from_spec   # user_laws builds on this module's classes
        return law_from_spec(name)
    if name not in LAWS:
        raise ValueError(f"law must be one of {sorted(LAWS)}, or a user law 'symmetric:<density of theta>' or "
                         f"'planar:<density of theta1, theta2>', got {name!r}")
    return LAWS[name]
