"""Figure 3: a snapshot of one network (h = 200, 2w = 300, rho_d = 0.028, theta_M = 30 deg)."""
from __future__ import annotations

import numpy as np

from .common import Check, plt, verdict
from .simulations import simulate


def run(quick: bool, out) -> list[Check]:
    r = simulate("fig3", 1, workers=1)
    ch, defects, types = r.data["network_chains"], r.data["network_defects"], r.data["network_types"]
    p = plt()
    fig, ax = p.subplots(figsize=(7.5, 5.2))
    ax.plot(defects[:, 0], defects[:, 1], ".", ms=1.5, color="0.6")
    big = ch[:, 2] >= 0.01
    for x0, z0, x1, z1, f in zip(ch[big, 5], ch[big, 6], ch[big, 7], ch[big, 8], ch[big, 2]):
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
                  f"{float(r.data['ledger_residual'].max()):.1e}", figures=[path])]
