"""The changes of variable of the moment integrals, written once for every quadrature.

A moment of a law at theta_M is split into *panels*: an interval of one variable in one
chart of ``integrands.py``, and which of the three integrals (normalization, alpha, beta)
it contributes to.  The mpmath path (``moments.py``) and the double-precision path
(``fastpath.py``) integrate the same panels with their own rules, so they cannot drift
apart.  The plans work on scalars of any kind (float or mpf): ``ops`` supplies ``log``.

Symmetric laws (:func:`symmetric_plan`):

* theta_M <= pi/4: the scaled chart, t in [0, 1];
* theta_M > pi/4: [0, pi/4] in theta; [delta, pi/4] in u = pi/2 - theta (delta =
  pi/2 - theta_M) for the normalization and beta; for alpha (the 1/cos) the further
  u = exp(s), in panels of at most :data:`LOG_STEP` e-folds, which turns the near-endpoint
  1/u into a smooth integrand whatever delta is (1e-15, 1e-100, ...).  At delta = 0 a law
  whose a0 is finite has an integrable endpoint singularity there, flagged.

Planar laws (:func:`planar_plan`): for delta >= :data:`CORNER_DELTA` the scaled chart on
the square; closer to pi/2 the corner theta_1 = theta_2 = pi/2, where
1/cos((theta_1+theta_2)/2) blows up, is resolved by a Duffy map of each triangle of the
u-square onto the corner, u_far = delta + x, u_near = delta + x s (s in [0, 1], jacobian
x), with x in [0, delta] and [:data:`X_LOG`, theta_M] linear and [delta, X_LOG] in
q = log x in panels of at most :data:`CORNER_LOG_STEP` e-folds.  The far part stays
linear: in q, the zero of sin((u1+u2)/2) at x(1+s) = 2 pi - 4 delta would sit next to
the panel and slow convergence.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["CORNER_DELTA", "CORNER_LOG_STEP", "LOG_STEP", "Panel", "X_LOG", "planar_plan",
           "symmetric_plan"]

#: below this distance of theta_M to pi/2 the planar corner map is used
CORNER_DELTA = 0.2
#: upper end of the log-mapped part of the corner ray (planar laws)
X_LOG = 0.25
#: e-folds per log panel: symmetric alpha near pi/2, and the planar corner ray
LOG_STEP = 4
CORNER_LOG_STEP = 3

NORM, ALPHA, BETA = "norm", "alpha", "beta"
ALL = (NORM, ALPHA, BETA)


@dataclass(frozen=True)
class Panel:
    """One interval of one chart.

    Attributes
    ----------
    chart : str
        Symmetric laws: ``scaled`` (t), ``theta``, ``u``, ``log_u`` (u = exp(s)).
        Planar laws: ``scaled`` (t1, t2 on the unit square; ``lo``, ``hi`` of t1),
        ``corner`` (x on [lo, hi], s on [0, 1]) and ``corner_log`` (q = log x).
    lo, hi : float or mpf
    parts : tuple of 'norm', 'alpha', 'beta'
        The integrals this panel contributes to.
    singular : bool
        The integrand has an integrable singularity at ``lo`` (a rule that samples the
        endpoint densely is needed).
    """

    chart: str
    lo: object
    hi: object
    parts: tuple = ALL
    singular: bool = False


def log_points(lo, hi, step: int, ceil=math.ceil) -> list:
    """Breakpoints from lo to hi, at most ``step`` apart (equal spacing)."""
    n = max(1, int(ceil((hi - lo) / step)))
    return [lo + (hi - lo) * k / n for k in range(n + 1)]


def symmetric_plan(theta_max, delta, quarter, diverges: bool, log=math.log, ceil=math.ceil) -> list[Panel]:
    """Panels of a symmetric law at ``theta_max`` (``delta`` = pi/2 - theta_max exactly,
    ``quarter`` = pi/4 in the same number type).  ``diverges``: a0 is infinite at pi/2,
    so at delta = 0 no alpha panel is made (alpha is then +inf)."""
    if theta_max <= quarter:
        return [Panel("scaled", 0, 1)]
    plan = [Panel("theta", 0, quarter), Panel("u", delta, quarter, (NORM, BETA))]
    if delta == 0:
        if not diverges:
            plan.append(Panel("u", 0, quarter, (ALPHA,), singular=True))
        return plan
    pts = log_points(log(delta), log(quarter), LOG_STEP, ceil)
    return plan + [Panel("log_u", a, b, (ALPHA,)) for a, b in zip(pts, pts[1:])]


def planar_plan(theta_max, delta, log=math.log, ceil=math.ceil) -> list[Panel]:
    """Panels of a planar law at ``theta_max`` (``delta`` = pi/2 - theta_max exactly)."""
    if delta >= CORNER_DELTA:
        return [Panel("scaled", 0, 1)]
    xlog = max(X_LOG, delta)
    if delta == 0:
        return [Panel("corner", 0, theta_max)]  # x / sin(x (1+s) / 2) is analytic at x = 0
    plan = [Panel("corner", 0, min(delta, theta_max))]
    if xlog < theta_max:
        plan.append(Panel("corner", xlog, theta_max))
    if delta < xlog:
        pts = log_points(log(delta), log(xlog), CORNER_LOG_STEP, ceil)
        plan += [Panel("corner_log", a, b) for a, b in zip(pts, pts[1:])]
    return plan


def signature(plan: list[Panel]) -> tuple:
    """What two plans must share to be evaluated side by side (all but the endpoints)."""
    return tuple((p.chart, p.parts, p.singular) for p in plan)
