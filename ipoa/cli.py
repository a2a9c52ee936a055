"""The ``ipoa`` command line.

``ipoa plan SCENE.json [-o RESULT.json] [--dt S] [--html FILE]`` plans a scene file and
writes the result file (``docs/scene-format.md``); exit codes: 0 a collision-free plan was
written, 3 none was found (the best attempt is still written), 2 invalid input (one line on
stderr names the field and the value), 1 an internal error.

``ipoa batch SCENES... -o OUT_DIR [--workers N] [--scheduler ADDRESS] [--quiet]`` plans many
scenes (files, folders, JSON-lines files) on every core or a Dask cluster (:mod:`ipoa.batch`);
exit codes: 0 all solved, 3 some unsolved, 2 some invalid, 1 an internal error.

``ipoa demo [--out DIR]`` runs the paper's single-obstacle experiment with both optimisers
and prints the direct move against the plans; ``ipoa robots`` regenerates the URDFs in
``robots/``; ``ipoa verify``, ``ipoa paper`` and ``ipoa bench`` check results, reproduce
the paper's experiments and measure speed.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from .errors import IpoaError

__all__ = ["main", "EXIT_OK", "EXIT_NO_PLAN", "EXIT_INVALID", "EXIT_INTERNAL"]

EXIT_OK = 0
EXIT_INTERNAL = 1
EXIT_INVALID = 2
EXIT_NO_PLAN = 3


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds (got {text!r})") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds (got {text!r})")
    return value


def _positive_count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number (got {text!r})") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be 1 or more (got {text!r})")
    return value


def _as_option(err: IpoaError, option: str) -> IpoaError:
    """An error about a file argument (field ``path``), or about ``dt``, renamed after the
    command-line option that gave it.
    """
    from .errors import InvalidInputError

    if isinstance(err, InvalidInputError) and err.field in ("path", "dt"):
        return err.renamed(option)
    return err


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ipoa",
        description="Collision-free, smooth and efficient arm motions by optimising intermediate points (IPOA).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("plan", help="plan a scene file and write the result file")
    p.add_argument("scene", type=Path, help="scene file (JSON, format 1)")
    p.add_argument("-o", "--output", type=Path, help="result file to write (default: standard output)")
    p.add_argument("--dt", type=_positive_seconds, default=0.01, help="time step of the written trajectory [s] (default 0.01)")
    p.add_argument("--html", type=Path, help="also write a self-contained meshcat preview (HTML)")

    ba = sub.add_parser("batch", help="plan many scenes on every core (or a Dask cluster): one result file a scene, and a summary")
    ba.add_argument("scenes", type=Path, nargs="+", metavar="SCENES", help="scene files, folders of them, or JSON-lines files (one scene a line)")
    ba.add_argument(
        "-o", "--output", type=Path, required=True, metavar="OUT_DIR", help="folder for <scene>.json, summary.json and plan_times.png (created)"
    )
    ba.add_argument("--workers", type=int, help="local worker processes (default: every core)")
    ba.add_argument("--scheduler", metavar="ADDRESS", help='plan on this Dask scheduler instead (tcp://host:8786; pip install "ipoa[distributed]")')
    ba.add_argument("--time-limit", type=_positive_seconds, metavar="S", help="planning budget [s] for every scene that sets no time_limit")
    ba.add_argument("--dt", type=_positive_seconds, default=0.01, help="time step of the written trajectories [s] (default 0.01)")
    ba.add_argument("--quiet", action="store_true", help="no progress bar and no summary lines")

    d = sub.add_parser("demo", help="the paper's single-obstacle experiment: direct move vs planned")
    d.add_argument("--out", type=Path, default=Path("ipoa-demo"), help="folder for the scene, results and previews (default ipoa-demo)")

    r = sub.add_parser("robots", help="regenerate the URDFs of robots/ from their D-H tables")
    r.add_argument("--out", type=Path, help="write them here instead of robots/")

    v = sub.add_parser("verify", help="check a result file against its scene, independently of how it was made")
    v.add_argument("scene", type=Path)
    v.add_argument("result", type=Path)

    pa = sub.add_parser("paper", help="reproduce the paper's four experiments: report, figures, previews")
    pa.add_argument("--out", type=Path, default=Path("ipoa-paper"), help="output folder (default ipoa-paper)")
    pa.add_argument("--quick", action="store_true", help="fewer random scenes (for CI)")

    b = sub.add_parser("bench", help="benchmark plan times and the speed-up over a per-sample Pinocchio + Coal loop")
    b.add_argument("--out", type=Path, default=Path("benchmark.json"), help="JSON file for the numbers (default benchmark.json)")
    b.add_argument("--quick", action="store_true", help="4 scenes per case and seed 0 only (the full run: 12 scenes x seeds 0-1)")
    b.add_argument(
        "--peers",
        action="store_true",
        help='also run the UR5/Panda comparison with OMPL\'s RRT-Connect (needs OMPL: pip install ".[peers]" in a checkout); writes OUT-peers.json',
    )
    b.add_argument(
        "--write-scenes", type=Path, metavar="DIR", help="only write the benchmark's scenes as scene files into DIR (for ipoa batch), then stop"
    )
    b.add_argument(
        "--mbm",
        type=Path,
        metavar="DIR",
        help="also plan the MotionBenchMaker scenes in DIR (<family>_panda-NN.json), with the exact level and with the capsules alone; "
        "writes OUT-mbm.json",
    )
    b.add_argument(
        "--settings",
        action="store_true",
        help="also compare plan time and quality for other CMA-ES settings (about 1.5 minutes more); writes OUT-settings.json",
    )
    b.add_argument(
        "--cmaes-backends",
        action="store_true",
        help="also plan the cases with both CMA-ES back-ends (cma's and ipoa's own) side by side, and time one generation of each; "
        "writes OUT-cmaes-backends.json",
    )
    b.add_argument(
        "--cmaes-seeds",
        type=_positive_count,
        metavar="N",
        help="seeds per scene for --cmaes-backends (default 2, quick 1); 6 tell a 1 %% fitness difference on the UR5 scenes",
    )
    return parser


def _plan(args: argparse.Namespace) -> int:
    from .io.scene import load_scene, write_result
    from .planning.fitness import one_shot, prepare_kernels
    from .planning.planner import plan_with
    from .validation import check_output_path

    for path, option in ((args.output, "--output"), (args.html, "--html")):
        if path is not None:  # refused before planning, not after
            try:
                check_output_path(path, "path")
            except IpoaError as err:
                raise _as_option(err, option) from None
    scene = load_scene(args.scene)
    problem = scene.to_problem()  # what scene.plan() plans
    with one_shot():  # one plan: numba is loaded only if this problem's work pays for it
        prepare_kernels(notify=lambda message: print(f"ipoa: {message}", file=sys.stderr, flush=True), problem=problem)
        plan = plan_with(problem, scene.settings)
    try:
        text = write_result(plan, args.output, dt=args.dt)
    except IpoaError as err:
        raise _as_option(err, "--dt" if getattr(err, "field", "") == "dt" else "--output") from None
    if args.output is None:
        print(text)
    if args.html:
        from .viewer import write_html

        try:
            write_html(plan, args.html)
        except IpoaError as err:
            raise _as_option(err, "--html") from None
    m = plan.metrics
    print(
        f"{'success' if plan.success else 'no plan'}: {plan.message}; fitness {m.fitness:.4g}, "
        f"joint variation {m.joint_variation:.3f} rad, EE path {m.ee_path_length:.3f} m, plan time {m.plan_time_s * 1000:.0f} ms",
        file=sys.stderr,
    )
    return EXIT_OK if plan.success else EXIT_NO_PLAN


def _batch(args: argparse.Namespace) -> int:
    from .batch import format_report, plan_many

    try:
        report = plan_many(
            args.scenes,
            args.output,
            workers=args.workers,
            scheduler=args.scheduler,
            dt=args.dt,
            time_limit=args.time_limit,
            progress=not args.quiet,
        )
    except IpoaError as err:
        names = {"out_dir": "--output", "workers": "--workers", "scheduler": "--scheduler", "time_limit": "--time-limit", "dt": "--dt"}
        raise (err.renamed(names[err.field]) if getattr(err, "field", None) in names else err) from None
    if not args.quiet:
        print(format_report(report), file=sys.stderr)
    return report.exit_code


def _demo(args: argparse.Namespace) -> int:
    from .demo import run_demo

    return EXIT_OK if run_demo(args.out) else EXIT_NO_PLAN


def _robots(args: argparse.Namespace) -> int:
    from .robots.builtin import generate_builtin_robots

    for path in generate_builtin_robots(args.out):
        print(f"wrote {path}")
    return EXIT_OK


def _verify(args: argparse.Namespace) -> int:
    from .verify import verify_files

    verdict = verify_files(args.scene, args.result)
    print(verdict.summary())
    return EXIT_OK if verdict.ok else EXIT_NO_PLAN


def _paper(args: argparse.Namespace) -> int:
    from .experiments.report import run_paper

    report = run_paper(args.out, quick=args.quick)
    print(f"wrote {report}")
    return EXIT_OK


def _bench(args: argparse.Namespace) -> int:
    from .bench import run_benchmark

    if args.write_scenes is not None:
        from .bench import write_scenes

        try:
            paths = write_scenes(args.write_scenes, quick=args.quick)
        except IpoaError as err:
            raise _as_option(err.renamed("path") if getattr(err, "field", "") == "out_dir" else err, "--write-scenes") from None
        print(f"wrote {len(paths)} scene files to {args.write_scenes}")
        return EXIT_OK

    run_benchmark(args.out, quick=args.quick)
    out = Path(args.out)
    if args.settings:
        from .bench import run_settings_benchmark

        run_settings_benchmark(out.with_name(out.stem + "-settings.json"), quick=args.quick)
    if args.cmaes_backends:
        from .bench import run_cmaes_backends_benchmark

        run_cmaes_backends_benchmark(out.with_name(out.stem + "-cmaes-backends.json"), quick=args.quick, seeds=args.cmaes_seeds)
    if args.mbm is not None:
        from .bench import run_mbm_benchmark

        run_mbm_benchmark(args.mbm, out.with_name(out.stem + "-mbm.json"), per_family=2 if args.quick else None)
    if args.peers:
        from .peers import OMPL_MISSING, ompl_available, run_peer_benchmark

        if not ompl_available():
            print(OMPL_MISSING, file=sys.stderr)
            return 1
        run_peer_benchmark(n_scenes=4 if args.quick else 20, out=out.with_name(out.stem + "-peers.json"))
    return EXIT_OK


_COMMANDS = {"plan": _plan, "batch": _batch, "demo": _demo, "robots": _robots, "verify": _verify, "paper": _paper, "bench": _bench}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    args = _parser().parse_args(argv)
    try:
        return _COMMANDS[args.command](args)
    except IpoaError as err:  # bad input of any kind: one line, exit 2
        print(f"ipoa: error: {err}", file=sys.stderr)
        return EXIT_INVALID
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # the reader went away (e.g. `ipoa demo | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except Exception as err:  # an internal error: say so in one line, keep the exit code distinct
        print(f"ipoa: internal error: {type(err).__name__}: {err} (please report this)", file=sys.stderr)
        if "IPOA_DEBUG" in os.environ:
            raise
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
