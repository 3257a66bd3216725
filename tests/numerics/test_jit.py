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
