"""`uavcoord demo`: the main job. The scenario's simulated vehicles (mavlink_sim, in this
process, real sockets, by default UDP on loopback), the GCS flight executive and the viewer fly the
whole scenario: healthy plan, faults, re-plans, allocation, strike, surveillance. ``--link`` says how
the GCS and the vehicles are linked (udpin, tcpin, udpout or tcp, :mod:`gcs.demo_link`).
``--architecture distributed`` flies ``uavcoord distributed``'s team instead (gcs.demo_architecture)."""

from __future__ import annotations

import asyncio
import dataclasses
import secrets
import sys

from gcs.cli_common import add_common_arguments, load, run_options
from gcs.console_log import make_console
from gcs.errors import UsageError

__all__ = ["add_arguments", "run", "run_demo"]

DT_S, DT_FAST_S, FAST_SPEEDUP = 0.1, 0.2, 200.0  # simulator step (s) below / above this speed-up


def add_arguments(p) -> None:
    add_common_arguments(p)
    p.add_argument("--signing", action="store_true",
                   help="MAVLink 2 signing between the GCS and the vehicles (a fresh in-process key)")
    p.add_argument("--speedup", type=float, default=20.0,
                   help="simulated seconds per wall second during the strike (default 20)")
    p.add_argument("--survey-speedup", type=float, default=1000.0,
                   help="speed-up of the (hours long) surveillance phase (default 1000)")
    p.add_argument("--link", default=None, metavar="LINK",
                   help="the link between the GCS and the vehicles, as the GCS sees it: udpin:HOST:PORT (the GCS "
                        "listens on UDP, the vehicles send to it), tcpin:HOST:PORT (the GCS listens on TCP, the "
                        "vehicles connect), udpout:HOST:PORT (vehicle i listens on UDP PORT+i, the GCS sends to it), "
                        "tcp:HOST:PORT (the vehicles' TCP server, the GCS connects); PORT 0 where the GCS listens is "
                        "a free port (default udpin:127.0.0.1:0, or --gcs-port's)")
    p.add_argument("--gcs-port", type=int, default=None, metavar="PORT",
                   help="the GCS's UDP port of the default link, the same as --link udpin:127.0.0.1:PORT "
                        "(default: a free one)")
    p.add_argument("--lockstep", action="store_true",
                   help="deterministic: the simulated vehicles and the GCS's decisions in simulated time only, "
                        "no sockets, no view; the same scenario and options give the same report, bit for bit")
    p.add_argument("--silent-faults", action="store_true",
                   help="the vehicles' faults change what they can fly without announcing it (as ArduPlane's "
                        "SIM_ENGINE_MUL): the GCS must detect them from the telemetry")
    from gcs.demo_architecture import add_arguments as add_architecture_arguments

    add_architecture_arguments(p)  # last: it records the defaults of every option above
    p.set_defaults(_check=check)  # --check: the link options, then the architecture's check


async def run_demo(scenario, args, *, on_ready=None):
    """Start the simulator, fly the scenario, stop the simulator; returns the mission record."""
    from gcs.fleet import sim_configs, sim_faults, sim_threats
    from gcs.runner import fly
    from mavlink_sim.simulator import Simulator

    key = secrets.token_bytes(32) if args.signing else None  # in-process: shared by both ends, never printed
    configs = sim_configs(scenario)
    link = checked_link(args, len(configs))
    if args.silent_faults:
        configs = [dataclasses.replace(c, silent_faults=True) for c in configs]
    # the vehicles wait at their starting state (simulated time stopped) until their missions have
    # started, so the initial plan is made from that state, as `uavcoord plan` makes it
    try:
        sim = Simulator(configs, speedup=0.0, faults=sim_faults(scenario), signing_key=key,
                        threats=sim_threats(scenario), **link.simulator)
    except OSError as exc:
        raise UsageError(f"--link {link.gcs}: cannot open the vehicles' sockets ({exc.strerror})") from None
    options = dataclasses.replace(run_options(args, listen=link.listen, connect=link.connect, signing_key=key,
                                              survey_speedup=args.survey_speedup, initial_speedup=args.speedup),
                                  start_speedup=args.speedup)
    def speedup_control(speedup: float) -> None:  # the demo owns its simulator: speed-up and step together
        if speedup > 0:
            sim.set_dt(DT_S if speedup <= FAST_SPEEDUP else DT_FAST_S)
        sim.set_speedup(speedup)

    if not args.quiet:
        make_console().print(f"[dim]link: {link}[/dim]")
        make_console().print("[dim]the vehicles wait at their bases until their missions start, so the initial plan "
                             "is `uavcoord plan`'s; a re-plan starts from where the vehicles are when the fault is "
                             "seen, which varies slightly between live runs (--lockstep: a run that does not)[/dim]")
    sim.start()
    try:
        return await fly(scenario, options, on_ready=None if on_ready is None else (lambda c: on_ready(c, sim)),
                         speedup_control=speedup_control)
    finally:
        sim.stop()


def checked_link(args, n_vehicles: int):
    """The demo's :class:`gcs.demo_link.DemoLink` from ``--link`` or ``--gcs-port`` (one of them)."""
    from gcs.demo_link import demo_link

    _refuse_link(args)
    return demo_link(args.link, args.gcs_port, n_vehicles)


def _refuse_link(args) -> None:
    """UsageError if ``--link`` means nothing here (distributed, lock-step) or comes with ``--gcs-port``."""
    if args.link is None:
        return
    if args.gcs_port is not None:
        raise UsageError(f"--gcs-port: not with --link (--gcs-port {args.gcs_port} is --link "
                         f"udpin:127.0.0.1:{args.gcs_port})")
    if args.architecture == "distributed":
        raise UsageError("--link: not with --architecture distributed (the managers fly the strike with no GCS)")
    if args.lockstep:
        raise UsageError("--link: there is no MAVLink link with --lockstep (the vehicles are stepped in process)")


def check(args) -> int:
    """``demo --check``: the link options, then :func:`gcs.demo_architecture.check`."""
    from gcs.demo_architecture import check as check_architecture
    from planner.scenario import load_scenario

    _refuse_link(args)
    if args.link is not None:
        try:
            n = len(load_scenario(args.scenario).vehicles)
        except Exception:  # the scenario's own error: check_architecture says it
            n = 1
        checked_link(args, n)
    return check_architecture(args)


def run_lockstep(scenario, args) -> int:
    """``demo --lockstep``: the mission flown in simulated time (:mod:`gcs.lockstep`), its log
    printed as the live demo prints it, its report written; 0 if it succeeded."""
    from gcs.console_log import ConsoleLog
    from gcs.lockstep import LockstepOptions, fly_lockstep
    from gcs.runner import conclude

    for flag, given in (("--tlog", args.tlog is not None), ("--signing", args.signing),
                        ("--gcs-port", args.gcs_port is not None)):
        if given:
            raise UsageError(f"{flag}: there is no MAVLink link with --lockstep (the vehicles are stepped in process)")
    if args.silent_faults:
        raise UsageError("--silent-faults: not with --lockstep (a silent fault is found from the VFR_HUD and "
                         "ATTITUDE telemetry, which the lock-step run does not produce)")
    options = run_options(args, listen="udpin:127.0.0.1:0", survey_speedup=args.survey_speedup)
    result = fly_lockstep(scenario, options.mission, LockstepOptions(speedup=args.speedup))
    if not args.quiet:
        log = ConsoleLog(make_console())
        for news in result.news:
            log(news)
    conclude(result.record, options)
    return 0 if result.record.succeeded else 1


def run(args) -> int:
    from gcs.demo_architecture import refuse_options, run_distributed

    _refuse_link(args)
    if args.architecture == "distributed":
        return run_distributed(args)
    refuse_options(args)
    scenario = load(args)
    if not (args.speedup > 0):
        raise UsageError(f"--speedup: expected a positive number, got {args.speedup}")
    if not (args.survey_speedup > 0):
        raise UsageError(f"--survey-speedup: expected a positive number, got {args.survey_speedup}")
    if args.gcs_port is not None and not (0 <= args.gcs_port <= 65535):
        raise UsageError(f"--gcs-port: expected 0..65535, got {args.gcs_port}")
    if args.lockstep:
        return run_lockstep(scenario, args)
    from gcs.executive import ExecutiveError

    try:
        asyncio.run(run_demo(scenario, args))
    except ExecutiveError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0
