"""`uavcoord run`: the GCS flight executive alone, for vehicles elsewhere.

Vehicles may be `uavcoord sim` in another process, or any MAVLink autopilot whose system ids
are the scenario's. The mission is flown by :func:`gcs.runner.fly`.
"""

from __future__ import annotations

import asyncio
import dataclasses
import sys
from pathlib import Path

from gcs.cli_common import add_common_arguments, load, run_options, signing_key_from_file
from gcs.errors import UsageError

__all__ = ["add_arguments", "run"]


DEFAULT_LISTEN = "udpin:0.0.0.0:14550"


def add_arguments(p) -> None:
    add_common_arguments(p)
    p.add_argument("--listen", default=DEFAULT_LISTEN,
                   help="where vehicles reach the GCS: udpin:HOST:PORT (UDP, vehicles send to it) or "
                        f"tcpin:HOST:PORT (a TCP server they connect to) (default {DEFAULT_LISTEN})")
    p.add_argument("--signing-key-file", default=None,
                   help="MAVLink 2 signing: file with 64 hex digits or a passphrase (as `uavcoord sim`); never logged")
    p.add_argument("--connect", action="append", default=[],
                   help="a vehicle or router the GCS reaches itself: udpout:HOST:PORT (UDP) or tcp:HOST:PORT "
                        "(TCP client, e.g. ArduPilot SITL's tcp:127.0.0.1:5760); repeatable (default: none)")
    p.add_argument("--resume", type=Path, default=None, metavar="REPORT",
                   help="go on with an interrupted run's mission (its --report): the vehicles' missions are read "
                        "back and the plan in force is flown on, re-planned only if they no longer fly it")
    p.add_argument("--survey-speedup", type=float, default=None,
                   help="set SIM_SPEEDUP on the vehicles for the surveillance phase (simulators only)")


def run(args) -> int:
    from gcs.links import parse_endpoint

    scenario = load(args)
    for flag, e, listens in [("--listen", args.listen, True), *(("--connect", c, False) for c in args.connect)]:
        try:
            ep = parse_endpoint(e)
        except ValueError as exc:
            raise UsageError(f"{flag}: {exc}") from None
        if ep.mode.listens != listens:
            forms = "udpin:HOST:PORT or tcpin:HOST:PORT" if listens else "udpout:HOST:PORT or tcp:HOST:PORT"
            raise UsageError(f"{flag}: expected {forms}, got {e!r}")
    key = signing_key_from_file(args.signing_key_file) if args.signing_key_file else None
    options = dataclasses.replace(run_options(args, listen=args.listen, connect=args.connect, signing_key=key,
                                              survey_speedup=args.survey_speedup), resume=args.resume)
    from gcs.executive import ExecutiveError
    from gcs.runner import fly

    try:
        asyncio.run(fly(scenario, options))
    except ExecutiveError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        raise UsageError(f"cannot open the link: {exc}") from None
    return 0
