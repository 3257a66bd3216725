"""The large-scale limit of the mean-field theory with merging: its hydrodynamic equations
at leading order, derived (docs/physics.md §9, "The large-scale limit").

``merging`` derives that the mean field has a bounded uniform state (mu* = 1, growth
gamma = 0 at eta*).  Its stress there is anisotropic, ``K = sigma_perp / sigma_par``
(measured, 0.155 +- 0.004 at theta_M = 30 deg in 2-D).  Three properties of the equation
turn that one number into hydrodynamic equations:

* **rotation invariance**: the split law is isotropic about the incoming chain and a
  merge follows the vector sum, so a uniform state turned as a whole is again a uniform
  state.  The axis ``e`` of the state is along its force flux;
* **homogeneity of degree one in the forces** (no cutoff): a uniform state with all forces
  scaled by p is again one.  Its stress is ``p [K delta_ab + (1 - K) e_a e_b]``, with p
  the flux along its axis;
* **the force vector is conserved** at splits and merges, so ``d_b sigma_ab = 0`` holds
  exactly, and the D components of the force flux are the only slow fields: the number
  of chains (mu) and the shape of the distribution relax over a few lambda.

At scales long compared with lambda the stress is then, to leading order, that of the
uniform state with the local p and e (a local-equilibrium, "Euler" closure).  Force balance
with that closure is hyperbolic: small disturbances of a state with vertical axis travel
along the two characteristics ``dx/dz = +-sqrt(K)``, and sigma_zz obeys a wave equation with
``z`` as time, the "oriented stress linearity" form ``sigma_xx = K sigma_zz`` (this module,
derived in every dimension D).  A fixed ratio of principal stresses is also the
Mohr-Coulomb condition of a medium at incipient failure, with friction angle
``sin(phi) = (1 - K) / (1 + K)``; its characteristics at ``pi/4 - phi/2`` from the major
axis are the same lines.

The next order in the gradients broadens each disturbance diffusively: a Fourier mode
``exp(i k x)`` goes with depth as ``exp(s z)``, ``s = +-i c k - D_h k^2``.  ``c`` and ``D_h``
are properties of the kinetic operator and are measured on it
(``numerics.transport.merging_modes``), not derived here; what is derived here is what
they imply: a small point overload on a loaded layer gives two Gaussian peaks at
``x = +-c z`` of variance ``2 D_h z``, which are one peak above the depth ``z* = 2 D_h / c^2``
and two below it.

That takes the overload to be in local equilibrium from the start.  One that is not (a
single chain has sigma_xx = 0 where the state has K sigma_zz) relaxes its lateral-stress
deficit Delta over a few lam; force balance, which is exact, turns the deficit's integral
I1 and first moment M1 into a delay of the peaks, ``z0 = I1 / c^2``, and a variance at the
source, ``V0 = 2 M1 - I1^2 / c^2`` (``relaxation_delay``), and the centre parts where
``c^2 (z - z0)^2 = 2 D_h z + V0`` (``delayed_crossover_depth``).  The linearized kinetic
equation's whole response is computed in ``numerics.transport.merging_overload``.
"""
from __future__ import annotations

from functools import lru_cache

import sympy as sp

__all__ = ["K", "p", "k", "s", "c", "Dh", "z0", "V0", "I1", "M1", "family_stress", "linear_stress", "dispersion",
           "wave_equation", "friction_angle", "hoop_stress", "overload_profile", "crossover_depth",
           "relaxation_delay", "delayed_profile", "delayed_crossover_depth"]

K = sp.Symbol("K", positive=True)        # sigma_perp / sigma_par of the uniform state, in (0, 1)
p = sp.Symbol("p", positive=True)        # the uniform state's flux along its axis
k = sp.Symbol("k", positive=True)        # lateral wavenumber (1 / length)
s = sp.Symbol("s")                       # growth rate with depth of a mode exp(i k x + s z)
c = sp.Symbol("c", positive=True)        # characteristic slope |dx/dz|
Dh = sp.Symbol("D_h", positive=True)     # the modes' diffusive broadening (length)
x, z = sp.Symbol("x", real=True), sp.Symbol("z", positive=True)
z0 = sp.Symbol("z_0", real=True)         # the peaks' delay behind +-c z (length)
V0 = sp.Symbol("V_0", real=True)         # their variance at the source, beyond 2 D_h z (length^2)
I1 = sp.Symbol("I_1", real=True)         # int_0^oo Delta dz: the lateral-stress deficit's integral
M1 = sp.Symbol("M_1", real=True)         # int_0^oo z Delta dz: its first moment


def _axis(dim: int) -> tuple[sp.Matrix, tuple]:
    """The unit axis tilted from the vertical (last coordinate) by small angles phi_i."""
    phis = sp.symbols(f"phi_1:{dim}", real=True)
    e = sp.Matrix(list(phis) + [1])
    return e / sp.sqrt(1 + sum(q ** 2 for q in phis)), phis


def family_stress(dim: int = 2) -> tuple[sp.Matrix, tuple]:
    """The stress of the uniform states, ``p [K I + (1 - K) e e^T]`` (the one with a vertical
    axis turned and scaled), with ``e`` tilted by the angles ``phi_i`` (returned) toward the
    transverse axes; coordinates (x_1, ..., x_{D-1}, z)."""
    e, phis = _axis(dim)
    return p * (K * sp.eye(dim) + (1 - K) * e * e.T), phis


@lru_cache(maxsize=None)
def linear_stress(dim: int = 2) -> sp.Matrix:
    """The stress to first order about the vertical state (p -> p + dp, phi small): the
    vertical entry is ``p + dp``, every transverse diagonal ``K (p + dp)``, the shears
    ``sigma_iz = p (1 - K) phi_i`` and the transverse off-diagonals zero."""
    sig, phis = family_stress(dim)
    dp, eps = sp.Symbol("dp"), sp.Symbol("epsilon")
    sub = {p: p + eps * dp, **{q: eps * q for q in phis}}
    lin = sig.subs(sub).applyfunc(lambda v: sp.series(v, eps, 0, 2).removeO())
    return lin.subs(eps, 1).applyfunc(sp.expand)


@lru_cache(maxsize=None)
def dispersion(dim: int = 2) -> list:
    """The roots s of force balance ``d_b sigma_ab = 0`` for a disturbance ``exp(i k x_1 + s z)``
    of the vertical state under the local-equilibrium closure: ``+-i sqrt(K) k`` (a travelling
    pair) and, for D >= 3, ``s = 0`` for each transverse direction other than the wave's (a
    shear that the closure leaves static at this order)."""
    lin = linear_stress(dim)
    dp = sp.Symbol("dp")
    phis = sp.symbols(f"phi_1:{dim}", real=True)
    unknowns = [dp, *phis]
    # d/dx_1 -> i k, d/dz -> s, the other transverse derivatives zero
    grad = [sp.I * k] + [0] * (dim - 2) + [s]
    dsig = lin - lin.subs({dp: 0, **{q: 0 for q in phis}})
    rows = [sum(grad[b] * dsig[a, b] for b in range(dim)) for a in range(dim)]
    mat = sp.Matrix([[sp.diff(r, u) for u in unknowns] for r in rows])
    return sp.solve(sp.factor(mat.det()), s)


@lru_cache(maxsize=None)
def wave_equation() -> sp.Expr:
    """The 2-D equation of sigma_zz: force balance with ``sigma_xx = K sigma_zz`` (the closure's
    first order) eliminates sigma_xz and leaves ``d_z^2 sigma_zz - K d_x^2 sigma_zz``, returned
    applied to a generic function; zero for every solution."""
    szz = sp.Function("sigma_zz")(x, z)
    sxz = sp.Function("sigma_xz")(x, z)
    bal_z = sp.diff(szz, z) + sp.diff(sxz, x)          # d_z sigma_zz + d_x sigma_xz = 0
    bal_x = sp.diff(sxz, z) + sp.diff(K * szz, x)      # d_z sigma_xz + d_x sigma_xx = 0
    # d_z (bal_z) - d_x (bal_x) removes sigma_xz
    return sp.expand(sp.diff(bal_z, z) - sp.diff(bal_x, x))


@lru_cache(maxsize=None)
def friction_angle() -> dict:
    """The Mohr-Coulomb reading of a fixed principal-stress ratio K: ``sin(phi)``, the
    half-angle ``t = tan(phi/2)`` in (0, 1), and the squared slope of the characteristics
    ``tan^2(pi/4 - phi/2) = ((1 - t) / (1 + t))^2`` simplified (it is K)."""
    q = sp.Symbol("q", positive=True)    # sqrt(K), so that the roots simplify
    sphi = (1 - q ** 2) / (1 + q ** 2)
    t = sp.Symbol("t", positive=True)
    roots = sp.solve(sp.Eq(2 * t / (1 + t ** 2), sphi), t)   # sin(phi) = 2t / (1 + t^2)
    half = next(r for r in roots if 0 < r.subs(q, sp.Rational(1, 2)) < 1)
    slope2 = sp.simplify(((1 - half) / (1 + half)) ** 2)
    back = {q: sp.sqrt(K)}
    return {"sin_phi": sp.simplify(sphi.subs(back)), "tan_half_phi": sp.simplify(half.subs(back)),
            "slope_squared": sp.simplify(slope2.subs(back))}


@lru_cache(maxsize=None)
def hoop_stress() -> tuple[sp.Expr, sp.Symbol]:
    """``(sigma_thetatheta / p, psi)``: the hoop stress about a point of the local uniform state
    whose axis makes the angle ``psi`` with the radius, ``K + (1 - K) sin^2 psi``, at least K.

    So the Euler limit has no point-load solution on an empty layer: a scale-free response
    with a surface free of traction has ``sigma_thetatheta = 0`` at every angle
    (``scale_free``), and here that needs p = 0 wherever K > 0."""
    psi = sp.Symbol("psi", real=True)
    sig, phis = family_stress(2)
    # in the polar frame (r, theta) at the point, with the radius as the last axis: the axis e
    # tilted by tan(psi) toward theta-hat
    hoop = sp.expand(sp.trigsimp(sp.expand(sig[0, 0].subs(phis[0], sp.tan(psi)) / p)))
    hoop = sp.expand(hoop.subs(sp.cos(psi) ** 2, 1 - sp.sin(psi) ** 2))
    return sp.collect(hoop, sp.sin(psi) ** 2), psi


def _two_peaks(mean: sp.Expr, var: sp.Expr) -> sp.Expr:
    """The inverse Fourier transform in x of ``cos(kappa mean) exp(-kappa^2 var / 2)``: two
    Gaussians at ``+-mean`` of variance ``var``, each of weight 1/2."""
    kk = sp.Symbol("kappa", real=True)
    m, v = sp.Symbol("m", real=True), sp.Symbol("v", positive=True)
    peak = sp.integrate(sp.exp(-kk ** 2 * v / 2) * sp.exp(sp.I * kk * (x - m)), (kk, -sp.oo, sp.oo)) / (2 * sp.pi)
    peak = sp.simplify(peak)
    return sp.simplify((peak + peak.subs(m, -m)) / 2).subs({m: mean, v: var})


@lru_cache(maxsize=None)
def overload_profile() -> sp.Expr:
    """The vertical stress under a unit point overload at depth z from the modes
    ``s = +-i c k - D_h k^2``: the inverse Fourier transform of ``cos(c k z) exp(-D_h k^2 z)``
    (each of the two travelling modes carries half the vertical force)."""
    return _two_peaks(c * z, 2 * Dh * z)


@lru_cache(maxsize=None)
def crossover_depth() -> sp.Expr:
    """The depth z* below which ``overload_profile`` has one peak at x = 0 and beyond which it
    has two: where its curvature at x = 0 changes sign."""
    curv = sp.simplify(sp.diff(overload_profile(), x, 2).subs(x, 0))
    return sp.solve(sp.simplify(curv * sp.exp(c ** 2 * z / (4 * Dh))), z)[0]


@lru_cache(maxsize=None)
def relaxation_delay() -> dict:
    """What an overload out of local equilibrium does to the two peaks: their delay ``z0``
    behind ``+-c z`` and their extra variance ``V0``, from the lateral-stress deficit
    ``Delta = c^2 sigma_zz - sigma_xx`` it relaxes (``I1`` its integral over depth, ``M1`` its
    first moment).

    Force balance is exact: ``d_z^2 sigma_zz = d_x^2 sigma_xx``.  With ``sigma_xx = c^2
    sigma_zz - Delta`` a Fourier mode obeys ``sigma'' + c^2 k^2 sigma = k^2 Delta(z)``, from
    ``sigma(0) = 1, sigma'(0) = 0`` (no shear at the source).  Beyond the relaxation (Delta
    gone) variation of constants gives ``cos(c k z) + (k / c) int sin(c k (z - z')) Delta(z')
    dz'``; to the first order in k of each coefficient that is ``cos(c k z) (1 - k^2 M1) +
    sin(c k z) k I1 / c``, matched here to ``exp(-k^2 V0 / 2) cos(c k (z - z0))``.  Returns
    ``{"far": the far-field transform, "z0": ..., "V0": ...}``."""
    zp = sp.Symbol("zp", positive=True)
    eps = sp.Symbol("epsilon", positive=True)      # bookkeeping of the order in k
    ke = eps * k
    # sin(c k (z - z')) expanded about z' = 0 to first order in k z' (the deficit lives at
    # depths small against 1 / (c k)): a + b z', so the integral is a I1 + b M1
    kernel = sp.expand(sp.expand_trig(sp.sin(c * ke * z - c * ke * zp)))
    kernel = sp.expand(kernel.subs({sp.cos(c * ke * zp): 1, sp.sin(c * ke * zp): c * ke * zp}))
    poly = sp.Poly(kernel, zp)
    a, b = poly.coeff_monomial(1), poly.coeff_monomial(zp)
    far = sp.cos(c * ke * z) + (ke / c) * (a * I1 + b * M1)
    cos_t, sin_t = sp.cos(c * ke * z), sp.sin(c * ke * z)
    # exp(-k^2 V0 / 2) cos(c k (z - z0)), the cosine of the difference written out
    tgt = sp.exp(-ke ** 2 * V0 / 2) * (cos_t * sp.cos(c * ke * z0) + sin_t * sp.sin(c * ke * z0))
    # coefficients of cos(c k z) and sin(c k z), to first order in k of each
    eqs = []
    for basis, order in ((cos_t, 3), (sin_t, 2)):
        lhs = sp.series(sp.expand(far).coeff(basis), eps, 0, order).removeO()
        rhs = sp.series(sp.expand(tgt).coeff(basis), eps, 0, order).removeO()
        eqs += [sp.expand(lhs - rhs).coeff(eps, j) for j in range(order)]
    sol = sp.solve([e for e in eqs if e != 0], [z0, V0], dict=True)[0]
    return {"far": far.subs(eps, 1), "z0": sp.simplify(sol[z0]), "V0": sp.simplify(sol[V0])}


@lru_cache(maxsize=None)
def delayed_profile() -> sp.Expr:
    """``overload_profile`` for an overload that relaxes first: two Gaussians at
    ``+-c (z - z0)`` of variance ``2 D_h z + V0`` (``relaxation_delay``)."""
    return _two_peaks(c * (z - z0), 2 * Dh * z + V0)


@lru_cache(maxsize=None)
def delayed_crossover_depth() -> sp.Expr:
    """The depth at which ``delayed_profile``'s centre turns from a maximum into a minimum:
    the larger root of ``c^2 (z - z0)^2 = 2 D_h z + V0`` (for z0 = V0 = 0 it is z*)."""
    curv = sp.diff(delayed_profile(), x, 2).subs(x, 0)
    zz = sp.Symbol("zeta", positive=True)
    # the curvature's sign is that of m^2 - v at x = 0: take its numerator
    num = sp.numer(sp.together(sp.simplify(curv * sp.exp(c ** 2 * (z - z0) ** 2 / (2 * (2 * Dh * z + V0))))))
    roots = sp.solve(sp.expand(num.subs(z, zz)), zz)
    return max(roots, key=lambda r: r.subs({c: 1, Dh: 1, z0: 3, V0: 1}).evalf())
