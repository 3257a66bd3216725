"""What every check returns, and small helpers shared by the checks."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np


@dataclass
class Check:
    """One claim of the paper (or of the theory) against a measurement.

    status is PASS or FAIL against ``tolerance`` (``why`` says where the tolerance comes
    from), or MEASURED for the measured deviation of an approximation (the P1 closure)
    from an exact result of the same model, which has no verdict.  A failing check stays FAIL with its numbers: checks are never tuned to pass.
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

    def to_dict(self) -> dict:
        d = asdict(self)
        d["figures"] = [str(f) for f in self.figures]
        for k in ("measured", "error"):
            if isinstance(d[k], float) and not math.isfinite(d[k]):
                d[k] = str(d[k])
        return d


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def count(checks) -> str:
    """'29 PASS, 4 FAIL, 1 MEASURED': MEASURED is an approximation's measured deviation
    from an exact result, which carries no verdict."""
    parts = [f"{sum(c.status == s for c in checks)} {s}" for s in ("PASS", "FAIL")]
    measured = sum(c.status == "MEASURED" for c in checks)
    return ", ".join(parts + ([f"{measured} MEASURED"] if measured else []))


def elastic(x: np.ndarray, h: float) -> np.ndarray:
    """G_e(x, h) = 2/(pi h) / (1 + (x/h)^2)^2, the elastic half-plane response."""
    return 2.0 / (math.pi * h) / (1.0 + (x / h) ** 2) ** 2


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
