"""The measured memory of a run counts its workers."""
import sys

import pytest

from chainsplit.numerics.mc.footprint import peak_memory


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_peak_memory_sees_the_parent_and_both_workers():
    # a run of about 1 s, sampled every 50 ms, sees its parent and both workers; together
    # they hold more than 100 MB (numpy, numba and the kernels in each), and the high-water
    # marks, which count the pages the processes share once per process, are at least the
    # proportional sum
    got = peak_memory("annealed", ["effects.branching=sample"], 1 << 18, 2, interval=0.05)
    assert got["processes"] == 3
    assert 100 < got["pss_MB"] <= got["hwm_sum_MB"] < 8000
    with pytest.raises(RuntimeError, match="failed"):
        peak_memory("annealed", ["effects.branching=nonsense"], 10, 1)
