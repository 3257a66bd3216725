"""What every check returns, and small helpers shared by the checks."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from functools import lru_cache

import numpy as np
import sympy as sp

from chainsplit.theory import flamant


#: the verdicts, and what each one means in the report's summary
STATUSES = {
    "PASS": "the measurement agrees with the claim under the stated rule",
    "FAIL": "the measurement contradicts the claim under the stated rule",
    "UNDECIDED": "the errors do not separate the numbers the rule compares; more samples (--full) may decide",
    "MEASURED": "an approximation's measured deviation from an exact result of the same model: a number, no verdict",
}


@dataclass
class Check:
    """One claim of the paper (or of the theory) against a measurement.

    ``status`` is PASS or FAIL against ``tolerance`` (the rule; ``why`` says where it comes
    from), UNDECIDED when the rule compares measured numbers whose errors do not separate
    them, or MEASURED for the measured deviation of an approximation (the P1 closure) from
    an exact result of the same model, which has no verdict.  A failing check stays FAIL
    with its numbers: checks are never tuned to pass.

    ``paper`` holds only what the paper says (its words or printed number); ``derived`` the
    reference value this package computes for the comparison (a derived formula evaluated,
    a quadrature, an exact solution).  ``finding`` is set by a check whose FAIL is physics
    (a claim of the paper refuted, the same with more samples), and says what was found;
    a FAIL without it is unexpected (a defect, or the quick mode's statistics).
    """

    name: str
    claim: str
    paper: str
    measured: float | str
    error: float | str
    status: str
    tolerance: str
    why: str = ""
    figures: list = field(default_factory=list)
    extra: dict = field(default_factory=dict)
    derived: str = ""
    finding: str = ""
    group: str = ""

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {sorted(STATUSES)}, got {self.status!r}")

    @property
    def meaning(self) -> str:
        """What the verdict means, in one phrase, for the summary."""
        if self.status == "FAIL":
            return ("physics: " + self.finding) if self.finding else \
                "unexpected: a defect, or the quick mode's statistics (rerun with --full)"
        return STATUSES[self.status]

    def to_dict(self) -> dict:
        d = asdict(self)
        d["figures"] = [str(f) for f in self.figures]
        for k in ("measured", "error"):
            if isinstance(d[k], float) and not math.isfinite(d[k]):
                d[k] = str(d[k])
        return d


def verdict(ok: bool) -> str:
    """PASS or FAIL, for a rule whose sides are exact or whose errors the rule already holds."""
    return "PASS" if ok else "FAIL"


def decide(margin: float, error: float, k: float = 3.0) -> str:
    """The verdict on ``margin > 0`` for a measured margin with standard error ``error``:
    PASS if margin > k error, FAIL if margin < -k error, UNDECIDED in between."""
    if not (math.isfinite(margin) and math.isfinite(error)):
        return "UNDECIDED"
    if margin > k * error:
        return "PASS"
    if margin < -k * error:
        return "FAIL"
    return "UNDECIDED"


def count(checks) -> str:
    """'29 PASS, 4 FAIL, 1 MEASURED': the statuses that occur, in a fixed order."""
    parts = [f"{sum(c.status == s for c in checks)} {s}" for s in STATUSES]
    return ", ".join(p for p, s in zip(parts, STATUSES) if s in ("PASS", "FAIL") or not p.startswith("0 "))


@lru_cache(maxsize=None)
def _elastic():
    return sp.lambdify((flamant.x, flamant.h), flamant.bottom_profile(), "numpy")


def elastic(x: np.ndarray, h: float) -> np.ndarray:
    """G_e(x, h), the elastic half-plane's vertical stress at depth h under a unit point
    load (``theory.flamant``, derived: 2/(pi h) / (1 + (x/h)^2)^2), per unit length."""
    return _elastic()(np.asarray(x, dtype=float), float(h))


def profile_width(x: np.ndarray, g: np.ndarray) -> float:
    """RMS half-width sqrt(<x^2>) of a profile (normalized on its support)."""
    w = np.clip(g, 0, None)
    return float(math.sqrt(np.sum(w * x * x) / np.sum(w)))


def power_law_fit(x: np.ndarray, y: np.ndarray, err: np.ndarray) -> tuple[float, float, float]:
    """Weighted least squares of log y = slope log x + c (weights from the relative errors
    err / y): returns (slope, its standard error, c)."""
    A = np.vstack([np.log(x), np.ones_like(x)]).T
    W = np.diag(1 / (err / y) ** 2)
    cov = np.linalg.inv(A.T @ W @ A)
    slope, icpt = cov @ A.T @ W @ np.log(y)
    return float(slope), math.sqrt(cov[0, 0]), float(icpt)


def plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as pyplot
    return pyplot


#: the unit of every length in the Monte Carlo scenes: the defect radius a
LENGTH_UNIT = "a"


def stamp(fig, text: str, ax=None, y: float = 0.0) -> None:
    """What a figure was made from (law, theta_M, box, samples), printed under it at height
    ``y`` (figure fraction; below 0 under a legend placed beneath the axes), or under ``ax``
    when given (a figure whose axes do not fill it, such as an equal-aspect map)."""
    if ax is None:
        fig.text(0.5, y, text, ha="center", va="top", fontsize=8, wrap=True)
    else:
        ax.annotate(text, xy=(0.5, 0.0), xycoords="axes fraction", xytext=(0, -34), textcoords="offset points",
                    ha="center", va="top", fontsize=8, wrap=True)


def save(fig, path, dpi: int = 150) -> None:
    """Write a figure with nothing clipped (titles, legends and the stamp included)."""
    fig.savefig(path, dpi=dpi, bbox_inches="tight", pad_inches=0.15)
    plt().close(fig)


def plain_log_ticks(ax, axis: str = "both") -> None:
    """Plain numbers (50, 100, 200) instead of 10^2 on a log axis."""
    from matplotlib.ticker import FuncFormatter, NullFormatter
    fmt = FuncFormatter(lambda v, _: f"{v:g}")
    for a in (("x", "y") if axis == "both" else (axis,)):
        target = ax.xaxis if a == "x" else ax.yaxis
        target.set_major_formatter(fmt)
        target.set_minor_formatter(NullFormatter())
