"""Compiled kernels whose on-disk cache cannot go stale.

numba caches a compiled function keyed on the source file that defines it, but the
machine code of a kernel also contains every compiled helper it calls, and numba does
not notice when a helper in *another* file changes: the stale kernel would be loaded
(numba's documentation lists this as a limitation of ``cache=True``).  The kernels of
this package call helpers across modules on purpose (the wall distance, the children's
directions and the scoring of an exit are each written once and used by both Monte
Carlo engines), so :func:`kernel` keys every cache on the sources of all the files in
:data:`FAMILY` together: an edit to any of them recompiles all of its kernels.

Use ``@kernel`` (or ``@kernel(inline="always")``) instead of ``numba.njit``; a kernel
defined in a file outside :data:`FAMILY` is refused at import, so the family cannot
silently miss a member.
"""
from __future__ import annotations

import hashlib
import inspect
import warnings
from pathlib import Path

import numba

__all__ = ["FAMILY", "family_stamp", "kernel"]

_ROOT = Path(__file__).resolve().parent

#: every file (relative to the numerics package) that defines compiled kernels
FAMILY = ("sampling.py", "mc/geometry.py", "mc/tallies.py", "mc/annealed.py", "mc/defects.py",
          "mc/frozen.py", "mc/meanfield.py", "transport/slab.py", "transport/box.py",
          "transport/merging.py", "transport/merging_box.py", "transport/merging3d.py")


def family_stamp(root: Path = _ROOT, family: tuple[str, ...] = FAMILY) -> str:
    """SHA-256 of the family's sources, in order: the freshness stamp of every kernel."""
    h = hashlib.sha256()
    for rel in family:
        h.update(rel.encode())
        h.update((root / rel).read_bytes())
    return h.hexdigest()


_FILES = {str((_ROOT / rel).resolve()) for rel in FAMILY}


def _install_locator() -> bool:
    """Put a locator in front of numba's own ones that stamps the family's kernels with
    :func:`family_stamp` (and leaves every other function to numba).  False when this
    numba has no such extension point: the kernels are then compiled without a cache."""
    from numba.core import caching

    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    bases = [getattr(caching, n, None) or getattr(caching, "_" + n, None)
             for n in ("InTreeCacheLocator", "UserWideCacheLocator")]
    if impl is None or None in bases or not hasattr(impl, "_locator_classes"):
        return False
    stamp = family_stamp()

    def make(base):
        class FamilyLocator(base):
            def get_source_stamp(self):
                return stamp

            @classmethod
            def from_function(cls, py_func, py_file):
                if str(Path(py_file).resolve()) not in _FILES:
                    return None
                return super().from_function(py_func, py_file)

        FamilyLocator.__name__ = FamilyLocator.__qualname__ = "Family" + base.__name__.lstrip("_")
        return FamilyLocator

    ours = [make(b) for b in bases]
    impl._locator_classes[:0] = [c for c in ours if c.__name__ not in
                                 {k.__name__ for k in impl._locator_classes}]
    return True


_CACHED = _install_locator()
if not _CACHED:  # pragma: no cover - depends on the numba version
    warnings.warn("this numba has no cache locator classes: chainsplit's kernels are compiled "
                  "in every process (correct, but each run starts about 20 s slower)", stacklevel=1)


def kernel(fn=None, *, refcounts: bool = True, **options):
    """``numba.njit(cache=True, **options)`` for a function of the :data:`FAMILY`.

    ``refcounts=False`` compiles it without numba's runtime (numba's ``_nrt=False`` target
    option, there in every numba this package accepts, >= 0.59): arrays are then not reference
    counted, which a kernel whose helpers take tuples of arrays needs to be fast (each call
    otherwise increfs and decrefs every array of the tuple atomically), and the kernel cannot
    allocate (numba refuses such a kernel when compiling it, "NRT required but not enabled").
    The helpers it calls are compiled with its flags."""
    def wrap(f):
        path = str(Path(inspect.getfile(f)).resolve())
        if path not in _FILES:
            raise RuntimeError(f"compiled kernel {f.__qualname__} is defined in {path}, which is not in "
                               "chainsplit.numerics.jit.FAMILY: add the file there")
        return numba.njit(cache=_CACHED, **options, **({} if refcounts else {"_nrt": False}))(f)
    return wrap(fn) if fn is not None else wrap
