"""The isotropic elastic half-plane under a point load (Flamant's problem), derived.

The paper judges the network's response by the vertical stress on the bottom, G(x),
against the elastic response G_e of a half-plane.  That profile belongs to a whole
stress field, and the field says more than its bottom row: here it is derived from an
Airy stress function, with compression counted positive (the convention of the chain
tallies, ``sigma = sum f n n / area``).

* A plane stress field without body force is ``sigma_xx = d2 phi / dz2``,
  ``sigma_zz = d2 phi / dx2``, ``sigma_xz = -d2 phi / dx dz``: equilibrium holds for any
  phi.  Compatibility of an isotropic medium, in plane strain or plane stress and for
  every Poisson ratio, is ``laplacian^2 phi = 0``; so a biharmonic phi that meets the
  boundary conditions is the answer for every nu.
* The candidate ``phi = (P / pi) r theta sin(theta)`` (r, theta polar about the load
  point, theta from the downward vertical) is checked, not assumed: biharmonic, no
  traction on the surface z = 0 away from the load, and a vertical force P through every
  depth.
* Its stress is radial: ``sigma_thetatheta = sigma_rtheta = 0`` and
  ``det sigma = 0`` everywhere.  A medium of chains has ``sigma = sum f n n``, positive
  semi-definite and of rank one only where every chain at the point lies along one line;
  so a chain medium can approach this field only as far as its chains at each point
  line up with the radius, and ``sigma_thetatheta / sigma_rr`` measures how far it is.
"""
from __future__ import annotations

from functools import lru_cache

import sympy as sp

__all__ = ["P", "x", "z", "h", "airy", "stress", "polar", "checks", "bottom_profile"]

x = sp.Symbol("x", real=True)
z = sp.Symbol("z", positive=True)       # depth below the loaded surface
h = sp.Symbol("h", positive=True)       # the depth of the bottom on which G is read
P = sp.Symbol("P", positive=True)       # the vertical point force


@lru_cache(maxsize=None)
def airy() -> sp.Expr:
    """phi = (P / pi) r theta sin(theta) in Cartesian coordinates (r sin(theta) = x)."""
    return P / sp.pi * x * sp.atan2(x, z)


@lru_cache(maxsize=None)
def stress(phi: sp.Expr | None = None) -> dict[str, sp.Expr]:
    """sigma_xx, sigma_zz, sigma_xz (compression positive) of the Airy function ``phi``
    (default :func:`airy`), simplified."""
    phi = airy() if phi is None else phi
    return {"sigma_xx": sp.simplify(sp.diff(phi, z, 2)), "sigma_zz": sp.simplify(sp.diff(phi, x, 2)),
            "sigma_xz": sp.simplify(-sp.diff(phi, x, z))}


@lru_cache(maxsize=None)
def polar() -> dict[str, sp.Expr]:
    """sigma_rr, sigma_thetatheta, sigma_rtheta of Flamant's field (:func:`to_polar`)."""
    return to_polar(stress())


def to_polar(s: dict[str, sp.Expr]) -> dict[str, sp.Expr]:
    """sigma_rr, sigma_thetatheta, sigma_rtheta of a Cartesian field ``s`` (keys sigma_xx,
    sigma_zz, sigma_xz, in x and z) rotated onto the radius about the origin (unit vectors
    e_r = (x, z) / r, e_theta = (z, -x) / r), simplified."""
    r = sp.sqrt(x ** 2 + z ** 2)
    er, et = (x / r, z / r), (z / r, -x / r)

    def comp(u, v):
        return (s["sigma_xx"] * u[0] * v[0] + s["sigma_xz"] * (u[0] * v[1] + u[1] * v[0])
                + s["sigma_zz"] * u[1] * v[1])
    return {"sigma_rr": sp.simplify(comp(er, er)), "sigma_thetatheta": sp.simplify(comp(et, et)),
            "sigma_rtheta": sp.simplify(comp(er, et))}


@lru_cache(maxsize=None)
def checks(phi: sp.Expr | None = None) -> dict[str, sp.Expr]:
    """What makes the field of ``phi`` (default :func:`airy`) Flamant's, each an
    expression that must be zero: the biharmonic equation, the surface tractions at z -> 0
    for x != 0, the vertical force through a depth minus P, and the field's determinant
    (its rank one)."""
    phi = airy() if phi is None else phi
    s = stress(phi)
    lap = lambda f: sp.diff(f, x, 2) + sp.diff(f, z, 2)  # noqa: E731
    xp = sp.Symbol("xp", positive=True)
    surface = [sp.limit(s[k].subs(x, xp), z, 0) for k in ("sigma_zz", "sigma_xz")]
    force = sp.integrate(s["sigma_zz"], (x, -sp.oo, sp.oo))
    return {"biharmonic": sp.simplify(lap(lap(phi))), "surface_sigma_zz": surface[0],
            "surface_sigma_xz": surface[1], "force_minus_P": sp.simplify(force - P),
            "determinant": sp.simplify(s["sigma_xx"] * s["sigma_zz"] - s["sigma_xz"] ** 2)}


@lru_cache(maxsize=None)
def bottom_profile() -> sp.Expr:
    """G_e(x, h) = sigma_zz(x, z = h) / P: the profile the paper compares with."""
    return sp.factor(sp.simplify(stress()["sigma_zz"].subs(z, h) / P))
