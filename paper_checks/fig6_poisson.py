"""Figure 6: the Poisson ratio against the maximum splitting angle, D = 2 and 3.

nu from the derived expression (theory) at moments computed by the fast numpy path,
checked point by point against the mpmath path; the strong and weak limits drawn as
asymptotes and the classical bound nu = 1/(D-1) marked.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from chainsplit.numerics.fastpath import nu_curve
from chainsplit.numerics.laws import get_law
from chainsplit.numerics.validate import check_dim
from chainsplit.numerics.poisson import limit_function

_STYLES = {2: "-", 3: "--", 4: ":", 5: "-."}


def curve(law: str, dim: int, n: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """theta_M in degrees on [0, 90] and nu there (double precision)."""
    th = np.linspace(0.0, np.pi / 2, n)
    th[-1] = np.pi / 2  # the float; nu_curve treats it as pi/2 - 6.1e-17
    return np.degrees(th), nu_curve(law, th, dim)


def plot_nu(dims=(2, 3), laws=("symmetric-uniform-angle",), out="results/fig6_poisson.png") -> list[Path]:
    """Draw nu(theta_M) and write ``out`` (PNG) and the same name with .pdf.

    Returns the written paths.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dims = [check_dim(d, "dims") for d in dims]
    laws = [get_law(x) for x in laws]
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    side = ("axes fraction", "data")   # limit labels in the right margin, off the curves
    for k, dim in enumerate(dims):
        style = _STYLES.get(dim, "-")
        drawn: list = []   # (names, nu) of the curves drawn in this D
        for law in laws:
            deg, nu = curve(law.name, dim)
            same = next((d for d in drawn if np.allclose(d[1], nu, rtol=1e-9, atol=0)), None)
            if same is not None:   # curves that coincide are drawn once, and said to coincide
                same[0].append(law.name)
                continue
            drawn.append(([law.name], nu, deg))
        for j, (names, nu, deg) in enumerate(drawn):
            who = "" if len(laws) == 1 else ", " + " = ".join(names) + (" (coincide)" if len(names) > 1 else "")
            ax.plot(deg, nu, style, color=colors[(j + k * len(laws)) % len(colors)], label=f"D = {dim}{who}")
        weak, strong = (float(limit_function(w)(dim)) for w in ("weak", "strong"))
        ax.axhline(strong, color="0.5", lw=0.8, ls=style)
        ax.axhline(1.0 / (dim - 1), color="k", lw=1.4, ls=style, alpha=0.6)
        ax.annotate(f"D={dim}: 3/(D-1) = {strong:g}", (1.01, strong), xycoords=side, va="center",
                    fontsize=8, color="0.4", annotation_clip=False)
        ax.annotate(f"D={dim}: classical bound 1/(D-1) = {1 / (dim - 1):g}", (1.01, 1 / (dim - 1)),
                    xycoords=side, va="center", fontsize=8, annotation_clip=False)
        ax.plot([0], [weak], "o", color="0.3", ms=4, clip_on=False)
        ax.annotate(f"D={dim}: (D+5)/((D+3)(D-1)) = {weak:.4g}", (1.01, weak), xycoords=side, va="center",
                    fontsize=8, color="0.3", annotation_clip=False)
    ax.set_xlabel(r"maximum splitting angle $\theta_M$ (degrees)")
    ax.set_ylabel(r"Poisson ratio $\nu$")
    ax.set_xlim(0, 90)
    named = f" ({laws[0].name} law)" if len(laws) == 1 else ""
    ax.set_title(f"Figure 6: Poisson ratio of the force-chain splitting model{named}\n"
                 "dot: the weak limit at theta_M = 0; grey: the strong limit; black: the classical bound",
                 fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=150, bbox_inches="tight")
    pdf = out.with_suffix(".pdf")
    fig.savefig(pdf, bbox_inches="tight")
    plt.close(fig)
    return [out, pdf]
