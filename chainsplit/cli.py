"""``chainsplit`` command line: argparse subcommands that call into the library.

The CLI formats and writes files; every number comes from theory/, numerics/ or
paper_checks/.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


class UsageError(Exception):
    """Bad input: reported as one line on stderr with exit code 2."""


def _out_dir(path: str | None, default: str = "results") -> Path:
    p = Path(path or default)
    p.mkdir(parents=True, exist_ok=True)
    return p


# derive ---------------------------------------------------------------------
def cmd_derive(args) -> int:
    from theory import derive, parse_dim
    from theory.report import to_json, to_latex, to_markdown

    try:
        dim = parse_dim(args.dim)
    except ValueError as e:
        raise UsageError(str(e)) from None
    t0 = time.perf_counter()
    d = derive(dim)
    out = _out_dir(args.out)
    suffix = "" if dim.free_symbols else f"_D{dim}"
    (out / f"derivation{suffix}.md").write_text(to_markdown(d))
    (out / f"derivation{suffix}.tex").write_text(to_latex(d))
    if args.json:
        print(to_json(d))
    else:
        print(f"derivation ({'D' if dim.free_symbols else 'D=' + str(dim)}) written to "
              f"{out}/derivation{suffix}.md and .tex in {time.perf_counter() - t0:.1f} s")
    return 0


# reproduce ------------------------------------------------------------------
REPRODUCE_STEPS: list = []  # (name, callable(out_dir) -> str summary); extended below


def _step_derive(out: Path) -> str:
    from theory import derive
    from theory.report import to_json, to_latex, to_markdown

    for dim in (None, 2, 3):
        d = derive(dim)
        suffix = "" if dim is None else f"_D{dim}"
        (out / f"derivation{suffix}.md").write_text(to_markdown(d))
        (out / f"derivation{suffix}.tex").write_text(to_latex(d))
        (out / f"derivation{suffix}.json").write_text(to_json(d))
    return "derivation.md/.tex/.json for D, 2, 3"


REPRODUCE_STEPS.append(("derive", _step_derive))


def cmd_reproduce(args) -> int:
    out = _out_dir(args.out)
    for name, fn in REPRODUCE_STEPS:
        t0 = time.perf_counter()
        summary = fn(out)
        print(f"[{name}] {summary} ({time.perf_counter() - t0:.1f} s)", flush=True)
    print(f"results in {out.resolve()}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="chainsplit", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser("derive", help="regenerate the symbolic derivation")
    d.add_argument("--dim", default="D", help="D (symbolic, default), or an integer >= 2")
    d.add_argument("--out", default=None, help="output folder (default results/)")
    d.add_argument("--json", action="store_true", help="print the results as one JSON object")
    d.set_defaults(func=cmd_derive)

    r = sub.add_parser("reproduce", help="the main job: every step into the results folder")
    r.add_argument("--out", default=None, help="output folder (default results/)")
    r.set_defaults(func=cmd_reproduce)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except UsageError as e:
        print(f"chainsplit {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
