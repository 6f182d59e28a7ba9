"""Command-line interface: ``python -m pipeline <command>`` (or ``ipp-pipeline``).

Commands
--------
plan     --scenario S.yaml --method M --out R.json   plan and write a verified route
verify   --scenario S.yaml --route R.json           re-check a route, print a JSON report
export   --scenario S.yaml --route R.json --out R.geojson [--format geojson|gpx|csv]   cruise plan in lon/lat
ingest   --input PATH [--variable V] [--date D] --out OUT.nc
stage    NAME                                        run one DVC stage with params.yaml

Every error from bad input is one line on stderr and a non-zero exit; no
half-written output is left behind.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

__all__ = ["main"]

#: Exit codes.
EXIT_OK, EXIT_ERROR, EXIT_INFEASIBLE = 0, 1, 3


def _threads_to_one() -> None:
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def _cmd_plan(args) -> int:
    from .stages.params import load_params
    from .planning.registry import plan
    from .core.routes import write_route
    from .core.scenario import load_scenario

    params = load_params(args.params)
    scenario = load_scenario(args.scenario)
    route = plan(scenario, args.method, params)
    write_route(args.out, route)
    summary = {k: route[k] for k in ("method", "objective", "length", "budget", "runtime_s", "feasible", "status")}
    print(json.dumps(summary))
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
    print(json.dumps(report, indent=2))
    return EXIT_OK if report["ok"] else EXIT_INFEASIBLE


def _cmd_export(args) -> int:
    from .core.io import atomic_write_text
    from .core.routes import read_route
    from .reporting.export import export_route
    from .core.scenario import load_scenario
    from .stages.arctic_plan import cruise_settings
    from .stages.params import load_params

    speed, departure = cruise_settings(load_params(args.params))
    text = export_route(read_route(args.route), load_scenario(args.scenario), args.format,
                        speed_knots=speed, departure=departure)
    atomic_write_text(args.out, text)
    return EXIT_OK


def _cmd_ingest(args) -> int:
    from .arctic.ingest import ingest_command

    ingest_command(args.input, variable=args.variable, date=args.date, out=args.out)
    return EXIT_OK


def _cmd_stage(args) -> int:
    from .stages.params import load_params
    from .stages import run_stage

    run_stage(args.name, load_params(args.params))
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m pipeline", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)

    q = sub.add_parser("plan", help="plan a route for a scenario")
    q.add_argument("--scenario", required=True)
    q.add_argument("--method", required=True, help="graph | hierarchical | direct_ipopt | cmaes")
    q.add_argument("--out", required=True)
    q.add_argument("--params", default=None, help="params.yaml (default: the project's)")
    q.set_defaults(func=_cmd_plan)

    q = sub.add_parser("verify", help="verify a route file against its scenario")
    q.add_argument("--scenario", required=True)
    q.add_argument("--route", required=True)
    q.set_defaults(func=_cmd_verify)

    q = sub.add_parser("export", help="write a route as a lon/lat cruise plan (GeoJSON, GPX or CSV)")
    q.add_argument("--scenario", required=True)
    q.add_argument("--route", required=True)
    q.add_argument("--out", required=True, help="OUT.geojson | OUT.gpx | OUT.csv")
    q.add_argument("--format", default="geojson", choices=["geojson", "gpx", "csv"],
                   help="geojson (route + stations), gpx (GPX 1.1 route + waypoints), csv (station list); "
                        "ship speed and departure from params arctic_plan")
    q.add_argument("--params", default=None, help="params.yaml (default: the project's)")
    q.set_defaults(func=_cmd_export)

    q = sub.add_parser("ingest", help="normalise a sea-ice concentration file")
    q.add_argument("--input", required=True, help="file or glob of files")
    q.add_argument("--variable", default=None)
    q.add_argument("--date", default=None, help="YYYY-MM-DD or YYYY-MM-DD:YYYY-MM-DD (mean)")
    q.add_argument("--out", required=True)
    q.set_defaults(func=_cmd_ingest)

    q = sub.add_parser("stage", help="run one DVC stage")
    q.add_argument("name")
    q.add_argument("--params", default=None)
    q.set_defaults(func=_cmd_stage)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit code."""
    _threads_to_one()
    args = build_parser().parse_args(argv)
    from .core.errors import USER_ERRORS

    try:
        return args.func(args)
    except USER_ERRORS as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_ERROR
