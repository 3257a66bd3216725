"""The whole derivation as one object: ordered steps, each a SymPy result with prose.

``derive()`` (symbolic D) and ``derive(2)``, ``derive(3)`` run the modules of this
package in order and collect their results; the work is cached per dimension.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import sympy as sp

from . import elasticity, hierarchy, kernel, sphere
from .indices import D


@dataclass(frozen=True)
class Step:
    """One displayed result of the derivation.

    Attributes
    ----------
    key : str       machine name
    title : str     one line of prose
    lhs, rhs : sympy expressions, displayed as ``lhs = rhs``
    note : str      where the paper is ambiguous or wrong, with the evidence ('' if not)
    """

    key: str
    title: str
    lhs: sp.Expr
    rhs: sp.Expr
    note: str = ""


@dataclass(frozen=True)
class Derivation:
    """All steps and the headline results, for one dimension (an int or the symbol D)."""

    dim: sp.Expr
    steps: tuple[Step, ...]
    results: dict = field(default_factory=dict)

    def step(self, key: str) -> Step:
        for s in self.steps:
            if s.key == key:
                return s
        raise KeyError(key)


def parse_dim(dim) -> sp.Expr:
    """Validate a dimension: an integer >= 2, or the symbol D (``None``/``'D'``).

    Raises
    ------
    ValueError
        Naming the parameter, the value and the allowed range.
    """
    if dim is None or (isinstance(dim, str) and dim.strip() == "D") or dim is D:
        return D
    try:
        if isinstance(dim, float) and not dim.is_integer():
            raise ValueError
        val = int(str(dim).strip()) if not isinstance(dim, (int, float)) else int(dim)
    except (TypeError, ValueError):
        raise ValueError(f"dim must be an integer >= 2 or the symbol 'D', got {dim!r}") from None
    if val < 2:
        raise ValueError(f"dim must be an integer >= 2 or the symbol 'D', got {val}")
    return sp.Integer(val)


A2_NOTE = ("The paper writes a2 = <cos^2 theta>. Its own definition a2 = int dn Psi (n.n') "
           "with the force-weighted kernel gives, for the symmetric split with "
           "f_i = f/(2 cos theta), sum_i w_i cos^2 theta = cos theta: a2 = <cos theta> "
           "over the law of theta. Only this reading gives the weak-scattering limit "
           "nu -> (D+5)/((D+3)(D-1)): with <cos^2> one would have 1 - a2 ~ 2 (a0 - 1) "
           "as theta_M -> 0 and the limit (2D+7)/((2D+5)(D-1)) instead.")
BOUND_NOTE = ("The paper says nu >= 1/(D-1) 'violates the thermodynamical bound "
              "nu <= 1/(D-1)'. The bound of classical isotropic elasticity (positive bulk "
              "and shear moduli) is -1 <= nu <= 1/(D-1), i.e. 1/2 in 3-D and 1 in 2-D; the "
              "chain model gives 1/(D-1) <= nu <= 3/(D-1), with equality to the classical "
              "bound only when alpha = a0 - 1 = 0. It is the derived Lambda/M < -2/D (a "
              "negative effective bulk modulus for positive shear modulus) that violates it.")
GAMMA_NOTE = ("The paper writes Gamma with (1 - delta) factors and says repeated indices "
              "are not summed there; this is the same tensor as K1 times the sum over "
              "pairings (checked component by component for D = 2, 3, 4 in the tests).")
SIGN_NOTE = ("Lambda/M and the prefactor of the constitutive law are negative (B - 1 < 0): "
             "J plays the displacement up to a negative factor, since stresses here are "
             "compressive-positive. Only the ratio Lambda/M is meaningful.")


def _sub(e, dim):
    return sp.simplify(e.subs(D, dim)) if dim != D else e


def derive(dim=None) -> Derivation:
    """Run the derivation for ``dim`` (int >= 2) or symbolic D (``None``/'D').

    The symbolic-D derivation takes a few seconds and is cached; a concrete dimension
    substitutes into it (also cached).
    """
    return _derive(parse_dim(dim))


@lru_cache(maxsize=None)
def _derive(dim: sp.Expr) -> Derivation:
    if dim != D:
        return _concrete(dim)
    st = []
    for kk in (1, 2, 3):
        st.append(Step(f"sphere_{2*kk}", f"Rank-{2*kk} sphere moment: isotropy and "
                       f"<(n.n)^{kk}> = 1 fix the coefficient of each pairing of deltas.",
                       sp.Symbol(f"c_{kk}"), sphere.moment_coefficient(kk)))
    g = sphere.gamma_tensor()
    st.append(Step("K1", "Gamma_abcd = <n_a n_b n_c n_d> = K1 (d_ab d_cd + d_ac d_bd + d_ad d_bc); "
                   "K1 is the component Gamma_1122.", sp.Symbol("K_1"), g["K1"], GAMMA_NOTE))
    st.append(Step("K2", "K2 is the component Gamma_1111.", sp.Symbol("K_2"), g["K2"]))
    sym, ind = kernel.symmetric_split(), kernel.independent_split()
    for s in (sym, ind):
        st.append(Step(f"balance_{s.name}", f"{s.name.capitalize()} split: child forces f_i/f "
                       "solved from f n' = sum_i f_i n_i.", sp.Tuple(*sp.symbols("w1 w2")),
                       sp.Tuple(*s.weights)))
        st.append(Step(f"a1_{s.name}", f"{s.name.capitalize()} split: a1 = sum_i w_i (n_i.n') "
                       "from force balance.", kernel.a1, sp.simplify(s.moment_integrand(1))))
    st.append(Step("a2_symmetric", "Symmetric split: the integrand of a2 is sum_i w_i cos^2 theta.",
                   kernel.a2, sp.simplify(sym.moment_integrand(2)), A2_NOTE))
    st.append(Step("alpha_integrand", "alpha = a0 - 1 = E[sum_i w_i (1 - cos theta_i)] (uses a1 = 1): "
                   "no cancellation.", kernel.alpha, ind.alpha_integrand()))
    st.append(Step("beta_integrand", "beta = 1 - a2 = E[sum_i w_i cos theta_i (1 - cos theta_i)].",
                   kernel.beta, ind.beta_integrand()))
    sc = kernel.scattering_tensor()
    st.append(Step("A", "Scattering tensor int dn n_a n_b Psi/(n.n') = A d_ab + B n'_a n'_b: "
                   "trace gives D A + B = a0, contraction with n'n' gives A + B = a2.",
                   sp.Symbol("A"), sc["A"]))
    st.append(Step("B", "", sp.Symbol("B"), sc["B"]))
    eqs = [hierarchy.moment_equation(kk) for kk in (0, 1, 2)]
    titles = ["Zeroth moment of the Schwarzschild-Milne equation (exact).",
              "First moment (exact): with a1 = 1 the J terms cancel, leaving equilibrium "
              "d_b sigma_ab = F0_a.",
              "Second moment with the closure a F = p + D n.J (c1 = D solved from <n F>)."]
    for kk, (eq, ttl) in enumerate(zip(eqs, titles)):
        st.append(Step(f"moment_{kk}", ttl, eq.lhs, eq.rhs))
    e3 = hierarchy.moment_equation(2, harmonics=3)
    st.append(Step("footnote", "Adding the next harmonic c2 Q_jk n_j n_k (c2 = (D+2)/2 solved from "
                   "<n n F> = sigma/(aD)) leaves the closed equation unchanged: the difference is",
                   sp.Symbol("Delta"), sp.simplify((e3.lhs - e3.rhs) - (eqs[2].lhs - eqs[2].rhs)),
                   "Confirms the paper's footnote. The rank-3 harmonic does change it "
                   "(adds terms in div T)."))
    st.append(Step("pressure", "p from the zeroth moment.", sp.Symbol("p"), elasticity.pressure()))
    st.append(Step("constitutive", "sigma_ab from the closed second moment, p eliminated.",
                   sp.Symbol("sigma_ab"), sp.collect(sp.factor_terms(elasticity.constitutive()),
                                                     [elasticity.delta_ab * elasticity.divJ])))
    lm = elasticity.lame()
    st.append(Step("lame_Lambda", "Identification sigma = Lambda d_ab div J + M (d_a J_b + d_b J_a): Lambda.",
                   sp.Symbol("Lambda"), lm["Lambda"], SIGN_NOTE))
    st.append(Step("lame_M", "M.", sp.Symbol("M"), lm["M"]))
    st.append(Step("lame_ratio", "Lambda/M, the only meaningful combination (free factor).",
                   sp.Symbol("Lambda") / sp.Symbol("M"), lm["ratio"]))
    st.append(Step("poisson", "nu from a uniaxial stress state in D dimensions, "
                   "nu = Lambda/((D-1) Lambda + 2 M).", sp.Symbol("nu"), elasticity.poisson()))
    st.append(Step("poisson_paper_difference", "Derived nu minus the paper's printed formula.",
                   sp.Symbol("Delta_nu"), sp.simplify(elasticity.poisson() - elasticity.paper_poisson())))
    st.append(Step("poisson_alpha_beta", "The same nu in alpha = a0 - 1, beta = 1 - a2: no 0/0 at weak scattering.",
                   sp.Symbol("nu"), elasticity.poisson_alpha_beta()))
    b = elasticity.bounds()
    st.append(Step("lower_bound", "nu - 1/(D-1): nonnegative for alpha, beta >= 0.",
                   sp.Symbol("nu") - 1 / (D - 1), b["nu_minus_lower"], BOUND_NOTE))
    st.append(Step("upper_bound", "3/(D-1) - nu: nonnegative for alpha, beta >= 0.",
                   3 / (D - 1) - sp.Symbol("nu"), b["upper_minus_nu"]))
    lim = elasticity.limits()
    st.append(Step("weak_limit", "Weak scattering: alpha, beta -> 0 with alpha/beta -> 1 (nu is homogeneous "
                   "of degree 0 in alpha, beta).", sp.Symbol("nu_weak"), lim["weak"]))
    st.append(Step("strong_limit", "Strong scattering: a0 -> infinity.", sp.Symbol("nu_strong"), lim["strong"]))
    results = {
        "dim": D, "K1": g["K1"], "K2": g["K2"], "A": sc["A"], "B": sc["B"],
        "pressure": elasticity.pressure(), "Lambda": lm["Lambda"], "M": lm["M"],
        "lame_ratio": lm["ratio"], "poisson": elasticity.poisson(),
        "poisson_alpha_beta": elasticity.poisson_alpha_beta(),
        "poisson_bounds": [b["lower"], b["upper"]], "bounds_proven": b["proven_nonnegative"],
        "weak_limit": lim["weak"], "strong_limit": lim["strong"],
    }
    return Derivation(D, tuple(st), results)


def _concrete(dim: sp.Integer) -> Derivation:
    """Substitute D = dim into every step of the symbolic derivation."""
    base = _derive(D)
    steps = tuple(Step(s.key, s.title, _sub(s.lhs, dim), _sub(s.rhs, dim), s.note) for s in base.steps)
    res = {}
    for key, val in base.results.items():
        if isinstance(val, list):
            res[key] = [_sub(v, dim) for v in val]
        elif isinstance(val, sp.Basic):
            res[key] = _sub(val, dim)
        else:
            res[key] = val
    res["dim"] = dim
    return Derivation(dim, steps, res)
