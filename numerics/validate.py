"""Validation where values enter: each check names the parameter, the value and the
allowed range, once, for every caller (the command line, scenes and the Python API)."""
from __future__ import annotations

import numpy as np

__all__ = ["check_digits", "check_dim"]


def check_dim(dim, name: str = "dim", lo: int = 2, hi: int | None = None) -> int:
    """An integer dimension in [lo, hi], or a ValueError naming it."""
    ok = isinstance(dim, (int, np.integer)) and not isinstance(dim, bool)
    if not ok and isinstance(dim, str) and dim.strip().lstrip("-").isdigit():
        dim, ok = int(dim), True
    rng = f"[{lo}, {hi}]" if hi else f">= {lo}"
    if not ok or dim < lo or (hi is not None and dim > hi):
        raise ValueError(f"{name} must be an integer {rng}, got {dim!r}")
    return int(dim)


def check_digits(digits) -> int:
    """Digits requested: an integer in [1, 10000]."""
    if isinstance(digits, bool) or not isinstance(digits, int) or not 1 <= digits <= 10000:
        raise ValueError(f"digits must be an integer in [1, 10000], got {digits!r}")
    return digits
