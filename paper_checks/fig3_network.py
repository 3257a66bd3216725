"""Figure 3: a snapshot of one network (h = 200, 2w = 300, rho_d = 0.028, theta_M = 30 deg)."""
from __future__ import annotations

import numpy as np

from .common import LENGTH_UNIT, Check, plt, save, stamp, verdict
from .simulations import Context


def run(ctx: Context) -> list[Check]:
    out = ctx.out
    r = ctx.runs.shipped("fig3", 1, workers=1)
    net = r.network()
    ch, defects, types = net["chains"], net["defects"], net["types"]
    p = plt()
    fig, ax = p.subplots(figsize=(7.5, 5.2))
    idle = (types != 1) & (types != 2)
    ax.plot(defects[idle, 0], defects[idle, 1], ".", ms=1.5, color="0.7", label="defect not reached")
    ax.plot(defects[types == 1, 0], defects[types == 1, 1], "o", ms=2.2, color="C0", mew=0,
            label="split defect (Psi: one chain in, two out)")
    ax.plot(defects[types == 2, 0], defects[types == 2, 1], "s", ms=2.4, color="C3", mew=0,
            label="merge defect (Y: chains in, one out)")
    big = ch["force"] >= 0.01
    for x0, z0, x1, z1, f in zip(*(ch[c][big] for c in ("x0", "z0", "x1", "z1", "force"))):
        ax.plot([x0, x1], [z0, z1], "k-", lw=0.3 + 3.0 * f, solid_capstyle="round")
    for f in (0.02, 0.2, 1.0):   # the thickness scale, as legend entries
        ax.plot([], [], "k-", lw=0.3 + 3.0 * f, label=f"chain carrying f = {f:g}")
    ax.set_xlim(-150, 150)
    ax.set_ylim(200, 0)
    ax.set_aspect("equal")
    ax.set_xlabel(f"x / {LENGTH_UNIT}")
    ax.set_ylabel(f"depth z / {LENGTH_UNIT}")
    ax.set_title(f"Figure 3: force chains (f >= 0.01, thickness ~ force) of one sample, seed {r.seed}", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    stamp(fig, "frozen medium with merging, independent-angles, theta_M = 30deg, rho_d = 0.028 / a^2, box 2w = 300 a, "
          "h = 200 a,\na unit load at the top centre (two chains at +-30deg); lengths in units of the defect radius a", ax=ax)
    fig.tight_layout()
    path = out / "fig3_network.png"
    save(fig, path)
    n_split, n_merge = int(np.sum(types == 1)), int(np.sum(types == 2))
    return [Check("Figure 3 network", "a realistic network of split (Psi) and merged (Y) chains",
                  "picture", f"{n_split} split, {n_merge} merge defects, {int(np.sum(big))} chains drawn",
                  "", verdict(n_split > 0 and n_merge > 0), "both processes present",
                  "qualitative figure; ledger closes to "
                  f"{float(r.per_sample('ledger_residual').max()):.1e}", figures=[path])]
