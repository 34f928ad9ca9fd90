"""The `uavcoord` command line: plan, fly and view cooperative UAV missions over MAVLink.

Each sub-command lives in its own module ``gcs.cli_<name>`` with ``add_arguments(parser)``
and ``run(args) -> int``; modules are imported lazily so that ``uavcoord plan`` does not
pay for pymavlink or viser.  User mistakes (bad arguments, bad files, a scenario the planner
cannot plan) print one line on stderr and exit with code 2, never a traceback.  Every
floating-point option must be a finite number (:func:`finite_float`); each command checks its
own ranges.  A command with ``--check`` (``demo``, ``run``, ``sim``, ``inject``) checks its
arguments and scenario, says so, and exits without flying (``args._check``).
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys

from gcs.errors import UsageError

__all__ = ["COMMANDS", "UsageParser", "build_parser", "finite_float", "main"]

COMMANDS = {
    "demo": "fly the whole scenario: simulated vehicles, GCS and viewer in one process",
    "plan": "print the healthy coordinated-strike plan of a scenario",
    "surveil": "plan the border surveillance mission for a team (thesis Chapter 4)",
    "sim": "run simulated MAVLink vehicles alone, for any GCS",
    "run": "run the GCS alone, for vehicles elsewhere",
    "export": "write the planned missions as QGroundControl .plan or QGC WPL 110 files",
    "inject": "set a vehicle's parameters at a given time (inject a fault from outside the GCS)",
    "sweep": "run a study's scenarios as Dask tasks and write one Parquet row per run",
    "distributed": "fly the strike with a coordination manager on every vehicle and no GCS (thesis Ch. 3, 5)",
}


class UsageParser(argparse.ArgumentParser):
    """An argument parser whose errors are a :class:`UsageError` naming the program (one line, exit 2)."""

    def error(self, message: str):  # one clear line, exit 2
        raise UsageError(f"{self.prog}: {message}")


def finite_float(text: str) -> float:
    """argparse ``type`` of every float option: a finite number (not nan, not inf)."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return x


def _finite_floats(parser: argparse.ArgumentParser) -> None:
    for action in parser._actions:  # argparse keeps its actions there; `type` may be replaced
        if action.type is float:
            action.type = finite_float


def build_parser() -> argparse.ArgumentParser:
    parser = UsageParser(prog="uavcoord", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=UsageParser)
    sub.required = True
    for name, help_text in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        try:
            mod = importlib.import_module(f"gcs.cli_{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"gcs.cli_{name}":
                raise
            p.set_defaults(_module=None)
            continue
        mod.add_arguments(p)
        _finite_floats(p)
        p.set_defaults(_module=mod)
    return parser


def _no_empty_values(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """``--opt=--`` gives the option ``[]`` instead of a value (argparse of Python 3.11): refuse it."""
    sub = parser._subparsers._group_actions[0].choices[args.command]
    for action in sub._actions:
        value = getattr(args, action.dest, None)
        appends = isinstance(action, argparse._AppendAction)
        if action.option_strings and (isinstance(value, list) and [] in value if appends else value == []):
            raise UsageError(f"uavcoord {args.command}: argument {action.option_strings[-1]}: expected a value, got '--'")


def _parse(argv: list[str] | None) -> argparse.Namespace | int:
    """The parsed arguments, or the exit code of ``--help`` (argparse exits after printing it)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else 0
    _no_empty_values(parser, args)
    return args


def _stacks_on_sigusr1() -> None:
    """``kill -USR1 <pid>`` prints every thread's Python stack to stderr (for a stuck program)."""
    import faulthandler
    import signal

    if hasattr(signal, "SIGUSR1"):
        try:
            faulthandler.register(signal.SIGUSR1, all_threads=True)
        except (RuntimeError, ValueError, OSError):  # no usable stderr
            pass


def main(argv: list[str] | None = None) -> int:
    from planner.errors import PlannerError, ScenarioError, one_line

    _stacks_on_sigusr1()
    try:
        args = _parse(argv)
        if isinstance(args, int):
            return args
        if args._module is None:
            raise UsageError(f"uavcoord {args.command}: not available in this build")
        if getattr(args, "check", False):
            return int(args._check(args) or 0)
        return int(args._module.run(args) or 0)
    except (UsageError, ScenarioError, PlannerError) as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
