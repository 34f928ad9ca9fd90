"""``uavcoord export``: the healthy planned strike missions, or every mission a flight flew, as mission files.

For each vehicle of the healthy plan (:class:`planner.rendezvous.RendezvousPlanner`)
the mission the GCS would upload (:func:`gcs.mission_items.strike_mission`: DO_CHANGE_SPEED
v_i, then NAV_WAYPOINT along the path at the vehicle's altitude, the target last) is written
to ``DIR/<scenario>-uav<id>.plan`` (QGroundControl JSON) or ``.waypoints`` ('QGC WPL 110',
which MAVProxy's ``wp load`` and QGroundControl read).  The file name is made from the scenario's
name (:func:`mission_file_name`) and always lies in DIR: a name that would leave it (``../x``,
an absolute path) is refused.  Home / planned home is the
vehicle's base.  Vehicles the plan leaves out of the team get no file (they are listed).

The file says what it is for and how it ends: a .plan names ArduPilot fixed wings
(``firmwareType`` 3, ``vehicleType`` 1 -- the simulated vehicles present as ArduPlane) and a
cruise speed as a person would type it; after the target comes NAV_RETURN_TO_LAUNCH, what
ArduPlane does after its last item anyway, written out so that a GCS shows it.

``--from-tlog FLIGHT.tlog`` (the ``--tlog`` of ``uavcoord demo`` / ``run``) writes instead every
mission the flight's vehicles accepted, item for item as uploaded (:mod:`gcs.flight_export`), in
both formats unless ``--format`` says one: ``DIR/<scenario>-uav<id>-<nn>-<kind>-t<s>s.plan``, in
order per vehicle (initial, each re-plan, transit, surveillance lanes), named by vehicle and
mission time; ``--report`` (the same run's) gives the exact mission clock and the scenario's name.
``--from-report REPORT`` (the ``--report`` of any run: without ``--tlog``, or ``--lockstep``) writes
the same files from the missions the report records (its ``uploads``: each vehicle's missions as
the GCS sent them, with the mission time each was asked for).
"""

from __future__ import annotations

import sys
from pathlib import Path

from gcs.errors import UsageError
from planner.errors import planner_errors
from planner.paths import PathMethod

FORMATS = {"plan": ".plan", "wpl": ".waypoints"}


def add_arguments(parser) -> None:
    parser.add_argument("scenario", metavar="SCENARIO_OR_NAME", nargs="?",
                        help="scenario TOML file or built-in name (e.g. thesis); not needed with --from-tlog, "
                             "not used with --from-report")
    parser.add_argument("--format", choices=tuple(FORMATS), default=None,
                        help="plan: QGroundControl .plan (JSON); wpl: 'QGC WPL 110' text (required for a planned "
                             "export; with --from-tlog or --from-report both unless given)")
    parser.add_argument("--from-tlog", type=Path, default=None, metavar="TLOG",
                        help="write every mission a flight uploaded, from its telemetry log (demo/run --tlog)")
    parser.add_argument("--from-report", type=Path, default=None, metavar="REPORT",
                        help="write every mission a flight uploaded, from its report (demo/run --report; also a run "
                             "without --tlog, or --lockstep)")
    parser.add_argument("--report", type=Path, default=None, metavar="REPORT",
                        help="with --from-tlog: the same run's --report, for its mission clock and scenario name")
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory (created if missing)")
    parser.add_argument("--method", choices=PathMethod.values(), default=PathMethod.EXACT.value,
                        help="path method of the planner (default exact)")


def mission_file_name(out_dir: Path, scenario_name: str, vehicle_id: int, fmt: str) -> Path:
    """``out_dir/<name>-uav<id><ext>``; UsageError unless that is a plain file name inside ``out_dir``."""
    return file_in(out_dir, f"{scenario_name}-uav{vehicle_id}{FORMATS[fmt]}", scenario_name)


def file_in(out_dir: Path, name: str, scenario_name: str) -> Path:
    """``out_dir/name``; UsageError unless ``name`` is a plain file name inside ``out_dir``."""
    path = out_dir / name
    if Path(name).name != name or name.startswith(".") or "\\" in name or "\0" in name \
            or path.resolve().parent != out_dir.resolve():
        raise UsageError(f"scenario name {scenario_name!r}: the mission file {name!r} would not be a file in {out_dir}")
    return path


def export_missions(scenario, *, fmt: str, out_dir: Path, method: PathMethod | str = PathMethod.EXACT):
    """Plan ``scenario`` (healthy) and write one mission file per engaged vehicle.

    Returns (paths written, in the order of ``plan.assignments``; the plan).
    """
    from gcs.mission_items import return_to_launch_item, strike_mission, write_plan, write_wpl
    from planner.geodesy import enu_km_to_geodetic
    from planner.rendezvous import RendezvousPlanner

    if fmt not in FORMATS:
        raise ValueError(f"fmt: expected one of {', '.join(FORMATS)}, got {fmt!r}")
    with planner_errors(f"{scenario.source}: planning"):
        planner = RendezvousPlanner(scenario, method=method)
        plan = planner.plan(planner.healthy_states())
    paths = [mission_file_name(out_dir, scenario.name, a.id, fmt) for a in plan.assignments]
    written = []
    for a, path in zip(plan.assignments, paths):
        v = scenario.vehicle(a.id)
        items = strike_mission(a.waypoints_km, origin=scenario.origin, altitude_m=v.altitude_rel_m,
                               airspeed_mps=a.v_mps)
        items += (return_to_launch_item(len(items)),)
        lat, lon, _ = enu_km_to_geodetic(scenario.origin, v.base)
        home = (round(float(lat), 7), round(float(lon), 7), float(scenario.origin.alt_m))
        (write_plan if fmt == "plan" else write_wpl)(path, items, home=home)
        written.append(path)
    return written, plan


def _out_dir(out: Path) -> Path:
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out {out}: cannot create directory ({exc.strerror})") from None
    except ValueError as exc:  # a NUL in the name
        raise UsageError(f"--out {str(out)!r}: not a usable directory name ({exc})") from None
    if not out.is_dir():
        raise UsageError(f"--out {out}: not a directory")
    return out


def run(args) -> int:
    if args.from_report is not None:
        if args.from_tlog is not None:
            raise UsageError("--from-report and --from-tlog: give one of them")
        if args.report is not None:
            raise UsageError("--report: only with --from-tlog (with --from-report the report is the source)")
        if args.scenario is not None:
            raise UsageError(f"{args.scenario}: no scenario with --from-report (the report names its own)")
        from gcs.cli_export_flight import run_report

        return run_report(args, _out_dir(Path(args.out)))
    if args.from_tlog is not None:
        from gcs.cli_export_flight import run_flight

        return run_flight(args, _out_dir(Path(args.out)))
    if args.report is not None:
        raise UsageError("--report: only with --from-tlog")
    if args.scenario is None or args.format is None:
        raise UsageError("export: give SCENARIO_OR_NAME and --format (or --from-tlog TLOG / --from-report REPORT "
                         "for a flight's missions)")
    from planner.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    out = _out_dir(Path(args.out))
    try:
        written, plan = export_missions(scenario, fmt=args.format, out_dir=out, method=args.method)
    except OSError as exc:
        raise UsageError(f"--out {out}: cannot write ({exc.strerror})") from None
    for path, a in zip(written, plan.assignments):
        print(f"UAV{a.id}: {path}  (v = {a.v_mps:.1f} m/s, {a.path_km:.3f} km, ETA {plan.eta_s:.1f} s)")
    if plan.dropped:
        print(f"not in the team (no file): {', '.join(f'UAV{i}' for i in plan.dropped)}", file=sys.stderr)
    return 0
