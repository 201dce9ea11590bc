"""The command line: `python -m lesson trace SCENE.json` and `python -m lesson report`.

    python -m lesson trace examples/exercise4.json            # the table, 4 decimals
    python -m lesson trace examples/exercise4.json --json     # machine-readable
    python -m lesson trace exercise6                          # a scene shipped with lesson
    python -m lesson report --quick                           # error against run time

Bad input (a malformed scene, a zero direction) is one line on stderr and exit
status 2.
"""

import argparse
import json
import sys
from importlib.resources import files
from pathlib import Path

from ._validate import InputError


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m lesson", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    trace = sub.add_parser("trace", help="trace the ray of a scene file and print its bounces")
    trace.add_argument("scene", help="a scene JSON file, or the name of a shipped example "
                                     "(exercise4, exercise6)")
    trace.add_argument("--json", action="store_true", help="print JSON instead of a table")
    trace.add_argument("--digits", type=int, default=4, help="decimals in the table (default 4)")
    trace.add_argument("--max-bounces", type=int, default=None,
                       help="override the scene's max_bounces")
    report = sub.add_parser("report", help="error against run time of every method")
    try:
        from . import report as report_module
    except ImportError:  # the numerics report is optional
        report_module = None
    if report_module is not None:
        report_module.add_arguments(report)
    args = parser.parse_args(argv)
    try:
        if args.command == "trace":
            return _trace(args)
        if report_module is None:
            raise InputError("the report is not available in this version")
        return report_module.run(args)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


def _trace(args):
    from .scenefile import load_scene

    path = Path(args.scene)
    if not path.exists() and not path.suffix:
        shipped = files("lesson") / "examples" / f"{args.scene}.json"
        if shipped.is_file():
            path = shipped
    scene, p0, v0, max_bounces = load_scene(path)
    if args.max_bounces is not None:
        max_bounces = args.max_bounces
    result = scene.trace(p0, v0, max_bounces=max_bounces)
    if args.json:
        json.dump({
            "p0": result.p0.tolist(), "v0": result.v0.tolist(), "bounces": len(result),
            "events": [
                {"index": int(j), "event": e, "point": p.tolist(), "direction": v.tolist()}
                for p, v, j, e in zip(result.points, result.directions, result.hits,
                                      result.events)],
        }, sys.stdout, indent=2)
        print()
    else:
        print(f"{len(result)} bounce(s); object k is the k-th in the file")
        print(result.table(args.digits))
    return 0
