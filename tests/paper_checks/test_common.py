"""The checks' own logic: verdict rules, fits, reference profiles and the report."""
import math

import numpy as np
import pytest
from scipy import integrate

from chainsplit.paper_checks.common import Check, elastic, power_law_fit, profile_width, verdict
from chainsplit.paper_checks.comparison_models import diffusion_constant, model_widths, telegraph


def test_verdict_rule():
    assert verdict(True) == "PASS" and verdict(False) == "FAIL"
    c = Check("n", "claim", "1", float("nan"), float("inf"), verdict(False), "rule")
    d = c.to_dict()
    assert d["measured"] == "nan" and d["error"] == "inf" and d["status"] == "FAIL"


def test_elastic_response_normalized_with_its_half_width():
    # G_e = 2/(pi h) / (1 + (x/h)^2)^2 integrates to 1; its HWHM is h sqrt(sqrt 2 - 1)
    h = 7.0
    total, _ = integrate.quad(lambda x: elastic(np.array(x), h), -np.inf, np.inf)
    assert total == pytest.approx(1.0, abs=1e-12)
    x = h * math.sqrt(math.sqrt(2) - 1)
    assert elastic(np.array(x), h) == pytest.approx(elastic(np.array(0.0), h) / 2, rel=1e-13)


def test_profile_width_of_a_gaussian():
    x = np.linspace(-40, 40, 8001)
    assert profile_width(x, np.exp(-x ** 2 / (2 * 3.0 ** 2))) == pytest.approx(3.0, rel=1e-9)


def test_power_law_fit_recovers_slope_and_error():
    # synthetic widths w = 2 h^1.1 with 2 % relative noise: over 400 repetitions the fitted
    # slope scatters around 1.1 as its stated error says (fraction within 2 errors: a
    # binomial 99.9 % band around 95.4 %)
    rng = np.random.default_rng(3)
    h = np.array([50.0, 100.0, 200.0, 400.0])
    inside, errs = 0, []
    for _ in range(400):
        w = 2 * h ** 1.1 * (1 + 0.02 * rng.standard_normal(h.size))
        s, e, c = power_law_fit(h, w, 0.02 * w)
        inside += abs(s - 1.1) < 2 * e
        errs.append(e)
    assert inside / 400 > 0.954 - 3.3 * math.sqrt(0.954 * 0.046 / 400)
    # the error of a slope fitted on log h with equal weights: sigma / sqrt(sum (log h - mean)^2)
    lh = np.log(h)
    assert np.median(errs) == pytest.approx(0.02 / math.sqrt(np.sum((lh - lh.mean()) ** 2)), rel=0.05)


def test_telegraph_density_has_unit_mass_and_the_diffusive_limit():
    c0, Dd, h = 0.6, 3.0, 40.0
    x = np.linspace(-c0 * h * 1.2, c0 * h * 1.2, 24001)
    g = telegraph(x, h, c0, Dd)
    assert np.sum(g) * (x[1] - x[0]) == pytest.approx(1.0, abs=2e-3)   # fronts in their bins
    w = model_widths(np.array([h]), 5.0, 10.0, c0)
    Dfit = diffusion_constant(5.0, 10.0)
    tau = Dfit / c0 ** 2
    assert w["telegraph"][0] ** 2 == pytest.approx(2 * Dfit * (h - tau * (1 - math.exp(-h / tau))), rel=1e-12)
    assert w["diffusive"][0] == pytest.approx(math.sqrt(2 * Dfit * h), rel=1e-12)


def test_decide_three_ways():
    from chainsplit.paper_checks.common import decide
    assert decide(0.31, 0.1) == "PASS" and decide(-0.31, 0.1) == "FAIL"
    assert decide(0.29, 0.1) == "UNDECIDED" and decide(-0.29, 0.1) == "UNDECIDED"
    assert decide(1.0, float("nan")) == "UNDECIDED"
    with pytest.raises(ValueError, match="status must be one of"):
        Check("n", "c", "", 1.0, 0.0, "MAYBE", "rule")


def _synthetic_checks():
    mk = lambda name, status, **kw: Check(name, "claim", "paper says", 1.0, 0.1, status, "rule", **kw)  # noqa: E731
    return [mk("agrees", "PASS", group="limits_poisson"),
            mk("refuted", "FAIL", finding="the paper's number is not reached", group="bottom_integral"),
            mk("broken", "FAIL", group="bottom_integral"),
            mk("close call", "UNDECIDED", group="fig5_width"),
            mk("closure", "MEASURED", derived="1.52 (P1)", group="nu_layer",
               figures=["fig6_poisson.png", "fig6_poisson.pdf"])]


def test_report_opens_with_a_summary_that_sorts_the_fails(tmp_path):
    from chainsplit.paper_checks.common import count
    from chainsplit.paper_checks.report import write
    checks = _synthetic_checks()
    assert count(checks) == "1 PASS, 2 FAIL, 1 UNDECIDED, 1 MEASURED"
    write(checks, {"limits_poisson": 1.0}, True, tmp_path)
    text = (tmp_path / "report.md").read_text()
    summary = text[text.index("## Summary"):text.index("## All checks")]
    physics = summary[summary.index("**FAIL, physics**"):summary.index("**FAIL, unexpected**")]
    assert "refuted: the paper's number is not reached" in physics and "broken" not in physics
    assert "- broken" in summary[summary.index("**FAIL, unexpected**"):]
    assert "close call" in summary[summary.index("**UNDECIDED**"):]
    # one line per group, with its counts in the order PASS, FAIL, UNDECIDED, MEASURED
    assert "| bottom_integral | The integral of the bottom stress" in summary
    assert "| 0 | 2 | 0 | 0 |" in summary
    # the derived value has its own column; a PDF is linked, never embedded as an image
    assert "| paper | derived | measured |" in text and "| 1.52 (P1) |" in text
    assert "![closure](fig6_poisson.png)" in text and "[fig6_poisson.pdf](fig6_poisson.pdf)" in text
    assert "![closure](fig6_poisson.pdf)" not in text


def test_figure6_says_which_curves_coincide(tmp_path, monkeypatch):
    # in 2-D the uniform-angle and uniform-cap laws are the same law (sin^(D-2) = 1), so
    # their curves coincide; in 3-D they differ.  The legend must say so, once per D.
    import matplotlib.pyplot as plt
    from chainsplit.paper_checks import fig6_poisson
    labels = []
    orig = plt.Axes.legend

    def spy(self, *a, **k):
        labels.extend(t for t in self.get_legend_handles_labels()[1])
        return orig(self, *a, **k)

    monkeypatch.setattr(plt.Axes, "legend", spy)
    fig6_poisson.plot_nu(dims=[2, 3], laws=["symmetric-uniform-angle", "symmetric-uniform-cap"],
                         out=tmp_path / "f.png")
    assert "D = 2, symmetric-uniform-angle = symmetric-uniform-cap (coincide)" in labels
    assert "D = 3, symmetric-uniform-angle" in labels and "D = 3, symmetric-uniform-cap" in labels
