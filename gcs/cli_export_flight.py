"""``uavcoord export --from-tlog TLOG`` or ``--from-report REPORT``: every mission a flight flew, as mission files.

From a log, the missions are read from the MAVLink traffic (:mod:`gcs.flight_export`); the
optional ``--report`` of the same run gives the exact mission clock (each vehicle's clock at
mission time 0) and the scenario's name, the optional SCENARIO_OR_NAME the vehicle ids of the
system ids. From a report (any run: with or without ``--tlog``, lock-step too), the missions are
its ``uploads``, the items as the GCS sent them, each at the mission time it was asked for, in
the scenario the report names. Both write the same files, named by vehicle, order, kind and
mission time. One line per mission says what was written. A missing or unreadable log or report,
or one with no accepted mission, is a one-line error (exit 2).
"""

from __future__ import annotations

import json
from pathlib import Path

from gcs.errors import UsageError

__all__ = ["run_flight", "run_report", "export_flight", "export_report"]


def _report(path: Path | None) -> tuple[str | None, dict[int, float]]:
    if path is None:
        return None, {}
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        zero = {int(k): float(v) for k, v in (doc.get("mission_zero_boot_s") or {}).items()}
        return str(doc.get("scenario") or "") or None, zero
    except (OSError, ValueError, AttributeError, TypeError) as exc:
        raise UsageError(f"--report {path}: not a mission report ({exc})") from None


def _write(missions, out_dir: Path, *, formats: tuple[str, ...], prefix: str):
    """Each FlownMission into ``out_dir`` in each format; returns [(FlownMission, [paths])]."""
    from gcs.cli_export import FORMATS, file_in
    from gcs.flight_export import file_stem
    from gcs.mission_items import write_plan, write_wpl

    out = []
    for m in missions:
        items = m.upload.items
        home = m.upload.home or (items[0].lat_deg, items[0].lon_deg, 0.0)
        paths = []
        for fmt in formats:
            path = file_in(out_dir, file_stem(prefix, m) + FORMATS[fmt], prefix)
            (write_plan if fmt == "plan" else write_wpl)(path, items, home=home)
            paths.append(path)
        out.append((m, paths))
    return out


def export_flight(tlog: Path, out_dir: Path, *, formats: tuple[str, ...], prefix: str,
                  vehicle_ids=None, mission_zero_boot_s=None):
    """Write every accepted mission of ``tlog`` into ``out_dir``; returns [(FlownMission, [paths])]."""
    from gcs.flight_export import flown_missions, read_flight

    missions = flown_missions(read_flight(tlog), vehicle_ids=vehicle_ids, mission_zero_boot_s=mission_zero_boot_s)
    return _write(missions, out_dir, formats=formats, prefix=prefix)


def export_report(doc: dict, out_dir: Path, *, formats: tuple[str, ...], prefix: str):
    """Write every mission a report's ``uploads`` holds into ``out_dir``; returns [(FlownMission, [paths])]."""
    from gcs.flight_export import reported_missions

    return _write(reported_missions(doc["uploads"]), out_dir, formats=formats, prefix=prefix)


def _formats(args) -> tuple[str, ...]:
    return (args.format,) if args.format else ("plan", "wpl")


def _print(written) -> None:
    for m, paths in written:
        t = "t unknown" if m.t_s is None else f"t = {m.t_s:.1f} s"
        print(f"UAV{m.vehicle_id} #{m.index:02d} {m.kind:8s} {t:>12s}  {len(m.upload.items):4d} items: "
              + ", ".join(str(p) for p in paths))


def run_flight(args, out_dir: Path) -> int:
    tlog = Path(args.from_tlog)
    if not tlog.is_file():
        raise UsageError(f"--from-tlog {tlog}: no such file")
    name, zero = _report(args.report)
    ids = None
    if args.scenario is not None:
        from planner.scenario import load_scenario

        scenario = load_scenario(args.scenario)
        ids, name = {v.sysid: v.id for v in scenario.vehicles}, scenario.name
    try:
        written = export_flight(tlog, out_dir, formats=_formats(args), prefix=name or "flight", vehicle_ids=ids,
                                mission_zero_boot_s=zero)
    except OSError as exc:
        raise UsageError(f"--out {out_dir}: cannot write ({exc.strerror})") from None
    if not written:
        raise UsageError(f"--from-tlog {tlog}: no mission accepted by a vehicle in this log")
    _print(written)
    return 0


def run_report(args, out_dir: Path) -> int:
    path = Path(args.from_report)
    if not path.is_file():
        raise UsageError(f"--from-report {path}: no such file")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(doc, dict) or "plans" not in doc:
            raise ValueError("no plans")
    except (OSError, ValueError) as exc:
        raise UsageError(f"--from-report {path}: not a mission report ({exc})") from None
    if "uploads" not in doc:
        raise UsageError(f"--from-report {path}: this report records no uploads (written by an older uavcoord): "
                         "export its flight with --from-tlog")
    from gcs.flight_export import reported_missions

    try:
        missions = reported_missions(doc["uploads"])
    except (KeyError, ValueError, TypeError, IndexError) as exc:
        raise UsageError(f"--from-report {path}: an upload that cannot be read ({type(exc).__name__}: {exc})") from None
    if not missions:
        raise UsageError(f"--from-report {path}: no mission was uploaded in this run")
    try:
        written = _write(missions, out_dir, formats=_formats(args), prefix=str(doc.get("scenario") or "") or "flight")
    except OSError as exc:
        raise UsageError(f"--out {out_dir}: cannot write ({exc.strerror})") from None
    _print(written)
    return 0
