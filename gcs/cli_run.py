"""`uavcoord run`: the GCS flight executive alone, for vehicles elsewhere (SPEC 9).

Vehicles may be `uavcoord sim` in another process, or any MAVLink autopilot whose system ids
are the scenario's.  Also home of :func:`fly`, the mission runner shared with `uavcoord demo`.
"""

from __future__ import annotations

import asyncio
import contextlib
import sys
from pathlib import Path

from gcs.errors import UsageError

__all__ = ["add_arguments", "run", "add_common_arguments", "fly", "signing_key_from_file"]


def add_common_arguments(p) -> None:
    p.add_argument("--scenario", default="thesis", help="built-in name or TOML file (default: thesis)")
    p.add_argument("--method", choices=("thesis", "exact", "envelope"), default="exact",
                   help="path method of the rendezvous planner (default: exact)")
    p.add_argument("--split", choices=("equal", "balanced"), default="equal",
                   help="surveillance region division (default: equal, as the thesis)")
    p.add_argument("--no-viewer", action="store_true", help="do not serve the 3D view")
    p.add_argument("--viewer-port", type=int, default=8080, help="viewer port (default 8080)")
    p.add_argument("--viewer-host", default="127.0.0.1", help="viewer bind address (default loopback only)")
    p.add_argument("--report", type=Path, help="write the JSON mission report here")
    p.add_argument("--tlog", type=Path, help="write a MAVLink telemetry log (.tlog) of all traffic here")
    p.add_argument("--no-survey", action="store_true", help="stop after the strike (no surveillance phase)")
    p.add_argument("--timeout", type=float, default=1800.0, help="wall-clock limit of the whole run, s")
    p.add_argument("--discover-timeout", type=float, default=20.0,
                   help="wall seconds to wait for every scenario vehicle's HEARTBEAT (default 20)")
    p.add_argument("--quiet", action="store_true", help="print only the final summary")


def add_arguments(p) -> None:
    add_common_arguments(p)
    p.add_argument("--listen", default="udpin:0.0.0.0:14550", help="UDP address to listen on")
    p.add_argument("--signing-key-file", default=None,
                   help="MAVLink 2 signing: file with 64 hex digits or a passphrase (as `uavcoord sim`); never logged")
    p.add_argument("--connect", action="append", default=[], help="udpout:HOST:PORT to connect to (repeatable)")
    p.add_argument("--survey-speedup", type=float, default=None,
                   help="set SIM_SPEEDUP on the vehicles for the surveillance phase (simulators only)")


def signing_key_from_file(path: str) -> bytes:
    from mavlink_sim.signing import load_key_file

    try:
        return load_key_file(path)
    except (OSError, ValueError) as exc:
        raise UsageError(f"--signing-key-file: {exc}") from None


def load(args):
    from planner.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    if not (0 <= args.viewer_port <= 65535):
        raise UsageError(f"--viewer-port: expected 0..65535, got {args.viewer_port}")
    if args.timeout <= 0 or args.discover_timeout <= 0:
        raise UsageError("--timeout / --discover-timeout: expected a positive number of seconds")
    for path in (args.report, args.tlog):
        if path is not None and path.parent and not path.parent.exists():
            raise UsageError(f"{path}: folder {path.parent} does not exist")
    return scenario


async def fly(scenario, args, *, listen: str, connect=(), strike_speedup=None, survey_speedup=None,
              signing_key=None, on_ready=None, initial_speedup=None):
    """Run the flight executive on ``scenario`` with a viewer unless ``--no-viewer``; returns the record."""
    from rich.console import Console

    from gcs.executive import ExecutiveConfig, FlightExecutive
    from gcs.vehicle_client import GcsClient

    console = Console(stderr=False, quiet=bool(getattr(args, "quiet", False)))
    cfg = ExecutiveConfig(method=args.method, split=args.split, survey=not args.no_survey,
                          mission_timeout_s=args.timeout, strike_speedup=strike_speedup,
                          discover_timeout_s=args.discover_timeout,
                          survey_speedup=survey_speedup)
    viewer = None
    loop = asyncio.get_running_loop()
    async with contextlib.AsyncExitStack() as stack:
        client = GcsClient(listen=listen, connect=list(connect), origin=scenario.origin, tlog=args.tlog,
                           signing_key=signing_key)
        await client.open()
        stack.push_async_callback(client.close)
        execu = FlightExecutive(client, scenario, cfg, console=console)
        execu._speedup_now = initial_speedup
        if not args.no_viewer:
            viewer = _start_viewer(scenario, execu, args, loop)
            stack.callback(viewer.stop)
            execu.viewer = viewer
            console.print(f"viewer: [link]{viewer.url}[/link]")
        if on_ready is not None:
            on_ready(client)
        record = await execu.run()
        out = Console()
        record.print_summary(out)
        if args.report is not None:
            record.write(args.report)
            out.print(f"report written to {args.report}")
        if args.tlog is not None:
            out.print(f"telemetry log written to {args.tlog}")
        return record


def _start_viewer(scenario, execu, args, loop):
    import numpy as np

    from gcs.viewer import MissionViewer

    def fault(vehicle_id: int, k: float):
        v = execu.vehicles.get(int(vehicle_id))
        if v is None:
            return
        loop.call_soon_threadsafe(lambda: asyncio.ensure_future(
            execu.client.param_set(v.sysid, "SIM_ENGINE_MUL", float(k))))

    def speedup(x: float):
        loop.call_soon_threadsafe(lambda: asyncio.ensure_future(execu.set_speedup(float(x))))

    def pause(paused: bool):
        def go():
            execu._paused = bool(paused)
            if paused:
                execu._resume_speedup = execu._speedup_now
                asyncio.ensure_future(execu.set_speedup(0.0))
            else:
                asyncio.ensure_future(execu.set_speedup(getattr(execu, "_resume_speedup", None) or 1.0))
        loop.call_soon_threadsafe(go)

    viewer = MissionViewer(host=args.viewer_host, port=args.viewer_port, on_fault=fault, on_speedup=speedup,
                           on_pause=pause)
    g = execu.planner.graph
    segs = np.stack([g.vertices_km[g.edges[:, 0]], g.vertices_km[g.edges[:, 1]]], axis=1) if len(g.edges) else None
    viewer.set_scene(area_km=scenario.area_km, radars_km=scenario.radars_km, radar_range_km=2.0,
                     target_km=scenario.target_km, bases_km={v.id: v.base_km for v in scenario.vehicles},
                     region_km=None if scenario.surveillance is None else scenario.surveillance.polygon_km,
                     voronoi_segments_km=segs, vehicle_ids=[v.id for v in scenario.vehicles],
                     altitudes_m={v.id: v.altitude_m for v in scenario.vehicles})
    viewer.start()
    return viewer


def run(args) -> int:
    from gcs.links import parse_endpoint

    scenario = load(args)
    for flag, e in [("--listen", args.listen), *(("--connect", c) for c in args.connect)]:
        try:
            parse_endpoint(e)
        except ValueError as exc:
            raise UsageError(f"{flag}: {exc}") from None
    key = signing_key_from_file(args.signing_key_file) if args.signing_key_file else None
    from gcs.executive import ExecutiveError

    try:
        asyncio.run(fly(scenario, args, listen=args.listen, connect=args.connect,
                        survey_speedup=args.survey_speedup, signing_key=key))
    except ExecutiveError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        raise UsageError(f"cannot open the link: {exc}") from None
    return 0
