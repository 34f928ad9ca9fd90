"""Plans as MAVLink mission items (SPEC 7 "Mission upload").

A strike plan (SPEC 4.4: path waypoints and speed v_i) becomes a DO_CHANGE_SPEED item (speed
type 0 = airspeed, v_i in m/s) followed by NAV_WAYPOINT items along the path in
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (lat/lon degE7), the target last.  A surveillance plan
(SPEC 5, thesis eq. 4.4 lanes) becomes lane waypoints and a final NAV_LOITER_UNLIM.  An
autopilot that wants a landing in every mission (PX4's fixed wings) gets :func:`landing_items`
after it.  Local east-north km are turned into WGS-84 through :func:`planner.geodesy.enu_km_to_geodetic`.

:class:`mavwire.MissionItem` (one MISSION_ITEM_INT, shared with the vehicle side) is the item;
:func:`missions_equal` compares missions read back from a vehicle (NaN params equal, ``current``
ignored).

Files (QGroundControl ``.plan``, ``QGC WPL 110``) are :mod:`gcs.mission_files`; its names
are re-exported here.
"""

from __future__ import annotations

import math
from typing import Callable, Iterable, Sequence

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.mission_files import MissionFile, check_mission, read_plan, read_wpl, typed_speed_mps, write_plan, write_wpl
from mavwire import FRAME_INT_TO_FLOAT, MissionItem
from planner.geodesy import enu_km_to_geodetic, geodetic_to_enu_km
from planner.scenario import Origin

__all__ = [
    "MissionFile",
    "strike_mission",
    "surveillance_mission",
    "speed_item",
    "missions_equal",
    "takeoff_mission",
    "landing_items",
    "LANDING_GLIDE_DEG",
    "return_to_launch_item",
    "typed_speed_mps",
    "renumber",
    "write_plan",
    "read_plan",
    "write_wpl",
    "read_wpl",
]


def _with(item: MissionItem, **valid) -> MissionItem:
    """``item`` with fields changed to values already known valid for it (a seq in range, a
    frame that stands for its own), without validating the others again: a 200-item upload
    copies its items several times (home offset, read-back comparison)."""
    out = object.__new__(MissionItem)
    out.__dict__.update(item.__dict__, **valid)
    return out


def missions_equal(a: Sequence[MissionItem], b: Sequence[MissionItem],
                   same_frame: Callable[[int, int], bool] | None = None) -> bool:
    """Same length and every item :meth:`MissionItem.same_as` (``current`` ignored). With
    ``same_frame(sent, got)`` (an autopilot profile's), ``b``'s frames that stand for ``a``'s
    count as equal (ArduPilot reports GLOBAL_RELATIVE_ALT_INT items back as GLOBAL_RELATIVE_ALT)."""
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        fx, fy = _fields(x), _fields(y)
        if fx[1] != fy[1] and same_frame is not None and same_frame(fx[1], fy[1]):
            fy = (fy[0], fx[1]) + fy[2:]  # b's frame stands for a's
            if fx != fy and not x.same_as(_with(y, frame=x.frame)):
                return False
        elif fx != fy and not x.same_as(y):
            return False
    return True


def _fields(it: MissionItem) -> tuple:
    """What :meth:`MissionItem.same_as` compares (exact equality here; NaN params fall to same_as)."""
    return (it.seq, it.frame, it.command, it.param1, it.param2, it.param3, it.param4, it.x_degE7, it.y_degE7,
            it.z_m, it.autocontinue, it.mission_type)


def renumber(items: Iterable[MissionItem], start: int = 0) -> tuple[MissionItem, ...]:
    """Items with seq = start, start + 1, ..."""
    out = []
    for seq, it in enumerate(items, start):
        if not 0 <= seq <= 65535:
            raise ValueError(f"MissionItem.seq: expected 0..65535, got {seq}")
        out.append(it if it.seq == seq else _with(it, seq=seq))
    return tuple(out)


# --------------------------------------------------------------------------- builders


def speed_item(seq: int, airspeed_mps: float) -> MissionItem:
    """MAV_CMD_DO_CHANGE_SPEED: param1 speed type 0 (airspeed), param2 m/s, param3 -1 (throttle unchanged)."""
    if not (math.isfinite(airspeed_mps) and airspeed_mps > 0):
        raise ValueError(f"airspeed_mps: expected a positive finite speed, got {airspeed_mps!r}")
    return MissionItem(seq=seq, frame=mavlink.MAV_FRAME_MISSION, command=mavlink.MAV_CMD_DO_CHANGE_SPEED,
                       param1=0.0, param2=airspeed_mps, param3=-1.0)


def return_to_launch_item(seq: int) -> MissionItem:
    """MAV_CMD_NAV_RETURN_TO_LAUNCH: the end of a mission that says what the vehicle does after it."""
    return MissionItem(seq=seq, frame=mavlink.MAV_FRAME_MISSION, command=mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)


def _points_degE7(origin: Origin, points_km) -> tuple[np.ndarray, np.ndarray]:
    pts = np.asarray(points_km, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) == 0:
        raise ValueError(f"expected waypoints of shape (P, 2) km with P >= 1, got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("waypoints contain NaN or inf")
    lat, lon, _ = enu_km_to_geodetic(origin, pts)
    return np.rint(np.asarray(lat) * 1e7).astype(np.int64), np.rint(np.asarray(lon) * 1e7).astype(np.int64)


def _waypoint(seq: int, lat_e7: int, lon_e7: int, altitude_m: float, acceptance_m: float) -> MissionItem:
    return MissionItem(seq=seq, frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                       command=mavlink.MAV_CMD_NAV_WAYPOINT, param2=acceptance_m,
                       x_degE7=lat_e7, y_degE7=lon_e7, z_m=altitude_m)


def strike_mission(waypoints_km, *, origin: Origin, altitude_m: float, airspeed_mps: float,
                   include_start: bool = False, acceptance_radius_m: float = 0.0) -> tuple[MissionItem, ...]:
    """DO_CHANGE_SPEED(airspeed_mps) then NAV_WAYPOINT along ``waypoints_km`` (P, 2); the target last.

    ``waypoints_km[0]`` is the vehicle's start (where it is when the plan is made) and is left
    out unless ``include_start``.  ``altitude_m`` is relative to home (MAV_FRAME_GLOBAL_RELATIVE_ALT_INT).
    """
    pts = np.asarray(waypoints_km, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < (1 if include_start else 2):
        raise ValueError(f"expected waypoints_km of shape (P, 2) with the start and at least one more point, got {pts.shape}")
    if not include_start:
        pts = pts[1:]
    lat, lon = _points_degE7(origin, pts)
    items = [speed_item(0, airspeed_mps)]
    items += [_waypoint(i + 1, int(a), int(b), altitude_m, acceptance_radius_m) for i, (a, b) in enumerate(zip(lat, lon))]
    return tuple(items)


def surveillance_mission(lane_waypoints_km, *, origin: Origin, altitude_m: float,
                         airspeed_mps: float | None = None, loiter_radius_m: float = 500.0,
                         acceptance_radius_m: float = 0.0) -> tuple[MissionItem, ...]:
    """[DO_CHANGE_SPEED] then NAV_WAYPOINT at every lane vertex (P, 2) km, then NAV_LOITER_UNLIM at the last one.

    NAV_LOITER_UNLIM param3 is the loiter radius (m, positive = clockwise).
    """
    lat, lon = _points_degE7(origin, lane_waypoints_km)
    items: list[MissionItem] = []
    if airspeed_mps is not None:
        items.append(speed_item(0, airspeed_mps))
    for a, b in zip(lat, lon):
        items.append(_waypoint(len(items), int(a), int(b), altitude_m, acceptance_radius_m))
    items.append(MissionItem(seq=len(items), frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                             command=mavlink.MAV_CMD_NAV_LOITER_UNLIM, param3=loiter_radius_m,
                             x_degE7=int(lat[-1]), y_degE7=int(lon[-1]), z_m=altitude_m))
    return tuple(items)


def takeoff_mission(point_km, *, origin: Origin, altitude_m: float, loiter_radius_m: float,
                    pitch_deg: float = 15.0) -> tuple[MissionItem, ...]:
    """NAV_TAKEOFF (param1 minimum pitch, z the altitude to climb to) then NAV_LOITER_UNLIM at
    ``point_km``: a fixed wing on the ground climbs out and circles there until its next mission."""
    lat, lon = _points_degE7(origin, np.asarray(point_km, dtype=float)[None, :])
    take = MissionItem(seq=0, frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command=mavlink.MAV_CMD_NAV_TAKEOFF,
                       param1=pitch_deg, x_degE7=int(lat[0]), y_degE7=int(lon[0]), z_m=altitude_m)
    loiter = MissionItem(seq=1, frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                         command=mavlink.MAV_CMD_NAV_LOITER_UNLIM, param3=loiter_radius_m,
                         x_degE7=int(lat[0]), y_degE7=int(lon[0]), z_m=altitude_m)
    return (take, loiter)


#: glide slope of the landing approach: inside PX4's FW_LND_ANG (5 deg by default), which its
#: mission feasibility check holds the approach waypoint to (FeasibilityChecker.cpp)
LANDING_GLIDE_DEG = 4.0
_APPROACH_FROM = (0.0, 1.0)  # east, north: from the north, when the mission gives no direction


def _last_position(items: Sequence[MissionItem]) -> MissionItem | None:
    return next((it for it in reversed(items) if it.frame in FRAME_INT_TO_FLOAT), None)


def landing_items(items: Sequence[MissionItem], home_lat_deg: float, home_lon_deg: float, *,
                  glide_deg: float = LANDING_GLIDE_DEG) -> tuple[MissionItem, ...]:
    """``items`` (seq 0..N-1) and a fixed-wing landing at home after them: an approach
    NAV_WAYPOINT, then NAV_LAND at home (altitude 0 relative to home), the landing pattern PX4's
    navigator wants (MIS_TKO_LAND_REQ; FeasibilityChecker::checkFixedWindLandApproach: the
    waypoint before NAV_LAND is the approach entrance, above the landing point and no steeper
    than FW_LND_ANG from it). No DO_LAND_START, which the check does not need: PX4 reports a
    waypoint followed by DO items as reached with the last DO item's seq, which would hide the
    reaching of the mission's last item (its target).

    The approach waypoint is at the altitude of the last item with a position, on the line from
    home towards that item, ``altitude / tan(glide_deg)`` from home: the vehicle comes straight
    in from where its mission ended. A mission ending with NAV_LOITER_UNLIM never gets there."""
    items = check_mission(items)
    last = _last_position(items)
    if last is None:
        raise ValueError("a landing needs a mission item with a position before it (for its altitude)")
    if not (0.0 < glide_deg < 90.0):
        raise ValueError(f"glide_deg: expected 0 < angle < 90, got {glide_deg!r}")
    home = Origin(home_lat_deg, home_lon_deg, 0.0)
    toward = np.asarray(geodetic_to_enu_km(home, last.x_degE7 / 1e7, last.y_degE7 / 1e7), dtype=float)
    norm = float(np.hypot(*toward))
    unit = toward / norm if norm > 1e-3 else np.asarray(_APPROACH_FROM)
    distance_km = max(last.z_m, 1.0) / math.tan(math.radians(glide_deg)) / 1000.0
    lat, lon = _points_degE7(home, unit[None, :] * distance_km)
    n, frame = len(items), last.frame
    return items + (
        MissionItem(seq=n, frame=frame, command=mavlink.MAV_CMD_NAV_WAYPOINT,
                    x_degE7=int(lat[0]), y_degE7=int(lon[0]), z_m=last.z_m),
        MissionItem(seq=n + 1, frame=frame, command=mavlink.MAV_CMD_NAV_LAND,
                    x_degE7=int(round(home_lat_deg * 1e7)), y_degE7=int(round(home_lon_deg * 1e7)), z_m=0.0),
    )


_check_items = check_mission  # the old private name, which gcs.plan_seq imports
