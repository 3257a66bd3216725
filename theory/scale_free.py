"""Every scale-free point response of a half-plane is radial, whatever the medium.

``flamant.py`` finds the isotropic elastic half-plane's point-load field radial
(``sigma_thetatheta = sigma_rtheta = 0``).  That is not a property of isotropic
elasticity, nor of any constitutive law: it follows from equilibrium and the absence of
an intrinsic length, and it is derived here.

* A vertical force P (per unit length out of the plane) on the surface of a medium with
  no length of its own can only give ``sigma = (P / r) s(theta)``: stress has the
  dimension of P over a length, and r is the only length.  A medium of chains has the
  mean free path lambda, so its field is ``(P / r) S(theta, r / lambda)``; a scale-free
  large-scale limit, if there is one, is ``S(theta, infinity) = s(theta)``.
* Equilibrium, ``div sigma = 0``, is written in polar coordinates (r, theta), theta from the
  downward vertical, by the chain rule from the Cartesian divergence (the Jacobian is
  inverted here, not copied from a table).  For ``sigma = s(theta) / r`` the radial
  component ``s_rr`` drops out, and the other two obey ``s_rtheta' = s_thetatheta``,
  ``s_thetatheta' = -s_rtheta``: harmonic in theta, two constants.
* A surface free of traction away from the load (theta = +-pi/2, where the surface
  normal is +-e_theta) sets both constants to zero, so ``s_thetatheta = s_rtheta = 0``
  at every angle.  ``s_rr(theta)`` is left free: it is what the constitutive law decides
  (Flamant's ``2 cos(theta) / pi``; an anisotropic elastic medium's other shape; a
  hyperbolic medium's rays), subject only to carrying P.

So ``sigma_thetatheta / sigma_rr -> 0`` at large depth is necessary for every
scale-free continuum limit: elastic of any anisotropy and any Poisson ratio, or
hyperbolic.  A limit with a length of its own (diffusive, with its ``sqrt(D z)``) need not
approach it.  ``paper_checks/radial_stress.py`` measures the ratio on the frozen network.

The converse reads the same fact off a profile.  In 2-D equilibrium alone fixes
``sigma_xz`` and ``sigma_xx`` from ``sigma_zz``: ``sigma_xz = -int d_z sigma_zz dx`` and
``sigma_xx = -int d_z sigma_xz dx``, from far on the left where nothing is carried.  For a
vertical stress of fixed shape, ``sigma_zz = g(x / z) / z`` (width in proportion to depth),
the integrals are done here in ``u = x / z`` and give ``sigma_xz = u g(u) / z``,
``sigma_xx = u^2 g(u) / z``: scale-free, and radial (:func:`self_similar`).  So a hoop
stress ``sigma_thetatheta != 0`` at depth means the vertical stress's shape, not only its
width, is still changing with depth; and a profile that has stopped changing shape makes
the field radial, whatever the medium.

How far from radial a profile that does change shape is, is linear in that change and
exact (:func:`drifting`).  Write ``sigma_zz = g(u, s) / z`` with ``s = ln z``, so that
``d_s g`` at fixed u is the drift of the shape with depth (zero for a fixed shape).  The
same two integrals, done in u with ``d_z = (d_s - u d_u) / z`` at fixed x, give

    z (1 + u^2) sigma_thetatheta = u I[d_s g] - I[v d_s g(v) - I[d_s^2 g]],

with ``I[f](u) = int_{-inf}^u f dv``: a hoop stress is a weighted sum of the drift and of
its own change with depth, nothing else.

The argument is two-dimensional: in a half-space, ``sigma = (P / r^2) s(theta)`` has a hoop
component that equilibrium leaves free, and the point-load field of an isotropic elastic
half-space is radial only at nu = 1/2.
"""
from __future__ import annotations

from functools import lru_cache

import sympy as sp

from . import flamant

__all__ = ["r", "theta", "components", "equilibrium", "general", "constants", "surface_conditions", "radial",
           "x", "z", "u", "g", "self_similar", "s", "drifting"]

r = sp.Symbol("r", positive=True)
theta = sp.Symbol("theta", real=True)   # from the downward vertical: x = r sin(theta), z = r cos(theta)
# printed names (the derivation document); results are keyed "s_rr", "s_rtheta", "s_thetatheta"
NAMES = (r"s_{rr}", r"s_{r\theta}", r"s_{\theta\theta}")
KEYS = ("s_rr", "s_rtheta", "s_thetatheta")
# the Cartesian frame of :func:`self_similar` (flamant's): x across, z down, u = x / z, the profile g(u)
x, z = flamant.x, flamant.z
u = sp.Symbol("u", real=True)
g = sp.Function("g")
s = sp.Symbol("s", real=True)   # ln z (z in any unit): :func:`drifting`'s profile is g(u, s)


@lru_cache(maxsize=None)
def components() -> tuple[sp.Function, ...]:
    """The unknown angular shapes s_rr(theta), s_rtheta(theta), s_thetatheta(theta)."""
    return tuple(sp.Function(n)(theta) for n in NAMES)


@lru_cache(maxsize=None)
def _derivatives() -> tuple[tuple[sp.Expr, sp.Expr], tuple[sp.Expr, sp.Expr]]:
    """(d/dx, d/dz) as combinations of (d/dr, d/dtheta): the rows of the inverse Jacobian
    of x = r sin(theta), z = r cos(theta)."""
    jac = sp.Matrix([[sp.diff(c, v) for v in (r, theta)] for c in (r * sp.sin(theta), r * sp.cos(theta))])
    inv = sp.simplify(jac.inv())   # inv[i, j] = d(r, theta)_i / d(x, z)_j
    return (inv[0, 0], inv[1, 0]), (inv[0, 1], inv[1, 1])


@lru_cache(maxsize=None)
def equilibrium() -> tuple[sp.Expr, sp.Expr]:
    """r^2 (div sigma . e_r, div sigma . e_theta) for sigma = s(theta) / r (P = 1): two
    expressions in the s's that equilibrium sets to zero."""
    srr, srt, stt = components()
    er = sp.Matrix([sp.sin(theta), sp.cos(theta)])      # (x, z) / r
    et = sp.Matrix([sp.cos(theta), -sp.sin(theta)])     # (z, -x) / r, as in flamant.to_polar
    sig = (srr * er * er.T + srt * (er * et.T + et * er.T) + stt * et * et.T) / r
    (dr_x, dt_x), (dr_z, dt_z) = _derivatives()

    def d(f, q):   # d f / dx (q = 0) or d f / dz (q = 1) by the chain rule
        a, b = ((dr_x, dt_x), (dr_z, dt_z))[q]
        return a * sp.diff(f, r) + b * sp.diff(f, theta)
    div = sp.Matrix([d(sig[0, 0], 0) + d(sig[0, 1], 1), d(sig[1, 0], 0) + d(sig[1, 1], 1)])
    return tuple(sp.simplify(sp.expand(r ** 2 * (div.T * e)[0])) for e in (er, et))


@lru_cache(maxsize=None)
def general() -> dict[str, sp.Expr]:
    """s_rtheta and s_thetatheta solving :func:`equilibrium` (constants C1, C2); s_rr
    does not enter it."""
    srr, srt, stt = components()
    eqs = [sp.Eq(e, 0) for e in equilibrium()]
    sol = {s.lhs: s.rhs for s in sp.dsolve(eqs, [srt, stt])}
    return {KEYS[1]: sp.simplify(sol[srt]), KEYS[2]: sp.simplify(sol[stt])}


@lru_cache(maxsize=None)
def surface_conditions() -> dict[sp.Symbol, sp.Expr]:
    """The constants that leave the surface theta = +-pi/2 free of traction (both s_rtheta
    and s_thetatheta vanish there, the normal being +-e_theta)."""
    g = general()
    conds = [g[k].subs(theta, t) for k in KEYS[1:] for t in (sp.pi / 2, -sp.pi / 2)]
    return sp.solve(conds, constants(), dict=True)[0]


@lru_cache(maxsize=None)
def constants() -> tuple[sp.Symbol, ...]:
    """The integration constants of :func:`general`, sorted by name (C1, C2)."""
    return tuple(sorted(set().union(*(e.free_symbols for e in general().values())) - {theta}, key=str))


@lru_cache(maxsize=None)
def radial() -> dict[str, sp.Expr]:
    """s_rtheta and s_thetatheta of a scale-free half-plane field with a free surface:
    both zero for every theta (what the module docstring says)."""
    sc = surface_conditions()
    return {k: sp.simplify(v.subs(sc)) for k, v in general().items()}


def _across(field: sp.Expr) -> sp.Expr:
    """``-int_{-inf}^x d_z field dx'`` for a field of x / z and z, integrated in u = x' / z
    (dx' = z du).  The antiderivative SymPy finds vanishes at u -> -inf when ``u^2 g(u)``
    does (a profile that falls faster than ``1/u^2``, as a finite load's does), so it is the
    definite integral from the far left."""
    integrand = sp.simplify((sp.diff(field, z) * z).subs(x, z * u).doit())
    return sp.simplify(-sp.integrate(integrand, u).subs(u, x / z))


@lru_cache(maxsize=None)
def self_similar() -> dict[str, sp.Expr]:
    """The 2-D stress field of a vertical stress of fixed shape, ``sigma_zz = g(x/z) / z``,
    from equilibrium alone (``d_x sigma_xz + d_z sigma_zz = 0``, ``d_x sigma_xx + d_z sigma_xz
    = 0``, nothing carried far away): keys ``sigma_zz``, ``sigma_xz``, ``sigma_xx`` (in x, z and
    the unknown profile g) and its polar ``sigma_thetatheta``, ``sigma_rtheta`` about the load
    point (theta from the downward vertical), both zero for every g."""
    szz = g(x / z) / z
    sxz = _across(szz)
    sxx = _across(sxz)
    pol = flamant.to_polar({"sigma_xx": sxx, "sigma_zz": szz, "sigma_xz": sxz})
    return {"sigma_zz": szz, "sigma_xz": sxz, "sigma_xx": sxx,
            "sigma_thetatheta": pol["sigma_thetatheta"], "sigma_rtheta": pol["sigma_rtheta"]}


def _from_left(expr: sp.Expr) -> sp.Integral:
    """``int_{-inf}^u expr dv`` (a fresh variable for each, printed v, w, ... so that nested
    ones read apart)."""
    taken = {d.name for d in expr.atoms(sp.Dummy)}
    v = sp.Dummy(next(n for n in "vwtq" if n not in taken), real=True)
    return sp.Integral(expr.subs(u, v), (v, -sp.oo, u))


def _across_drifting(F: sp.Expr) -> sp.Expr:
    """``z`` times ``-int_{-inf}^x d_z (F / z) dx'`` for a field ``F(u, s) / z``.

    The derivative at fixed x is taken by the chain rule (u = x/z and s = ln z both move
    with z); the part of the integrand that is a total u-derivative, ``d_u (u F)``, is
    integrated exactly, and what is left must be free of u-derivatives (checked): it is
    the drift ``-d_s F``, kept as an integral from the far left (nothing carried there)."""
    du_dz = sp.diff(x / z, z).subs(x, u * z)    # -u / z
    ds_dz = sp.diff(sp.log(z), z)                 # 1 / z
    f = F / z
    minus_dz = sp.expand(-z ** 2 * (sp.diff(f, u) * du_dz + sp.diff(f, s) * ds_dz + sp.diff(f, z)))
    rest = sp.expand(minus_dz - sp.diff(u * F, u))
    if any(u in d.variables for d in rest.atoms(sp.Derivative)):
        raise AssertionError(f"the remainder {rest} still holds a u-derivative")
    return u * F + _from_left(rest)


@lru_cache(maxsize=None)
def drifting() -> dict[str, sp.Expr]:
    """The 2-D stress field of a vertical stress whose shape drifts with depth,
    ``sigma_zz = g(u, s) / z`` (u = x / z, s = ln z), from equilibrium alone as in
    :func:`self_similar`: keys ``F_zz``, ``F_xz``, ``F_xx`` (z times sigma_zz, sigma_xz,
    sigma_xx, in u, s and the unknown g, with integrals from u = -inf) and ``hoop``,
    ``shear``: ``z (1 + u^2)`` times sigma_thetatheta and sigma_rtheta about the load point
    (flamant.to_polar's axes; ``tan theta = u``).  Every term of ``hoop`` and ``shear``
    holds ``d_s g`` or ``d_s^2 g``: with no drift they vanish (:func:`self_similar`)."""
    Fzz = g(u, s)
    Fxz = _across_drifting(Fzz)
    Fxx = _across_drifting(Fxz)
    # sigma_thetatheta = (sxx - 2 u sxz + u^2 szz) / (1 + u^2), sigma_rtheta = (u (sxx - szz)
    # + (1 - u^2) sxz) / (1 + u^2): the rotation of flamant.to_polar with x = u z
    pol = flamant.to_polar({"sigma_xx": Fxx / z, "sigma_zz": Fzz / z, "sigma_xz": Fxz / z})
    scale = z * (1 + u ** 2)
    hoop = sp.expand(sp.cancel(pol["sigma_thetatheta"].subs(x, u * z) * scale))
    shear = sp.expand(sp.cancel(pol["sigma_rtheta"].subs(x, u * z) * scale))
    return {"F_zz": Fzz, "F_xz": Fxz, "F_xx": Fxx, "hoop": hoop, "shear": shear}

