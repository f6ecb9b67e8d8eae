"""The ``tora-cosim`` command line: thin subcommands over the library.

Errors in what the user gave (files, names, values) print one line and exit 2; a
failure during a run names the instance, time and status, keeps the rows written so
far and exits 1; Ctrl-C exits 130 with the rows so far.  ``--debug`` shows tracebacks.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from pathlib import Path
from typing import Callable, Sequence

from .. import __version__, startup_gc
from ..literals import integer_option, real_option
from ..protocol import ALGORITHMS, MasterError, OutputFailed, StepFailed
from ..stopping import STOP_SIGNALS, STOP_SIGNALS_RECEIVED, UNANSWERED_STOPS, quiet_finalizers, quiet_swallowed_stops
from .constants import DEFAULT_BUILD_DIR, DEFAULT_STOP_TIME
from .renamed_environment import adopt_renamed_variables

__all__ = ["main"]

EXIT_USAGE = 2
EXIT_FAILED = 1
EXIT_INTERRUPTED = 130


def _add_build(sub) -> None:
    p = sub.add_parser("build", help="build the FMUs (pythonfmu, and native with a C compiler), the system files "
                                     "and the closed loops as one FMU each")
    p.add_argument("--out", type=Path, default=DEFAULT_BUILD_DIR, help="output folder (default: out/)")
    p.add_argument("--cross-check", type=Path, metavar="DIR",
                   help="also write the FMI cross-check layout (DIR/fmus/2.0/cs/linux64/tora-cosim/...)")
    p.add_argument("--platforms", metavar="LIST",
                   help="comma-separated platforms the native FMUs must have (x86_64-linux, x86_64-windows, "
                        "aarch64-linux; or linux64, win64); a missing compiler is an error.  Default: every "
                        "platform whose compiler is on this machine")
    p.set_defaults(handler=_build)


def _build(args) -> int:
    from ..compilers import CompilerError, select_platforms
    from .system import build_products, platform_lines

    try:
        required = [name.strip() for name in args.platforms.split(",") if name.strip()] if args.platforms else None
        choice = select_platforms(required)
    except CompilerError as error:
        return _report(args, EXIT_USAGE, f"error: {error}")
    try:
        products = build_products(args.out, choice.targets)
    except BaseException as error:  # an interruption, in the build's own words (not a run's "rows are kept")
        interruption = _interruption_behind(error)
        if interruption is None:
            raise
        reason = f" ({interruption})" if str(interruption) else ""
        return _report(args, EXIT_INTERRUPTED, f"interrupted{reason}: the build in {args.out} was not completed; "
                                               "nothing half-written is left")
    for path in products:
        print(path)
    for line in platform_lines(products, choice.skipped):
        print(line)
    if args.cross_check is not None:
        from .crosscheck import write_cross_check_repository

        for folder in write_cross_check_repository(args.out, args.cross_check):
            print(folder)
    return 0


def _interruption_behind(error: BaseException) -> KeyboardInterrupt | None:
    """The KeyboardInterrupt that is, or caused, this exception (a library's clean-up
    can fail with another error, e.g. a closed descriptor, while the interrupt unwinds)."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return error
        seen.add(id(error))
        error = error.__context__
    return None


def _add_run(sub) -> None:
    p = sub.add_parser("run", help="co-simulate a system (default: the built ToraClosedLoop)",
                       description="Co-simulate an SSP system and stream the results to a CSV file.",
                       epilog=RUN_EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--system", type=Path, help="SSP file, or 'native' for the all-native ToraClosedLoopNative.ssp, 'sensed' / 'sensed-native' for the sensed loops (default: ToraClosedLoop.ssp; the robustness study: sensed-native; all built on first use in the user cache)")
    p.add_argument("--stop-time", type=real_option("--stop-time"), default=None,
                   help="stop time in s (default: the SSP's, else 30)")
    p.add_argument("--step-size", type=real_option("--step-size"), default=None,
                   help="communication step in s (default: the SSP's, else 0.001)")
    p.add_argument("--algorithm", choices=ALGORITHMS, default="gauss-seidel", help="coupling (default: gauss-seidel)")
    p.add_argument(
        "--set",
        dest="assignments",
        action="append",
        default=[],
        metavar="INSTANCE.VARIABLE=VALUE",
        help="start value or parameter, before initialization (repeatable; booleans as true/false)",
    )
    p.add_argument("--parameter-set", help="apply a named parameter set of the SSP (e.g. jacobi)")
    p.add_argument("--plant", type=Path, help="replace the plant instance by this FMU")
    p.add_argument("--controller", type=Path, help="replace the controller instance by this FMU")
    p.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="SRC.OUTPUT=DST.INPUT",
        help="add or re-route a connection, e.g. plant.beam_angle=controller.q1 (repeatable)",
    )
    p.add_argument(
        "--unconnected",
        action="append",
        default=[],
        metavar="DST.INPUT",
        help="leave an input unconnected (it keeps its start value), e.g. controller.ddq1 (repeatable)",
    )
    p.add_argument("--output", type=Path, default=Path("results/run.csv"), help="result CSV (default: results/run.csv)")
    p.add_argument("--output-interval", type=real_option("--output-interval"), default=None,
                   help="write a row every this many seconds (a whole number of steps; default: every step)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar even on a terminal")
    p.set_defaults(handler=_run)


def _run(args) -> int:
    from .run import run_and_summarize

    replace = {name: path for name, path in (("plant", args.plant), ("controller", args.controller)) if path}
    print(run_and_summarize(
        args.system, output=args.output, parameters=_assignments(args), replace=replace, connect=args.connect,
        unconnected=args.unconnected, stop_time=args.stop_time, step_size=args.step_size, algorithm=args.algorithm,
        parameter_set=args.parameter_set, output_interval=args.output_interval, progress=not args.no_progress,
    ))
    return 0


def _assignments(args) -> dict[str, str]:
    from ..session import parse_assignment

    return dict(parse_assignment(text) for text in args.assignments)


def _add_reproduce(sub) -> None:
    p = sub.add_parser("reproduce", help="the paper's experiment: non-adaptive vs adaptive, figures and metrics")
    p.add_argument("--out", type=Path, default=Path("results"), help="output folder (default: results/)")
    p.add_argument("--stop-time", type=real_option("--stop-time"), default=None,
                   help=f"stop time in s (default: {DEFAULT_STOP_TIME:g}; for the stability map: its own, shorter)")
    p.add_argument("--system", type=Path, help="SSP file, or 'native' for the all-native ToraClosedLoopNative.ssp, 'sensed' / 'sensed-native' for the sensed loops (default: ToraClosedLoop.ssp; the robustness study: sensed-native; all built on first use in the user cache)")
    p.add_argument("--set", dest="assignments", action="append", default=[], metavar="INSTANCE.VARIABLE=VALUE",
                   help="change every run, on top of the scenario's nominal motions (repeatable)")
    p.add_argument("--scenario", help="run only this scenario (default: all; see docs/design.md section 5)")
    p.add_argument("--stability-map", action="store_true",
                   help="instead: the stability map, a grid of Ac x model-error factor run on Dask")
    p.add_argument("--map-axis", type=integer_option("--map-axis"), default=2,
                   help="axis whose Ac the map varies (default: 2)")
    p.add_argument("--map-gains", default=None, metavar="START:STOP:COUNT",
                   help="Ac values of the map (negative: write --map-gains=-3:-0.5:6)")
    p.add_argument("--map-factors", default=None, metavar="START:STOP:COUNT",
                   help="model-error factors of the map (approximate = factor x exact parameters)")
    p.add_argument("--robustness", action="store_true",
                   help="instead: the sensor-noise study (noise sigma x mode x response x seed, and remedies) on Dask")
    p.add_argument("--noise-sigmas", default=None, metavar="S1,S2,...",
                   help="sigma values of the robustness study in rad/s2 (default: 1e-3 .. 10, two per decade)")
    p.add_argument("--noise-seeds", type=integer_option("--noise-seeds"), default=None,
                   help="sensor seeds per point of the robustness study (default: 3)")
    p.add_argument("--workers", type=integer_option("--workers"), default=None,
                   help="Dask workers of the map or the robustness study (default: one per core)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar even on a terminal")
    p.set_defaults(handler=_reproduce)


def _reproduce(args) -> int:
    if args.robustness:
        from .noise_study import DEFAULT_SEEDS, DEFAULT_SIGMAS, STUDY_SCENARIO, robustness_study_and_report, sigma_list

        print(robustness_study_and_report(
            args.out, system=args.system, stop_time=args.stop_time, workers=args.workers,
            scenario=args.scenario or STUDY_SCENARIO, parameters=_assignments(args),
            sigmas=DEFAULT_SIGMAS if args.noise_sigmas is None else sigma_list(args.noise_sigmas),
            seeds=DEFAULT_SEEDS if args.noise_seeds is None else args.noise_seeds,
        ))
        return 0
    if args.stability_map:
        from .stability import stability_map_and_report

        print(stability_map_and_report(
            args.out, system=args.system, axis=args.map_axis, gains=args.map_gains, factors=args.map_factors,
            stop_time=args.stop_time, workers=args.workers, scenario=args.scenario or "independent",
            parameters=_assignments(args), progress=not args.no_progress,
        ))
        return 0
    from .reproduce import reproduce_and_report

    stop_time = DEFAULT_STOP_TIME if args.stop_time is None else args.stop_time
    print(reproduce_and_report(args.out, stop_time, args.system, _assignments(args),
                               progress=not args.no_progress, scenario=args.scenario))
    return 0


def _add_check(sub) -> None:
    p = sub.add_parser("check", help="compare a result CSV with reference results; exit 1 if it differs")
    p.add_argument("result", type=Path, help="result CSV of 'tora-cosim run', or of one FMU under 'fmpy simulate'")
    p.add_argument("--reference", type=Path, action="append", default=[],
                   help="reference CSV (repeatable; default: the committed reference sets, see --model)")
    p.add_argument("--model", help="whose committed set: e.g. ToraClosedLoop for a Jacobi run or the closed-loop "
                                   "FMU (default: the blocks of the default system; for one FMU's result, that FMU)")
    p.add_argument("--scenario", help="committed scenario (default: from the result's qN columns)")
    p.add_argument("--mode", help="adaptive or non_adaptive (default: from the result's adaptivity_on)")
    p.add_argument("--instance", help="instance whose variables the reference names (default: from <Model>_ref.csv)")
    p.add_argument("--atol", type=real_option("--atol"), default=1e-6, help="strict absolute tolerance (default: 1e-6)")
    p.add_argument("--rtol", type=real_option("--rtol"), default=0.0,
                   help="strict tolerance relative to each signal's max |reference| (default: 0)")
    p.add_argument("--overlap", action="store_true",
                   help="compare a shorter run on the part of the references it covers (a smoke check)")
    p.set_defaults(handler=_check)


def _check(args) -> int:
    from .reference_check import check_against_references

    selection = {"model": args.model, "scenario": args.scenario, "mode": args.mode}
    text, passed = check_against_references(args.result, args.reference, args.instance, args.atol, args.rtol, selection,
                                            args.overlap)
    print(text)
    return 0 if passed else EXIT_FAILED


def _add_references(sub) -> None:
    p = sub.add_parser("references", help="regenerate the committed reference sets (source checkout)")
    p.add_argument("--fmus-dir", type=Path, default=None, help="folder of the FMU sources (default: the fmus package)")
    p.add_argument("--build-dir", type=Path, help="folder of built FMUs and ToraClosedLoop.ssp (default: a fresh build in out/)")
    p.set_defaults(handler=_references)


def _references(args) -> int:
    from .references import regenerate_references

    for path in regenerate_references(args.build_dir, args.fmus_dir):
        print(path)
    print("rebuild the FMUs ('tora-cosim build') to ship the new references inside them")
    return 0


def _add_plot(sub) -> None:
    p = sub.add_parser("plot", help="draw a result CSV (of 'run', 'reproduce' or 'fmpy simulate') to PNG or PDF")
    p.add_argument("result", type=Path, help="result CSV")
    p.add_argument("--columns", nargs="+", default=[], metavar="COLUMN",
                   help="columns to draw, one panel each (instance.variable, or a variable name only one column has;"
                        " default for a TORA run: q1..q3 with their nominals, and Q1)")
    p.add_argument("--out", type=Path, default=None, help="FILE.png or FILE.pdf (default: the CSV's name with .png)")
    p.set_defaults(handler=_plot)


def _plot(args) -> int:
    from .plot import plot_result

    print(plot_result(args.result, args.columns, args.out))
    return 0


def _add_sweep(sub) -> None:
    from .sweep.command import add_subcommand

    add_subcommand(sub)


COMMANDS: list[Callable] = [_add_build, _add_run, _add_reproduce, _add_check, _add_references, _add_plot, _add_sweep]


RUN_EXAMPLES = """\
examples:
  tora-cosim run                                     the default system, 30 s, into results/run.csv
  tora-cosim run --stop-time 5 --output results/smoke.csv
  tora-cosim run --set controller.adaptive=false --set plant.m=2.2
  tora-cosim run --algorithm jacobi --parameter-set jacobi
  tora-cosim run --system my.ssp --plant other/ToraPlant.fmu --connect plant.beam_angle=controller.q1

Exit status: 0 done, 1 the run failed (an FMU's error, or the result file could not be
written), 2 bad input, 130 interrupted (Ctrl-C, SIGTERM, SIGHUP); rows so far are kept.
"""

def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tora-cosim",
        description="SSGFPT adaptive control of an underactuated TORA as FMI 2.0 co-simulation.",
    )
    parser.add_argument("--version", action="version", version=f"tora-cosim {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks and the FMUs' debug log")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in COMMANDS:
        add(sub)
    for subparser in sub.choices.values():  # --debug before or after the subcommand
        subparser.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                               help="show tracebacks and the FMUs' debug log")
    return parser


def _parse(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> argparse.Namespace:
    """Parse; an unknown option gets the subcommand's usage and a "did you mean"."""
    import difflib

    args, unknown = parser.parse_known_args(argv)
    if not unknown:
        return args
    subparser = _subparsers(parser).get(getattr(args, "command", None), parser)
    options = [o for action in subparser._actions for o in action.option_strings if o.startswith("--")]
    hints = []
    for word in unknown:
        close = difflib.get_close_matches(word.split("=", 1)[0], options, n=1) if word.startswith("-") else []
        hints.append(f"{word} (did you mean {close[0]}?)" if close else word)
    subparser.error(f"unrecognized arguments: {' '.join(hints)}")
    raise AssertionError("unreachable")  # pragma: no cover - error() exits


def _subparsers(parser: argparse.ArgumentParser) -> dict:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _interrupt(number, frame) -> None:
    STOP_SIGNALS_RECEIVED.append(number)
    UNANSWERED_STOPS.append(number)  # until the command ends: library code may swallow the exception
    raise KeyboardInterrupt(f"stopped by signal {signal.Signals(number).name}")


def main(argv: Sequence[str] | None = None) -> int:
    """The command; SIGINT, SIGTERM and SIGHUP stop it with a KeyboardInterrupt that the
    work cleans up after.  The console script (:mod:`.entry`) handles them before this
    module is imported and again after this returns."""
    STOP_SIGNALS_RECEIVED.clear()
    UNANSWERED_STOPS.clear()
    adopt_renamed_variables()
    previous = {number: signal.signal(number, _interrupt) for number in STOP_SIGNALS}
    startup_gc.defer()  # while the command imports what it needs (see orchestrator.startup_gc)
    try:
        with quiet_swallowed_stops():
            return _main(argv)
    except KeyboardInterrupt as interruption:  # before the arguments were understood
        reason = f" ({interruption})" if str(interruption) else ""
        quiet_finalizers()
        print(f"tora-cosim: interrupted{reason}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception:  # e.g. numpy's import, which turns a KeyboardInterrupt into an ImportError
        if not STOP_SIGNALS_RECEIVED:
            raise
        quiet_finalizers()
        print(f"tora-cosim: interrupted ({_stopped_by()})", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        UNANSWERED_STOPS.clear()
        startup_gc.resume(freeze=False)
        for number, handler in previous.items():
            signal.signal(number, handler)


def _stopped_by() -> str:
    return f"stopped by signal {signal.Signals(STOP_SIGNALS_RECEIVED[0]).name}"


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    try:
        args = _parse(parser, argv)
    except MasterError as error:  # a malformed number in an option (orchestrator.literals)
        debug = argparse.Namespace(debug="--debug" in (sys.argv[1:] if argv is None else argv))
        return _report(debug, EXIT_USAGE, f"error: {error}")
    if not getattr(args, "resumes_collection", False):  # the sweep resumes it before its cluster starts
        startup_gc.resume()
    # The CLI shows the FMUs' messages through the FMI log itself (see fmus/toolkit/pythonfmu_runtime.py).
    os.environ.setdefault("TORA_COSIM_FMU_STDERR", "0")
    logging.basicConfig(
        level=logging.DEBUG if args.debug else logging.WARNING,
        format="%(levelname)s %(message)s",
        stream=sys.stderr,
    )
    try:
        code = args.handler(args)
    except KeyboardInterrupt as interruption:
        return _interrupted(args, str(interruption))
    except Exception as error:
        if STOP_SIGNALS_RECEIVED:  # a KeyboardInterrupt that surfaced as another error (an import, an FMU)
            return _interrupted(args, _stopped_by())
        return _failed(args, error)
    if code == 0 and STOP_SIGNALS_RECEIVED:  # a stop that library code swallowed (caught as another error)
        return _interrupted(args, _stopped_by())
    return code


def _interrupted(args, reason: str) -> int:
    return _report(args, EXIT_INTERRUPTED,
                   f"interrupted{f' ({reason})' if reason else ''}; rows up to the interruption are kept")


def _failed(args, error: Exception) -> int:
    """The one line (and exit code) for what the command raised."""
    if isinstance(error, (MasterError, _build_error())):
        return _report(args, EXIT_USAGE, f"error: {error}")
    if isinstance(error, StepFailed):
        return _report(args, EXIT_FAILED, f"run failed: {error}; rows up to the failure are kept")
    if isinstance(error, OutputFailed):
        return _report(args, EXIT_FAILED, f"cannot write the results: {error}")
    if isinstance(error, OSError):  # a file or folder the user named: unwritable, missing, full
        where = f"{error.filename}: " if error.filename else ""
        return _report(args, EXIT_USAGE, f"error: {where}{error.strerror or error}")
    # a defect: still one line, the traceback with --debug
    return _report(args, EXIT_FAILED, f"internal error: {type(error).__name__}: {error} (--debug shows where)")


def _build_error() -> type[Exception]:
    """fmus' build error, imported only when a command failed (the module costs every
    command's start 30 ms)."""
    from fmus.toolkit.pythonfmu_compat import FmuBuildError

    return FmuBuildError


def _report(args, code: int, message: str) -> int:
    """One line on stderr (with ``--debug`` the traceback first); the exit code."""
    if code == EXIT_INTERRUPTED and not args.debug:
        quiet_finalizers()  # before the interrupted work's frames (and what they held) are freed
    if args.debug:
        import traceback

        traceback.print_exc()
    print(f"tora-cosim: {' '.join(message.split())}", file=sys.stderr)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
