"""Figure 3: a snapshot of one network (h = 200, 2w = 300, rho_d = 0.028, theta_M = 30 deg)."""
from __future__ import annotations

import numpy as np

from .common import Check, plt, verdict
from .simulations import Context


def run(ctx: Context) -> list[Check]:
    out = ctx.out
    r = ctx.runs.shipped("fig3", 1, workers=1)
    net = r.network()
    ch, defects, types = net["chains"], net["defects"], net["types"]
    p = plt()
    fig, ax = p.subplots(figsize=(7.5, 5.2))
    ax.plot(defects[:, 0], defects[:, 1], ".", ms=1.5, color="0.6")
    big = ch["force"] >= 0.01
    for x0, z0, x1, z1, f in zip(*(ch[c][big] for c in ("x0", "z0", "x1", "z1", "force"))):
        ax.plot([x0, x1], [z0, z1], "k-", lw=0.3 + 3.0 * f, solid_capstyle="round")
    ax.set_xlim(-150, 150)
    ax.set_ylim(200, 0)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("depth z")
    ax.set_title(f"Figure 3: force chains (f >= 0.01) of one sample, seed {r.seed}")
    fig.tight_layout()
    path = out / "fig3_network.png"
    fig.savefig(path, dpi=150)
    p.close(fig)
    n_split, n_merge = int(np.sum(types == 1)), int(np.sum(types == 2))
    return [Check("Figure 3 network", "a realistic network of split (Psi) and merged (Y) chains",
                  "picture", f"{n_split} split, {n_merge} merge defects, {int(np.sum(big))} chains drawn",
                  "", verdict(n_split > 0 and n_merge > 0), "both processes present",
                  "qualitative figure; ledger closes to "
                  f"{float(r.per_sample('ledger_residual').max()):.1e}", figures=[path])]
