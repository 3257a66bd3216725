"""One BLAS thread for the deterministic transport solvers.

The solvers' linear algebra is Krylov iteration (ARPACK, BiCGSTAB) on vectors of 10^4 to
10^6 entries and a (cells x n) @ (n x n) scattering product with n of 64 to 264: memory-bound
work that OpenBLAS's threads do not speed up, while their start-up and spin-waiting cost time
on every call and slow the compiled sweep beside them.  Measured on the 2-core machine,
``transport_reach`` of the full check in turns (same code, same results): 55.4 and 58.2 s with
OpenBLAS's default of one thread per core, 31.3 and 34.5 s with one thread.  The limit holds
only while a decorated function runs, through threadpoolctl (the library that scikit-learn and
joblib use for this), so a user's own numpy keeps its threads.
"""
from __future__ import annotations

import functools

__all__ = ["serial_blas"]

_controller = None


def _limit():
    global _controller
    if _controller is None:
        # created at the first call, once numpy's and scipy's BLAS libraries are loaded
        # (threadpoolctl sees the libraries loaded when it looks)
        from threadpoolctl import ThreadpoolController
        _controller = ThreadpoolController()
    return _controller.limit(limits=1, user_api="blas")


def serial_blas(fn):
    """Run ``fn`` with every loaded BLAS limited to one thread (restored on return)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with _limit():
            return fn(*args, **kwargs)
    return wrapper
