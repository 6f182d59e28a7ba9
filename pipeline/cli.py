"""Command-line interface: ``python -m pipeline <command>`` (or ``ipp-pipeline``).

Commands
--------
plan     --scenario S.yaml --method M --out R.json   plan and write a verified route
verify   --scenario S.yaml --route R.json           re-check a route, print a JSON report
export   --scenario S.yaml --route R.json --out R.rtz [--format rtz|gpx|kml|geojson|csv|tex]   cruise-plan file
ingest   --input PATH [--variable V] [--date D] --out OUT.nc
stage    NAME                                        run one DVC stage with params.yaml
replan   --scenario S.yaml --out-dir D [--report-dir R] [--stations-per-leg K] [--refit]   simulate the cruise, replanning after each leg

Every failure ends as one ``error: ...`` line on stderr and a documented exit
code (see :data:`EPILOG`; ``--debug`` shows the traceback); no half-written
output is left behind, and cheap checks (output path writable, not a
directory, not an input) run before any planning.
"""
from __future__ import annotations

import argparse
import json
import sys
from contextlib import contextmanager

__all__ = ["main", "EPILOG"]

#: Exit codes (docs/validation.md, "Validation and exit codes").
EXIT_OK = 0            # success
EXIT_ERROR = 1         # bad input, unanswerable problem, OS / decoding / numerical error
EXIT_USAGE = 2         # bad command line (argparse)
EXIT_INFEASIBLE = 3    # the verifier rejected the route (plan, verify, export)
EXIT_INTERNAL = 4      # an unexpected internal error (a bug): rerun with --debug
EXIT_INTERRUPTED = 130  # Ctrl-C / SIGINT


# --------------------------------------------------------------------------- cheap checks first

def _check_output(out: str, inputs: list, flag: str = "--out") -> None:
    """Fail before any work when ``out`` cannot be written or would overwrite an input."""
    from .core.io import check_output_path

    check_output_path(out, [i for i in inputs if i], flag)


@contextmanager
def _writing(flag: str = "--out"):
    """An output that cannot be written is named with its option: ``cannot write --out (reason): PATH``."""
    from .core.io import OutputWriteError

    try:
        yield
    except OutputWriteError as exc:
        raise OutputWriteError(exc.errno, exc.reason, exc.filename, flag) from None


def _emit(text: str) -> None:
    """Print a command's result on stdout; a closed pipe (``verify ... | head``) is not an error.

    The reader has gone, so the rest of the output is dropped (stdout is pointed at
    ``/dev/null``, also for the interpreter's final flush) and the command keeps its
    own exit code.
    """
    import os

    try:
        print(text, flush=True)
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


# --------------------------------------------------------------------------- commands

def _cmd_plan(args) -> int:
    from .stages.params import load_params
    from .planning.registry import PlanningError, check_method, plan
    from .core.routes import write_route
    from .core.scenario import load_scenario

    _check_output(args.out, [args.scenario, args.params])
    check_method(args.method)
    params = load_params(args.params)
    scenario = load_scenario(args.scenario)
    try:
        route = plan(scenario, args.method, params)
    except PlanningError as exc:        # an unanswerable problem: name the file it came from
        raise PlanningError(f"scenario file {args.scenario}, method {args.method!r}: {exc}") from None
    with _writing():
        write_route(args.out, route)
    summary = {k: route[k] for k in ("method", "objective", "length", "budget", "runtime_s", "feasible", "status")}
    _emit(json.dumps(summary))
    if not route["feasible"]:
        print(f"route is infeasible: {', '.join(route['verification']['violations'])}", file=sys.stderr)
        return EXIT_INFEASIBLE
    return EXIT_OK


def _cmd_verify(args) -> int:
    from .core.evaluation import verify_route
    from .core.routes import read_route
    from .core.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    report = verify_route(scenario, read_route(args.route))
    _emit(json.dumps(report, indent=2))
    return EXIT_OK if report["ok"] else EXIT_INFEASIBLE


def _cmd_export(args) -> int:
    from .core.routes import read_route
    from .core.scenario import load_scenario
    from .reporting.export import CruiseSettings, format_for_path, verify_for_export, write_export
    from .stages.params import load_params

    fmt = format_for_path(args.out, args.format)      # --format gpx --out x.geojson: refused before any work
    _check_output(args.out, [args.scenario, args.route])
    params = load_params(args.params)
    settings = CruiseSettings.from_vessel(params.vessel, params.arctic_plan.departure)
    # the one export path: the verifier's verdict and certified fields, never the file's claims
    scenario = load_scenario(args.scenario)
    verified = verify_for_export(read_route(args.route), scenario)
    if not verified.ok and not args.allow_infeasible:
        print(f"error: route {args.route} is rejected by the verifier against {args.scenario} "
              f"({', '.join(verified.violations)}); not exported (--allow-infeasible exports it "
              f"with the verdict in its properties)", file=sys.stderr)
        return EXIT_INFEASIBLE
    with _writing():
        write_export(verified, settings, fmt, args.out)
    if not verified.ok:
        print(f"exported an infeasible route: {', '.join(verified.violations)}", file=sys.stderr)
        return EXIT_INFEASIBLE
    return EXIT_OK


def _cmd_ingest(args) -> int:
    from .arctic.ingest import ingest_command

    _check_output(args.out, [args.input])
    with _writing():
        ingest_command(args.input, variable=args.variable, date=args.date, out=args.out)
    return EXIT_OK


def _cmd_stage(args) -> int:
    from .stages.params import load_params
    from .stages import run_stage

    # the pipeline's resource metrics record DVC's runs (the project's params.yaml);
    # a run with another params file is an experiment and leaves them alone
    run_stage(args.name, load_params(args.params), record=args.params is None)
    return EXIT_OK


def _cmd_replan(args) -> int:
    from pathlib import Path

    from .core.io import check_output_dir
    from .stages.params import load_params
    from .stages.arctic_replan import run_replan

    check_output_dir(args.out_dir, "--out-dir")         # before any work: '' or unwritable fail here
    if args.report_dir is not None:
        check_output_dir(args.report_dir, "--report-dir")
    params = load_params(args.params)
    cfg = params.replan
    upd = {k: v for k, v in (("stations_per_leg", args.stations_per_leg), ("method", args.method)) if v is not None}
    if args.refit:
        upd["refit"] = True
    if upd:
        from .stages.params import params_from_dict

        d = params.model_dump(mode="json")
        d["replan"].update(upd)
        cfg = params_from_dict(d, "replan options").replan
    out = Path(args.out_dir)
    res = run_replan(params.planner(), cfg, Path(args.scenario), out, Path(args.report_dir or out / "report"),
                     out / "replan.json", speed_knots=params.vessel.speed_knots)
    return EXIT_OK if res["executed_verified"] else EXIT_INFEASIBLE


#: The exit codes, as the help text lists them.
EPILOG = """exit codes: 0 ok; 1 bad input or unanswerable problem; 2 bad command line;
3 route rejected by the verifier; 4 internal error (a bug; rerun with --debug); 130 interrupted"""


def build_parser() -> argparse.ArgumentParser:
    from .planning.methods import METHODS

    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show the full traceback of an error")
    p = argparse.ArgumentParser(prog="python -m pipeline", description=__doc__.split("\n")[0],
                                parents=[common], epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)

    q = sub.add_parser("plan", parents=[common], help="plan a route for a scenario")
    q.add_argument("--scenario", required=True)
    q.add_argument("--method", required=True, help=" | ".join(METHODS))
    q.add_argument("--out", required=True)
    q.add_argument("--params", default=None, help="params.yaml (default: the project's)")
    q.set_defaults(func=_cmd_plan)

    q = sub.add_parser("verify", parents=[common], help="verify a route file against its scenario")
    q.add_argument("--scenario", required=True)
    q.add_argument("--route", required=True)
    q.set_defaults(func=_cmd_verify)

    q = sub.add_parser("export", parents=[common],
                       help="write a verified route as a cruise-plan file (RTZ, GPX, KML, GeoJSON, CSV, LaTeX)")
    q.add_argument("--scenario", required=True)
    q.add_argument("--route", required=True)
    q.add_argument("--out", required=True, help="OUT.rtz | OUT.gpx | OUT.kml | OUT.geojson | OUT.csv | OUT.tex")
    q.add_argument("--format", default=None, choices=["rtz", "gpx", "kml", "geojson", "csv", "tex"],
                   help="rtz (ECDIS), gpx (OpenCPN / chart plotter), kml (Google Earth), geojson (GIS), "
                        "csv (station schedule), tex (LaTeX station table); default: from the suffix of --out, "
                        "which must match; ship from params vessel, departure from arctic_plan.departure")
    q.add_argument("--params", default=None, help="params.yaml (default: the project's)")
    q.add_argument("--allow-infeasible", action="store_true",
                   help="export a route the verifier rejects (exit 3; verdict and violations in its properties)")
    q.set_defaults(func=_cmd_export)

    q = sub.add_parser("ingest", parents=[common], help="normalise a sea-ice concentration file")
    q.add_argument("--input", required=True, help="file or glob of files")
    q.add_argument("--variable", default=None)
    q.add_argument("--date", default=None,
                   help="YYYY-MM-DD, YYYY-MM, or a range START:END or START/END of days or months (mean)")
    q.add_argument("--out", required=True)
    q.set_defaults(func=_cmd_ingest)

    q = sub.add_parser("replan", parents=[common], help="simulate the cruise, replanning after every leg")
    q.add_argument("--scenario", required=True, help="an Arctic scenario (meta names truth and importance fields)")
    q.add_argument("--out-dir", required=True, help="plans, executed track, replan.json")
    q.add_argument("--report-dir", default=None, help="tables and figures (default: OUT_DIR/report)")
    q.add_argument("--stations-per-leg", type=int, default=None)
    q.add_argument("--method", default=None, help="planner (default: params replan.method)")
    q.add_argument("--refit", action="store_true", help="re-fit the GP hyperparameters after each leg")
    q.add_argument("--params", default=None)
    q.set_defaults(func=_cmd_replan)

    q = sub.add_parser("stage", parents=[common], help="run one DVC stage")
    q.add_argument("name")
    q.add_argument("--params", default=None)
    q.set_defaults(func=_cmd_stage)
    return p


def classify_error(exc: BaseException) -> tuple[int, str]:
    """Exit code and one-line message for an exception that reached the boundary."""
    import numpy as np

    from .core.errors import USER_ERRORS

    def one(text) -> str:
        return " ".join(str(text).split())

    if isinstance(exc, KeyboardInterrupt):
        return EXIT_INTERRUPTED, "interrupted"
    if isinstance(exc, USER_ERRORS):
        if isinstance(exc, FileNotFoundError) and exc.filename:
            what = exc.strerror if exc.strerror and exc.strerror != "No such file or directory" else "file not found"
            return EXIT_ERROR, f"{what}: {exc.filename}"
        return EXIT_ERROR, one(exc)
    if isinstance(exc, OSError):
        what = exc.strerror or one(exc) or type(exc).__name__
        where = f": {exc.filename}" if exc.filename else ""
        return EXIT_ERROR, f"{what}{where}"
    if isinstance(exc, UnicodeError):
        return EXIT_ERROR, f"cannot decode input: {one(exc)}"
    if isinstance(exc, RecursionError):
        return EXIT_ERROR, "input nested too deeply"
    if isinstance(exc, MemoryError):
        return EXIT_ERROR, "out of memory (the problem is too large for this machine; see the bounds in docs/validation.md)"
    if isinstance(exc, (FloatingPointError, OverflowError, ZeroDivisionError, np.linalg.LinAlgError)):
        return EXIT_ERROR, f"numerical error: {type(exc).__name__}: {one(exc)} (check kernel and coordinate magnitudes)"
    return EXIT_INTERNAL, f"internal error: {type(exc).__name__}: {one(exc)[:300]}; rerun with --debug"


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit code (see :data:`EPILOG`)."""
    from .core import interrupts
    from .core.threads import set_thread_env

    set_thread_env()
    # SIGINT and SIGTERM (``kill``, a scheduler stopping the job) are recorded and raise
    # KeyboardInterrupt; a solver that swallows it cannot turn it into a fallback
    # (pipeline/core/interrupts.py); worker pools are stopped on the way out.
    interrupts.install()
    args = build_parser().parse_args(argv)
    debug = bool(getattr(args, "debug", False))
    try:
        code = args.func(args)
        interrupts.check()              # a signal some layer swallowed still ends as 130
        return code
    except BaseException as exc:  # the one error boundary
        if isinstance(exc, SystemExit):
            raise
        code, msg = classify_error(exc)
        if debug:
            import traceback

            traceback.print_exc()
        print(f"error: {msg}", file=sys.stderr)
        if interrupts.interrupted():
            interrupts.reported()
        return code
