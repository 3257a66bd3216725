"""Figure 4: bottom stress response for a range of h (2w = 500); where the two peaks merge."""
from __future__ import annotations

import math

import numpy as np

from .common import Check, plt, verdict
from .simulations import Context

HEIGHTS_QUICK = (20, 50, 100, 200)
HEIGHTS_FULL = (20, 50, 100, 200, 400)


def dip(res, h: float, rng) -> tuple[float, float]:
    """G(0) / G(+-h tan 30deg) (averaged over both sides) and its bootstrap error."""
    x = res.profile()["x"]
    c = np.abs(x) <= max(0.08 * h, 5.0)
    pk = np.abs(np.abs(x) - h * math.tan(math.radians(30))) <= max(0.08 * h, 5.0)
    per = res.bottom_samples()

    def ratio(rows):
        m = rows.mean(axis=0)
        return m[c].mean() / m[pk].mean()

    boot = [ratio(per[rng.integers(0, per.shape[0], per.shape[0])]) for _ in range(200)]
    return float(ratio(per)), float(np.std(boot))


def run(ctx: Context) -> list[Check]:
    quick, out = ctx.quick, ctx.out
    hs, n = (HEIGHTS_QUICK, 40) if quick else (HEIGHTS_FULL, 1000)
    rng = np.random.default_rng(4)
    p = plt()
    fig, ax = p.subplots(figsize=(7, 4.5))
    rows, merged_at = [], None
    for h in hs:
        r = ctx.runs.shipped("fig4", n, (f"geometry.height={h}",))
        prof = r.profile()
        ax.plot(prof["x"] / h, prof["G"] * h, label=f"h = {h}")
        d, e = dip(r, h, rng)
        rows.append((h, d, e))
        if merged_at is None and d > 1 - 2 * e:
            merged_at = h
    ax.set_xlabel("x / h")
    ax.set_ylabel("h G(x, h)")
    ax.set_xlim(-2, 2)
    ax.set_title(f"Figure 4: response, 2w = 500, {n} samples per h")
    ax.legend()
    fig.tight_layout()
    path = out / "fig4_response.png"
    fig.savefig(path, dpi=150)
    p.close(fig)
    two_small = rows[0][1] < 1 - 3 * rows[0][2]
    one_large = rows[-1][1] > 1 - 2 * rows[-1][2]
    text = "; ".join(f"h={h}: G(0)/G(peak) = {d:.2f}+-{e:.2f}" for h, d, e in rows)
    return [Check("Figure 4 two peaks -> one", "two peaks near +-h tan30 at small h merge into one broad peak",
                  "qualitative", f"peaks merged by h = {merged_at}" if merged_at else "no merging seen",
                  text, verdict(two_small and one_large), "dip ratio < 1 - 3 se at the smallest h, "
                  ">= 1 - 2 se at the largest", "errors: bootstrap over samples", figures=[path],
                  extra={"dip": rows})]
