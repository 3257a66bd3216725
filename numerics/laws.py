"""Split laws: one object per law, used by the quadrature and by the Monte Carlo sampler.

A law says how the two children of a split are drawn: their angles to the incoming
direction (the force weights then follow from force balance, derived in
``theory.kernel``).  Two families cover the paper and user laws:

* :class:`SymmetricLaw`: both children at the same angle theta, theta with an
  (unnormalized) density on [0, theta_M] given as a SymPy expression in ``theta``
  (and possibly ``D`` and ``theta_M``).  Built in: ``symmetric-uniform-angle``
  (density 1) and ``symmetric-uniform-cap`` (density sin^(D-2) theta: n_i uniform
  on the cap of half-angle theta_M).
* :class:`PlanarLaw`: two angles theta_1, theta_2 on opposite sides of n' in one
  plane, with a joint density on [0, theta_M]^2.  Built in: ``independent-angles``,
  the paper's simulation rule (density 1).

The quadrature (``moments.py``) integrates exactly the integrands that these objects
expose, and both Monte Carlo engines draw their splits with :meth:`SplitLaw.pool` (and
:meth:`SplitLaw.children` turns them into child directions for a batch); so theory and
simulation cannot drift apart.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import mpmath as mp
import numba
import numpy as np
import sympy as sp

from chainsplit.theory import kernel
from chainsplit.theory.indices import D as D_SYM

from .angles import Angle, parse_angle

THETA, T, T1, T2, U, THM = kernel.theta, kernel.t, kernel.t1, kernel.t2, kernel.u, kernel.theta_M
_MODULES_NP = ["numpy", {"sinc": lambda x: np.sinc(x / np.pi)}]
_MODULES_MP = ["mpmath", {"sinc": mp.sinc}]


def _lam(args, expr):
    """Lambdify for mpmath and numpy at once."""
    return (sp.lambdify(args, expr, modules=_MODULES_MP),
            sp.lambdify(args, expr, modules=_MODULES_NP))


def check_dim(dim, name: str = "dim", lo: int = 2, hi: int | None = None) -> int:
    """An integer dimension in [lo, hi], or a ValueError naming it."""
    ok = isinstance(dim, (int, np.integer)) and not isinstance(dim, bool)
    if not ok and isinstance(dim, str) and dim.strip().lstrip("-").isdigit():
        dim, ok = int(dim), True
    rng = f"[{lo}, {hi}]" if hi else f">= {lo}"
    if not ok or dim < lo or (hi is not None and dim > hi):
        raise ValueError(f"{name} must be an integer {rng}, got {dim!r}")
    return int(dim)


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

    def check(self, theta_max, dim: int = 2) -> Angle:
        """Validate (theta_max, dim) for this law; returns the parsed angle."""
        check_dim(dim, "dim", self.min_dim, self.max_dim)
        return parse_angle(theta_max, "theta_max", 0, sp.pi / 2)

    # Monte Carlo --------------------------------------------------------------
    @abstractmethod
    def sample_angles(self, rng: np.random.Generator, n: int, theta_max: float, dim: int):
        """Angles (theta_1, theta_2) of the two children, arrays of shape (n,)."""

    @abstractmethod
    def weights(self, th1: np.ndarray, th2: np.ndarray) -> np.ndarray:
        """f_i / f from force balance, shape (n, 2)."""

    @abstractmethod
    def integrands(self, dim: int) -> dict:
        """Callables (mpmath, numpy) of the pieces the quadrature integrates."""

    @abstractmethod
    def diverges_at_half_pi(self, dim: int) -> bool:
        """Whether a0 -> infinity as theta_M -> pi/2."""

    def pool(self, rng: np.random.Generator, n: int, theta_max: float, dim: int) -> np.ndarray:
        """``n`` independent draws of everything a split needs, shape (8, n).

        Rows: cos, sin of theta_1 and theta_2; the force weights f_1/f, f_2/f (force
        balance, from ``theory.kernel``, lambdified in the cosines and sines so that no
        further trigonometry is needed); the orientation of the split plane: in 2-D the
        mirror side (+1 or -1, keeping the law isotropic whatever its asymmetry; always +1
        for a law symmetric under theta_1 <-> theta_2, which mirroring leaves unchanged)
        and 0, in 3-D the cosine and sine of a uniform azimuth around the incoming
        direction.  Both Monte Carlo engines draw their splits here, through
        :func:`child_dirs`.
        """
        th1, th2 = self.sample_angles(rng, n, theta_max, dim)
        same = th2 is th1
        out = np.empty((8, n))  # one contiguous row per column, written in place
        # cos and sin from t = tan(theta/2): numpy's tan is vectorized, its sin and cos
        # are not (about 3 ns against 15 ns per element here)
        np.tan(np.multiply(th1, 0.5, out=out[0]), out=out[0])
        if not same:
            np.tan(np.multiply(th2, 0.5, out=out[2]), out=out[2])
        if dim != 2:
            np.tan(np.multiply(np.pi, rng.random(n, out=out[6]) - 0.5, out=out[6]), out=out[6])
        elif self.exchangeable:
            out[6] = 0.0
        else:
            rng.random(n, out=out[6])
        _trig_rows(out, same, dim == 2)
        trig = self._weights_trig
        if trig is not None:
            out[4], out[5] = trig(out[0], out[1], out[2], out[3])
        else:
            out[4:6] = self.weights(th1, th2).T
        return out

    @property
    def exchangeable(self) -> bool:
        """Is the law unchanged by swapping the two children (theta_1 <-> theta_2)?"""
        return True

    @cached_property
    def _weights_trig(self):
        """The weights as numpy functions of (c1, s1, c2, s2), or None where the split's
        weights are not rational in them."""
        return _weights_in_trig(self._split)

    def children(self, rng: np.random.Generator, dirs: np.ndarray, theta_max: float,
                 dim: int) -> tuple[np.ndarray, np.ndarray]:
        """Draw the two children of a batch of chains.

        Parameters
        ----------
        rng : numpy Generator
        dirs : array (n, dim)
            Unit directions of the incoming chains.
        theta_max : float, radians in [0, pi/2]
        dim : 2 or 3

        Returns
        -------
        weights : array (n, 2)
            Child force / parent force (from force balance).
        child_dirs : array (n, 2, dim)
            Unit directions of the children.
        """
        if dim not in (2, 3):
            raise ValueError(f"dim must be 2 or 3 for sampling, got {dim}")
        pool = self.pool(rng, dirs.shape[0], theta_max, dim)
        kids = np.empty((dirs.shape[0], 2, dim))
        _child_dirs_all(np.ascontiguousarray(dirs, dtype=float), pool, kids)
        return pool[4:6].T.copy(), kids


@numba.njit(cache=True)
def _trig_rows(out, same, planar):  # pragma: no cover - compiled
    """Turn the pool's rows of t = tan(theta/2) into cos theta = (1 - t^2)/(1 + t^2) and
    sin theta = 2t/(1 + t^2) (rows 0, 1 and 2, 3; the azimuth in rows 6, 7 in 3-D; within
    2.3e-16 of numpy's cos and sin), and in 2-D the uniform in row 6 into the mirror side
    (+1 where it is <= 1/2), row 7 into 0."""
    for i in range(out.shape[1]):
        t = out[0, i]
        d = 1.0 / (1.0 + t * t)
        out[0, i], out[1, i] = (1.0 - t * t) * d, 2.0 * t * d
        if same:
            out[2, i], out[3, i] = out[0, i], out[1, i]
        else:
            t = out[2, i]
            d = 1.0 / (1.0 + t * t)
            out[2, i], out[3, i] = (1.0 - t * t) * d, 2.0 * t * d
        if planar:
            out[6, i] = 1.0 if out[6, i] <= 0.5 else -1.0
            out[7, i] = 0.0
        else:
            t = out[6, i]
            d = 1.0 / (1.0 + t * t)
            out[6, i], out[7, i] = (1.0 - t * t) * d, 2.0 * t * d


def _weights_in_trig(split):
    """Lambdify the split's weights in c_i = cos theta_i, s_i = sin theta_i (expand_trig,
    then substitution); None if an angle is left over."""
    if hasattr(split, "angles"):
        a1, a2 = split.angles
    else:
        a1 = a2 = kernel.theta
    c1, s1, c2, s2 = sp.symbols("c1 s1 c2 s2")
    rep = {sp.sin(a1): s1, sp.cos(a1): c1, sp.sin(a2): s2, sp.cos(a2): c2}
    ws = [sp.expand_trig(sp.sympify(w)).subs(rep) for w in split.weights]
    if any(w.free_symbols & {a1, a2} for w in ws):
        return None
    return sp.lambdify((c1, s1, c2, s2), ws, "numpy", cse=True)


@numba.njit(cache=True, inline="always")
def child_dirs(nx, ny, nz, pool, i, planar):  # pragma: no cover - compiled
    """The two children's unit directions (ax, ay, az, bx, by, bz) of the incoming unit
    direction (nx, ny, nz) for draw ``i`` of :meth:`SplitLaw.pool`.  ``planar``: the
    2-D case, directions in the x-z plane (ny = 0), the split mirrored by pool[6, i]."""
    c1, s1, c2, s2 = pool[0, i], pool[1, i], pool[2, i], pool[3, i]
    if planar:
        px, py, pz = -nz * pool[6, i], 0.0, nx * pool[6, i]
    else:
        # an orthonormal basis (e1, e2) of the plane normal to n (Duff et al. 2017); a
        # uniform azimuth makes the result independent of that choice
        sg = 1.0 if nz >= 0 else -1.0
        a = -1.0 / (sg + nz)
        b = nx * ny * a
        cp, sp_ = pool[6, i], pool[7, i]
        px = cp * (1 + sg * nx * nx * a) + sp_ * b
        py = cp * (sg * b) + sp_ * (sg + ny * ny * a)
        pz = cp * (-sg * nx) + sp_ * (-ny)
    return (c1 * nx + s1 * px, c1 * ny + s1 * py, c1 * nz + s1 * pz,
            c2 * nx - s2 * px, c2 * ny - s2 * py, c2 * nz - s2 * pz)


@numba.njit(cache=True)
def _child_dirs_all(dirs, pool, out):  # pragma: no cover - compiled
    planar = dirs.shape[1] == 2
    for i in range(dirs.shape[0]):
        if planar:
            ax, ay, az, bx, by, bz = child_dirs(dirs[i, 0], 0.0, dirs[i, 1], pool, i, True)
            out[i, 0, 0], out[i, 0, 1], out[i, 1, 0], out[i, 1, 1] = ax, az, bx, bz
        else:
            ax, ay, az, bx, by, bz = child_dirs(dirs[i, 0], dirs[i, 1], dirs[i, 2], pool, i, False)
            out[i, 0, 0], out[i, 0, 1], out[i, 0, 2] = ax, ay, az
            out[i, 1, 0], out[i, 1, 1], out[i, 1, 2] = bx, by, bz


@dataclass(frozen=True)
class SymmetricLaw(SplitLaw):
    """Symmetric split, theta with unnormalized density ``density`` on [0, theta_M].

    Parameters
    ----------
    density : sympy expression in ``theory.kernel.theta`` (and optionally ``D``)
        Unnormalized, nonnegative, integrable on [0, pi/2].
    """

    density: sp.Expr = sp.S.One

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

    def integrands(self, dim: int) -> dict:
        """Callables (mpmath, numpy) of every piece the quadrature needs.

        Keys: ``rho`` (theta), ``alpha``, ``beta`` (theta); ``rho_s``, ``alpha_s``,
        ``beta_s`` (t, theta_M) in the scaled variable theta = theta_M t with
        alpha/theta_M^2, beta/theta_M^2 and the density divided by its leading power;
        ``rho_u``, ``alpha_u``, ``beta_u`` (u) with theta = pi/2 - u.
        """
        return _symmetric_integrands(self, dim)

    def sample_angles(self, rng, n, theta_max, dim):
        th = self._inverse_cdf(dim, theta_max)(rng.random(n))
        return th, th

    def weights(self, th1, th2):
        w = self._weights_np(th1)
        return np.stack([w, w], axis=1)

    @cached_property
    def _weights_np(self):
        return sp.lambdify(THETA, self._split.weights[0], "numpy")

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
    """How to sample theta from this density (decided once: the engines call per step)."""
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


_SYM_CACHE: dict = {}


def _leading_power(expr: sp.Expr, var: sp.Symbol) -> sp.Expr:
    """The exponent k with expr ~ var^k as var -> 0+ (for scaling densities)."""
    return sp.limit(var * sp.diff(sp.log(expr), var), var, 0, "+")


def _symmetric_integrands(law: SymmetricLaw, dim: int) -> dict:
    key = (law.name, sp.srepr(law.density), dim)
    if key in _SYM_CACHE:
        return _SYM_CACHE[key]
    s = law._split
    rho = law.density_at(dim)
    ga, gb = s.alpha_integrand(), s.beta_integrand()
    rho_t = rho.subs(THETA, THM * T)
    k = _leading_power(rho_t.subs(T, 1), THM) if rho_t.has(THM) else 0
    rho_s = sp.powsimp(sp.expand_power_base(
        rho_t.replace(sp.sin, lambda x: x * sp.sinc(x)) / THM ** k, force=True), force=True)
    out = {
        "rho": _lam((THETA,), rho), "alpha": _lam((THETA,), ga), "beta": _lam((THETA,), gb),
        "rho_s": _lam((T, THM), rho_s),
        "alpha_s": _lam((T, THM), kernel.scaled(ga, (THETA,), (T,))),
        "beta_s": _lam((T, THM), kernel.scaled(gb, (THETA,), (T,))),
        "rho_u": _lam((U,), kernel.near_half_pi(rho, THETA)),
        "alpha_u": _lam((U,), kernel.near_half_pi(ga, THETA)),
        "beta_u": _lam((U,), kernel.near_half_pi(gb, THETA)),
    }
    # (alpha, beta) of the scaled variable in one numpy function sharing sinc(theta_M t / 2)
    sa, sb = kernel.scaled(ga, (THETA,), (T,)), kernel.scaled(gb, (THETA,), (T,))
    out["alpha_beta_s"] = (None, sp.lambdify((T, THM), [sa, sb], modules=_MODULES_NP, cse=True))
    _SYM_CACHE[key] = out
    return out


@dataclass(frozen=True)
class PlanarLaw(SplitLaw):
    """Two children in one plane at angles theta_1, theta_2 (opposite sides of n').

    Parameters
    ----------
    density : sympy expression in ``theory.kernel.theta1, theta2``
        Unnormalized joint density on [0, theta_M]^2 (1: independent and uniform).
    sampler : callable (rng, n, theta_max) -> (th1, th2), optional
        Needed for a non-uniform density (the built-in law samples directly).
    """

    density: sp.Expr = sp.S.One
    sampler: object = field(default=None, compare=False)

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

    def is_symmetric(self) -> bool:
        """Is the joint density symmetric under theta_1 <-> theta_2?  (The integrands
        of alpha and beta always are: they sum over both children.)"""
        rho = sp.sympify(self.density)
        swapped = rho.subs({kernel.theta1: kernel.theta2, kernel.theta2: kernel.theta1}, simultaneous=True)
        return sp.simplify(rho - swapped) == 0

    @cached_property
    def exchangeable(self) -> bool:
        return self.is_symmetric()  # decided once: the engines draw pools all the time

    def integrands(self, dim: int) -> dict:
        return _planar_integrands(self)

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
        return sp.sympify(self.density) == 1  # decided once: the engines sample every step

    def weights(self, th1, th2):
        return np.stack([self._w1(th1, th2), self._w2(th1, th2)], axis=1)

    @cached_property
    def _w1(self):
        return sp.lambdify((kernel.theta1, kernel.theta2), self._split.weights[0], "numpy")

    @cached_property
    def _w2(self):
        return sp.lambdify((kernel.theta1, kernel.theta2), self._split.weights[1], "numpy")


@lru_cache(maxsize=None)
def _planar_diverges(rho: sp.Expr) -> bool:
    corner = sp.limit(rho.subs({kernel.theta1: sp.pi / 2 - U, kernel.theta2: sp.pi / 2 - U}), U, 0, "+")
    return bool(corner.is_infinite)


_PLANAR_CACHE: dict = {}


def _planar_integrands(law: PlanarLaw) -> dict:
    """``all_s(t1, t2, theta_M)`` and ``all_u(u1, u2)``: (rho, rho alpha, rho beta).

    ``_s``: theta_i = theta_M t_i with alpha, beta divided by theta_M^2; ``_u``:
    theta_i = pi/2 - u_i.  One function returns all three, with common subexpressions
    shared (``cse``), since the quadrature needs them at the same nodes.
    """
    cache_key = (law.name, sp.srepr(law.density))
    if cache_key in _PLANAR_CACHE:
        return _PLANAR_CACHE[cache_key]
    th = (kernel.theta1, kernel.theta2)
    ga = kernel.independent_alpha_product()
    gb = law._split.beta_integrand()
    rho = sp.sympify(law.density)
    uu = sp.symbols("u1 u2", nonnegative=True)
    to_u = {th[0]: sp.pi / 2 - uu[0], th[1]: sp.pi / 2 - uu[1]}
    rs = rho.subs({th[0]: THM * T1, th[1]: THM * T2})
    sa, sb = kernel.scaled(ga, th, (T1, T2)), kernel.scaled(gb, th, (T1, T2))
    # substitution only: simplify() would recombine the non-cancelling form of beta
    ru, au, bu = rho.subs(to_u), ga.subs(to_u), gb.subs(to_u)
    out = {"rho": _lam(th, rho)}
    for name, args, exprs in (("all_s", (T1, T2, THM), [rs, rs * sa, rs * sb]),
                              ("all_u", uu, [ru, ru * au, ru * bu])):
        out[name] = (sp.lambdify(args, exprs, modules=_MODULES_MP, cse=True),
                     sp.lambdify(args, exprs, modules=_MODULES_NP, cse=True))
    _PLANAR_CACHE[cache_key] = out
    return out


UNIFORM_ANGLE = SymmetricLaw("symmetric-uniform-angle",
                             "symmetric split, theta uniform in [0, theta_M]", density=sp.S.One)
UNIFORM_CAP = SymmetricLaw("symmetric-uniform-cap",
                           "symmetric split, n_i uniform on the cap of half-angle theta_M "
                           "(density sin^(D-2) theta)", density=sp.sin(THETA) ** (D_SYM - 2))
INDEPENDENT = PlanarLaw("independent-angles",
                        "the paper's simulation rule: theta_1, theta_2 independent, uniform in "
                        "[0, theta_M], on opposite sides of n' in one plane, forces from balance",
                        density=sp.S.One)

LAWS: dict[str, SplitLaw] = {law.name: law for law in (UNIFORM_ANGLE, UNIFORM_CAP, INDEPENDENT)}


def get_law(name) -> SplitLaw:
    """A law by name (or the law itself)."""
    if isinstance(name, SplitLaw):
        return name
    if name not in LAWS:
        raise ValueError(f"law must be one of {sorted(LAWS)}, got {name!r}")
    return LAWS[name]


def symmetric_law(name: str, density, description: str = "user-defined symmetric law") -> SymmetricLaw:
    """A user symmetric law from a density of theta (SymPy expression or string in ``theta``)."""
    expr = sp.sympify(density, locals={"theta": THETA, "D": D_SYM}) if isinstance(density, str) else density
    extra = expr.free_symbols - {THETA, D_SYM}
    if extra:
        raise ValueError(f"density must be an expression in theta (and D), got symbols {extra}")
    return SymmetricLaw(name, description, density=expr)
