"""One BLAS thread inside the transport solvers, the caller's setting outside."""
import numpy as np
import scipy.sparse.linalg  # noqa: F401  (scipy's BLAS loaded, so that it is seen)
from threadpoolctl import threadpool_info, threadpool_limits

from chainsplit.numerics.threads import serial_blas


def _blas_threads():
    return [m["num_threads"] for m in threadpool_info() if m["user_api"] == "blas"]


def test_serial_blas_limits_inside_and_restores_after():
    @serial_blas
    def inside():
        return _blas_threads(), np.ones((4, 4)) @ np.ones(4)

    with threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        assert before and all(n == 2 for n in before)
        threads, value = inside()
        assert threads == [1] * len(before)
        assert np.allclose(value, 4.0)
        assert _blas_threads() == before


def test_the_solvers_run_arnoldi_on_one_thread(monkeypatch):
    # the BLAS thread count seen by ARPACK's calls inside the slab and box solvers
    from chainsplit.numerics.mc.scene import from_dict
    from chainsplit.numerics.transport import box, slab, solve
    from chainsplit.numerics.transport.angular import grid, isotropic_moments
    seen = []
    for module in (slab, box):
        real = module.eigs

        def spy(*args, _real=real, **kwargs):
            seen.append(_blas_threads())
            return _real(*args, **kwargs)
        monkeypatch.setattr(module, "eigs", spy)
    s = from_dict({"geometry": {"width": 60.0, "height": 40.0}, "medium": {"kind": "annealed"},
                   "effects": {"merging": False, "small_forces": "none", "cutoff": 0.0}}, "box")
    with threadpool_limits(limits=2, user_api="blas"):
        slab.multiplication(grid(2, 16, isotropic_moments(1.2, 8)), 2.0, 40)
        box.box_k(s, solve._angular(s, 16), 10.0)
    assert len(seen) == 2 and all(t and set(t) == {1} for t in seen)
