"""An isotropic elastic layer on a rigid base under a surface load, derived in Fourier space.

The half-plane's response to a point load (``flamant``) is the same for every Poisson
ratio, so it cannot say which nu an elastic-like medium has. A layer of finite thickness
h on a rigid base can: its displacements vanish on the base, and displacements involve
nu. This module derives the stress of such a layer under a surface pressure cos(k x),
compression counted positive as in ``flamant``:

* the Airy function ``phi = cos(k x) g(z)`` makes the stress balanced for any g; the
  compatibility equation ``laplacian^2 phi = 0`` becomes the ordinary differential
  equation ``g'''' - 2 k^2 g'' + k^4 g = 0``, solved by SymPy (four constants);
* the constitutive law is the planar Hooke law of the paper's two-dimensional elasticity,
  ``e_xx = (s_xx - nu s_zz) / E``, ``e_zz = (s_zz - nu s_xx) / E``, ``e_xz = (1 + nu) s_xz / E``
  (strains e = -sym grad u, contraction positive like the stress; plane strain with a
  three-dimensional nu_3 is the same law with nu = nu_3 / (1 - nu_3)); the displacements
  of the Fourier mode are integrated from it, and their compatibility checked;
* the surface z = 0 carries the pressure cos(k x) and no shear; the base z = h is
  *bonded* (u_x = u_z = 0) or *smooth* (u_z = 0, no shear).

The result is the transfer function ``T(q, nu)``, q = k h: the base pressure per unit
surface pressure of wavenumber k. A point load P at x = 0 then gives the base profile
``G(x) = (P / (pi h)) int_0^inf T(q, nu) cos(q x / h) dq``. Two facts follow and are checked,
not assumed: T(0) = 1 (the load reaches the base), and the smooth base's T does not depend
on nu (its conditions are tractions and u_z, and mirrored about the base it is a
traction-only problem, whose stress is the same for every nu by Michell's theorem); only a
bonded base lets a response reveal nu.
"""
from __future__ import annotations

from functools import lru_cache

import sympy as sp

__all__ = ["k", "z", "h", "q", "nu", "BASES", "general_mode", "layer", "transfer", "field", "checks"]

k = sp.Symbol("k", positive=True)      # the load's wavenumber
z = sp.Symbol("z", positive=True)      # depth below the loaded surface
h = sp.Symbol("h", positive=True)      # the layer's thickness
q = sp.Symbol("q", positive=True)      # k h
nu = sp.Symbol("nu", real=True)        # the planar Poisson ratio
x = sp.Symbol("x", real=True)

#: the base's conditions: which of u_x, u_z, s_xz vanish at z = h
BASES = ("bonded", "smooth")


@lru_cache(maxsize=None)
def general_mode() -> tuple[sp.Expr, tuple[sp.Symbol, ...]]:
    """g(z) solving g'''' - 2 k^2 g'' + k^4 g = 0 (the biharmonic equation for
    phi = cos(k x) g(z)), and its four integration constants."""
    g = sp.Function("g")
    phi = sp.cos(k * x) * g(z)
    lap = lambda f: sp.diff(f, x, 2) + sp.diff(f, z, 2)   # noqa: E731
    ode = sp.simplify(lap(lap(phi)) / sp.cos(k * x))
    sol = sp.dsolve(sp.Eq(ode, 0), g(z)).rhs
    consts = tuple(sorted(sol.free_symbols - {k, z}, key=lambda s: s.name))
    return sol, consts


def _fields(gz: sp.Expr) -> dict[str, sp.Expr]:
    """Stress and displacement amplitudes of phi = cos(k x) g(z), E = 1: each field is its
    amplitude times cos(k x) (s_xx, s_zz, u_z) or sin(k x) (s_xz, u_x)."""
    phi = sp.cos(k * x) * gz
    s_xx, s_zz, s_xz = sp.diff(phi, z, 2), sp.diff(phi, x, 2), -sp.diff(phi, x, z)
    # e_xx = -du_x/dx: u_x is the x-integral (the mode has no x-independent part)
    u_x = -sp.integrate(s_xx - nu * s_zz, x)
    # e_xz = -(du_x/dz + du_z/dx) / 2 = (1 + nu) s_xz, so du_z/dx is known, and u_z its x-integral
    u_z = sp.integrate(-2 * (1 + nu) * s_xz - sp.diff(u_x, z), x)
    c, s = sp.cos(k * x), sp.sin(k * x)
    return {"s_xx": sp.cancel(s_xx / c), "s_zz": sp.cancel(s_zz / c), "s_xz": sp.cancel(s_xz / s),
            "u_x": sp.cancel(u_x / s), "u_z": sp.cancel(u_z / c),
            # the third strain, e_zz = -du_z/dz, must follow from Hooke's law too
            "compatibility": sp.cancel((-sp.diff(u_z, z) - (s_zz - nu * s_xx)) / c)}


#: exp(k h) as a symbol: at z = 0 and z = h every field is rational in it
_E = sp.Symbol("E", positive=True)


def _at(e: sp.Expr, depth) -> sp.Expr:
    """A field amplitude at z = 0 or z = h, exp(k h) written as the symbol E."""
    e = sp.expand(e.subs(z, depth))
    return e.subs({sp.exp(k * h): _E, sp.exp(-k * h): 1 / _E}) if depth == h else e


@lru_cache(maxsize=None)
def layer(base: str) -> tuple[dict[sp.Symbol, sp.Expr], dict[str, sp.Expr]]:
    """The four constants of g solved from the four boundary conditions (a linear system)
    of the layer under the surface pressure cos(k x) with the ``base`` ('bonded' or
    'smooth') at z = h, in units of h = 1 (so k = q) with exp(q) as the symbol E; and the
    fields (``_fields``) of g."""
    if base not in BASES:
        raise ValueError(f"base = {base!r} is not allowed: one of {', '.join(BASES)}")
    gz, consts = general_mode()
    f = _fields(gz)
    below = [f["u_x"], f["u_z"]] if base == "bonded" else [f["u_z"], f["s_xz"]]
    # lengths in units of h (the answer depends on k h alone): k h = q
    eqs = [(_at(f["s_zz"], 0) - 1).subs(k, q / h), _at(f["s_xz"], 0).subs(k, q / h)] + \
        [_at(e, h).subs(k, q / h) for e in below]
    A, b = sp.linear_eq_to_matrix([sp.expand(e.subs(h, 1)) for e in eqs], consts)
    return {c: sp.factor(v) for c, v in zip(consts, A.LUsolve(b))}, f


@lru_cache(maxsize=None)
def transfer(base: str) -> sp.Expr:
    """T(q, nu): the base pressure s_zz(z = h) per unit surface pressure of wavenumber
    k = q / h, a rational function of q, nu and exp(-q) (the form that evaluates without
    overflow at large q)."""
    sol, f = layer(base)
    w = sp.Symbol("w", positive=True)   # exp(-q)
    t = sp.cancel(_at(f["s_zz"], h).subs({k: q / h}).subs(h, 1).subs(sol).subs(_E, 1 / w))
    return sp.factor(t).subs(w, sp.exp(-q))


def field(base: str, name: str) -> sp.Expr:
    """The amplitude of one field of ``_fields`` ('s_xx', 's_zz', 's_xz', 'u_x', 'u_z') in
    the layer with that ``base``, lengths in units of h: a function of q, the depth z in
    [0, 1] and nu."""
    sol, f = layer(base)
    return f[name].subs(k, q / h).subs(h, 1).subs(sol).subs(_E, sp.exp(q))


@lru_cache(maxsize=None)
def checks() -> dict[str, sp.Expr]:
    """Expressions that must vanish: the compatibility of the displacements (for every g),
    T(0) - 1 for both bases, and the smooth base's dependence on nu."""
    gz, _ = general_mode()
    out = {"compatibility": sp.simplify(_fields(gz)["compatibility"])}
    for b in BASES:
        out[f"T0_minus_1_{b}"] = sp.simplify(sp.limit(transfer(b), q, 0) - 1)
    out["smooth_dT_dnu"] = sp.simplify(sp.diff(transfer("smooth"), nu))
    return out
