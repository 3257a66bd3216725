"""Two binnings of one line against each other: how much of each bin of one lies in each
bin of the other.  A deterministic solution is read on a Monte Carlo's tally bins, or a
Monte Carlo's field is built from a solution's cells, through these overlaps."""
from __future__ import annotations

import numpy as np

__all__ = ["overlap"]


def overlap(edges: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The length of ``[edges[i], edges[i + 1]]`` that lies in ``[lo[j], hi[j]]``, shape
    (len(edges) - 1, len(lo)); the same units as the edges (0 where they do not meet)."""
    edges, lo, hi = np.asarray(edges, float), np.asarray(lo, float), np.asarray(hi, float)
    return np.clip(np.minimum(hi[None, :], edges[1:, None]) - np.maximum(lo[None, :], edges[:-1, None]), 0, None)
