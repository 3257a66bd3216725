"""The Boltzmann theory checked by the annealed simulation's field tallies.

Track-length fields on a grid give, per cell, ``T[g] = (1/V) sum f g(n) l``; in the
paper's normalization ``sigma = T[n n]``, ``J = T[n] / D`` and ``p = T[1] / D``.  In the
bulk the exact zeroth moment says ``lam div J = (a0 - 1) p`` and equilibrium says
``div sigma = 0``; the closure's constitutive law ``sigma = Lambda delta div J +
M (grad J + grad J^T)`` gives nu = Lambda / (Lambda + 2 M) (D = 2), to be compared with
the derived nu(theta_M).
"""
from __future__ import annotations

import math

import numpy as np

from chainsplit.numerics.mc.scene import from_dict
from chainsplit.numerics.moments import moments
from chainsplit.numerics.poisson import nu

from .common import Check, verdict
from .simulations import Context

SCENE = {"geometry": {"width": 400.0, "height": 200.0},
         "source": {"kind": "two-chains"},
         "medium": {"kind": "annealed", "defect_density": 0.028},
         "splitting": {"law": "independent-angles", "theta_max": "30deg"},
         "effects": {"merging": False, "small_forces": "roulette", "cutoff": 1e-3},
         "tallies": {"fields": True, "field_cells": [20, 10], "bottom": True}}


def run(ctx: Context) -> list[Check]:
    quick = ctx.quick
    samples = 8192 if quick else 131072
    r = ctx.runs.run(from_dict(SCENE, "fields"), samples, seed=77, workers=2)
    F = {name: r.field(name) for name in ("p", "J_x", "J_z", "sigma_xx", "sigma_xz", "sigma_zz")}
    s = r.scene
    dx, dz = s.geometry.width / 20, s.geometry.height / 10
    lam = s.mean_free_path
    m = moments("independent-angles", "30deg", 2, 15)
    a0 = float(m.a0)
    p, Jx, Jz = F["p"].mean, F["J_x"].mean, F["J_z"].mean
    sxx, sxz, szz = F["sigma_xx"].mean, F["sigma_xz"].mean, F["sigma_zz"].mean
    g = lambda f, ax, h: np.gradient(f, h, axis=ax)  # noqa: E731
    divJ = g(Jx, 1, dx) + g(Jz, 0, dz)
    bulk = (slice(2, 8), slice(5, 15))   # away from the walls and the source
    lhs, rhs = lam * divJ[bulk], (a0 - 1) * p[bulk]
    ratio = float(np.sum(lhs) / np.sum(rhs))
    # error: propagate the cell errors of J and p (independent cells, central differences)
    ej = np.sqrt((F["J_x"].error / dx) ** 2 + (F["J_z"].error / dz) ** 2) * lam / math.sqrt(2)
    err = float(ratio * math.sqrt(np.sum(ej[bulk] ** 2) / np.sum(lhs) ** 2
                                  + np.sum(((a0 - 1) * F["p"].error[bulk]) ** 2) / np.sum(rhs) ** 2))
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
    nu_mc = float(Lam / (Lam + 2 * Mfit))
    nu_th = float(nu("independent-angles", "30deg", 2, 15).nu)
    common = f"annealed, {samples} samples, seed 77, 2w = 400, h = 200, lambda = {lam:.2f}, bulk cells rows 2-7, cols 5-14"
    return [
        Check("zeroth moment lam div J = (a0-1) p", "exact moment of the Boltzmann equation",
              "ratio 1", ratio, err, verdict(abs(ratio - 1) < 3 * err + 0.05), "3 se + 0.05 (finite-difference bias)",
              common),
        Check("equilibrium div sigma = 0 (bulk)", "d_b sigma_ab = F0_a = 0 away from the source",
              "0", eq, "", verdict(eq < 0.2), "|div sigma| < 0.2 x typical |d sigma|", common),
        Check("nu from the constitutive law", "sigma = Lambda d div J + M (grad J + grad J^T) with the "
              "derived nu", f"{nu_th:.4f}", nu_mc, "", verdict(abs(nu_mc - nu_th) < 0.15 * nu_th),
              "15 % (P1 closure, box of ~10 lambda)",
              f"{common}; M from sigma_xz {M1:.3g}, from sigma_xx - sigma_zz {M2:.3g}; "
              "the closure is only expected for L >> lambda"),
    ]
