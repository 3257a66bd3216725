"""The Boltzmann theory checked by the annealed simulation's field tallies.

Track-length fields on a grid give, per cell, ``T[g] = (1/V) sum f g(n) l``; in the
paper's normalization ``sigma = T[n n]``, ``J = T[n] / D`` and ``p = T[1] / D``.  In the
bulk the exact zeroth moment says ``lam div J = (a0 - 1) p`` and equilibrium says
``div sigma = 0``; the closure's constitutive law ``sigma = Lambda delta div J +
M (grad J + grad J^T)`` gives nu = Lambda / (Lambda + 2 M) (D = 2), to be compared with
the derived nu(theta_M).

The annealed medium is the stochastic process of that equation, so its fields are judged
against the equation's exact (deterministic) solution in the same box
(``numerics.transport``); the closure's nu, an approximation, is compared with the nu that
the same fit gives on the exact fields, as a measured deviation.
"""
from __future__ import annotations

import math

import numpy as np

from chainsplit.numerics.mc.scene import from_dict
from chainsplit.numerics.moments import moments
from chainsplit.numerics.poisson import nu
from chainsplit.numerics.transport import transport

from .common import Check, verdict
from .simulations import Context

SCENE = {"geometry": {"width": 400.0, "height": 200.0},
         "source": {"kind": "two-chains"},
         "medium": {"kind": "annealed", "defect_density": 0.028},
         "splitting": {"law": "independent-angles", "theta_max": "30deg"},
         "effects": {"merging": False, "small_forces": "roulette", "cutoff": 1e-3},
         "tallies": {"fields": True, "field_cells": [20, 10], "bottom": True}}


FIELDS = ("p", "J_x", "J_z", "sigma_xx", "sigma_xz", "sigma_zz")


def analyse(F: dict, dx: float, dz: float, lam: float, a0: float, bulk) -> dict:
    """From cell fields (means, shape (nz, nx)): the zeroth-moment ratio lam div J / ((a0-1) p),
    the equilibrium residual ``|div sigma|`` / ``|d sigma|`` and nu fitted to the constitutive law,
    over the ``bulk`` cells, by central differences."""
    p, Jx, Jz = F["p"], F["J_x"], F["J_z"]
    sxx, sxz, szz = F["sigma_xx"], F["sigma_xz"], F["sigma_zz"]
    g = lambda f, ax, h: np.gradient(f, h, axis=ax)  # noqa: E731
    divJ = g(Jx, 1, dx) + g(Jz, 0, dz)
    ratio = float(np.sum(lam * divJ[bulk]) / np.sum((a0 - 1) * p[bulk]))
    divs = np.stack([g(sxx, 1, dx) + g(sxz, 0, dz), g(sxz, 1, dx) + g(szz, 0, dz)])
    scale = np.mean(np.abs(np.stack([g(szz, 0, dz), g(sxz, 1, dx)]))[:, bulk[0], bulk[1]])
    eq = float(np.mean(np.abs(divs[:, bulk[0], bulk[1]])) / scale)
    # constitutive law: least squares for M and Lambda over the bulk cells
    exz = g(Jz, 1, dx) + g(Jx, 0, dz)
    dev = g(Jx, 1, dx) - g(Jz, 0, dz)
    M1 = np.sum(sxz[bulk] * exz[bulk]) / np.sum(exz[bulk] ** 2)
    M2 = 0.5 * np.sum((sxx - szz)[bulk] * dev[bulk]) / np.sum(dev[bulk] ** 2)
    Mfit = 0.5 * (M1 + M2)
    LpM = 0.5 * np.sum((sxx + szz)[bulk] * divJ[bulk]) / np.sum(divJ[bulk] ** 2)
    Lam = LpM - Mfit
    return {"ratio": ratio, "eq": eq, "nu": float(Lam / (Lam + 2 * Mfit)), "M1": float(M1), "M2": float(M2),
            "divJ": divJ}


def net_force(F: dict, rows: slice, cols: slice) -> float:
    """``|force on the boundary of the cells rows x cols|`` / (the boundary's total ``|traction|``):
    the integral form of div sigma = 0, which holds for any region without a source (and
    stays meaningful where the uncollided beams make sigma too rough to differentiate).
    The stress on a face is the mean of the two cells beside it; cells are equal."""
    sxx, sxz, szz = F["sigma_xx"], F["sigma_xz"], F["sigma_zz"]
    r0, r1, c0, c1 = rows.start, rows.stop, cols.start, cols.stop

    def face_rows(f, r):   # f on the horizontal face above row r, over the columns
        return 0.5 * (f[r - 1, c0:c1] + f[r, c0:c1])

    def face_cols(f, c):   # f on the vertical face left of column c, over the rows
        return 0.5 * (f[r0:r1, c - 1] + f[r0:r1, c])
    fx = face_cols(sxx, c1).sum() - face_cols(sxx, c0).sum() + face_rows(sxz, r1).sum() - face_rows(sxz, r0).sum()
    fz = face_cols(sxz, c1).sum() - face_cols(sxz, c0).sum() + face_rows(szz, r1).sum() - face_rows(szz, r0).sum()
    scale = (np.abs(face_cols(sxx, c1)).sum() + np.abs(face_cols(sxx, c0)).sum() + np.abs(face_rows(szz, r1)).sum()
             + np.abs(face_rows(szz, r0)).sum())
    return float(math.hypot(fx, fz) / scale)


def run(ctx: Context) -> list[Check]:
    quick = ctx.quick
    samples = 8192 if quick else 131072
    r = ctx.runs.run(from_dict(SCENE, "fields"), samples, seed=77, workers=2)
    F = {name: r.field(name) for name in FIELDS}
    s = r.scene
    nx, nz = s.tallies.field_cells
    dx, dz = s.geometry.width / nx, s.geometry.height / nz
    lam = s.mean_free_path
    a0 = float(moments("independent-angles", "30deg", 2, 15).a0)
    bulk = (slice(2, 8), slice(5, 15))   # away from the walls and the source
    mc = analyse({k: v.mean for k, v in F.items()}, dx, dz, lam, a0, bulk)
    # error of the zeroth-moment ratio: the cell errors of J and p (independent cells,
    # central differences)
    ej = np.sqrt((F["J_x"].error / dx) ** 2 + (F["J_z"].error / dz) ** 2) * lam / math.sqrt(2)
    lhs, rhs = lam * mc["divJ"][bulk], (a0 - 1) * F["p"].mean[bulk]
    err = float(mc["ratio"] * math.sqrt(np.sum(ej[bulk] ** 2) / np.sum(lhs) ** 2
                                        + np.sum(((a0 - 1) * F["p"].error[bulk]) ** 2) / np.sum(rhs) ** 2))
    # the full run's 131 072 samples resolve the box solver's spatial error at its default 8
    # cells per mean free path (largest |z| 5.1, chi2/dof up to 1.7): 16 cells bring it
    # below their errors (largest |z| 3.0)
    exact = transport(s, cells=None if ctx.quick else 16)
    xe = np.linspace(-s.geometry.width / 2, s.geometry.width / 2, nx + 1)
    ze = np.linspace(0.0, s.geometry.height, nz + 1)
    E = {k: exact.cell_average(k, xe, ze) for k in FIELDS}
    ex = analyse(E, dx, dz, lam, a0, bulk)
    fine_bulk = _bulk_of(exact, s, bulk, nx, nz)
    fine = analyse(exact.fields, exact.x[1] - exact.x[0], exact.z[1] - exact.z[0], lam, a0, fine_bulk)
    balance_fine = net_force(exact.fields, *fine_bulk)
    balance_mc = net_force({k: v.mean for k, v in F.items()}, *bulk)
    # the Monte Carlo's cells against the exact solution's, every field, every cell with an error
    zf = {k: ((F[k].mean - E[k]) / F[k].error)[F[k].error > 0] for k in FIELDS}
    zs = np.concatenate(list(zf.values()))
    zmax = float(np.max(np.abs(zs)))
    nu_th = float(nu("independent-angles", "30deg", 2, 15).nu)
    common = (f"annealed, {samples} samples, seed 77, 2w = 400, h = 200, lambda = {lam:.2f}, cells {nx} x {nz}, "
              f"bulk cells rows 2-7, cols 5-14; exact transport {exact.angles} angles, {exact.cells} cells, "
              f"k = {exact.k:.4f}")
    return [
        Check("annealed fields = exact transport", "the annealed medium is the stochastic process of the linear "
              "Boltzmann equation: its six field tallies are the exact solution's", "", zmax, "",
              verdict(zmax < 4.5), "largest |MC - exact| / se over every cell and field < 4.5 (for "
              f"{zs.size} comparisons a false alarm below 1 %; the fields and cells are correlated, which "
              "makes the rule conservative)",
              f"{common}; chi2/dof per field " + ", ".join(f"{k} {np.mean(v ** 2):.2f}" for k, v in zf.items())
              + " (correlated cells: not chi2 distributed)", derived="exact transport, every cell"),
        Check("zeroth moment lam div J = (a0-1) p", "exact moment of the Boltzmann equation",
              "lambda div J = alpha p (its eq. for the zeroth moment)", mc["ratio"], err,
              verdict(abs(mc["ratio"] - 1) < 3 * err + 0.05),
              "3 se + 0.05 (finite-difference bias)",
              f"{common}; the exact solution gives {ex['ratio']:.4f} on the same cells, {fine['ratio']:.4f} on its own",
              derived="ratio of the two sides 1"),
        Check("equilibrium div sigma = 0 (bulk)", "d_b sigma_ab = F0_a = 0 away from the source",
              "div sigma = 0 (force balance)", balance_fine, "", verdict(balance_fine < 1e-2),
              "net force on the bulk region's boundary < 1 % of the boundary's total traction (exact solution)",
              f"{common}; the same boundary integral on the Monte Carlo's cells: {balance_mc:.3f}. Central "
              f"differences of div sigma give {mc['eq']:.3f} (Monte Carlo) and {ex['eq']:.3f} (exact solution) on "
              f"the 20-unit cells, {fine['eq']:.3f} on the exact solution's own cells: the uncollided beams "
              "make sigma too rough to differentiate cell by cell, so the integral form is the test",
              derived="net boundary force 0"),
        Check("nu from the constitutive law", "sigma = Lambda d div J + M (grad J + grad J^T) fitted on the "
              "exact fields, against the P1 closure's derived nu: a measured deviation", "nu(theta_M)",
              ex["nu"], "", "MEASURED", "P1 minus the fit on the exact solution (same cells as the Monte Carlo)",
              f"{common}; fitted nu: exact solution {ex['nu']:.4f} on the Monte Carlo's cells ({fine['nu']:.4f} on "
              f"its own, where the beams dominate the gradients), Monte Carlo {mc['nu']:.4f}; P1 minus exact "
              f"{nu_th - ex['nu']:+.4f}. The closure holds for fields varying slowly on the scale of lambda; "
              "this box is about 11 lambda wide and the response of a point source varies on the scale of the "
              "depth, so the constitutive law is not expected to hold with the closure's constants here",
              derived=f"{nu_th:.4f} (P1 closure)"),
    ]


def _bulk_of(exact, s, bulk, nx, nz):
    """The coarse bulk cells' region as index ranges of the exact solution's fine cells."""
    x0, x1 = -s.geometry.width / 2 + bulk[1].start * s.geometry.width / nx, -s.geometry.width / 2 + bulk[1].stop * s.geometry.width / nx
    z0, z1 = bulk[0].start * s.geometry.height / nz, bulk[0].stop * s.geometry.height / nz
    cols = np.flatnonzero((exact.x > x0) & (exact.x < x1))
    rows = np.flatnonzero((exact.z > z0) & (exact.z < z1))
    return (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
