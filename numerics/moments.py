"""a0, a2, alpha = a0 - 1 and beta = 1 - a2 of a split law by mpmath quadrature.

Any number of digits.  The integrals are split into the panels of ``panels.py`` (the
changes of variable that keep every integrand smooth on the closed range theta_M in
[0, pi/2]) and each panel is integrated by Gauss-Legendre, raised in degree until it
converges: after the changes of variable every integrand is analytic on its panel, where
Gauss-Legendre converges far faster than tanh-sinh; tanh-sinh is kept for the one true
endpoint singularity (u -> 0 for a law with finite a0 at pi/2).

nu itself only needs alpha/beta (it is homogeneous of degree 0), which is why the scaled
integrals are kept next to alpha and beta.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import mpmath as mp

from .angles import Angle
from .gauss import mp_tensor_quad
from .laws import PlanarLaw, SymmetricLaw, get_law
from .panels import ALPHA, BETA, NORM, planar_plan, symmetric_plan
from .validate import check_digits
from .values import shown

__all__ = ["GUARD", "Moments", "moments"]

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
        Absolute error estimates of alpha, beta (and of their scaled versions): the
        quadrature's own estimates (differences between successive degrees), so far
        below the digits asked for when the rule has converged.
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

    def __post_init__(self):
        # printed with the digits asked for (an mpf shows mpmath's global 15)
        for k in ("a0", "a2", "alpha", "beta", "alpha_scaled", "beta_scaled"):
            setattr(self, k, shown(getattr(self, k), self.digits))
        self.error = {k: shown(v, 3) for k, v in self.error.items()}

    def __str__(self) -> str:
        def show(x):
            return mp.nstr(x, self.digits)
        return (f"{self.law}, D = {self.dim}, theta_M = {self.theta_max.text}: a0 = {show(self.a0)}, "
                f"a2 = {show(self.a2)}, alpha = {show(self.alpha)}, beta = {show(self.beta)}")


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
            r = _planar(law, ang, wp)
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


def _symmetric_integrand(I, chart: str, part: str, thm):
    """The mpmath integrand of one part of the moment in one chart."""
    if chart == "scaled":
        rho, g = I.rho_s.mp, {ALPHA: I.alpha_s.mp, BETA: I.beta_s.mp}.get(part)
        return (lambda t: rho(t, thm)) if g is None else (lambda t: rho(t, thm) * g(t, thm))
    if chart == "log_u":
        rho, g = I.rho_u.mp, I.alpha_u.mp
        return lambda s: rho(mp.exp(s)) * g(mp.exp(s)) * mp.exp(s)
    rho, alpha, beta = (I.rho, I.alpha, I.beta) if chart == "theta" else (I.rho_u, I.alpha_u, I.beta_u)
    g = {ALPHA: alpha.mp, BETA: beta.mp}.get(part)
    return rho.mp if g is None else (lambda x: rho.mp(x) * g(x))


def _symmetric(law: SymmetricLaw, ang: Angle, dim: int, wp: int) -> dict:
    I = law.integrands(dim)
    thm, delta = ang.mpf(wp), ang.complement(wp)
    diverges = delta == 0 and law.diverges_at_half_pi(dim)
    plan = symmetric_plan(thm, delta, mp.pi / 4, diverges, mp.log, mp.ceil)
    deg = _maxdegree(wp)
    total = {p: [mp.mpf(0), mp.mpf(0)] for p in (NORM, ALPHA, BETA)}
    for part in total:
        panels = [p for p in plan if part in p.parts]
        # the log panels of a part form one integral over its breakpoints
        logs = [p for p in panels if p.chart == "log_u"]
        panels = [p for p in panels if p.chart != "log_u"]
        for p in panels:
            f = _symmetric_integrand(I, p.chart, part, thm)
            v, e = _quad(f, [p.lo, p.hi], maxdegree=deg + 2 if p.singular else deg,
                         method="tanh-sinh" if p.singular else "gauss-legendre")
            total[part][0] += v
            total[part][1] += e
        if logs:
            v, e = _quad(_symmetric_integrand(I, "log_u", part, thm), [logs[0].lo] + [p.hi for p in logs],
                         maxdegree=deg)
            total[part][0] += v
            total[part][1] += e
    (z, ez), (a, ea), (b, eb) = total[NORM], total[ALPHA], total[BETA]
    scale = thm ** 2 if plan[0].chart == "scaled" else 1
    if diverges:
        return _result(mp.inf, b / z, 1, mp.inf, _ratio_err(b, eb, z, ez), diverges=True)
    return _result(a / z, b / z, scale, _ratio_err(a, ea, z, ez), _ratio_err(b, eb, z, ez))


def _planar(law: PlanarLaw, ang: Angle, wp: int) -> dict:
    I = law.integrands(2)
    thm, delta = ang.mpf(wp), ang.complement(wp)
    tol = mp.mpf(10) ** (-(wp - GUARD + 2))  # 2 digits beyond those asked
    plan = planar_plan(thm, delta, mp.log, mp.ceil)
    if plan[0].chart == "scaled":
        f = I.all_s.mp
        (z, a, b), (ez, ea, eb) = mp_tensor_quad(lambda x, y: f(x, y, thm), [(0, 1)], [(0, 1)], 3, tol)
        return _result(a / z, b / z, thm ** 2, _ratio_err(a, ea, z, ez), _ratio_err(b, eb, z, ez))
    g = I.all_u.mp
    symmetric = law.exchangeable

    def both(s, x):  # the two triangles of the u-square, mapped onto the corner
        uf, un = delta + x, delta + x * s
        if symmetric:  # the two triangles give the same integral
            return [2 * x * p for p in g(uf, un)]
        return [x * (p + q) for p, q in zip(g(uf, un), g(un, uf))]

    def both_log(s, q):
        x = mp.exp(q)
        return [x * v for v in both(s, x)]

    sums, errs = [mp.mpf(0)] * 3, [mp.mpf(0)] * 3
    for chart, f in (("corner", both), ("corner_log", both_log)):
        xs = [(p.lo, p.hi) for p in plan if p.chart == chart]
        if xs:  # the panels of one chart converge together
            v, e = mp_tensor_quad(f, [(0, 1)], xs, 3, tol)
            sums = [s + x for s, x in zip(sums, v)]
            errs = [s + x for s, x in zip(errs, e)]
    (z, a, b), (ez, ea, eb) = sums, errs
    return _result(a / z, b / z, 1, _ratio_err(a, ea, z, ez), _ratio_err(b, eb, z, ez))


def _quad(f, interval, maxdegree: int, method: str = "gauss-legendre"):
    """mpmath quadrature over the breakpoints ``interval``, with its error estimate."""
    v, e = mp.quad(f, interval, error=True, maxdegree=maxdegree, method=method)
    return v, abs(e)


def _ratio_err(num, enum, den, eden):
    return abs(num / den) * (enum / abs(num) + eden / abs(den)) if num else enum / abs(den)


def _maxdegree(wp: int) -> int:
    """Gauss-Legendre degree cap: 3 * 2^(m-1) nodes per panel, grown with precision."""
    return 6 + int(mp.log(max(wp, 15) / 15, 2))
