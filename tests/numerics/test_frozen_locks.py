"""The lock rule of the frozen network (``effects.lock_after``): where the paper's procedure
settles it changes nothing; where it does not, it ends in a network that balances the force
at every defect and breaks the paper's rule only at the defects it reports."""
import numpy as np
import pytest

from chainsplit.numerics.mc import frozen
from chainsplit.numerics.mc.defects import place_defects
from chainsplit.numerics.mc.frozen import C_DIR, C_FORCE, C_ORIGIN, C_TARGET, Network
from chainsplit.numerics.mc.geometry import Box
from chainsplit.numerics.mc.run import run
from chainsplit.numerics.mc.scene import SceneError, load


#: the order and work cap under which seed 1133's sample was measured to cycle
FIFO = ["effects.order=fifo", "effects.max_events=500000"]


def _network(overrides, seed):
    s = load("fig4", overrides)
    box = Box.from_scene(s)
    rng = np.random.default_rng(seed)
    d = place_defects(rng, box.half_width, box.height, s.medium.defect_density, s.medium.defect_radius)
    return Network(s, rng, d)


def _check_every_defect(net):
    """Recount, from the alive chains alone, each defect's inputs and outputs against the
    rule it is under (the paper's, or its lock), and its force balance; returns the number
    of locked defects that break the paper's rule."""
    ch, st, lk_ = net.chains(), net._state, net._locks
    load_ = np.abs(ch[ch[:, C_ORIGIN] == net.src, C_FORCE]).sum()
    broken = 0
    for d in range(net.m):
        into, out = ch[ch[:, C_TARGET] == d], ch[ch[:, C_ORIGIN] == d]
        if lk_.removed[d]:
            assert into.shape[0] == 0 and out.shape[0] == 0
            continue
        k, lk = into.shape[0], lk_.locked[d]
        assert k == st.n_in[d]
        merge = lk == 2 or (lk == 0 and k >= 2)
        expected = 0 if k == 0 else (1 if merge else 2 * k)
        assert out.shape[0] == expected, (d, k, lk, out.shape[0])
        f_in = (into[:, C_FORCE, None] * into[:, C_DIR]).sum(axis=0)
        f_out = (out[:, C_FORCE, None] * out[:, C_DIR]).sum(axis=0)
        assert np.all(np.abs(f_in - f_out) <= 1e-12 * load_)
        broken += (lk == 2 and k == 1) or (lk == 1 and k >= 2)
    return broken


def test_locks_change_nothing_where_the_paper_procedure_settles():
    plain = _network(["geometry.height=200"], 7)
    assert plain.settle()[0]
    # counting the updates (a lock that never fires) reproduces the plain network
    counted = _network(["geometry.height=200", "effects.lock_after=100000"], 7)
    assert counted.settle()[0]
    top = int(counted._locks.updates.max())
    assert np.array_equal(plain.chains(), counted.chains())
    # a lock at the largest count any defect needed never fires: the same network, bit for bit
    at_top = _network(["geometry.height=200", f"effects.lock_after={top}"], 7)
    ok, _ = at_top.settle()
    assert ok and at_top.status == frozen.SETTLED and not np.any(at_top._locks.locked)
    assert np.array_equal(plain.chains(), at_top.chains())
    # one lower, the busiest defect locks; the network is still checked defect by defect
    below = _network(["geometry.height=200", f"effects.lock_after={top - 1}"], 7)
    below.settle()
    assert np.any(below._locks.locked)
    assert _check_every_defect(below) == below.violations


def test_locks_end_a_sample_whose_paper_procedure_cycles():
    # seed 1133's Figure 4 sample enters an exact cycle of states first in, first out
    # (measured: period 93; the default staged order settles it)
    plain = _network(FIFO, 1133)
    ok, _ = plain.settle()
    assert not ok and plain.status == frozen.UNSETTLED
    net = _network(FIFO + ["effects.lock_after=100"], 1133)
    ok, events = net.settle()
    assert net.status in (frozen.SETTLED, frozen.LOCKED) and events < net.scene.effects.max_events
    assert net._state.st[frozen.Q_LEN] == 0 and net.removed == 0
    assert _check_every_defect(net) == net.violations


def test_the_removal_backstop_keeps_the_force_balance():
    # a lock after 2 updates removes every defect still updated 20 * 2 times
    net = _network(FIFO + ["effects.lock_after=2"], 1133)
    net.settle()
    assert net.status == frozen.PRUNED and net.removed > 0
    assert _check_every_defect(net) == net.violations


def test_a_run_with_locks_reports_them_and_closes_its_ledger():
    s = load("fig4", ["effects.lock_after=100"])
    r = run(s, 3, seed=1)
    assert not np.any(r.data["unsettled"])
    assert np.all(r.data["ledger_residual"] < 1e-12)
    assert set(r.summary()) >= {"locked_samples", "locked_defects_mean", "removed_samples"}


@pytest.mark.parametrize("overrides, match", [
    (["effects.lock_after=-1"], r"effects.lock_after = -1 is not allowed: an integer in \[0, 100000\]"),
    (["effects.lock_after=10", "effects.merging=false"], "effects.lock_after = 10 is not allowed: 0 without merging"),
    (["effects.lock_after=10", "effects.cycles=resolve"], "effects.lock_after = 10 is not allowed: 0 with effects.cycles"),
])
def test_bad_lock_settings_are_refused(overrides, match):
    with pytest.raises(SceneError, match=match):
        load("fig4", overrides)


def test_locks_are_refused_for_an_annealed_medium():
    with pytest.raises(SceneError, match="effects.lock_after = 5 is not allowed: only for a frozen medium"):
        load("annealed", ["effects.lock_after=5"])
