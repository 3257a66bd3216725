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


#: what ``chainsplit --help`` opens with
DESCRIPTION = """\
chainsplit derives, evaluates and simulates the theory of force-chain splitting in
granular materials (Bouchaud, Claudin, Levine, Otto, EPJ E 4, 451 (2001)): the symbolic
hydrodynamic limit and its Poisson ratio nu, the split laws' moments to any precision,
Monte Carlo and exact transport solutions of the models, and every claim of the paper
checked.  Start with `chainsplit reproduce` (everything into results/), or
`chainsplit nu --law independent-angles --theta-max 30deg`."""

EPILOG = """\
examples:
  chainsplit reproduce --out results        derivation, Figure 6 and the quick paper checks
  chainsplit nu --law symmetric-uniform-angle --theta-max 30deg --digits 40
  chainsplit simulate fig4 --samples 200 --seed 1 --workers 2
  chainsplit transport confined --json      the annealed medium solved exactly
  chainsplit check --full                   every check at the paper's sample counts"""


class UsageError(Exception):
    """Bad input: reported as one line on stderr with exit code 2."""


def _out_dir(path: str | None, default: str = "results") -> Path:
    p = Path(path or default)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"--out {p}: cannot create the folder ({e.strerror})") from None
    return p


# derive ---------------------------------------------------------------------
def cmd_derive(args) -> int:
    from chainsplit.theory import parse_dim
    from chainsplit.theory.report import to_json

    try:
        dim = parse_dim(args.dim)
    except ValueError as e:
        raise UsageError(str(e)) from None
    t0 = time.perf_counter()
    if args.json and args.out is None:   # --json prints; files only where asked
        from chainsplit.theory import derive
        print(to_json(derive(dim)))
        return 0
    out = _out_dir(args.out)
    d, suffix = _write_derivation(out, dim)
    if args.json:
        print(to_json(d))
    else:
        print(f"derivation ({'D' if dim.free_symbols else 'D=' + str(dim)}) written to "
              f"{out}/derivation{suffix}.md and .tex in {time.perf_counter() - t0:.1f} s")
    return 0


# moments and nu -------------------------------------------------------------
def _moments_record(args) -> dict:
    import mpmath as mp

    from chainsplit.numerics.laws import get_law
    from chainsplit.numerics.validate import check_digits, check_dim
    from chainsplit.numerics.poisson import nu

    try:
        law = get_law(args.law)
        dim = check_dim(args.dim, "--dim", law.min_dim, law.max_dim)
        digits = check_digits(args.digits)
        ang = law.check(args.theta_max, dim)
    except ValueError as e:
        raise UsageError(str(e)) from None
    t0 = time.perf_counter()
    r = nu(law, ang, dim, digits)
    m = r.moments
    fmt = lambda x: "inf" if mp.isinf(x) else mp.nstr(x, digits, strip_zeros=False)  # noqa: E731
    err = lambda x: "inf" if mp.isinf(x) else mp.nstr(x, 3)  # noqa: E731
    return {
        "law": law.name, "dim": dim, "theta_max": ang.text,
        "theta_max_rad": mp.nstr(ang.mpf(digits + 5), digits), "digits": digits,
        "a0": fmt(m.a0), "a2": fmt(m.a2), "alpha": fmt(m.alpha), "beta": fmt(m.beta),
        "nu": fmt(r.nu), "a0_diverges": m.diverges,
        "error": {"alpha": err(m.error["alpha"]), "beta": err(m.error["beta"]),
                  "a0": err(m.error["alpha"]), "a2": err(m.error["beta"]), "nu": err(r.error)},
        "seconds": round(time.perf_counter() - t0, 6),
    }


def cmd_moments(args) -> int:
    rec = _moments_record(args)
    if not args.show_nu:
        rec.pop("nu")
        rec["error"].pop("nu")
    if args.json:
        print(json.dumps(rec, indent=2))
    else:
        keys = ["a0", "a2", "alpha", "beta"] + (["nu"] if args.show_nu else [])
        print(f"law {rec['law']}, D = {rec['dim']}, theta_max = {rec['theta_max']} "
              f"({rec['theta_max_rad']} rad), {rec['digits']} digits")
        for k in keys:
            print(f"  {k:6s} = {rec[k]}   (error estimate {rec['error'][k]})")
    return 0


def _add_law_options(p, law_default="symmetric-uniform-angle"):
    p.add_argument("--law", default=law_default,
                   help="symmetric-uniform-angle, symmetric-uniform-cap, independent-angles, or a user law "
                        "'symmetric:<density of theta>' or 'planar:<density of theta1, theta2>'")
    p.add_argument("--theta-max", required=True, dest="theta_max",
                   help="maximum split angle: '30deg', radians ('0.5'), or 'pi/2 - 1e-12'")
    p.add_argument("--dim", type=int, default=2, help="dimension D >= 2 (default 2)")
    p.add_argument("--digits", type=int, default=15, help="significant digits (default 15)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def cmd_plot_nu(args) -> int:
    from chainsplit.paper_checks.fig6_poisson import plot_nu

    try:
        dims = [int(x) for x in args.dims.split(",")]
    except ValueError:
        raise UsageError(f"--dims must be a comma-separated list of integers >= 2, got {args.dims!r}") from None
    try:
        files = plot_nu(dims=dims, laws=args.law or ["symmetric-uniform-angle"], out=args.out)
    except ValueError as e:
        raise UsageError(str(e)) from None
    print("wrote " + ", ".join(str(f) for f in files))
    return 0


# simulate -------------------------------------------------------------------
def cmd_simulate(args) -> int:
    from chainsplit.numerics.mc.run import WorkerLost, run
    from chainsplit.numerics.mc.scene import SceneError, load

    try:
        scene = load(args.scene, args.set)
        out = Path(args.out) if args.out else Path("results") / "simulate" / scene.name
        scene = _against_stored(args, scene, out)
        if args.samples is None:
            args.samples = 100
        if args.samples < 1:
            raise ValueError(f"--samples must be >= 1, got {args.samples}")
        if args.workers < 1:
            raise ValueError(f"--workers must be >= 1, got {args.workers}")
        if args.seed is not None and args.seed < 0:
            raise ValueError(f"--seed must be >= 0, got {args.seed}")
    except (SceneError, ValueError) as e:
        raise UsageError(str(e)) from None
    _check_memory(scene, args.samples, args.workers)
    client = None
    if args.scheduler:
        try:
            import distributed
        except ImportError:
            raise UsageError("--scheduler needs dask.distributed: pip install 'chainsplit[dask]'") from None
        try:
            client = distributed.Client(args.scheduler, timeout="10s")
        except (OSError, TimeoutError) as e:
            raise UsageError(f"--scheduler {args.scheduler}: cannot reach the dask scheduler ({e})") from None
    try:
        res = run(scene, args.samples, seed=args.seed, workers=args.workers, out=out,
                  resume=args.resume, progress=not args.json,
                  executor=client.get_executor() if client else None)
    except ValueError as e:
        raise UsageError(str(e)) from None
    except WorkerLost as e:
        print(f"chainsplit simulate: {e}", file=sys.stderr)
        return 1
    finally:
        if client:
            client.close()
    for i, why in sorted((res.recomputed or {}).items()):
        print(f"chainsplit simulate: --resume: chunk {i} was recomputed from its seed: {why}", file=sys.stderr)
    summary = json.loads((out / "run.json").read_text())
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    st = summary.get("bottom_integral_stats", {})
    print(f"scene {scene.name}: {res.samples} samples, seed {res.seed}, {res.wall_seconds:.1f} s wall")
    if "bottom_integral" in summary:
        print(f"  bottom integral = {summary['bottom_integral']:.5f} +- {summary['bottom_integral_error']:.5f}"
              f"  ({'trustworthy' if st.get('trustworthy') else 'NOT trustworthy: ' + '; '.join(st.get('problems', []))})")
    if summary.get("field_self_consistent") in ("no", "undecided"):
        ez, ee = summary["exchange_mean"][-1], summary["exchange_mean_error"][-1]
        why = ("beyond 3 standard errors of zero" if summary["field_self_consistent"] == "no" else
               "too uncertain to say it vanishes")
        print(f"  WARNING: the mean field is not known to be self-consistent: the z exchange (force handed on in "
              f"merges minus received) is {ez:+.4f} +- {ee:.4f}, {why}, so its numbers need not be the mean-field "
              f"equation's (docs/physics.md section 9 lists where this happens)")
    print(f"  largest ledger mismatch {summary['ledger_residual']:.2e}; capped samples {summary['capped_samples']}"
          + (f"; unsettled {summary['unsettled']}" if "unsettled" in summary else ""))
    print(f"  written to {out}/run.json and results.npz")
    return 0


def _stored_run(out: Path) -> dict | None:
    """The meta record of the run saved in ``out`` (None if there is none)."""
    f = out / "chunks" / "meta.json"
    if not f.exists():
        return None
    try:
        meta = json.loads(f.read_text())
    except (ValueError, OSError, UnicodeDecodeError):
        return {}   # garbled: the store reports it with what to do
    return meta if isinstance(meta, dict) else {}


def _differences(old, new, prefix: str = "") -> list[tuple[str, object, object]]:
    """(key, stored value, given value) for every leaf where two scene dicts differ."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in sorted(set(old) | set(new)):
            out += _differences(old.get(k), new.get(k), f"{prefix}.{k}" if prefix else k)
        return out
    return [] if old == new else [(prefix, old, new)]


def _against_stored(args, scene, out: Path):
    """Settle the run's scene, seed and samples against the run stored in ``out``.

    With ``--resume`` a value not given on the command line (the seed, the sample count, the
    scene's settings when no ``--set`` is given) is the stored one; a given value that
    differs is refused, naming the field and both values.  Without ``--resume`` a folder
    that holds another run is refused unless ``--force`` is given.
    """
    from chainsplit.numerics.mc.scene import from_dict

    meta = _stored_run(out)
    if not args.resume:
        if meta is not None and not args.force:
            what = (f" (scene {meta.get('scene', {}).get('name', '?')}, seed {meta.get('seed', '?')}, "
                    f"{meta.get('samples', '?')} samples)") if meta else ""
            raise UsageError(f"--out {out} holds another run{what}: add --resume to finish it, --force to "
                             "overwrite it, or give another --out")
        return scene
    if not meta:
        return scene   # nothing to resume (or a garbled record, reported by the store)
    stored = meta.get("scene", {})
    if not args.set and stored.get("name") == scene.name:
        scene = from_dict(dict(stored), scene.name)   # the stored settings, --set overrides included
    diffs = _differences(stored, scene.to_dict())
    if diffs:
        key, a, b = diffs[0]
        more = f" (and {len(diffs) - 1} more)" if len(diffs) > 1 else ""
        raise UsageError(f"--resume: {out} holds a run with {key} = {a!r}, but this command gives {b!r}{more}; "
                         "give the same settings, or run without --resume into another --out")
    if args.samples is None:
        args.samples = meta.get("samples")
    if args.seed is None:
        args.seed = meta.get("seed")
    elif meta.get("seed") is not None and args.seed != meta["seed"]:
        raise UsageError(f"--resume: {out} holds a run with seed {meta['seed']}, but --seed {args.seed} was given; "
                         "drop --seed to reuse the stored one")
    return scene


def _check_memory(scene, samples: int, workers: int) -> None:
    """Refuse, before any work, a run whose estimated memory exceeds this machine's."""
    from chainsplit.numerics.mc.budget import MemoryBudgetError, check_memory
    try:
        check_memory(scene, samples, workers)
    except MemoryBudgetError as e:
        raise UsageError(str(e)) from None


# check ----------------------------------------------------------------------
def cmd_check(args) -> int:
    from chainsplit.paper_checks.common import count
    from chainsplit.paper_checks.report import run_all

    out = _out_dir(args.out)
    say = (lambda m: print(m, file=sys.stderr)) if args.json else print
    checks = run_all(quick=not args.full, out=out, progress=say)
    if args.json:
        print(json.dumps({"checks": [c.to_dict() for c in checks]}, indent=2, default=str))
    else:
        print(f"{count(checks)}; report in {out / 'report.md'}")
    return 0


# transport ------------------------------------------------------------------
def _transport_scene(args):
    from chainsplit.numerics.mc.scene import SceneError, load

    try:
        return load(args.scene, args.set)
    except SceneError as e:
        raise UsageError(str(e)) from None


def cmd_transport(args) -> int:
    from chainsplit.numerics.mc.scene import SceneError
    from chainsplit.numerics.transport.slab import SupercriticalError
    from chainsplit.numerics.transport.solve import transport

    scene = _transport_scene(args)
    if scene.medium.kind == "mean-field":
        return _transport_mean_field(scene, args)
    try:
        res = transport(scene, angles=args.angles, cells=args.cells, extrapolate=args.extrapolate)
    except (SceneError, SupercriticalError) as e:
        raise UsageError(str(e)) from None
    rec = res.summary()
    if args.json:
        print(json.dumps(rec, indent=2))
        return 0
    print(f"scene {scene.name}: deterministic solution ({res.angles} angles, {res.cells} depth cells) in "
          f"{res.wall_seconds:.2f} s")
    print(f"  bottom integral = {rec['bottom_integral']:.8g}; sigma_xx/sigma_zz in the middle fifth = "
          f"{rec['stress_ratio_mid']:.8g}")
    ledger = "n/a (the kernel does not balance forces)" if res.ledger_residual is None else \
        f"{res.ledger_residual:.1e}"
    print(f"  multiplication eigenvalue k = {res.k:.8g}; ledger mismatch {ledger}")
    return 0


def _transport_mean_field(scene, args) -> int:
    """The nonlinear mean-field equation, solved deterministically: the laterally uniform
    layer (periodic sides, uniform load), or the 2-D box under the scene's source."""
    from chainsplit.numerics.transport.merging import MergeGrid, solve_scene, solve_scene_extrapolated
    from chainsplit.numerics.transport.solve import is_slab
    if not is_slab(scene) and scene.geometry.dim == 2:
        return _transport_mean_field_box(scene, args)
    if args.cells is not None:
        raise UsageError("--cells is for the linear solver; the mean-field solver's depth cells are lambda/4 "
                         "(--angles sets its number of angles: in 2-D an odd integer >= 9, in 3-D the polar "
                         "nodes, an integer in [5, 97])")
    ext = None
    try:
        if scene.geometry.dim == 3:   # polar nodes of a layer symmetric about the vertical
            from chainsplit.numerics.transport.merging3d import SphereGrid, solve_scene_3d, solve_scene_3d_extrapolated
            grid = SphereGrid(n_polar=args.angles) if args.angles is not None else SphereGrid()
            solve, solve_ext = solve_scene_3d, solve_scene_3d_extrapolated
        else:
            grid = MergeGrid(n_theta=args.angles) if args.angles is not None else MergeGrid()
            solve, solve_ext = solve_scene, solve_scene_extrapolated
        if getattr(args, "extrapolate", False):
            res, ext = solve_ext(scene, grid)
        else:
            res = solve(scene, grid)
    except ValueError as e:
        raise UsageError(str(e)) from None
    rec = res.summary()
    if ext is not None:
        rec["extrapolated"] = {k: (v if k == "grids" else {"value": v.value, "error": v.error, "order": v.order})
                               for k, v in ext.items()}
    if args.json:
        print(json.dumps(rec, indent=2))
        return 0
    print(f"scene {scene.name}: mean-field equation solved deterministically ({res.z.size} depth cells, "
          f"{res.passes} passes) in {res.seconds:.1f} s")
    if not res.converged:
        print(f"  NOT CONVERGED after {res.passes} passes: last change of mu {res.change:.2g}, forces leaving "
              f"within an estimated {res.force_error:.2g} of their limit")
    print(f"  bottom integral = {rec['bottom_integral']:.6g}; sigma_xx/sigma_zz in the middle fifth = "
          f"{rec['stress_ratio_mid']:.6g}; deepest mu = {res.mu[-2]:.4f}")
    if ext is not None:
        angles = ", ".join(str(g["angles"]) for g in ext["grids"])
        for key in ("stress_ratio_mid", "bottom_integral"):
            e = ext[key]
            print(f"  {key} extrapolated from {angles} angles: {e.value:.6g} +- {e.error:.2g} (order {e.order:.2f})")
    return 0


def _transport_mean_field_box(scene, args) -> int:
    """The mean-field equation in a 2-D box (``numerics.transport.merging_box``)."""
    from dataclasses import replace

    from chainsplit.numerics.transport.merging_box import BOX_GRID, solve_scene_box
    if args.cells is not None or getattr(args, "extrapolate", False):
        raise UsageError("--cells and --extrapolate are not for the mean-field box solver (its cells are lambda/2 "
                         "each way; --angles sets its number of angles, an odd integer >= 9)")
    try:
        grid = BOX_GRID if args.angles is None else replace(BOX_GRID, n_theta=args.angles)
        res = solve_scene_box(scene, grid)
    except ValueError as e:
        raise UsageError(str(e)) from None
    rec = res.summary()
    if args.json:
        print(json.dumps(rec, indent=2))
        return 0
    print(f"scene {scene.name}: mean-field equation solved deterministically in its box ({res.z.size} rows x "
          f"{res.x.size} columns, {res.passes} passes) in {res.seconds:.1f} s"
          + (" (on its right half, with a mirror at the load)" if res.mirrored else ""))
    if not res.converged:
        print(f"  NOT CONVERGED after {res.passes} passes: last change of mu {res.change:.2g}, forces leaving "
              f"within an estimated {res.force_error:.2g} of their limit")
    print(f"  forces leaving per unit load (z): bottom {res.bottom_integral:.5g}, sides {res.side_force:.3g}, top "
          f"{res.top_force:.3g}, dropped {res.dropped_force:.3g}; rms width of the bottom profile on |x| < 3h "
          f"{res.width():.4g}; largest mu {res.mu.max():.3f}")
    return 0


def cmd_critical(args) -> int:
    from chainsplit.numerics.mc.scene import SceneError
    from chainsplit.numerics.transport.solve import critical

    scene = _transport_scene(args)
    try:
        rec = critical(scene, args.vary, angles=args.angles, cells=args.cells, extrapolate=args.extrapolate)
    except (SceneError, ValueError) as e:
        raise UsageError(str(e)) from None
    if args.json:
        print(json.dumps(rec, indent=2))
    else:
        print(f"scene {scene.name}: k = 1 at {args.vary} = {rec['critical_value']:.8g} "
              f"(|k - 1| = {rec['k_tolerance']:.1e}; {rec['wall_seconds']:.2f} s)")
    return 0


# bench ----------------------------------------------------------------------
def cmd_bench(args) -> int:
    out = _out_dir(args.out)
    if args.what == "accuracy":
        from chainsplit.numerics import bench

        rows = bench.accuracy_table(quick=args.quick)
        files = bench.write_report(rows, out)
        tg = bench.targets()
        with open(out / "bench_accuracy.md", "a") as fh:
            fh.write("\n## Speed targets (medians, this run)\n\n| what | seconds |\n|---|---|\n")
            for k, v in tg.items():
                fh.write(f"| {k} | {v:.4g} |\n")
        print((out / "bench_accuracy.md").read_text())
        print("wrote " + ", ".join(str(f) for f in files))
        return 0
    if args.what == "transport":
        from chainsplit.numerics.transport.bench import transport_bench, write_report as write_transport

        files = write_transport(transport_bench(quick=args.quick), out)
        print((out / "bench_transport.md").read_text())
        print("wrote " + ", ".join(str(f) for f in files))
        return 0
    from chainsplit.numerics.mc.bench import mc_bench, write_report

    res = mc_bench(quick=args.quick)
    write_report(res, out / "bench_mc.md")
    print((out / "bench_mc.md").read_text())
    return 0


# reproduce ------------------------------------------------------------------
REPRODUCE_STEPS: list = []  # (name, callable(out_dir) -> str summary); extended below


def _write_derivation(out: Path, dim):
    """derivation[_D<dim>].md, .tex and .json in ``out``; returns (Derivation, suffix)."""
    from chainsplit.theory import derive
    from chainsplit.theory.report import to_json, to_latex, to_markdown

    d = derive(dim)
    suffix = "" if d.dim.free_symbols else f"_D{d.dim}"
    (out / f"derivation{suffix}.md").write_text(to_markdown(d))
    (out / f"derivation{suffix}.tex").write_text(to_latex(d))
    (out / f"derivation{suffix}.json").write_text(to_json(d))
    return d, suffix


def _step_derive(out: Path) -> str:
    for dim in (None, 2, 3):
        _write_derivation(out, dim)
    return "derivation.md/.tex/.json for D, 2, 3"


def _step_plot_nu(out: Path) -> str:
    from chainsplit.paper_checks.fig6_poisson import plot_nu

    files = plot_nu(dims=[2, 3], laws=["symmetric-uniform-angle"], out=out / "fig6_poisson.png")
    return ", ".join(f.name for f in files)


def _step_check(out: Path) -> str:
    from chainsplit.paper_checks.common import count
    from chainsplit.paper_checks.report import run_all

    checks = run_all(quick=True, out=out)
    return f"{count(checks)} (report.md)"


REPRODUCE_STEPS.append(("derive", _step_derive))
REPRODUCE_STEPS.append(("plot-nu", _step_plot_nu))
REPRODUCE_STEPS.append(("check --quick", _step_check))


def cmd_reproduce(args) -> int:
    out = _out_dir(args.out)
    for name, fn in REPRODUCE_STEPS:
        t0 = time.perf_counter()
        summary = fn(out)
        print(f"[{name}] {summary} ({time.perf_counter() - t0:.1f} s)", flush=True)
    print(f"results in {out.resolve()}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from chainsplit import __version__

    p = argparse.ArgumentParser(prog="chainsplit", description=DESCRIPTION, epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"chainsplit {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser("derive", help="regenerate the symbolic derivation")
    d.add_argument("--dim", default="D", help="D (symbolic, default), or an integer >= 2")
    d.add_argument("--out", default=None, help="output folder (default results/)")
    d.add_argument("--json", action="store_true", help="print the results as one JSON object")
    d.set_defaults(func=cmd_derive)

    m = sub.add_parser("moments", help="a0, a2, alpha, beta of a split law by quadrature")
    _add_law_options(m)
    m.set_defaults(func=cmd_moments, show_nu=False)

    n = sub.add_parser("nu", help="the Poisson ratio nu(theta_max) (with the moments)")
    _add_law_options(n)
    n.set_defaults(func=cmd_moments, show_nu=True)

    pn = sub.add_parser("plot-nu", help="the paper's Figure 6: nu against theta_max")
    pn.add_argument("--dims", default="2,3", help="comma-separated dimensions (default 2,3)")
    pn.add_argument("--law", action="append", help="law (repeatable; default symmetric-uniform-angle)")
    pn.add_argument("--out", default="results/fig6_poisson.png", help="PNG path (a PDF is written beside it)")
    pn.set_defaults(func=cmd_plot_nu)

    sm = sub.add_parser("simulate", help="Monte Carlo of a scene (a TOML file or a shipped name)")
    sm.add_argument("scene", help="path to a scene .toml, or fig3, fig4, fig5, annealed, annealed3d")
    sm.add_argument("--samples", type=int, default=None,
                    help="samples (default 100, or the stored run's with --resume)")
    sm.add_argument("--seed", type=int, default=None,
                    help="recorded in the output; drawn if absent (the stored one with --resume)")
    sm.add_argument("--workers", type=int, default=1)
    sm.add_argument("--out", default=None, help="folder (default results/simulate/SCENE)")
    sm.add_argument("--resume", action="store_true",
                    help="finish an interrupted run in --out (its seed, samples and settings are reused)")
    sm.add_argument("--force", action="store_true", help="overwrite another run stored in --out")
    sm.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run the chunks on an existing dask cluster (e.g. tcp://host:8786); the chunks are "
                         "saved by this process, so --out need only be reachable from here")
    sm.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override a scene value (repeatable)")
    sm.add_argument("--json", action="store_true", help="print the run's JSON record")
    sm.set_defaults(func=cmd_simulate)

    for name, helptext, func in (("transport", "solve a scene's annealed medium deterministically (exact transport)",
                                   cmd_transport),
                                  ("critical", "the value of a scene key at which the geometry becomes critical (k = 1)",
                                   cmd_critical)):
        t = sub.add_parser(name, help=helptext)
        t.add_argument("scene", help="path to a scene .toml, or a shipped name (confined, confined3d, ...)")
        if name == "critical":
            t.add_argument("--vary", required=True, metavar="SECTION.KEY",
                           help="the key to vary, e.g. geometry.height; geometry.scale: a box's width and "
                           "height together (the factor is printed)")
        t.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                       help="override a scene value (repeatable)")
        t.add_argument("--angles", type=int, default=None, help="directions (2-D) or Gauss points in mu (3-D); mean-field "
                       "3-D layers: polar nodes")
        t.add_argument("--cells", type=int, default=None, help="depth cells per mean free path (default 40)")
        t.add_argument("--extrapolate", action="store_true",
                       help="2-D slabs: solve with N and 2N angles and extrapolate to N -> infinity; mean-field "
                            "layers: N, 2N - 1 and 4N - 3 angles (3-D: polar nodes), the order measured")
        t.add_argument("--json", action="store_true", help="print one JSON object")
        t.set_defaults(func=func)

    ck = sub.add_parser("check", help="every figure and claim of the paper, and theory vs simulation")
    g = ck.add_mutually_exclusive_group()
    g.add_argument("--quick", action="store_true", help="reduced sample counts (default)")
    g.add_argument("--full", action="store_true", help="the paper's sample counts")
    ck.add_argument("--out", default=None, help="output folder (default results/)")
    ck.add_argument("--json", action="store_true", help="print one JSON object with a list under 'checks'")
    ck.set_defaults(func=cmd_check)

    b = sub.add_parser("bench", help="benchmarks: accuracy against time ('accuracy'), Monte Carlo throughput ('mc')")
    b.add_argument("what", choices=["accuracy", "mc", "transport"], help="which benchmark")
    b.add_argument("--out", default=None, help="output folder (default results/)")
    b.add_argument("--quick", action="store_true", help="fewer repeats")
    b.set_defaults(func=cmd_bench)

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
    except OSError as e:   # a file that cannot be written or read: one line, not a traceback
        where = f"{e.filename}: " if e.filename else ""
        print(f"chainsplit {args.command}: error: {where}{e.strerror or e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
