"""User split laws: from a density written as text, in Python, in a scene or on the command line.

A law is named by a *spec* wherever a law name is accepted (``get_law``, scene files'
``splitting.law``, the CLI's ``--law``)::

    symmetric:<density of theta>              e.g. "symmetric:cos(theta)**2"
    planar:<density of theta1, theta2>        e.g. "planar:1 + theta1*theta2"

The density is unnormalized and checked to be a probability density on the range
(``density_check``) before anything is computed with it.

Sampling.  A symmetric law is sampled by its inverse CDF (``laws.SymmetricLaw``).  A
planar law with a non-uniform density and no sampler of its own is sampled exactly by
rejection from the uniform square: a candidate (theta_1, theta_2) is kept with probability
rho / M, M an upper bound of rho (the largest value on a 257 x 257 grid, polished by a
bounded optimizer, plus 5 %).  A candidate above M would bias the draws, so it stops the
run with an error instead.  A density too peaked for that (M more than 1000 times its
mean, or unbounded) needs a sampler of its own.

A sampler given by the user (``planar_law(..., sampler=f)``) is tested before use: 2^14
draws must lie in [0, theta_M]^2, be finite, and have the five moments <theta_1>,
<theta_2>, <theta_1^2>, <theta_2^2>, <theta_1 theta_2> of the density within 5 standard
errors (a correct sampler fails this with probability about 3e-6).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import sympy as sp
from scipy import integrate, optimize

from chainsplit.theory import kernel
from chainsplit.theory.indices import D as D_SYM

from .density_check import DensityError
from .laws import PlanarLaw, SplitLaw, SymmetricLaw
from .validate import parse_expression

__all__ = ["RejectionSampler", "SamplerError", "check_sampler", "law_from_spec", "planar_law", "symmetric_law"]

_CHECK_DRAWS = 1 << 14
_CHECK_SIGMAS = 5.0


class SamplerError(ValueError):
    """A user's sampler does not draw from its law's density."""


def symmetric_law(name: str, density, description: str = "user-defined symmetric law") -> SymmetricLaw:
    """A user symmetric law from a density of theta (SymPy expression or string in ``theta``
    and optionally ``D``)."""
    names = {"theta": kernel.theta, "D": D_SYM}
    expr = parse_expression(density, f"the density of law {name!r}", names) if isinstance(density, str) else density
    extra = sp.sympify(expr).free_symbols - {kernel.theta, D_SYM}
    if extra:
        raise ValueError(f"density must be an expression in theta (and D), got symbols {extra}")
    return SymmetricLaw(name, description, density=expr)


def planar_law(name: str, density, sampler=None, description: str = "user-defined planar law") -> PlanarLaw:
    """A user planar law from a joint density of (theta1, theta2) on [0, theta_M]^2.

    Parameters
    ----------
    density : SymPy expression or string in ``theta1``, ``theta2``
    sampler : callable (rng, n, theta_max) -> (theta1, theta2), arrays of shape (n,), optional
        Tested against the density before use (``check_sampler``).  Without one, a
        non-uniform density is sampled exactly by rejection (:class:`RejectionSampler`).
    """
    names = {"theta1": kernel.theta1, "theta2": kernel.theta2}
    expr = parse_expression(density, f"the density of law {name!r}", names) if isinstance(density, str) else density
    extra = sp.sympify(expr).free_symbols - {kernel.theta1, kernel.theta2}
    if extra:
        raise ValueError(f"density must be an expression in theta1, theta2, got symbols {extra}")
    own = sampler is not None
    if sampler is None and sp.sympify(expr) != 1:
        sampler = RejectionSampler(name, sp.sympify(expr))
    return _CheckedPlanarLaw(name, description, density=expr, sampler=sampler, user_sampler=own)


@dataclass(frozen=True)
class _CheckedPlanarLaw(PlanarLaw):
    """A planar law whose ``check`` also tests a user's sampler against the density."""

    user_sampler: bool = field(default=False, compare=False)

    def check(self, theta_max, dim: int = 2):
        ang = super().check(theta_max, dim)
        if self.user_sampler and float(ang) > 0:
            check_sampler(self, float(ang))
        return ang


@lru_cache(maxsize=64)
def law_from_spec(spec: str) -> SplitLaw:
    """The law a spec ``symmetric:<density>`` or ``planar:<density>`` names (its name is the spec)."""
    family, _, text = spec.partition(":")
    family = family.strip()
    if family == "symmetric":
        return symmetric_law(spec, text.strip(), "user symmetric law, density " + text.strip())
    if family == "planar":
        return planar_law(spec, text.strip(), description="user planar law, density " + text.strip())
    raise ValueError(f"a user law is written 'symmetric:<density of theta>' or "
                     f"'planar:<density of theta1, theta2>', got {spec!r}")


class RejectionSampler:
    """Exact draws of (theta_1, theta_2) from a bounded joint density by rejection."""

    def __init__(self, name: str, density: sp.Expr):
        self.name = name
        self.density = density
        self._f = sp.lambdify((kernel.theta1, kernel.theta2), density, "numpy")
        self._bounds: dict[float, tuple[float, float]] = {}

    def __repr__(self) -> str:
        return f"RejectionSampler({self.density})"

    def f(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):
            return np.broadcast_to(np.asarray(self._f(x, y), dtype=float), np.shape(x))

    def bound(self, theta_max: float) -> tuple[float, float]:
        """(M, acceptance): the upper bound used and the expected fraction kept."""
        if theta_max not in self._bounds:
            t = np.linspace(0.0, theta_max, 257)
            x, y = np.meshgrid(t, t, indexing="ij")
            v = self.f(x, y)
            if not np.all(np.isfinite(v)):
                raise DensityError(f"law {self.name!r}: its density is unbounded on [0, {theta_max:.6g}]^2 rad, "
                                   "so it cannot be sampled by rejection: give the law a sampler")
            k = np.unravel_index(int(np.argmax(v)), v.shape)
            opt = optimize.minimize(lambda p: -float(self.f(p[0], p[1])), [x[k], y[k]],
                                    bounds=[(0.0, theta_max)] * 2, method="L-BFGS-B")
            top = max(float(v[k]), -float(opt.fun) if np.isfinite(opt.fun) else 0.0)
            mean = float(np.mean(v))
            if not mean > 0 or top > 1000 * mean:
                raise DensityError(f"law {self.name!r}: its density is too peaked on [0, {theta_max:.6g}]^2 rad "
                                   f"(largest value {top:.4g}, mean {mean:.4g}) for rejection sampling: "
                                   "give the law a sampler")
            self._bounds[theta_max] = (1.05 * top, mean / (1.05 * top))
        return self._bounds[theta_max]

    def __call__(self, rng: np.random.Generator, n: int, theta_max: float):
        m_bound, acc = self.bound(float(theta_max))
        parts, got = [], 0
        while got < n:
            m = int((n - got) / acc * 1.1) + 64
            u = rng.random((3, m))
            x, y = (1.0 - u[0]) * theta_max, (1.0 - u[1]) * theta_max   # (0, theta_M]: no 0/0 corner
            v = self.f(x, y)
            if np.any(v > m_bound):
                i = int(np.argmax(v))
                raise DensityError(f"law {self.name!r}: its density reaches {v[i]:.6g} at theta1 = {x[i]:.6g}, "
                                   f"theta2 = {y[i]:.6g}, above the rejection bound {m_bound:.6g}; the draws "
                                   "would be biased: give the law a sampler")
            keep = u[2] * m_bound < v
            parts.append((x[keep], y[keep]))
            got += int(np.count_nonzero(keep))
        th1 = np.concatenate([p[0] for p in parts])[:n]
        th2 = np.concatenate([p[1] for p in parts])[:n]
        return th1, th2


def density_moments(law: PlanarLaw, theta_max: float) -> np.ndarray:
    """<theta_1>, <theta_2>, <theta_1^2>, <theta_2^2>, <theta_1 theta_2> under the
    normalized density (scipy's adaptive dblquad), and the same of squares for the
    standard errors: shape (2, 5)."""
    f = sp.lambdify((kernel.theta1, kernel.theta2), sp.sympify(law.density), "numpy")
    gs = [lambda a, b: a, lambda a, b: b, lambda a, b: a * a, lambda a, b: b * b, lambda a, b: a * b]

    def q(g):
        return integrate.dblquad(lambda b, a: float(f(a, b)) * g(a, b), 0, theta_max, 0, theta_max,
                                 epsabs=0, epsrel=1e-9)[0]

    norm = q(lambda a, b: 1.0)
    first = np.array([q(g) for g in gs]) / norm
    second = np.array([q(lambda a, b, g=g: g(a, b) ** 2) for g in gs]) / norm
    return np.array([first, second])


@lru_cache(maxsize=64)
def check_sampler(law: PlanarLaw, theta_max: float) -> None:
    """Raise SamplerError unless the law's sampler draws from its density at ``theta_max``
    (range, finiteness and five moments within 5 standard errors; fixed seed)."""
    where = f"on [0, {theta_max:.6g}]^2 rad"
    try:
        th1, th2 = law.sampler(np.random.default_rng(20011), _CHECK_DRAWS, theta_max)
        th1, th2 = np.asarray(th1, dtype=float), np.asarray(th2, dtype=float)
    except Exception as e:  # noqa: BLE001 - any failure of user code is reported as the sampler's
        raise SamplerError(f"law {law.name!r}: its sampler failed: {type(e).__name__}: {e}") from None
    if th1.shape != (_CHECK_DRAWS,) or th2.shape != (_CHECK_DRAWS,):
        raise SamplerError(f"law {law.name!r}: its sampler must return two arrays of shape ({_CHECK_DRAWS},) "
                           f"for n = {_CHECK_DRAWS}, got {th1.shape} and {th2.shape}")
    both = np.concatenate([th1, th2])
    if not np.all(np.isfinite(both)) or both.min() < 0 or both.max() > theta_max:
        raise SamplerError(f"law {law.name!r}: its sampler draws angles outside {where} "
                           f"(from {np.nanmin(both):.6g} to {np.nanmax(both):.6g}, or NaN)")
    (mean, mean_sq) = density_moments(law, theta_max)
    vals = np.array([th1, th2, th1 * th1, th2 * th2, th1 * th2])
    se = np.sqrt(np.maximum(mean_sq - mean ** 2, 1e-300) / _CHECK_DRAWS)
    z = (vals.mean(axis=1) - mean) / se
    k = int(np.argmax(np.abs(z)))
    if abs(z[k]) > _CHECK_SIGMAS:
        names = ["<theta1>", "<theta2>", "<theta1^2>", "<theta2^2>", "<theta1 theta2>"]
        raise SamplerError(f"law {law.name!r}: its sampler does not draw from its density {where}: "
                           f"{names[k]} is {vals[k].mean():.6g} over {_CHECK_DRAWS} draws against "
                           f"{mean[k]:.6g} from the density ({z[k]:+.1f} standard errors; the rule is 5)")
