"""Figure 4: bottom stress response for a range of h (2w = 500); where the two peaks merge."""
from __future__ import annotations

import math

import numpy as np

from .common import LENGTH_UNIT, Check, plt, save, stamp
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
        xs, g, ge = prof["x"] / h, prof["G"] * h, prof["G_error"] * h
        line, = ax.plot(xs, g, lw=1, label=f"h = {h} {LENGTH_UNIT}")
        ax.fill_between(xs, g - ge, g + ge, color=line.get_color(), alpha=0.25, lw=0)
        wall = r.scene.geometry.width / 2 / h
        if wall < 2:   # the profile stops at the side wall: mark where
            for sgn in (-1, 1):
                ax.axvline(sgn * wall, color=line.get_color(), ls=":", lw=1)
        d, e = dip(r, h, rng)
        rows.append((h, d, e))
        if merged_at is None and d > 1 - 2 * e:
            merged_at = h
    ax.set_xlabel("x / h")
    ax.set_ylabel("h G(x, h)")
    ax.set_xlim(-2, 2)
    ax.set_ylim(0, None)
    ax.set_title(f"Figure 4: bottom response to a point force, {n} samples per h\n"
                 "(bands: +- 1 standard error; dotted: the side walls, where a profile stops)", fontsize=10)
    ax.legend(fontsize=8)
    stamp(fig, "frozen medium with merging, independent-angles, theta_M = 30deg, rho_d = 0.028 / a^2, box 2w = 500 a, "
          "cutoff 1e-5; lengths in units of the defect radius a")
    fig.tight_layout()
    path = out / "fig4_response.png"
    save(fig, path)
    two_small = rows[0][1] < 1 - 3 * rows[0][2]
    one_large = rows[-1][1] > 1 - 2 * rows[-1][2]
    # clearly wrong: no dip at the smallest h, or a clear dip at the largest
    refuted = rows[0][1] > 1 + 3 * rows[0][2] or rows[-1][1] < 1 - 3 * rows[-1][2]
    status = "PASS" if two_small and one_large else ("FAIL" if refuted else "UNDECIDED")
    text = "; ".join(f"h={h}: G(0)/G(peak) = {d:.2f}+-{e:.2f}" for h, d, e in rows)
    return [Check("Figure 4 two peaks -> one", "two peaks near +-h tan30 at small h merge into one broad peak",
                  "qualitative", f"peaks merged by h = {merged_at}" if merged_at else "no merging seen",
                  text, status, "PASS: dip ratio < 1 - 3 se at the smallest h and >= 1 - 2 se at the largest; "
                  "FAIL: > 1 + 3 se at the smallest or < 1 - 3 se at the largest; otherwise UNDECIDED", "errors: bootstrap over samples", figures=[path],
                  extra={"dip": rows})]
