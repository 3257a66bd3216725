"""a0, a2, alpha = a0 - 1 and beta = 1 - a2 of a split law by mpmath quadrature.

Any number of digits; every integrand is small where it should be (``theory.kernel``
rewrites ``1/cos - 1`` and ``1 - cos`` with half-angle sines), and three changes of
variable keep the quadrature accurate on the whole closed range theta_M in [0, pi/2]:

* theta_M <= pi/4: theta = theta_M t, with alpha/theta_M^2 and beta/theta_M^2
  integrated directly (finite at theta_M = 0, no underflow at 1e-300);
* theta_M > pi/4, symmetric laws: [0, pi/4] in theta; [pi/4, theta_M] in
  u = pi/2 - theta (cos theta = sin u exactly), and for 1/cos the further
  u = exp(s), which turns the near-endpoint 1/u into a smooth integrand whatever
  pi/2 - theta_M is (1e-15, 1e-100, ...);
* pi/2 - theta_M < 0.2, planar laws: the corner theta_1 = theta_2 = pi/2 where
  1/cos((theta_1+theta_2)/2) blows up: u_i = pi/2 - theta_i, a Duffy map of each
  triangle of the square onto the corner and x = exp(q) along the ray.

nu itself only needs alpha/beta (it is homogeneous of degree 0), which is why the scaled
integrals are kept next to alpha and beta.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import mpmath as mp

from .angles import Angle
from .gauss import mp_tensor_quad
from .laws import PlanarLaw, SymmetricLaw, get_law

GUARD = 12  # guard digits carried by the quadrature beyond those asked for


@dataclass
class Moments:
    """Moments of a split law at one theta_M (all mpf at ``digits`` + guard).

    Attributes
    ----------
    law, dim, theta_max, digits
    a0, a2, alpha, beta : mpf   (``a0 = alpha = +inf`` where a0 diverges)
    alpha_scaled, beta_scaled : mpf
        alpha and beta divided by a common positive factor (theta_M^2 for small
        theta_M, 1 otherwise); ratios such as nu only need these.
    error : dict of mpf
        Absolute error estimates of alpha, beta (and of their scaled versions).
    diverges : bool
        a0 is infinite (theta_M = pi/2 for a law whose a0 diverges there).
    """

    law: str
    dim: int
    theta_max: Angle
    digits: int
    a0: mp.mpf
    a2: mp.mpf
    alpha: mp.mpf
    beta: mp.mpf
    alpha_scaled: mp.mpf
    beta_scaled: mp.mpf
    error: dict = field(default_factory=dict)
    diverges: bool = False


def check_digits(digits) -> int:
    """Digits requested: an integer in [1, 10000]."""
    if isinstance(digits, bool) or not isinstance(digits, int) or not 1 <= digits <= 10000:
        raise ValueError(f"digits must be an integer in [1, 10000], got {digits!r}")
    return digits


def _quad(f, *intervals, maxdegree: int, method: str = "gauss-legendre"):
    """mpmath quadrature with its error estimate.

    Gauss-Legendre by default: after the changes of variable every integrand here is
    analytic on its panel, where it converges far faster than tanh-sinh (measured:
    30 ms against 900 ms for a 2-D integral at 27 digits); tanh-sinh is kept for the
    one true endpoint singularity (u -> 0 for a law with finite a0 at pi/2).
    """
    v, e = mp.quad(f, *intervals, error=True, maxdegree=maxdegree, method=method)
    return v, abs(e)


def moments(law, theta_max, dim: int = 2, digits: int = 15) -> Moments:
    """a0, a2, alpha, beta of ``law`` at ``theta_max`` in dimension ``dim``.

    Parameters
    ----------
    law : str or SplitLaw
    theta_max : angle (see ``numerics.angles.parse_angle``), radians in [0, pi/2]
    dim : int >= 2 (the law's own range)
    digits : int in [1, 10000]
        Significant digits wanted; the quadrature runs with ``GUARD`` more.

    Returns
    -------
    Moments
    """
    law = get_law(law)
    ang = law.check(theta_max, dim)
    digits = check_digits(digits)
    wp = digits + GUARD
    with mp.workdps(wp):
        if isinstance(law, SymmetricLaw):
            r = _symmetric(law, ang, dim, wp)
        elif isinstance(law, PlanarLaw):
            r = _planar(law, ang, dim, wp)
        else:  # pragma: no cover - only the two families exist
            raise TypeError(f"unsupported law type {type(law).__name__}")
    return Moments(law.name, dim, ang, digits, **r)


def _result(alpha_s, beta_s, scale, ea, eb, diverges=False) -> dict:
    alpha = mp.inf if diverges else alpha_s * scale
    beta = beta_s * scale
    return dict(a0=1 + alpha, a2=1 - beta, alpha=alpha, beta=beta,
                alpha_scaled=alpha_s, beta_scaled=beta_s,
                error={"alpha_scaled": ea, "beta_scaled": eb,
                       "alpha": mp.inf if diverges else ea * scale, "beta": eb * scale},
                diverges=diverges)


def _symmetric(law: SymmetricLaw, ang: Angle, dim: int, wp: int) -> dict:
    I = {k: v[0] for k, v in law.integrands(dim).items()}
    thm = ang.mpf(wp)
    deg = _maxdegree(wp)
    if thm <= mp.pi / 4:
        z, ez = _quad(lambda t: I["rho_s"](t, thm), [0, 1], maxdegree=deg)
        a, ea = _quad(lambda t: I["rho_s"](t, thm) * I["alpha_s"](t, thm), [0, 1], maxdegree=deg)
        b, eb = _quad(lambda t: I["rho_s"](t, thm) * I["beta_s"](t, thm), [0, 1], maxdegree=deg)
        return _result(a / z, b / z, thm ** 2, _ratio_err(a, ea, z, ez), _ratio_err(b, eb, z, ez))
    delta = ang.complement(wp)
    q = mp.pi / 4
    z1, ez1 = _quad(I["rho"], [0, q], maxdegree=deg)
    z2, ez2 = _quad(I["rho_u"], [delta, q], maxdegree=deg)
    b1, eb1 = _quad(lambda x: I["rho"](x) * I["beta"](x), [0, q], maxdegree=deg)
    b2, eb2 = _quad(lambda x: I["rho_u"](x) * I["beta_u"](x), [delta, q], maxdegree=deg)
    z, ez = z1 + z2, ez1 + ez2
    beta, ebeta = (b1 + b2) / z, _ratio_err(b1 + b2, eb1 + eb2, z, ez)
    if delta == 0 and law.diverges_at_half_pi(dim):
        return _result(mp.inf, beta, 1, mp.inf, ebeta, diverges=True)
    a1, ea1 = _quad(lambda x: I["rho"](x) * I["alpha"](x), [0, q], maxdegree=deg)
    if delta == 0:
        a2_, ea2 = _quad(lambda x: I["rho_u"](x) * I["alpha_u"](x), [0, q], maxdegree=deg + 2,
                         method="tanh-sinh")
    else:
        def g(s):
            x = mp.exp(s)
            return I["rho_u"](x) * I["alpha_u"](x) * x
        pts = _log_points(mp.log(delta), mp.log(q))
        a2_, ea2 = _quad(g, pts, maxdegree=deg)
    return _result((a1 + a2_) / z, beta, 1, _ratio_err(a1 + a2_, ea1 + ea2, z, ez), ebeta)


#: below this distance of theta_M to pi/2 the planar corner map is used
CORNER_DELTA = 0.2
#: upper end of the log-mapped part of the corner ray
X_LOG = mp.mpf("0.25")


def _planar(law: PlanarLaw, ang: Angle, dim: int, wp: int) -> dict:
    I = law.integrands(dim)
    thm = ang.mpf(wp)
    delta = ang.complement(wp)
    tol = mp.mpf(10) ** (-(wp - GUARD + 2))  # 2 digits beyond those asked
    if delta >= CORNER_DELTA:
        f = I["all_s"][0]
        (z, a, b), (ez, ea, eb) = mp_tensor_quad(lambda x, y: f(x, y, thm), [(0, 1)], [(0, 1)], 3, tol)
        return _result(a / z, b / z, thm ** 2, _ratio_err(a, ea, z, ez), _ratio_err(b, eb, z, ez))
    # Duffy map of the two triangles of the u-square onto its corner (delta, delta):
    # u_far = delta + x, u_near = delta + x s, x in [0, theta_M], s in [0, 1], jacobian x;
    # for x > delta also x = exp(q), so the 1/(2 delta + x (1+s)) scale is resolved.
    g = I["all_u"][0]
    symmetric = law.is_symmetric()

    def both(s, x):
        uf, un = delta + x, delta + x * s
        if symmetric:  # the two triangles give the same integral
            return [2 * x * p for p in g(uf, un)]
        return [x * (p + q) for p, q in zip(g(uf, un), g(un, uf))]

    def both_log(s, q):
        x = mp.exp(q)
        return [x * v for v in both(s, x)]

    # x in [0, delta] and [X_LOG, theta_M] linear; [delta, X_LOG] in q = log x.  The far
    # part stays linear: in q, the zero of sin((u1+u2)/2) at x(1+s) = 2 pi - 4 delta
    # would sit next to the panel and slow convergence.
    xlog = max(X_LOG, delta)
    if delta == 0:
        xs = [(0, thm)]  # x / sin(x (1+s) / 2) is analytic at x = 0
    else:
        xs = [(0, min(delta, thm))] + ([(xlog, thm)] if xlog < thm else [])
    (z0, a0_, b0), (ez0, ea0, eb0) = mp_tensor_quad(both, [(0, 1)], xs, 3, tol)
    z1 = a1 = b1 = ez1 = ea1 = eb1 = mp.mpf(0)
    if 0 < delta < xlog:
        pts = _log_points(mp.log(delta), mp.log(xlog), step=3)
        (z1, a1, b1), (ez1, ea1, eb1) = mp_tensor_quad(both_log, [(0, 1)], list(zip(pts, pts[1:])), 3, tol)
    z, a, b = z0 + z1, a0_ + a1, b0 + b1
    ez, ea, eb = ez0 + ez1, ea0 + ea1, eb0 + eb1
    return _result(a / z, b / z, 1, _ratio_err(a, ea, z, ez), _ratio_err(b, eb, z, ez))


def _ratio_err(num, enum, den, eden):
    return abs(num / den) * (enum / abs(num) + eden / abs(den)) if num else enum / abs(den)


def _log_points(lo, hi, step=4):
    """Breakpoints every ``step`` e-folds: keeps each tanh-sinh panel short."""
    n = max(1, int(mp.ceil((hi - lo) / step)))
    return [lo + (hi - lo) * k / n for k in range(n + 1)]


def _maxdegree(wp: int) -> int:
    """Gauss-Legendre degree cap: 3 * 2^(m-1) nodes per panel, grown with precision."""
    return 6 + int(mp.log(max(wp, 15) / 15, 2))
