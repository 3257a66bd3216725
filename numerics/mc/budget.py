"""The memory a Monte Carlo run needs, estimated before it starts.

A scene such as ``fig4`` with ``geometry.height = 1e9`` asks for 1.4e10 defects per sample:
without an estimate it starts and dies inside numpy asking for hundreds of GiB.  The
estimate below is an upper bound of the two costs that grow with the input:

- per worker, the working set of one chunk: for a frozen medium the defects of a sample
  (positions, cell grid, node state; measured at about 2 kB a defect over 2e4 to 9e4
  defects, counted here as 4 kB) and the table of the chains the settle procedure emits
  (below), on top of a fixed ~150 MB; for an annealed medium the chunk's tallies (field
  cells and bottom bins per sample);
- in the parent, the per-sample arrays every run keeps (walls, ledger, field tallies and,
  when asked, each sample's bottom profile), for all samples.

The chain table (``frozen._new_net``) is not compacted: every update emits up to two
chains, so a sample that runs to the work cap ``effects.max_events`` fills up to
2 max_events + sources rows of :data:`BYTES_PER_CHAIN` bytes, whatever the box (Figure 5's
box: 460 MB a worker, measured with ``chainsplit bench mc``).  A box whose table starts
smaller (256 rows a defect) doubles it when it runs out, the old table alive while the new
one is made: at most three times that many rows.

The limit is 80 % of this machine's physical memory.
"""
from __future__ import annotations

import math
import os

__all__ = ["MemoryBudgetError", "check_memory", "estimate"]

#: bytes per defect of a frozen sample, and the fixed working set of a worker (upper bounds)
BYTES_PER_DEFECT = 4096
FIXED = 150e6
#: share of the physical memory a run may plan to use
SHARE = 0.8
#: bytes of a row of the frozen engine's chain table (``frozen._new_net``): ci (3 int64), cf
#: (7 float64 in 2-D, 10 in 3-D), in_next, in_prev, out_next, mark, stack (int64), alive (bool)
BYTES_PER_CHAIN = {2: 8 * (3 + 7 + 5) + 1, 3: 8 * (3 + 10 + 5) + 1}
#: rows of the chain table per defect that a box starts with, at most (the frozen engine reads it here)
ROWS_PER_DEFECT = 256


class MemoryBudgetError(ValueError):
    """The run would not fit in memory; the message names the parameter and its range."""


def physical_memory() -> float:
    """Bytes of physical memory on this machine (inf where the OS does not say)."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return math.inf


def defects_per_sample(scene) -> float:
    """Expected number of defects of one frozen sample (density times the box's volume)."""
    g, m = scene.geometry, scene.medium
    volume = g.width * g.height * (g.width if g.dim == 3 else 1.0)
    return m.defect_density * volume


def sources(scene) -> int:
    """The number of source chains of a frozen sample (a uniform load: one per ``spacing``)."""
    src, g = scene.source, scene.geometry
    if src.kind == "uniform":
        return math.ceil(g.width / src.spacing) ** (g.dim - 1)
    return 2 if src.kind == "two-chains" else 1


def chain_table(scene) -> float:
    """Upper bound, in bytes, of the frozen engine's chain table at its peak (module docstring)."""
    need = 2 * scene.effects.max_events + sources(scene) + 1
    m = defects_per_sample(scene)   # the mean: a sample's own count is 5 sd below it once in 3.5 million
    start = ROWS_PER_DEFECT * (m - 5 * math.sqrt(m) + 1)
    rows = need if start >= need else 3 * need   # a table that starts small may double past need
    return rows * BYTES_PER_CHAIN[scene.geometry.dim]


def estimate(scene, samples: int, workers: int = 1) -> dict:
    """Upper-bound memory estimate of a run, in bytes: ``{"worker": ..., "parent": ...,
    "total": ...}`` (``total`` = workers x worker + parent)."""
    from .run import DEFAULT_CHUNK
    t = scene.tallies
    d, walls = scene.geometry.dim, 2 * scene.geometry.dim
    cells = t.field_cells[0] * t.field_cells[1] if t.fields else 0
    per_sample = 8 * (5 * d + walls * d + 4 + 6 * cells
                      + (t.bottom_bins if t.bottom and t.bottom_samples else 0))
    if scene.medium.kind == "frozen":
        per_sample += 8 * 3 * (t.field_cells[1] if t.fields else 0)
        worker = FIXED + BYTES_PER_DEFECT * defects_per_sample(scene) + chain_table(scene)
    else:
        worker = FIXED + 2 * DEFAULT_CHUNK["annealed"] * per_sample
    parent = FIXED + 2 * samples * per_sample   # the chunks and their concatenation
    return {"worker": worker, "parent": parent, "total": workers * worker + parent}


def check_memory(scene, samples: int, workers: int = 1, available: float | None = None) -> None:
    """Raise :class:`MemoryBudgetError` if the run's estimate exceeds ``SHARE`` of the
    physical memory (or of ``available`` bytes), naming what makes it large."""
    avail = SHARE * (physical_memory() if available is None else available)
    est = estimate(scene, samples, workers)
    if est["total"] <= avail:
        return
    gib = 2 ** 30
    if scene.medium.kind == "frozen" and workers * est["worker"] > est["parent"]:
        n = defects_per_sample(scene)
        room = (avail - est["parent"]) / workers - FIXED - chain_table(scene)
        g = scene.geometry
        hmax = max(room, 0) / BYTES_PER_DEFECT / (n / g.height)
        raise MemoryBudgetError(
            f"geometry.height = {g.height:g} with geometry.width = {g.width:g} and medium.defect_density = "
            f"{scene.medium.defect_density:g} gives {n:.3g} defects per sample, about {est['worker'] / gib:.3g} GiB "
            f"per worker x {workers} worker(s); this machine allows {avail / gib:.3g} GiB, so here geometry.height "
            f"must be <= {hmax:.3g} (or the width or the density smaller)")
    raise MemoryBudgetError(
        f"samples = {samples} of this scene need about {est['total'] / gib:.3g} GiB "
        f"({est['parent'] / samples:.3g} bytes kept per sample"
        + (f", tallies.field_cells = {scene.tallies.field_cells}" if scene.tallies.fields else "")
        + (", tallies.bottom_samples = true" if scene.tallies.bottom_samples else "")
        + f"); this machine allows {avail / gib:.3g} GiB: run at most "
        f"{max(int((avail - est['total'] + est['parent']) / (est['parent'] / samples)), 0):.3g} samples"
        + (", or fewer field cells" if scene.tallies.fields else ""))
