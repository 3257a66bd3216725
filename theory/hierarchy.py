"""Angular moments of the Schwarzschild-Milne equation and their closure, symbolic D.

The paper's Eq. (SM), multiplied by ``a``::

    lam a n.grad F(n) = -a F(n) + a int dn' F(n') Psi(n', n)/(n.n') + lam n.F0.

Multiply by ``n_i1 ... n_ik`` and integrate over the normalized sphere.  The angular
moments of F are the paper's definitions (``a<F> = p``, ``a<n_i F> = J_i``,
``a<n_i n_j F> = sigma_ij / D``); a moment of rank 3 or more needs the closure
``a F = p + c1 n.J + c2 Q_jk n_j n_k + ...`` with ``Q = sigma - p delta`` traceless;
the coefficients c1, c2 are solved from the requirement that the closure reproduce
the defined moments.

The kernel term needs ``int dn n_i1..n_ik Psi/(n.n')`` as a tensor in n' (kernel.py);
integrating it against F(n') again gives defined moments.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from . import kernel, sphere
from .indices import D, Factor, IExpr, const, delta, named_structure, reduce, tensor

lam = sp.Symbol("lam", positive=True)  # mean free path lambda
a = sp.Symbol("a", positive=True)      # defect size
c1, c2, c3 = sp.symbols("c1 c2 c3")

#: What the gradient of each field is called (index of the derivative first).
_GRAD = {"p": "gradp", "J": "gradJ", "sigma": "gradsigma", "Q": "gradQ", "T": "gradT"}


def _trace_rules(dim=D):
    """Traces of fields: Tr sigma = D p (because n.n = 1), Q and T traceless.

    A gradient ``gradX_{g i..}`` contracted on its derivative index is a divergence
    ``divX``; contracted on two field indices it is the gradient of X's trace.
    """
    field_trace = {"sigma": lambda g: tensor("gradp", g).scale(dim),
                   "Q": lambda g: IExpr(), "T": lambda g: IExpr()}

    def grad_rule(fct: Factor, i: str) -> IExpr:
        if fct.idx[0] == i:
            return _div(fct, i)
        return field_trace[fct.name[4:]](fct.idx[0])

    rules = {"gradJ": lambda fct, i: tensor("divJ"),
             "sigma": lambda fct, i: tensor("p").scale(dim),
             "Q": lambda fct, i: IExpr(), "T": lambda fct, i: IExpr()}
    rules.update({f"grad{n}": grad_rule for n in field_trace})
    return rules


def _div(fct: Factor, i: str) -> IExpr:
    """A divergence: the derivative index contracted with a field index."""
    rest = list(fct.idx[1:])
    rest.remove(i)
    return tensor("div" + fct.name[4:], *rest)


def red(e: IExpr) -> IExpr:
    """Reduce with the field trace rules."""
    return reduce(e, _trace_rules())


def grad(e: IExpr, g: str) -> IExpr:
    """``d/dx_g`` of an index expression, by the product rule over its fields."""
    out = IExpr()
    for t, c in e.terms.items():
        for k, fct in enumerate(t):
            if fct.name in _GRAD:
                new = t[:k] + (Factor(_GRAD[fct.name], (g,) + fct.idx),) + t[k + 1:]
                out = out + IExpr({new: c})
    return out


@dataclass(frozen=True)
class Closure:
    """``a F(n) = p + c1 n.J + c2 Q_jk n_j n_k + c3 T_jkl n_j n_k n_l`` (harmonics kept)."""

    harmonics: int = 2  # 2: p and J (the paper); 3: adds Q; 4: adds the rank-3 T

    def expansion(self, idx_prefix: str = "k") -> IExpr:
        """Return a F(n) as a polynomial in n, each n_j as a factor named ``n``."""
        j, k, l_ = (f"{idx_prefix}{m}" for m in range(3))
        e = tensor("p") + tensor("n", j) * tensor("J", j).scale(c1)
        if self.harmonics >= 3:
            e = e + (tensor("n", j) * tensor("n", k) * tensor("Q", j, k)).scale(c2)
        if self.harmonics >= 4:
            e = e + (tensor("n", j) * tensor("n", k) * tensor("n", l_)
                     * tensor("T", j, k, l_)).scale(c3)
        return e

    def moment(self, idx: tuple[str, ...]) -> IExpr:
        """``a <n_idx F>`` from the closure: each term's n's are averaged on the sphere."""
        out = IExpr()
        for t, c in self.expansion().terms.items():
            ns = tuple(fct.idx[0] for fct in t if fct.name == "n")
            rest = tuple(fct for fct in t if fct.name != "n")
            out = out + sphere.moment(tuple(idx) + ns) * IExpr({rest: c})
        return red(out)

    def coefficients(self) -> dict[sp.Symbol, sp.Expr]:
        """c1, c2 solved so the closure reproduces the defined moments of rank 1 and 2."""
        sol = {}
        m1 = self.moment(("a",)).to_sympy() - defined_moment(("a",)).to_sympy()
        sol[c1] = sp.solve(m1, c1)[0]
        if self.harmonics >= 3:
            e2 = _subs(self.moment(("a", "b")), sol) - defined_moment(("a", "b"))
            e2 = red(_q_to_sigma(e2)).to_sympy()
            sol[c2] = sp.solve(e2, c2)[0]
        return sol


def _subs(e: IExpr, sol) -> IExpr:
    return IExpr({t: sp.sympify(c).subs(sol) for t, c in e.terms.items()})


def _q_to_sigma(e: IExpr) -> IExpr:
    """Rewrite Q_ij as sigma_ij - p delta_ij."""
    out = IExpr()
    for t, c in e.terms.items():
        term = IExpr({(): c})
        for fct in t:
            if fct.name == "Q":
                i, j = fct.idx
                term = term * (tensor("sigma", i, j) - tensor("p") * delta(i, j))
            else:
                term = term * IExpr({(fct,): sp.S.One})
        out = out + term
    return out


def defined_moment(idx: tuple[str, ...]) -> IExpr:
    """``a <n_idx F>`` for rank <= 2, from the paper's definitions of p, J, sigma."""
    if len(idx) == 0:
        return tensor("p")
    if len(idx) == 1:
        return tensor("J", idx[0])
    if len(idx) == 2:
        return tensor("sigma", *idx).scale(1 / D)
    raise ValueError("moments of rank > 2 are not defined; use a Closure")


def _moment(idx, closure: Closure | None, sol) -> IExpr:
    if len(idx) <= 2:
        return defined_moment(idx)
    if closure is None:
        raise ValueError(f"rank-{len(idx)} moment needs a closure")
    return _subs(closure.moment(idx), sol)


def kernel_tensor(k: int) -> IExpr:
    """``int dn n_i1..n_ik Psi(n', n)/(n.n')`` as a tensor in m = n' (k <= 2)."""
    idx = ("a", "b")[:k]
    if k == 0:
        return const(kernel.a0)
    if k == 1:
        return tensor("m", "a").scale(kernel.first_moment_tensor())
    if k == 2:
        st = kernel.scattering_tensor()
        return delta("a", "b").scale(st["A"]) + (tensor("m", "a") * tensor("m", "b")).scale(st["B"])
    raise ValueError(f"kernel tensor of rank {k} is not needed by the hierarchy: {idx}")


def _integrate_over_source(e: IExpr) -> IExpr:
    """``a int dn' F(n') (...)``: each product of m's becomes a defined moment."""
    out = IExpr()
    for t, c in e.terms.items():
        ms = tuple(fct.idx[0] for fct in t if fct.name == "m")
        rest = tuple(fct for fct in t if fct.name != "m")
        out = out + defined_moment(ms) * IExpr({rest: c})
    return out


@dataclass(frozen=True)
class MomentEquation:
    """``lhs = rhs`` for the k-th angular moment (multiplied by a), free indices ``idx``."""

    k: int
    idx: tuple[str, ...]
    lhs: sp.Expr
    rhs: sp.Expr
    parts: dict

    @property
    def equation(self) -> sp.Eq:
        return sp.Eq(self.lhs, self.rhs)


@lru_cache(maxsize=None)
def moment_equation(k: int, harmonics: int = 2) -> MomentEquation:
    """The k-th angular moment (k = 0, 1, 2) of the Schwarzschild-Milne equation.

    Parameters
    ----------
    k : int in {0, 1, 2}
    harmonics : int in {2, 3, 4}
        Closure used for moments of rank > 2 (only k = 2 needs one).
    """
    if k not in (0, 1, 2):
        raise ValueError(f"k must be 0, 1 or 2, got {k}")
    closure = Closure(harmonics)
    sol = closure.coefficients()
    idx = ("a", "b")[:k]
    g = "g"
    stream = red(grad(_moment(idx + (g,), closure, sol), g)).scale(lam)
    loss = -defined_moment(idx)
    scatter = red(_integrate_over_source(kernel_tensor(k)))
    body = red(sphere.moment(idx + ("h",)) * tensor("F0", "h")).scale(lam)
    lhs = stream.to_sympy()
    rhs = (loss + scatter + body).to_sympy()
    parts = {"stream": lhs, "loss": loss.to_sympy(), "scatter": scatter.to_sympy(),
             "body": body.to_sympy(), "closure": sol}
    return MomentEquation(k, idx, sp.expand(lhs), sp.expand(rhs), parts)


#: The structure symbol of a fully indexed field, e.g. ``S("sigma_ab")``.
S = named_structure
