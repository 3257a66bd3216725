"""Results print with the digits asked for; runs that cannot fit in memory are refused first."""
import pickle

import mpmath as mp
import numpy as np
import pytest

from chainsplit.numerics import moments, nu
from chainsplit.numerics.mc.budget import MemoryBudgetError, check_memory, estimate
from chainsplit.numerics.mc.scene import load
from chainsplit.numerics.values import Value


def test_value_prints_its_digits_and_keeps_its_precision():
    with mp.workdps(70):
        ref = mp.pi
        v = Value(ref, 50)
        assert str(v) == mp.nstr(ref, 50, strip_zeros=False) and repr(v) == str(v)
        back = pickle.loads(pickle.dumps(v))
        assert back.digits == 50 and abs(back - ref) < mp.mpf(10) ** -55
        assert type(v * 2) is mp.mpf and float(v) == pytest.approx(3.141592653589793, abs=0)


def test_nu_prints_the_digits_asked_for():
    # the 50-digit result printed, against an independent 70-digit evaluation rounded to 50
    r = nu("symmetric-uniform-angle", "pi/2 - 1e-100", dim=3, digits=50)
    ref = nu("symmetric-uniform-angle", "pi/2 - 1e-100", dim=3, digits=70)
    with mp.workdps(80):
        assert str(r.nu) == mp.nstr(ref.nu, 50, strip_zeros=False)
    assert len(str(r.nu).replace(".", "").lstrip("0")) == 50
    assert str(r).startswith(f"nu = {r.nu} (error estimate") and "D = 3" in str(r)
    m = moments("independent-angles", "30deg", dim=2, digits=30)
    assert len(str(m.a0).replace(".", "")) == 30


def test_memory_estimate_refuses_a_box_that_cannot_fit():
    huge = load("fig4", ["geometry.height=1e9"])
    with pytest.raises(MemoryBudgetError, match=r"geometry.height = 1e\+09 .* geometry.height must be <="):
        check_memory(huge, 100, 1, available=24 * 2 ** 30)
    check_memory(load("fig4"), 1000, 2, available=24 * 2 ** 30)   # the shipped scene fits
    # the estimate scales with the defects: 56 000 of them at h = 4000 (0.028 x 500 x 4000);
    # from there on the chain table is the work cap's, the same at both heights
    small, big = (estimate(load("fig4", [f"geometry.height={h}"]), 1)["worker"] for h in (4000, 40000))
    assert big - small == pytest.approx(9 * 56000 * 4096, rel=1e-9)


@pytest.mark.parametrize("dim", [2, 3])
def test_the_chain_table_bound_counts_the_engines_own_arrays(dim):
    # the bytes of the frozen engine's chain table, read off the arrays it allocates (lazily:
    # nbytes touches no page), against the budget's bound for a table that starts at the work
    # cap's 2 max_events + sources rows (Figure 5's box; 460 MB measured a worker)
    from chainsplit.numerics.mc import budget, frozen
    scene = load("fig5") if dim == 2 else load("frozen3d", ["geometry.width=2000"])
    rows = 2 * scene.effects.max_events + budget.sources(scene) + 1
    net = frozen._new_net(10, rows, np.zeros(10), 0, False, dim)
    table = sum(a.nbytes for a in net if isinstance(a, np.ndarray) and a.shape[0] in (rows, rows + 1))
    assert table == pytest.approx(budget.chain_table(scene), rel=1e-6)


def test_memory_estimate_refuses_too_many_samples_naming_them():
    with pytest.raises(MemoryBudgetError, match=r"samples = 100000000 .* run at most"):
        check_memory(load("annealed"), 100_000_000, 1, available=24 * 2 ** 30)
