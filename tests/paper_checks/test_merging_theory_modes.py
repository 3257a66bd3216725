"""The full report's large-scale rows of paper_checks.merging_theory, built on the coarsest
grid: the modes' slope and the overload's split depth, with the delayed crossover's numbers
consistent with its defining equation."""
from types import SimpleNamespace

import pytest

from chainsplit.paper_checks import merging_theory as mt


class _Solved:
    """``Runs.solved`` without a folder: each solution made once, kept in memory."""

    def __init__(self):
        self.memo = {}

    def solved(self, name, params, solve):
        key = (name, repr(sorted(params.items())))
        if key not in self.memo:
            self.memo[key] = solve()
        return self.memo[key]


@pytest.fixture(scope="module")
def rows():
    old = mt.MODES_GRID
    mt.MODES_GRID = (11, 2)
    try:
        ctx = SimpleNamespace(runs=_Solved())
        modes_row, row = mt._modes(ctx), mt._overload(ctx)
        (rec,) = ctx.runs.memo.values()      # both rows read the one record
        return rec, modes_row, row
    finally:
        mt.MODES_GRID = old


def test_the_overload_row_reports_the_split_and_the_delayed_crossover(rows):
    rec, modes_row, row = rows
    ov, m = rec["overload"], rec["modes"]
    assert modes_row.status == row.status == "MEASURED"
    assert row.measured == pytest.approx(ov["split"])
    assert ov["well_posed"]
    # the delayed crossover solves c^2 (z - z0)^2 = 2 D_h z + V0 (merging_hydro), and lies
    # beyond z* when the peaks are delayed
    c, d, z = m["c"], m["D_h_lambda"], ov["predicted"]
    assert c ** 2 * (z - ov["z0"]) ** 2 == pytest.approx(2 * d * z + ov["V0"], rel=1e-9)
    assert ov["z0"] > 0 and z > m["z_star_lambda"]
    assert f"{ov['split']:.2f}" in row.why and f"{m['z_star_lambda']:.2f}" in row.derived
