"""Run every check and write ``report.md`` (and the figures) to the results folder."""
from __future__ import annotations

import json
import time
from pathlib import Path

from . import (bottom_integral, comparison_models, critical_size, fig3_network, fig4_response, fig5_width,
               frozen_confined, limits_poisson, moments_sampling, nu_layer, response_models, theory_vs_mc, transport_reach)
from .common import count
from .simulations import Context, Runs

MODULES = [limits_poisson, moments_sampling, fig3_network, fig4_response, fig5_width, comparison_models,
           bottom_integral, theory_vs_mc, response_models, nu_layer, frozen_confined, transport_reach,
           critical_size]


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
        checks.extend(got)
        if progress:
            progress(f"[check {name}] {sum(c.status == 'PASS' for c in got)}/{len(got)} PASS "
                     f"({times[name]:.1f} s)")
    write(checks, times, quick, out)
    return checks


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.5g}"
    return str(v).replace("|", "/")


def write(checks, times, quick, out: Path) -> None:
    lines = [f"# Paper checks ({'quick' if quick else 'full'})", "",
             "Bouchaud, Claudin, Levine, Otto, EPJ E 4, 451 (2001): every figure and numeric claim, "
             "and the theory against simulation. Seeds are recorded in each check."
             + (" Quick mode: reduced sample counts." if quick else ""), "",
             f"{count(checks)}; total {sum(times.values()):.0f} s.", "",
             "| check | claim | paper | measured | error | status | tolerance |", "|---|---|---|---|---|---|---|"]
    for c in checks:
        lines.append(f"| {c.name} | {_cell(c.claim)} | {_cell(c.paper)} | {_cell(c.measured)} | {_cell(c.error)} "
                     f"| **{c.status}** | {_cell(c.tolerance)} |")
    lines += ["", "## Details", ""]
    for c in checks:
        lines.append(f"- **{c.name}** ({c.status}): {c.why}")
        for f in c.figures:
            lines.append(f"  ![{c.name}]({Path(f).name})")
    lines += ["", "## Time per check (s)", ""] + [f"- {k}: {v:.1f}" for k, v in times.items()]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    (out / "report.json").write_text(json.dumps({"checks": [c.to_dict() for c in checks], "seconds": times},
                                                indent=2, default=str))
