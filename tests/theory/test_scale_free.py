"""Scale-free point responses of a half-plane are radial: the derivation checked against a
Cartesian divergence computed independently, and against Flamant's field."""
import numpy as np
import pytest
import sympy as sp

from chainsplit.theory import flamant as fl
from chainsplit.theory import scale_free as sf

X, Z = sp.symbols("X Z", real=True)


def _cartesian(shapes):
    """sigma(X, Z) = s(theta) / r with theta = atan2(X, Z), built directly in Cartesian
    coordinates (not through the module's chain rule)."""
    r, t = sp.sqrt(X ** 2 + Z ** 2), sp.atan2(X, Z)
    srr, srt, stt = (s.subs(sf.theta, t) for s in shapes)
    er, et = sp.Matrix([X / r, Z / r]), sp.Matrix([Z / r, -X / r])
    sig = (srr * er * er.T + srt * (er * et.T + et * er.T) + stt * et * et.T) / r
    div = sp.Matrix([sp.diff(sig[0, 0], X) + sp.diff(sig[0, 1], Z), sp.diff(sig[1, 0], X) + sp.diff(sig[1, 1], Z)])
    return [sp.lambdify((X, Z), r ** 2 * (div.T * e)[0]) for e in (er, et)]


def _module(shapes):
    """The module's equilibrium expressions with concrete shapes put in, as f(theta)."""
    subs = dict(zip(sf.components(), shapes))
    return [sp.lambdify(sf.theta, e.subs(subs).doit()) for e in sf.equilibrium()]


def test_polar_equilibrium_matches_the_cartesian_divergence():
    th = sf.theta
    shapes = (sp.cos(th) + th ** 2, sp.sin(2 * th), sp.exp(th) / 3)   # no symmetry, nothing special
    cart = _cartesian(shapes)
    mod = _module(shapes)
    rng = np.random.default_rng(5)
    for xv, zv in zip(rng.uniform(-3, 3, 12), rng.uniform(0.1, 3, 12)):
        t = float(np.arctan2(xv, zv))
        for c, m in zip(cart, mod):
            assert c(xv, zv) == pytest.approx(m(t), abs=1e-10)


def test_the_general_solution_is_in_equilibrium_and_loads_the_surface_unless_radial():
    # C1 = 1, C2 = 0 of the general solution, put into the Cartesian divergence: zero; but
    # on the surface it has s_rtheta != 0, so only the surface conditions make it radial
    g = sf.general()
    c1, c2 = sf.constants()
    one = {c1: 1, c2: 0}
    shapes = (sp.cos(sf.theta), g["s_rtheta"].subs(one), g["s_thetatheta"].subs(one))
    cart = _cartesian(shapes)
    rng = np.random.default_rng(6)
    for xv, zv in zip(rng.uniform(-3, 3, 8), rng.uniform(0.1, 3, 8)):
        assert abs(cart[0](xv, zv)) < 1e-12 and abs(cart[1](xv, zv)) < 1e-12
    assert shapes[1].subs(sf.theta, sp.pi / 2) != 0
    assert sf.surface_conditions() == {c1: 0, c2: 0}


def test_scale_free_and_free_surface_leave_only_the_radial_component():
    assert all(sp.simplify(v) == 0 for v in sf.radial().values())


def test_flamants_field_is_one_such_field():
    # r sigma_rr of the elastic field depends on theta alone, and its other components vanish
    r, t = sp.symbols("r t", positive=True)
    pol = {k: sp.simplify(v.subs({fl.x: r * sp.sin(t), fl.z: r * sp.cos(t)})) for k, v in fl.polar().items()}
    assert sp.simplify(sp.diff(r * pol["sigma_rr"], r)) == 0
    assert sp.simplify(pol["sigma_thetatheta"]) == 0 and sp.simplify(pol["sigma_rtheta"]) == 0


def test_a_self_similar_profile_gives_a_field_in_equilibrium_and_radial():
    # the module's integrals, differentiated back in Cartesian coordinates for an unknown g:
    # both equilibrium equations vanish identically, and the field is radial
    f = sf.self_similar()
    sxx, sxz, szz = f["sigma_xx"], f["sigma_xz"], f["sigma_zz"]
    assert sp.simplify(sp.diff(sxx, sf.x) + sp.diff(sxz, sf.z)) == 0
    assert sp.simplify(sp.diff(sxz, sf.x) + sp.diff(szz, sf.z)) == 0
    assert f["sigma_thetatheta"] == 0 and f["sigma_rtheta"] == 0


def test_flamants_profile_gives_back_flamants_field():
    # Flamant's sigma_zz (from its Airy function) has a fixed shape, z sigma_zz = g(x/z):
    # the module, given that g alone, must return Flamant's sigma_xz and sigma_xx
    el = {k: v.subs(fl.P, 1) for k, v in fl.stress().items()}   # (sf.x, sf.z are flamant's symbols)
    g_fl = sp.simplify((sf.z * el["sigma_zz"]).subs(sf.x, sf.u * sf.z))
    assert sf.z not in g_fl.free_symbols   # a fixed shape indeed
    f = sf.self_similar()
    for key in ("sigma_xz", "sigma_xx"):
        got = f[key].replace(sf.g, sp.Lambda(sf.u, g_fl))
        assert sp.simplify(got - el[key]) == 0, key


def test_a_drifting_profile_is_radial_without_drift():
    """drifting()'s hoop and shear stresses, with a profile that does not depend on depth
    (g(u, s) = G(u)), vanish: self_similar()'s result, reached by the other path."""
    G = sp.Function("G")
    d = sf.drifting()
    fixed = {k: d[k].replace(sf.g, sp.Lambda((sf.u, sf.s), G(sf.u))).doit() for k in ("hoop", "shear")}
    assert fixed == {"hoop": 0, "shear": 0}
    assert any(isinstance(a, sp.Integral) for a in sp.preorder_traversal(d["hoop"]))   # a real drift term


def _load_above(z0):
    """Flamant's field of a unit load at height ``z0`` above the surface (shifted down by
    z0), its profile seen from the origin, g(u, s) = z sigma_zz(u z, z) at z = e^s, and its
    polar stresses about the origin rotated directly from the Cartesian field."""
    field = {k: v.subs(fl.P, 1).subs(fl.z, fl.z + z0) for k, v in fl.stress().items()}
    profile = (fl.z * field["sigma_zz"]).subs(fl.x, sf.u * fl.z).subs(fl.z, sp.exp(sf.s))
    return profile, fl.to_polar(field)


def _with_profile(expr, profile):
    """``expr`` with the unknown g replaced by ``profile`` and its s-derivatives taken."""
    e = expr.replace(sf.g, sp.Lambda((sf.u, sf.s), profile))
    return e.replace(lambda t: isinstance(t, sp.Derivative), lambda t: t.doit())


def _quadrature(expr, env, leaves):
    """``expr`` evaluated in floats at the values ``env``, its (nested) integrals by
    scipy's adaptive quadrature; each integral-free part lambdified once (``leaves``)."""
    from scipy.integrate import quad
    if isinstance(expr, sp.Integral):
        (v, lo, hi), = expr.limits
        a, b = (-np.inf if q == -sp.oo else _quadrature(q, env, leaves) for q in (lo, hi))
        return quad(lambda t: _quadrature(expr.function, {**env, v: t}, leaves), a, b, epsabs=1e-14,
                    epsrel=1e-12, limit=200)[0]
    if isinstance(expr, (sp.Add, sp.Mul)) and expr.has(sp.Integral):
        parts = [_quadrature(a, env, leaves) for a in expr.args]
        return float(np.sum(parts)) if isinstance(expr, sp.Add) else float(np.prod(parts))
    if expr not in leaves:
        syms = tuple(sorted(expr.free_symbols, key=str))
        leaves[expr] = syms, sp.lambdify(syms, expr, "math")
    syms, f = leaves[expr]
    return f(*(env[q] for q in syms))


@pytest.mark.parametrize("uu, zz", [(0.5, 1.0), (-1.3, 2.5)])
def test_the_drift_formula_gives_the_hoop_stress_of_a_load_above_the_surface(uu, zz):
    """A load at height z0 = 1 above the surface, seen from the origin: its profile
    z sigma_zz(u z, z) changes shape with depth, and its hoop stress about the origin,
    rotated directly from the Cartesian field, is not zero.  The module's formula, given
    only that profile, must return it; its nested integrals by quadrature (the exact
    version, SymPy doing the integrals, is a slow test)."""
    profile, polar = _load_above(sp.Integer(1))
    exact = sp.N((polar["sigma_thetatheta"] * fl.z * (1 + uu ** 2)).subs({fl.x: uu * zz, fl.z: zz}), 20)
    hoop = _with_profile(sf.drifting()["hoop"], profile)
    value = _quadrature(hoop, {sf.u: uu, sf.s: float(np.log(zz))}, {})
    assert abs(exact) > 1e-3
    assert value == pytest.approx(float(exact), rel=1e-8)


@pytest.mark.slow
def test_the_drift_formula_is_exact_for_a_load_above_the_surface():
    """The same at one point in exact rational arithmetic, SymPy doing the integrals."""
    profile, polar = _load_above(sp.Integer(1))
    uu, zz = sp.Rational(1, 2), sp.Integer(1)
    exact = (polar["sigma_thetatheta"] * fl.z * (1 + uu ** 2)).subs({fl.x: uu * zz, fl.z: zz})
    value = _with_profile(sf.drifting()["hoop"], profile).subs(sf.s, sp.log(zz)).subs(sf.u, uu).doit()
    assert sp.simplify(value - exact) == 0
