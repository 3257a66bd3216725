"""Validation where values enter: each check names the parameter, the value and the
allowed range, once, for every caller (the command line, scenes and the Python API)."""
from __future__ import annotations

import math
import re

import numpy as np
import sympy as sp

__all__ = ["check_digits", "check_dim", "parse_expression"]

#: longest expression text accepted (SymPy's parser evaluates what it reads)
MAX_TEXT = 400
# a decimal exponent of five digits or more (1e-99999 as an exact rational never returns),
# an integer of more than 100 digits
_HUGE_LITERAL = re.compile(r"[eE][+-]?\d{5,}|\d{101,}")
_MAX_POWER_DIGITS = 1000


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


def parse_expression(text: str, what: str, names: dict, rational: bool = False) -> sp.Expr:
    """Read ``text`` as a SymPy expression in the symbols ``names`` ({text: Symbol}),
    refusing (with a ValueError naming ``what``) what cannot be read, other symbols, and
    inputs whose evaluation would not return: longer than MAX_TEXT characters, literals
    such as 1e-99999, powers of numbers with more than 1000 digits (9**9**9)."""
    if not isinstance(text, str) or not text.strip() or len(text) > MAX_TEXT:
        raise ValueError(f"{what} must be a non-empty expression of at most {MAX_TEXT} characters, got {text!r}")
    if _HUGE_LITERAL.search(text):
        raise ValueError(f"{what} has a number too large to evaluate (an exponent of 5 digits or an integer "
                         f"of more than 100): {text!r}")
    bad = f"{what} cannot be read as an expression" + (f" in {', '.join(sorted(names))}" if names else "")
    try:
        lazy = sp.sympify(text, locals=names, rational=rational, evaluate=False)
    except (sp.SympifyError, SyntaxError, TypeError, ValueError, AttributeError, RecursionError, MemoryError,
            IndexError, KeyError, ZeroDivisionError, OverflowError):
        raise ValueError(f"{bad}: {text!r}") from None
    if not isinstance(lazy, sp.Expr):
        raise ValueError(f"{bad}: {text!r}")
    for node in sp.postorder_traversal(lazy):
        if isinstance(node, sp.Pow) and node.base.is_number and node.exp.is_number:
            b, e = sp.N(node.base, 15), sp.N(node.exp, 15)
            if not (b.is_real and e.is_real):
                continue
            if abs(b) > 1 and abs(float(e)) * math.log10(abs(float(b))) > _MAX_POWER_DIGITS:
                raise ValueError(f"{what} has a power of more than {_MAX_POWER_DIGITS} digits: {text!r}")
    extra = lazy.free_symbols - set(names.values())
    if extra:
        raise ValueError(f"{what} must be an expression in {', '.join(sorted(names)) or 'numbers'}, "
                         f"got symbols {sorted(map(str, extra))}")
    try:
        return sp.sympify(text, locals=names, rational=rational)
    except (sp.SympifyError, SyntaxError, TypeError, ValueError, RecursionError, MemoryError,
            ZeroDivisionError, OverflowError):
        raise ValueError(f"{bad}: {text!r}") from None
