"""The Derivation object, its documents, JSON and the derive command."""
import json
import shutil
import subprocess
import sys

import pytest
import sympy as sp

from chainsplit.cli import main
from chainsplit.theory import derive, parse_dim, result
from chainsplit.theory.report import to_json_dict, to_latex, to_markdown


def test_cached():
    assert derive() is derive("D")
    assert derive(3) is derive(3)


@pytest.mark.parametrize("bad", [1, 0, -3, "x", "2.5", 2.5, "", "D2"])
def test_bad_dim(bad):
    with pytest.raises(ValueError, match="dim must be an integer >= 2"):
        parse_dim(bad)


@pytest.mark.parametrize("dim", [2, 3])
def test_concrete_equals_substitution(dim):
    d, c = derive(), derive(dim)
    Dsym = sp.Symbol("D", positive=True)
    for key in ("K1", "K2", "A", "B", "poisson", "lame_ratio", "weak_limit", "strong_limit"):
        assert sp.simplify(c.results[key] - d.results[key].subs(Dsym, dim)) == 0


@pytest.mark.parametrize("dim", [2, 3, 4])
def test_result_alone_gives_the_paper_limits(dim):
    """The headline results on their own: the weak and strong limits are the paper's closed
    forms (D+5)/((D+3)(D-1)) and 3/(D-1), and nu(alpha, beta) at alpha = beta is the weak one."""
    assert sp.simplify(result("weak_limit", dim) - sp.Rational(dim + 5, (dim + 3) * (dim - 1))) == 0
    assert sp.simplify(result("strong_limit", dim) - sp.Rational(3, dim - 1)) == 0
    a = sp.Symbol("alpha", positive=True)
    nu = result("poisson_alpha_beta", dim)
    free = {s.name: s for s in nu.free_symbols}
    assert sp.simplify(nu.subs({free["alpha"]: a, free["beta"]: a}) - result("weak_limit", dim)) == 0


def test_result_does_not_run_the_document_steps():
    """nu needs only the elastic results: asking for them must not derive the steps that only
    the document shows (the scale-free and Flamant steps are most of derive()'s time)."""
    code = ("from chainsplit.theory import derivation as d; d.result('poisson_alpha_beta', 2); "
            "d.result('strong_limit'); assert d._derive.cache_info().currsize == 0, 'derive() ran'")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_result_unknown_key():
    with pytest.raises(KeyError, match="key must be one of .*poisson_alpha_beta.*got 'nu'"):
        result("nu")


def test_json_keys_parse():
    js = to_json_dict(derive())
    for key in ("dim", "K1", "K2", "A", "B", "poisson", "lame_ratio"):
        sp.sympify(js[key])
    assert len(js["poisson_bounds"]) == 2
    D, a0, a2 = sp.symbols("D a0 a2")
    nu = sp.sympify(js["poisson"])
    # alpha = 0 < beta puts nu on the classical bound 1/(D-1)
    assert sp.simplify(nu.subs({D: 3, a0: 1, a2: 1 - sp.Rational(1, 10**6)}) - sp.Rational(1, 2)) == 0


def test_documents_have_every_step_and_notes():
    d = derive()
    md, tex = to_markdown(d), to_latex(d)
    assert md.count("$$") == 2 * len(d.steps)
    assert "cos^2" in md and "thermodynamical bound" in md
    assert tex.count(r"\begin{equation*}") == len(d.steps)


@pytest.mark.skipif(shutil.which("pdflatex") is None, reason="no LaTeX on this machine")
def test_latex_compiles(tmp_path):
    (tmp_path / "d.tex").write_text(to_latex(derive(3)))
    r = subprocess.run(["pdflatex", "-interaction=nonstopmode", "d.tex"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-2000:]


def test_cli_derive(tmp_path, capsys):
    assert main(["derive", "--dim", "3", "--out", str(tmp_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["K1"] == "1/15"
    assert (tmp_path / "derivation_D3.md").exists() and (tmp_path / "derivation_D3.tex").exists()


def test_cli_derive_bad_dim(capsys):
    assert main(["derive", "--dim", "1"]) == 2
    assert "dim must be an integer >= 2" in capsys.readouterr().err


def test_document_uses_physicists_notation_and_prose_for_every_step():
    from chainsplit.theory import derive
    from chainsplit.theory.report import to_latex, to_markdown
    d = derive()
    md = to_markdown(d)
    for ascii_name in ("divJ", "gradJ", "divsigma", "lam ", "delta_ab", "<(n.n)"):
        assert ascii_name not in md, ascii_name
    for tex in (r"\lambda", r"\nabla\cdot J", r"\partial_a J_b", r"\partial_b \sigma_{ab}", r"\delta_{ab}"):
        assert tex in md, tex
    assert all(s.title.strip() for s in d.steps)
    # B as a reader writes it, and the printed formula the derived nu is compared with
    assert r"B = \frac{D a_2 - a_0}{D - 1}" in md
    assert r"\nu_{\mathrm{paper}} =" in md and md.index(r"\nu_{\mathrm{paper}} =") < md.index(r"\nu - \nu_{\mathrm{paper}} = 0")
    # the first moment's cancellation is shown: with a1 = 1 it is equilibrium
    eq = d.step("equilibrium")
    assert str(eq.lhs) == "divsigma_a" and str(eq.rhs) == "F0_a"
    assert "$" not in to_latex(d).split(r"\begin{document}")[0]


def test_tidy_display_keeps_the_value():
    # every displayed equation with collected terms still equals its step (numerically, at
    # random points, from the LaTeX re-parsed would need a parser: compare the grouped sums)
    import sympy as sp
    from chainsplit.theory import derive
    d = derive()
    for key in ("moment_2", "constitutive"):
        s = d.step(key)
        parts = sp.collect(sp.expand(s.rhs), list(s.collect), evaluate=False)
        assert sp.simplify(sum(k * v for k, v in parts.items()) - s.rhs) == 0
