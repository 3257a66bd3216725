"""What merging does to a frozen network, per sample (``tallies.merging_stats = true``).

The numbers a kinetic theory with merging has to reproduce, against depth (the depth
slabs are the rows of ``tallies.field_cells``):

* ``ms_crossing``: chains crossing each slab's mid-plane, per unit width (in 3-D per unit
  area of the plane), and ``ms_force``: the force they carry (so the mean force per chain
  is their ratio);
* ``ms_split``, ``ms_merge``: defects in each slab that split (one incoming chain: Psi)
  and that merge (two or more: Y), per unit area (in 3-D per unit volume);
* ``ms_incoming``: merging defects by their number of incoming chains (2, 3, ..., 7 or more);
* ``ms_merge_in``, ``ms_merge_out``, ``ms_split_in``: per unit area, the sum of ``|f|``
  reaching the merging defects of each slab, of what leaves them (the resultant), and of
  ``|f|`` reaching the splitting ones (the merging efficiency eta of ``theory.merging`` is
  out / in);
* ``ms_angle_number``, ``ms_angle_force``: the direction of the chains crossing the
  mid-depth plane (angle to the vertical in [-pi, pi], 36 bins; in 3-D that of the
  direction's projection on the x-z plane, as the 3-D mean field bins it), by number and by
  force;
* ``ms_bottom_f``: the forces of the chains reaching the bottom, as a histogram of
  log10(f / <f>) in 40 bins over [-6, 2] (the q-model predicts an exponential tail of
  P(f); a power law or a faster fall shows here).
"""
from __future__ import annotations

import numpy as np

__all__ = ["ANGLE_BINS", "FORCE_EDGES", "KEYS", "bottom_force_histogram", "sample_stats", "summarize"]

ANGLE_BINS = 36
FORCE_EDGES = np.linspace(-6.0, 2.0, 41)
MAX_INCOMING = 7
KEYS = ("ms_crossing", "ms_force", "ms_split", "ms_merge", "ms_incoming", "ms_angle_number", "ms_angle_force",
        "ms_bottom_f", "ms_merge_in", "ms_merge_out", "ms_split_in")


def sample_stats(chains: np.ndarray, columns: tuple[str, ...], defects: np.ndarray, n_in: np.ndarray, width: float,
                 height: float, slabs: int, bottom_wall: int) -> dict:
    """One sample's statistics (see the module docstring).

    Parameters
    ----------
    chains : alive chains, one row each (segments unwrapped);  columns : their names
        (``frozen.chain_columns``: origin, target, force, the direction, start and end, depth last)
    defects : (m, D) centres, depth last;  n_in : (m,) incoming chains per defect
    width, height : the box (2w, h; in 3-D the top is 2w by 2w);  slabs : depth slabs;
    bottom_wall : target code of the bottom
    """
    col = {name: chains[:, i] for i, name in enumerate(columns)}
    dim = defects.shape[1]
    z0, z1, f = col["z0"], col["z1"], col["force"]
    planes = (np.arange(slabs) + 0.5) * height / slabs
    lo, hi = np.minimum(z0, z1), np.maximum(z0, z1)
    cross = (lo[None, :] < planes[:, None]) & (hi[None, :] >= planes[:, None])
    top = width ** (dim - 1)   # the top's width, or its area in 3-D
    out = {"ms_crossing": cross.sum(axis=1) / top, "ms_force": (cross * f).sum(axis=1) / top}
    iz = np.clip((defects[:, -1] / height * slabs).astype(int), 0, slabs - 1)
    area = top * height / slabs
    out["ms_split"] = np.bincount(iz[n_in == 1], minlength=slabs) / area
    out["ms_merge"] = np.bincount(iz[n_in >= 2], minlength=slabs) / area
    tgt, org = col["target"].astype(np.int64), col["origin"].astype(np.int64)
    m = defects.shape[0]
    on_defect = (tgt >= 0) & (tgt < m)
    from_defect = (org >= 0) & (org < m)
    f_in = np.bincount(tgt[on_defect], weights=f[on_defect], minlength=m)
    f_out = np.bincount(org[from_defect], weights=f[from_defect], minlength=m)
    merge, split = n_in >= 2, n_in == 1
    out["ms_merge_in"] = np.bincount(iz[merge], weights=f_in[merge], minlength=slabs) / area
    out["ms_merge_out"] = np.bincount(iz[merge], weights=f_out[merge], minlength=slabs) / area
    out["ms_split_in"] = np.bincount(iz[split], weights=f_in[split], minlength=slabs) / area
    k = np.clip(n_in[n_in >= 2], 2, MAX_INCOMING) - 2
    out["ms_incoming"] = np.bincount(k, minlength=MAX_INCOMING - 1).astype(float)
    mid = cross[slabs // 2]
    ang = np.arctan2(col["nx"][mid], col["nz"][mid])
    edges = np.linspace(-np.pi, np.pi, ANGLE_BINS + 1)
    out["ms_angle_number"] = np.histogram(ang, edges)[0].astype(float)
    out["ms_angle_force"] = np.histogram(ang, edges, weights=f[mid])[0]
    out["ms_bottom_f"] = bottom_force_histogram(f[col["target"] == bottom_wall])
    return out


def bottom_force_histogram(fb: np.ndarray) -> np.ndarray:
    """``ms_bottom_f`` of one sample from the forces of its chains reaching the bottom."""
    if not fb.size:
        return np.zeros(FORCE_EDGES.size - 1)
    return np.histogram(np.log10(fb / fb.mean()), FORCE_EDGES)[0].astype(float)


def summarize(result: dict) -> dict:
    """The JSON part: per-slab means and a few headline numbers."""
    if "ms_crossing" not in result:
        return {}
    c, fo = result["ms_crossing"].mean(axis=0), result["ms_force"].mean(axis=0)
    sp_, mg = result["ms_split"].mean(axis=0), result["ms_merge"].mean(axis=0)
    inc = result["ms_incoming"].sum(axis=0)
    return {"merging": {
        "chains_per_width": [float(v) for v in c],
        "mean_force_per_chain": [float(v) for v in fo / np.where(c > 0, c, np.nan)],
        "merge_fraction": [float(v) for v in mg / np.where(sp_ + mg > 0, sp_ + mg, np.nan)],
        "merging_efficiency": [float(v) for v in result["ms_merge_out"].sum(axis=0)
                               / np.where(result["ms_merge_in"].sum(axis=0) > 0, result["ms_merge_in"].sum(axis=0), np.nan)]
        if "ms_merge_in" in result else None,
        "incoming_at_merges": {str(k + 2) + ("+" if k + 2 == MAX_INCOMING else ""): int(v) for k, v in enumerate(inc)},
        "bottom_force_histogram_log10_edges": [float(v) for v in FORCE_EDGES],
        "bottom_force_histogram": [int(v) for v in result["ms_bottom_f"].sum(axis=0)],
    }}
