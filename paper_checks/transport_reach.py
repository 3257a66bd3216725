"""How far the hydrodynamic limit reaches: the exact slab against the P1 closure.

Splitting multiplies force by a0 > 1 per collision, so a thick enough layer is
supercritical (no steady state), while the elastic regime of the closure needs the layer
to be much thicker than the few mean free paths over which the non-hydrodynamic angular
modes relax.  For each law and theta_M this check measures, with the deterministic solver
(``numerics.transport``) of the annealed medium's equation:

* the critical thickness H_c of a confined slab (periodic sides, uniform load), in mean
  free paths and as alpha H_c / lambda;
* the stress ratio sigma_xx / sigma_zz in the middle fifth of the slab against H / H_c,
  beside the closure's confined ratio (P1), and its value just below criticality as
  (r - 1/(D-1)) / (nu_P1 - 1/(D-1)), the share of the closure's excess over the classical
  bound that the exact solution reaches.

* the decay length of the slowest non-hydrodynamic mode of the infinite medium
  (``transport.relaxation_length``) against H_c: the width of the window.

The critical side of a square box (2-D, absorbing walls) is measured for every 2-D case
(3-D boxes are not solved).  The P1
closure's own critical thickness does not exist (see the conclusion in the check).
"""
from __future__ import annotations


from chainsplit.numerics.mc.scene import from_dict
from chainsplit.numerics.moments import moments
from chainsplit.numerics.poisson import confined_ratio, nu

from chainsplit.numerics.transport import critical, relaxation_length, transport
from chainsplit.numerics.transport.solve import angular_grid

from .common import Check, plt, save
from .simulations import Context

FRACTIONS = (0.25, 0.5, 0.75, 0.9, 0.97)
#: grid of the study (angles, cells per lambda): its ratios are good to about 1e-3, far
#: finer than the distances to P1 it measures (several per cent)
GRID = {2: (128, 20), 3: (32, 20)}
CASES_QUICK = (("independent-angles", 2, "60deg"), ("symmetric-uniform-angle", 3, "45deg"))
# (symmetric-uniform-cap is symmetric-uniform-angle in 2-D)
CASES_FULL = tuple((law, dim, th) for dim, laws in ((2, ("symmetric-uniform-angle", "independent-angles")),
                                                    (3, ("symmetric-uniform-angle", "symmetric-uniform-cap",
                                                         "independent-angles")))
                   for law in laws for th in ("30deg", "60deg"))


def slab(law: str, dim: int, theta: str, height: float = 100.0):
    return from_dict({"geometry": {"dim": dim, "width": 100.0, "height": float(height), "sides": "periodic"},
                      "source": {"kind": "uniform"}, "medium": {"kind": "annealed", "defect_density": 0.028},
                      "splitting": {"law": law, "theta_max": theta},
                      "effects": {"merging": False, "small_forces": "none", "cutoff": 0.0}}, "reach")


#: the square box whose critical side is measured (2-D): law, theta_M
SQUARE = ("independent-angles", "60deg")


def square_critical_side(law: str, theta: str, Hc: float) -> float:
    """The side L of a square box (absorbing walls) with k = 1, on a coarse grid (64 angles,
    4 cells per lambda: k to about 1e-4), to 1e-4: the secant search on the square's scale
    from side 2 H_c (a square leaks through its sides, so L > H_c; the squares measured are
    critical at 2.06-2.07 H_c, so the search starts next to the root)."""
    s = from_dict({"geometry": {"width": 2 * Hc, "height": 2 * Hc},
                   "medium": {"kind": "annealed", "defect_density": 0.028},
                   "splitting": {"law": law, "theta_max": theta},
                   "effects": {"merging": False, "small_forces": "none", "cutoff": 0.0}}, "square")
    return 2 * Hc * critical(s, "geometry.scale", angles=64, cells=4, rtol=1e-4)["critical_value"]


def run(ctx: Context) -> list[Check]:
    cases = CASES_QUICK if ctx.quick else CASES_FULL
    rows = []
    p = plt()
    fig, axes = p.subplots(1, 2, figsize=(11, 4.3))
    for law, dim, th in cases:
        s = slab(law, dim, th)
        lam = s.mean_free_path
        n, c = GRID[dim]
        Hc = critical(s, "geometry.height", angles=n, cells=c, rtol=1e-5)["critical_value"]
        m = moments(law, th, dim, 15)
        k0 = float(confined_ratio(law, th, dim))
        nu_p1 = float(nu(law, th, dim, 15).nu)
        L_nh, zeros = relaxation_length(angular_grid(s, n), 1.0)
        ratios = [transport(slab(law, dim, th, f * Hc), angles=n, cells=c).stress_ratio_mid() for f in FRACTIONS]
        bound = 1 / (dim - 1)
        reach = (ratios[-1] - bound) / (k0 - bound)
        rows.append((law, dim, th, Hc / lam, float(m.alpha) * Hc / lam, k0, nu_p1, ratios, reach,
                     max(ratios) < k0, L_nh, zeros))
        line, = axes[dim - 2].plot(FRACTIONS, ratios, "o-", ms=3, label=f"{law}, {th}")
        axes[dim - 2].axhline(k0, color=line.get_color(), ls="--", lw=0.8)
    for ax, dim in zip(axes, (2, 3)):
        ax.axhline(1 / (dim - 1), color="k", lw=0.6)
        ax.set_xlabel("H / H_c (slab thickness over its critical thickness)")
        ax.set_ylabel("sigma_xx / sigma_zz, middle fifth")
        ax.set_title(f"D = {dim}: exact (points) and P1's confined ratio (dashed); 1/(D-1) solid", fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    path = ctx.out / "transport_reach.png"
    save(fig, path)
    table = "; ".join(f"{law} D={dim} {th}: H_c = {hc:.2f} lambda (alpha H_c/lambda = {ahc:.3f}), slowest "
                      f"non-hydrodynamic decay length {L:.2f} lambda (H_c / it = {hc / L:.1f}), exact ratio at "
                      f"0.97 H_c {r[-1]:.4f} against P1 {k0:.4f}, reach {reach:.2f}"
                      for law, dim, th, hc, ahc, k0, _, r, reach, _below, L, _z in rows)
    # the critical side of a square box: every 2-D case in the full run (at 30deg the box is
    # some 45 lambda wide: 7 s), one in the quick one
    lam2 = slab(SQUARE[0], 2, SQUARE[1]).mean_free_path
    hc2 = {(r[0], r[2]): r[3] for r in rows if r[1] == 2}
    squares = {key: square_critical_side(key[0], key[1], hc * lam2) / lam2 for key, hc in hc2.items()
               if key == SQUARE or not ctx.quick}
    fig, ax = p.subplots(figsize=(6.5, 4.3))
    for law in dict.fromkeys(r[0] for r in rows):
        for dim in (2, 3):
            pts = [(float(r[2].rstrip("deg")), r[4]) for r in rows if r[0] == law and r[1] == dim]
            if pts:
                ax.plot(*zip(*pts), "o-" if dim == 2 else "s--", label=f"{law}, D = {dim}")
    ax.set_xlabel("theta_M (degrees)")
    ax.set_ylabel("alpha H_c / lambda")
    ax.set_title("Critical thickness of a confined slab, scaled by the growth alpha = a0 - 1", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path_hc = ctx.out / "transport_reach_hc.png"
    save(fig, path_hc)
    best = max(rows, key=lambda r: r[8])
    worst = min(rows, key=lambda r: r[8])
    below = all(r[9] for r in rows)
    conclusion = (f"Just below criticality the exact confined ratio covers between {worst[8]:.0%} "
                  f"({worst[0]}, D = {worst[1]}, {worst[2]}) and {best[8]:.0%} ({best[0]}, D = {best[1]}, "
                  f"{best[2]}) of the closure's excess over 1/(D-1). "
                  + ("At every thickness studied the exact ratio stays below P1's value, so in the annealed medium "
                     "the closure's nu is not reached before the layer becomes supercritical. " if below else
                     "Some layers reach P1's value below H_c (see the rows). ")
                  + f"H_c is only {min(r[3] for r in rows):.1f} to {max(r[3] for r in rows):.1f} mean free paths, "
                  f"and alpha H_c / lambda stays between {min(r[4] for r in rows):.2f} and {max(r[4] for r in rows):.2f}; "
                  f"the window exists in the sense that H_c is {min(r[3] / r[10] for r in rows):.1f} to "
                  f"{max(r[3] / r[10] for r in rows):.1f} times the slowest non-hydrodynamic decay length, "
                  "but within it the exact ratio approaches P1's only partly. "
                  "Square boxes with absorbing walls (D = 2) are critical at side "
                  + ", ".join(f"{v:.2f} lambda ({law}, {th}; {v / hc2[(law, th)]:.2f} H_c)"
                              for (law, th), v in squares.items())
                  + ". The P1 closure itself has no critical size: with "
                  "a1 = 1 its first moment is force balance with no removal term, div sigma = 0, and the "
                  "growth lambda div J = alpha p is absorbed into the constitutive law (p eliminated), leaving "
                  "Navier's equations, which have a steady solution at every size; the critical thickness is "
                  "a property of the kinetic equation that the closure drops.")
    return [Check("reach of the hydrodynamic limit (exact slabs)", "(not in the paper) the confined layer's "
                  "stress ratio reaches the closure's value in layers thick against lambda but below H_c",
                  "P1's confined ratio", f"reach {worst[8]:.2f} to {best[8]:.2f}", "", "MEASURED",
                  "share of P1's excess over 1/(D-1) reached by the exact ratio at 0.97 H_c",
                  conclusion + " " + table, figures=[path, path_hc], extra={"rows": [r[:7] + (list(r[7]), r[8]) for r in rows]})]

