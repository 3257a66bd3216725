"""The compiled kernels' cache is keyed on the sources of the whole kernel family."""
import importlib

import pytest

from chainsplit.numerics import jit


def test_stamp_changes_with_any_family_file(tmp_path):
    for rel in jit.FAMILY:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("x = 1\n")
    base = jit.family_stamp(tmp_path)
    for rel in jit.FAMILY:
        (tmp_path / rel).write_text("x = 2\n")
        assert jit.family_stamp(tmp_path) != base, rel   # an edited helper invalidates all kernels
        (tmp_path / rel).write_text("x = 1\n")
    assert jit.family_stamp(tmp_path) == base


def test_every_compiled_function_is_in_the_family():
    # a kernel defined outside FAMILY would be cached on its own file only: refused
    with pytest.raises(RuntimeError, match="FAMILY"):
        @jit.kernel
        def outside(x):  # pragma: no cover - never compiled
            return x


def test_kernels_are_cached_with_the_family_stamp():
    from chainsplit.numerics.mc import geometry

    assert jit._CACHED
    locator = geometry.wall_distance._cache._impl.locator
    assert locator.get_source_stamp() == jit.family_stamp()


@pytest.mark.parametrize("name, module, kernel_name", [("fig4", "frozen", "_settle"),
                                                       ("annealed", "annealed", "_transport")])
def test_whole_numbers_in_a_scene_compile_no_second_kernel(name, module, kernel_name):
    # A kernel is specialised on its arguments' types; a height typed as 40 (an int, as
    # ``--set geometry.height=40`` gives it) once compiled the frozen settle loop a second
    # time beside the one for 40.0, about 80 s on a clean machine.
    from chainsplit.numerics.mc.run import run
    from chainsplit.numerics.mc.scene import load

    kern = getattr(importlib.import_module(f"chainsplit.numerics.mc.{module}"), kernel_name)
    run(load(name, ("geometry.height=20", "geometry.width=40", "medium.defect_radius=1")), 1, seed=1)
    after_ints = set(kern.signatures)
    run(load(name, ("geometry.height=20.0", "geometry.width=40.0", "medium.defect_radius=1.0")), 1, seed=1)
    assert set(kern.signatures) == after_ints


def test_the_settle_kernel_is_compiled_without_numbas_runtime():
    # its helpers take the Net and Medium tuples: with the runtime each call increfs and
    # decrefs every array in them (84 % of a settle's time, numerics/mc/frozen.py)
    from chainsplit.numerics.mc import frozen, geometry

    assert frozen._settle.targetoptions.get("_nrt") is False
    assert "_nrt" not in geometry.wall_distance.targetoptions   # the default keeps the runtime


@pytest.mark.slow
def test_the_settle_without_the_runtime_builds_the_networks_it_builds_with_it(monkeypatch):
    # the same kernel compiled with numba's runtime (its default), against the one in use,
    # on Figure 4's box: the chains bit for bit, a shuffled retry's included (about a minute
    # of compiling)
    import numba
    import numpy as np

    from chainsplit.numerics.mc import frozen
    from chainsplit.numerics.mc.defects import place_defects
    from chainsplit.numerics.mc.geometry import Box
    from chainsplit.numerics.mc.scene import load

    scene = load("fig4", ("geometry.height=200.0",))
    box = Box.from_scene(scene)

    def networks():
        out = []
        for j in range(3):
            rng = np.random.Generator(np.random.SFC64(np.random.SeedSequence(11, spawn_key=(j,))))
            d = place_defects(rng, box.half_width, box.height, scene.medium.defect_density,
                              scene.medium.defect_radius, box.periodic, scene.medium.discs == "inside", box.dim)
            net = frozen.Network(scene, rng, d)
            out.append((net.settle(), net.chains()))
            out.append((net.settle(np.random.default_rng(j)), net.chains()))
        return out

    fast = networks()
    monkeypatch.setattr(frozen, "_settle", numba.njit(frozen._settle.py_func))
    counted = networks()
    for (done_a, ch_a), (done_b, ch_b) in zip(fast, counted):
        assert done_a == done_b
        np.testing.assert_array_equal(ch_a, ch_b)
