"""Run every check and write ``report.md`` (and the figures) to the results folder."""
from __future__ import annotations

import json
import time
from pathlib import Path

from . import (bottom_integral, comparison_models, critical_size, fig3_network, fig4_response, fig5_width,
               frozen_confined, limits_poisson, merging_3d, merging_theory, moments_sampling, nu_layer,
               order_independence, radial_stress, response_models, theory_vs_mc, transport_reach)
from .common import STATUSES, count
from .simulations import Context, Runs

MODULES = [limits_poisson, moments_sampling, fig3_network, fig4_response, fig5_width, comparison_models,
           bottom_integral, order_independence, theory_vs_mc, response_models, radial_stress, nu_layer,
           frozen_confined, merging_theory, merging_3d, transport_reach, critical_size]


def run_all(quick: bool, out: Path, progress=print) -> list:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ctx = Context(quick, out, Runs(out / "runs"))
    checks, times = [], {}
    for mod in MODULES:
        t0 = time.perf_counter()
        name = mod.__name__.split(".")[-1]
        try:
            got = mod.run(ctx)
        except Exception as e:  # a check that crashes is reported as FAIL, not hidden
            from .common import Check
            got = [Check(name, "check ran", "", "crashed", "", "FAIL", "", f"{type(e).__name__}: {e}")]
        times[name] = time.perf_counter() - t0
        for c in got:
            c.group = name
        checks.extend(got)
        if progress and not got:
            progress(f"[check {name}] none in this mode (the full run has them)")
        elif progress:
            progress(f"[check {name}] {sum(c.status == 'PASS' for c in got)}/{len(got)} PASS "
                     f"({times[name]:.1f} s)")
    write(checks, times, quick, out)
    return checks


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.5g}"
    return str(v).replace("|", "/")


def _purpose(name: str) -> str:
    """The first paragraph of a check module's docstring: what that group checks."""
    mod = next((m for m in MODULES if m.__name__.split(".")[-1] == name), None)
    doc = (mod.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ") if mod else ""
    return doc.replace("|", "/")


def summary(checks, quick: bool) -> list[str]:
    """The report's opening: what each verdict means, every FAIL (physics or unexpected) and
    UNDECIDED with its numbers, and a line per group of checks."""
    lines = ["## Summary", "", f"**{count(checks)}.**", ""]
    for status, text in STATUSES.items():
        lines.append(f"- **{status}**: {text}.")
    lines.append("")
    fails = [c for c in checks if c.status == "FAIL"]
    physics = [c for c in fails if c.finding]
    other = [c for c in fails if not c.finding]
    if physics:
        lines += ["**FAIL, physics** (a claim of the paper refuted; more samples do not change it):", ""]
        lines += [f"- {c.name}: {c.finding}" for c in physics] + [""]
    if other:
        lines += ["**FAIL, unexpected** (a defect, or the quick mode's statistics: rerun with "
                  "`chainsplit check --full`):" if quick else "**FAIL, unexpected** (not a known "
                  "finding: a defect or a new result, to investigate):", ""]
        lines += [f"- {c.name}" for c in other] + [""]
    und = [c for c in checks if c.status == "UNDECIDED"]
    if und:
        lines += ["**UNDECIDED** (the errors do not separate the numbers):", ""]
        lines += [f"- {c.name}: {_cell(c.measured)} +- {_cell(c.error)} ({c.tolerance})" for c in und] + [""]
    lines += ["| group | what it checks | " + " | ".join(STATUSES) + " |",
              "|---|---|" + "---|" * len(STATUSES)]
    groups = list(dict.fromkeys(c.group for c in checks))
    for g in groups:
        got = [c for c in checks if c.group == g]
        lines.append(f"| {g} | {_purpose(g)} | " + " | ".join(str(sum(c.status == s for c in got))
                                                            for s in STATUSES) + " |")
    return lines + [""]


#: figure formats a Markdown viewer shows inline (a PDF is linked, not embedded)
_INLINE = {".png", ".svg", ".jpg", ".jpeg", ".gif"}


def write(checks, times, quick, out: Path) -> None:
    lines = [f"# Paper checks ({'quick' if quick else 'full'})", "",
             "Bouchaud, Claudin, Levine, Otto, EPJ E 4, 451 (2001): every figure and numeric claim, "
             "and the theory against simulation. Seeds are recorded in each check."
             + (" Quick mode: reduced sample counts (statistical FAILs and UNDECIDEDs may change with "
                "`--full`)." if quick else ""), "",
             f"{count(checks)}; total {sum(times.values()):.0f} s.", ""]
    lines += summary(checks, quick)
    lines += ["## All checks", "",
              "*paper*: what the paper says; *derived*: the value this package computes for the comparison "
              "(a derived formula, a quadrature, an exact solution); *rule*: what decides the status.", "",
              "| check | claim | paper | derived | measured | error | status | rule |",
              "|---|---|---|---|---|---|---|---|"]
    for c in checks:
        lines.append(f"| {c.name} | {_cell(c.claim)} | {_cell(c.paper)} | {_cell(c.derived)} | {_cell(c.measured)} "
                     f"| {_cell(c.error)} | **{c.status}** | {_cell(c.tolerance)} |")
    lines += ["", "## Details", ""]
    for c in checks:
        lines.append(f"- **{c.name}** ({c.status}): {c.why}")
        for f in c.figures:
            f = Path(f)
            if f.suffix.lower() in _INLINE:
                lines.append(f"  ![{c.name}]({f.name})")
            else:
                lines.append(f"  [{f.name}]({f.name})")
    lines += ["", "## Time per check (s)", ""] + [f"- {k}: {v:.1f}" for k, v in times.items()]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    (out / "report.json").write_text(json.dumps({"checks": [c.to_dict() for c in checks], "seconds": times},
                                                indent=2, default=str))
