"""The compiled kernels' cache is keyed on the sources of the whole kernel family."""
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
