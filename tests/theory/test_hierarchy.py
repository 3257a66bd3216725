"""The moment hierarchy of the Schwarzschild-Milne equation and its closure."""
import sympy as sp

from chainsplit.theory import hierarchy as h
from chainsplit.theory import kernel
from chainsplit.theory.hierarchy import S
from chainsplit.theory.indices import D


def test_zeroth_moment():
    e = h.moment_equation(0)
    expected = h.lam * S("divJ") - (kernel.a0 - 1) * S("p")
    assert sp.simplify(e.lhs - e.rhs - expected) == 0


def test_first_moment_is_equilibrium():
    e = h.moment_equation(1)
    diff = (e.lhs - e.rhs).subs(kernel.a1, 1) * D / h.lam
    assert sp.simplify(diff - (S("divsigma_a") - S("F0_a"))) == 0


def test_closure_coefficients():
    sol = h.Closure(3).coefficients()
    assert sp.simplify(sol[h.c1] - D) == 0
    assert sp.simplify(sol[h.c2] - (D + 2) / 2) == 0


def test_second_moment_matches_paper_form():
    # paper Eq. (third1): lam D Gamma grad J = (a0-a2)/(D-1) p delta + ((D a2 - a0)/(D-1) - 1) sigma / D
    e = h.moment_equation(2)
    K1 = 1 / (D * (D + 2))
    lhs = h.lam * D * K1 * (S("delta_ab") * S("divJ") + S("gradJ_ab") + S("gradJ_ba"))
    rhs = ((kernel.a0 - kernel.a2) / (D - 1) * S("p") * S("delta_ab")
           + ((D * kernel.a2 - kernel.a0) / (D - 1) - 1) * S("sigma_ab") / D)
    assert sp.simplify(e.lhs - lhs) == 0
    assert sp.simplify(e.rhs - rhs) == 0


def test_footnote_next_harmonic_does_not_change_closure():
    e2, e3 = h.moment_equation(2, 2), h.moment_equation(2, 3)
    assert sp.simplify((e3.lhs - e3.rhs) - (e2.lhs - e2.rhs)) == 0


def test_rank3_harmonic_does_change_it():
    e2, e4 = h.moment_equation(2, 2), h.moment_equation(2, 4)
    assert sp.simplify((e4.lhs - e4.rhs) - (e2.lhs - e2.rhs)) != 0


def test_trace_of_second_moment_is_zeroth():
    # contracting a = b: delta_aa = D, d_a J_a = div J, sigma_aa = D p (each structure
    # appears linearly, so the trace is a substitution)
    e = h.moment_equation(2)
    tr = {S("delta_ab"): D, S("gradJ_ab"): S("divJ"), S("gradJ_ba"): S("divJ"),
          S("sigma_ab"): D * S("p")}
    z = h.moment_equation(0)
    assert sp.simplify((e.lhs - e.rhs).subs(tr) - (z.lhs - z.rhs)) == 0
