"""A small algebra of index expressions with Kronecker deltas in symbolic dimension D.

SymPy has no convenient way to contract Kronecker deltas when the dimension is a
symbol, so the derivation uses this minimal representation: an expression is a sum of
terms ``coefficient * product of factors``; a factor is a named tensor with index labels
(``delta`` is the Kronecker delta).  An index label that occurs twice in a term is summed.

Only three reductions are needed by the derivation:

* ``delta_ii = D`` and ``delta_ij X_..j.. = X_..i..`` (substitution);
* a tensor contracted with itself on one factor (a trace), by a rule per name;
* two factors contracted with each other, by a rule per pair of names.

Fully reduced expressions with only free indices are converted to SymPy polynomials in
"structure symbols" (one symbol per factor), which is how the derivation then solves and
compares tensor equations with ordinary SymPy.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable, Iterator, Mapping

import sympy as sp

#: The dimension of space, kept symbolic throughout the derivation.
D = sp.Symbol("D", positive=True)

@dataclass(frozen=True, order=True)
class Factor:
    """A named tensor with index labels; ``symmetric`` factors sort their indices."""

    name: str
    idx: tuple[str, ...] = ()

    def relabel(self, old: str, new: str) -> "Factor":
        f = Factor(self.name, tuple(new if i == old else i for i in self.idx))
        return f.canonical()

    def canonical(self) -> "Factor":
        if self.name in SYMMETRIC:
            return Factor(self.name, tuple(sorted(self.idx)))
        return self


#: Names of tensors that are symmetric in all their indices.
SYMMETRIC: set[str] = {"delta", "sigma", "Q", "T", "divT"}

Term = tuple[Factor, ...]


class IExpr:
    """A sum of ``coeff * prod(factors)``; immutable by convention."""

    __slots__ = ("terms",)

    def __init__(self, terms: Mapping[Term, sp.Expr] | None = None):
        self.terms: dict[Term, sp.Expr] = {}
        for t, c in (terms or {}).items():
            self._add(t, c)

    def _add(self, t: Term, c: sp.Expr) -> None:
        key = tuple(sorted(f.canonical() for f in t))
        new = sp.together(self.terms.get(key, sp.S.Zero) + c)
        if new == 0:
            self.terms.pop(key, None)
        else:
            self.terms[key] = new

    # arithmetic -------------------------------------------------------------
    def __add__(self, other: "IExpr") -> "IExpr":
        out = IExpr(self.terms)
        for t, c in other.terms.items():
            out._add(t, c)
        return out

    def __neg__(self) -> "IExpr":
        return self.scale(-1)

    def __sub__(self, other: "IExpr") -> "IExpr":
        return self + (-other)

    def scale(self, c: sp.Expr) -> "IExpr":
        return IExpr({t: c * v for t, v in self.terms.items()})

    def __mul__(self, other: "IExpr") -> "IExpr":
        if not isinstance(other, IExpr):
            return self.scale(sp.sympify(other))
        out = IExpr()
        for t1, c1 in self.terms.items():
            for t2, c2 in other.terms.items():
                out._add(t1 + t2, c1 * c2)
        return out

    __rmul__ = __mul__

    def __repr__(self) -> str:
        return f"IExpr({self.to_sympy()})"

    def free_indices(self) -> set[str]:
        out: set[str] = set()
        for t in self.terms:
            seen: dict[str, int] = {}
            for f in t:
                for i in f.idx:
                    seen[i] = seen.get(i, 0) + 1
            out |= {i for i, n in seen.items() if n == 1}
        return out

    def to_sympy(self) -> sp.Expr:
        """The expression as a polynomial in one SymPy symbol per factor."""
        return sp.Add(*[c * sp.Mul(*[structure_symbol(f) for f in t])
                        for t, c in self.terms.items()])


_STRUCTURE_SYMBOLS: set[sp.Symbol] = set()


def named_structure(name: str) -> sp.Symbol:
    """The structure symbol called ``name`` (e.g. ``'sigma_ab'``), registered as such."""
    s = sp.Symbol(name)
    _STRUCTURE_SYMBOLS.add(s)
    return s


def structure_symbol(f: Factor) -> sp.Symbol:
    """The SymPy symbol that stands for one (fully indexed) factor."""
    return named_structure(f.name if not f.idx else f"{f.name}_{''.join(f.idx)}")


def const(c) -> IExpr:
    """A scalar constant as an index expression."""
    return IExpr({(): sp.sympify(c)})


def tensor(name: str, *idx: str) -> IExpr:
    """A single factor ``name_{idx}``."""
    return IExpr({(Factor(name, tuple(idx)),): sp.S.One})


def delta(i: str, j: str) -> IExpr:
    """The Kronecker delta."""
    return tensor("delta", i, j)


# reduction ------------------------------------------------------------------
TraceRule = Callable[[Factor, str], "IExpr"]
PairRule = Callable[[Factor, Factor, str], "IExpr"]


def _pairs(idx: Iterable[str]) -> Iterator[str]:
    seen = set()
    for i in idx:
        if i in seen:
            yield i
        seen.add(i)


def reduce(expr: IExpr, trace_rules: Mapping[str, TraceRule] | None = None,
           pair_rules: Mapping[tuple[str, str], PairRule] | None = None,
           dim: sp.Expr = D) -> IExpr:
    """Contract every repeated index that a delta or a rule can remove.

    Parameters
    ----------
    expr : IExpr
        Expression to reduce.
    trace_rules : mapping name -> rule(factor, index) -> IExpr
        How a factor contracted on itself over ``index`` reduces.
    pair_rules : mapping (name1, name2) -> rule(f1, f2, index) -> IExpr
        How two factors sharing the dummy ``index`` reduce (names sorted).
    dim : sympy expression
        The dimension that ``delta_ii`` evaluates to.
    """
    trace_rules = trace_rules or {}
    pair_rules = pair_rules or {}
    todo = list(expr.terms.items())
    out = IExpr()
    while todo:
        t, c = todo.pop()
        new = _reduce_once(t, trace_rules, pair_rules, dim)
        if new is None:
            out._add(t, c)
        else:
            todo.extend((t2, c * c2) for t2, c2 in new.terms.items())
    return out


def _reduce_once(t: Term, trace_rules, pair_rules, dim) -> IExpr | None:
    """One reduction step on a term, or None when it is fully reduced."""
    fs = list(t)
    for k, f in enumerate(fs):
        rest = fs[:k] + fs[k + 1:]
        if f.name == "delta":
            i, j = f.idx
            if i == j:
                return IExpr({tuple(rest): dim})
            for m, g in enumerate(rest):
                for a, b in ((i, j), (j, i)):
                    if a in g.idx:
                        new = rest[:m] + [g.relabel(a, b)] + rest[m + 1:]
                        return IExpr({tuple(new): sp.S.One})
        for i in _pairs(f.idx):
            if f.name in trace_rules:
                return trace_rules[f.name](f, i) * IExpr({tuple(rest): sp.S.One})
    for k, f in enumerate(fs):
        for m in range(k + 1, len(fs)):
            g = fs[m]
            shared = set(f.idx) & set(g.idx)
            if not shared:
                continue
            a, b = sorted((f, g), key=lambda x: x.name)
            rule = pair_rules.get((a.name, b.name))
            if rule is None:
                continue
            rest = [x for n, x in enumerate(fs) if n not in (k, m)]
            return rule(a, b, next(iter(shared))) * IExpr({tuple(rest): sp.S.One})
    return None


def pairings(idx: tuple[str, ...]) -> Iterator[list[tuple[str, str]]]:
    """All ways to split an even tuple of labels into unordered pairs."""
    if not idx:
        yield []
        return
    first, rest = idx[0], idx[1:]
    for k, other in enumerate(rest):
        remaining = rest[:k] + rest[k + 1:]
        for p in pairings(remaining):
            yield [(first, other)] + p


def pairing_sum(idx: tuple[str, ...]) -> IExpr:
    """Sum over all pairings of products of deltas (the isotropic symmetric tensor)."""
    out = IExpr()
    for p in pairings(idx):
        term = const(1)
        for i, j in p:
            term = term * delta(i, j)
        out = out + term
    return out


def coefficients(expr: sp.Expr, structures: Iterable[sp.Expr]) -> dict[sp.Expr, sp.Expr]:
    """Coefficients of ``expr`` as a linear combination of structure monomials.

    Raises ValueError when ``expr`` contains a monomial that is not among
    ``structures``, so a tensor identity cannot be "proven" by dropping a term.
    """
    structures = list(structures)
    atoms = sorted((expr.free_symbols | set().union(*(s.free_symbols for s in structures)))
                   & _STRUCTURE_SYMBOLS, key=str)
    poly = sp.Poly(sp.expand(sp.together(expr) * 1), *atoms) if atoms else None
    out = {s: sp.S.Zero for s in structures}
    if poly is None:
        if sp.simplify(expr) != 0:
            raise ValueError(f"expression has no tensor structure: {expr}")
        return out
    wanted = {sp.Poly(s, *atoms).monoms()[0]: s for s in structures}
    for monom, c in zip(poly.monoms(), poly.coeffs()):
        if monom not in wanted:
            if sp.simplify(c) != 0:
                raise ValueError(f"term outside {structures}: {c} * {monom}")
            continue
        out[wanted[monom]] = sp.simplify(c)
    return out


def component(expr: IExpr, values: Mapping[str, int]) -> sp.Expr:
    """Evaluate an expression made of deltas at explicit integer index values."""
    total = sp.S.Zero
    for t, c in expr.terms.items():
        v = c
        for f in t:
            if f.name != "delta":
                raise ValueError(f"component() takes deltas only, got {f.name}")
            i, j = (values[x] for x in f.idx)
            v = v * (1 if i == j else 0)
        total += v
    return total
