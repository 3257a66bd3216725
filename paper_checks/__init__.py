"""chainsplit.paper_checks: every figure and numeric claim of the paper, checked.

One module per figure or claim, each with ``run(ctx) -> list[Check]`` (``common.Check``:
the claim, the paper's value, the measured value with its error, the verdict and its rule);
``report.run_all`` runs them all and writes ``report.md``; ``simulations`` holds the runs of
a session (saved and resumed).
"""
from .common import Check
from .fig6_poisson import plot_nu
from .report import run_all
from .simulations import Context, Runs

__all__ = ["Check", "Context", "Runs", "plot_nu", "run_all"]
