"""Mission files: QGroundControl ``.plan`` and ``QGC WPL 110`` text, written and read (``uavcoord export``).

A mission here is :class:`mavwire.MissionItem` items numbered seq 0..N-1 (:func:`check_mission`,
also what :func:`gcs.mission_items.landing_items` appends to); the builders of
:mod:`gcs.mission_items` make them, and that module re-exports these names.

QGroundControl ``.plan`` (JSON, ``"fileType": "Plan"``, ``mission.items`` of ``SimpleItem``,
home in ``mission.plannedHomePosition``) and ``QGC WPL 110`` text (line 0 is home, as
QGroundControl, Mission Planner and MAVProxy write it).  Both store degrees, so the writers use
the non-INT twin of a global frame (GLOBAL_RELATIVE_ALT_INT 6 -> GLOBAL_RELATIVE_ALT 3, as
QGroundControl does) and the readers map it back; coordinates round-trip exactly (7 decimals =
degE7).  NaN params are written as ``null`` in .plan, as QGroundControl does; the cruise speed
is rounded as a person would type it (:func:`typed_speed_mps`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mavwire import FRAME_FLOAT_TO_INT, FRAME_INT_TO_FLOAT, MissionItem

__all__ = ["MissionFile", "check_mission", "typed_speed_mps", "write_plan", "read_plan", "write_wpl", "read_wpl"]


def check_mission(items: Sequence[MissionItem]) -> tuple[MissionItem, ...]:
    """``items`` as a tuple; ValueError unless each is a MissionItem and they are numbered seq 0..N-1."""
    items = tuple(items)
    for i, it in enumerate(items):
        if not isinstance(it, MissionItem):
            raise ValueError(f"item {i}: expected a MissionItem, got {type(it).__name__}")
        if it.seq != i:
            raise ValueError(f"item {i}: expected seq {i}, got {it.seq} (use renumber())")
    return items


def typed_speed_mps(v_mps: float) -> float:
    """A speed as a person would type it into a GCS: whole m/s (tenths below 10 m/s)."""
    return float(round(v_mps)) if v_mps >= 10.0 else round(v_mps, 1)


@dataclass(frozen=True)
class MissionFile:
    """A mission read from a file: items (seq 0..N-1, home excluded) and the planned home."""

    items: tuple[MissionItem, ...]
    home_lat_deg: float
    home_lon_deg: float
    home_alt_m: float


def _file_coords(it: MissionItem) -> tuple[int, float, float]:
    if it.frame in FRAME_INT_TO_FLOAT:
        return FRAME_INT_TO_FLOAT[it.frame], it.x_degE7 / 1e7, it.y_degE7 / 1e7
    if it.frame in FRAME_FLOAT_TO_INT:
        return it.frame, it.x_degE7 / 1e7, it.y_degE7 / 1e7
    return it.frame, float(it.x_degE7), float(it.y_degE7)


def _item_from_file(seq, frame, command, params4, x, y, z, autocontinue, current=0) -> MissionItem:
    if frame in FRAME_FLOAT_TO_INT:
        frame = FRAME_FLOAT_TO_INT[frame]
    if frame in FRAME_INT_TO_FLOAT:
        xi, yi = int(round(x * 1e7)), int(round(y * 1e7))
    else:
        xi, yi = int(round(x)), int(round(y))
    return MissionItem(seq=seq, frame=frame, command=command, param1=params4[0], param2=params4[1],
                       param3=params4[2], param4=params4[3], x_degE7=xi, y_degE7=yi, z_m=z,
                       autocontinue=autocontinue, current=current)


def _json_num(v: float):
    return None if math.isnan(v) else v


def write_plan(path: str | Path, items: Sequence[MissionItem], *, home: tuple[float, float, float],
               cruise_speed_mps: float | None = None, firmware_type: int = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
               vehicle_type: int = mavlink.MAV_TYPE_FIXED_WING) -> Path:
    """Write a QGroundControl .plan (JSON) file; ``home`` = (lat_deg, lon_deg, alt_m).

    ``firmware_type`` / ``vehicle_type`` (MAV_AUTOPILOT / MAV_TYPE) are those of the vehicles the
    plan is for -- ArduPilot fixed wings, the simulated ones included -- so QGroundControl opens it
    with their commands and modes; the cruise speed is the first DO_CHANGE_SPEED's unless given,
    rounded as a person would type it (:func:`typed_speed_mps`)."""
    items = check_mission(items)
    out = []
    for it in items:
        frame, x, y = _file_coords(it)
        d = {
            "autoContinue": bool(it.autocontinue),
            "command": it.command,
            "doJumpId": it.seq + 1,
            "frame": frame,
            "params": [_json_num(p) for p in (*it.params, x, y, it.z_m)],
            "type": "SimpleItem",
        }
        if frame in FRAME_FLOAT_TO_INT:
            d.update({"AMSLAltAboveTerrain": None, "Altitude": it.z_m,
                      "AltitudeMode": 1 if frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT else 2})
        out.append(d)
    if cruise_speed_mps is None:
        speeds = [it.param2 for it in items if it.command == mavlink.MAV_CMD_DO_CHANGE_SPEED]
        cruise_speed_mps = speeds[0] if speeds else 15.0
    cruise_speed_mps = typed_speed_mps(cruise_speed_mps)
    doc = {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "uavcoord",
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
        "mission": {
            "version": 2,
            "firmwareType": int(firmware_type),
            "vehicleType": int(vehicle_type),
            "cruiseSpeed": cruise_speed_mps,
            "hoverSpeed": 5,
            "globalPlanAltitudeMode": 1,
            "plannedHomePosition": [float(home[0]), float(home[1]), float(home[2])],
            "items": out,
        },
    }
    path = Path(path)
    path.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return path


def read_plan(path: str | Path) -> MissionFile:
    """Read a QGroundControl .plan file (SimpleItem items only). ValueError names what is wrong."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON ({exc})") from None
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan":
        raise ValueError(f"{path}: expected a QGroundControl plan (\"fileType\": \"Plan\")")
    mission = doc.get("mission")
    if not isinstance(mission, dict) or not isinstance(mission.get("items"), list):
        raise ValueError(f"{path}: mission.items: expected a list")
    home = mission.get("plannedHomePosition") or [0.0, 0.0, 0.0]
    if len(home) != 3:
        raise ValueError(f"{path}: mission.plannedHomePosition: expected [lat, lon, alt]")
    items = []
    for i, d in enumerate(mission["items"]):
        if not isinstance(d, dict) or d.get("type") != "SimpleItem":
            raise ValueError(f"{path}: mission.items[{i}]: expected a SimpleItem (complex items are not supported)")
        params = d.get("params")
        if not isinstance(params, list) or len(params) != 7:
            raise ValueError(f"{path}: mission.items[{i}].params: expected 7 numbers")
        p = [math.nan if v is None else float(v) for v in params]
        try:
            items.append(_item_from_file(i, int(d["frame"]), int(d["command"]), p[:4], p[4], p[5], p[6],
                                         int(bool(d.get("autoContinue", True)))))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{path}: mission.items[{i}]: {exc}") from None
    return MissionFile(tuple(items), float(home[0]), float(home[1]), float(home[2]))


def _num(v: float) -> str:
    return repr(float(v))


def write_wpl(path: str | Path, items: Sequence[MissionItem], *, home: tuple[float, float, float]) -> Path:
    """Write 'QGC WPL 110' text: line seq 0 is home (frame GLOBAL, absolute alt), items follow at seq 1.."""
    items = check_mission(items)
    lines = ["QGC WPL 110",
             "\t".join(["0", "1", str(mavlink.MAV_FRAME_GLOBAL), str(mavlink.MAV_CMD_NAV_WAYPOINT),
                        "0", "0", "0", "0", f"{home[0]:.7f}", f"{home[1]:.7f}", _num(home[2]), "1"])]
    for it in items:
        frame, x, y = _file_coords(it)
        xs = f"{x:.7f}" if frame in FRAME_FLOAT_TO_INT else _num(x)
        ys = f"{y:.7f}" if frame in FRAME_FLOAT_TO_INT else _num(y)
        lines.append("\t".join([str(it.seq + 1), "0", str(frame), str(it.command),
                                *(_num(p) for p in it.params), xs, ys, _num(it.z_m), str(it.autocontinue)]))
    path = Path(path)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def read_wpl(path: str | Path) -> MissionFile:
    """Read 'QGC WPL 110' text; line 0 is home, the rest become items seq 0..N-1."""
    path = Path(path)
    lines = [ln.strip() for ln in path.read_text(encoding="utf-8").splitlines()]
    if not lines or lines[0] != "QGC WPL 110":
        raise ValueError(f"{path}: expected first line 'QGC WPL 110'")
    rows = [ln for ln in lines[1:] if ln and not ln.startswith("#")]
    if not rows:
        raise ValueError(f"{path}: no home line")
    parsed = []
    for n, ln in enumerate(rows):
        a = ln.split()
        if len(a) != 12:
            raise ValueError(f"{path}: waypoint line {n}: expected 12 values, got {len(a)}")
        try:
            parsed.append((int(a[0]), int(a[1]), int(a[2]), int(a[3]), [float(v) for v in a[4:8]],
                           float(a[8]), float(a[9]), float(a[10]), int(a[11])))
        except ValueError as exc:
            raise ValueError(f"{path}: waypoint line {n}: {exc}") from None
    home = parsed[0]
    items = []
    for i, (seq, cur, frame, cmd, p, x, y, z, ac) in enumerate(parsed[1:]):
        if seq != i + 1:
            raise ValueError(f"{path}: waypoint line {i + 1}: expected seq {i + 1}, got {seq}")
        items.append(_item_from_file(i, frame, cmd, p, x, y, z, ac))
    return MissionFile(tuple(items), home[5], home[6], home[7])
