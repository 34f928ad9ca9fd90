"""Plans -> the missions a vehicle flies: pure functions, no I/O.

- :func:`strike_items`: one vehicle's strike path (thesis eq. 3.15 assignment) as waypoints
  plus a DO_CHANGE_SPEED, its target waypoint accepted on the spot (1 m) so that the vehicle's
  MISSION_ITEM_REACHED times its arrival.
- :func:`skip_behind`: a re-planned path starts where the vehicle is; leading graph vertices
  just behind it are left out (a fixed wing would fly a loop back to them).
- :func:`region_waypoint_km` / :func:`region_items`: a vehicle dropped from the strike team
  flies to the nearest point of the border region and loiters there (or home, with no region).
- :func:`lane_items`: a surveyor's boustrophedon lanes (thesis Ch. 4) as a fixed-wing route
  (:func:`planner.lanes.fixed_wing_route`), then a loiter.
- :func:`for_autopilot`: any of these missions as the vehicle's autopilot takes it: with a
  landing at its home after the last item where the autopilot's profile requires one (PX4's
  fixed wings; :func:`gcs.mission_items.landing_items`), 0 for the params it keeps no field
  for (PX4: NAV_TAKEOFF's pitch) and item 0 marked current where that is how the autopilot
  learns where a new mission begins (PX4); unchanged otherwise (ArduPilot).

Positions in km east/north of the scenario origin; altitudes relative to home
(MAV_FRAME_GLOBAL_RELATIVE_ALT); psi in radians counter-clockwise from east.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import shapely
from shapely.ops import nearest_points

from gcs import mission_items as mi
from gcs.arrival import turn_radius_km
from planner.lanes import fixed_wing_route

__all__ = ["TARGET_ACCEPTANCE_M", "strike_items", "skip_behind", "region_waypoint_km", "region_items",
           "region_speed_mps", "lane_items", "for_autopilot"]

TARGET_ACCEPTANCE_M = 1.0


def strike_items(waypoints_km, *, origin, altitude_rel_m: float, airspeed_mps: float) -> tuple:
    """The strike mission of one vehicle; the last item is the target, accepted within 1 m."""
    items = mi.strike_mission(np.asarray(waypoints_km, dtype=float), origin=origin, altitude_m=altitude_rel_m,
                              airspeed_mps=airspeed_mps)
    return items[:-1] + (dataclasses.replace(items[-1], param2=TARGET_ACCEPTANCE_M),)


def skip_behind(waypoints_km: np.ndarray, heading_rad: float | None, v_mps: float, *,
                turn_rate_dps: float, radii: float) -> np.ndarray:
    """Leave out the leading vertices (after the start) within ``radii`` turn radii of the start
    and behind the vehicle (more than 90 deg off its heading ``heading_rad``): it joins the path
    at the next vertex. The start and the target are always kept."""
    wps = np.asarray(waypoints_km, dtype=float)
    if heading_rad is None or len(wps) < 3:
        return wps
    hd = np.array([np.cos(heading_rad), np.sin(heading_rad)])
    near_km = radii * turn_radius_km(v_mps, turn_rate_dps)
    return np.vstack([wps[:1], wps[_first_not_behind(wps, 1, wps[0], hd, near_km):]])


def _first_not_behind(wps: np.ndarray, j: int, from_km: np.ndarray, hd: np.ndarray, near_km: float) -> int:
    """The first index from ``j`` of a vertex of ``wps`` that is not both within ``near_km`` of
    ``from_km`` and behind it (more than 90 deg off the unit heading ``hd``); the last vertex
    (the target) at the latest: the rule of :func:`skip_behind` and :func:`join_index`."""
    while j < len(wps) - 1:
        d = wps[j] - from_km
        if not (float(np.hypot(*d)) < near_km and float(d @ hd) < 0):
            break
        j += 1
    return j


def join_index(position_km, heading_rad: float | None, waypoints_km: np.ndarray, v_mps: float, *,
               turn_rate_dps: float, radii: float) -> int:
    """The index of the first of a new mission's ``waypoints_km`` (its waypoints, the target last)
    that a vehicle at ``position_km`` heading ``heading_rad`` should fly to when it takes the
    mission, which may be a while after it was planned (a slow upload): the vehicle is placed on
    the nearest leg it flies along (heading within 90 deg of the leg's direction, within ``radii``
    turn radii of it) and flies to that leg's end, unless it is still before the leg's start;
    then, as :func:`skip_behind`, waypoints within ``radii`` turn radii behind it are passed too.
    The target is never passed; a vehicle on no leg begins at the first waypoint."""
    wps = np.asarray(waypoints_km, dtype=float)
    if heading_rad is None or position_km is None or len(wps) < 2:
        return 0
    p = np.asarray(position_km, dtype=float)
    hd = np.array([np.cos(heading_rad), np.sin(heading_rad)])
    near_km = radii * turn_radius_km(v_mps, turn_rate_dps)
    a, leg = wps[:-1], np.diff(wps, axis=0)
    length = np.maximum(np.hypot(leg[:, 0], leg[:, 1]), 1e-12)
    u = leg / length[:, None]
    t = np.clip(np.einsum("ij,ij->i", p - a, u) / length, 0.0, 1.0)
    dist = np.hypot(*(a + t[:, None] * leg - p).T)
    along = (u @ hd > 0) & (dist < near_km)
    j = 0
    if along.any():
        k = int(np.argmin(np.where(along, dist, np.inf)))
        j = k if t[k] <= 0 else k + 1
    return min(_first_not_behind(wps, j, p, hd, near_km), len(wps) - 1)


def _to_segment_km(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = min(max(float((p - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0), 1.0)
    return float(np.hypot(*(a + t * ab - p)))


def past_waypoints(position_km, heading_rad: float | None, waypoints_km: np.ndarray, index: int) -> int:
    """``index`` of the waypoint a vehicle flies to (as its autopilot last reported), moved on past
    the waypoints it has visibly passed: it is beyond the line through the waypoint square to the
    next leg, heads along that leg, and is nearer that leg than the one it came by. An L1 follower
    switches at the waypoint, and the report of the switch may come late (lost on the link).
    Never past the target (the last)."""
    wps = np.asarray(waypoints_km, dtype=float)
    j = min(max(int(index), 0), len(wps) - 1)
    if heading_rad is None or position_km is None:
        return j
    p = np.asarray(position_km, dtype=float)
    hd = np.array([np.cos(heading_rad), np.sin(heading_rad)])
    while j < len(wps) - 1:
        a, b = wps[j], wps[j + 1]
        came = _to_segment_km(p, wps[j - 1], a) if j > 0 else float(np.hypot(*(p - a)))
        if float((p - a) @ (b - a)) > 0 and float(hd @ (b - a)) > 0 and _to_segment_km(p, a, b) <= came:
            j += 1
            continue
        break
    return j


def region_waypoint_km(position_km, region: shapely.Polygon | None, base_km) -> np.ndarray:
    """Where a vehicle dropped from the strike goes: the nearest point of the region, else its base."""
    if region is None or position_km is None:
        return np.asarray(base_km, dtype=float)
    return np.asarray(nearest_points(region, shapely.Point(position_km))[0].coords[0], dtype=float)


def region_speed_mps(v_min_mps: float, v_max_mps: float) -> float:
    """Transit airspeed to the region: the middle of the vehicle's speed range."""
    return min(max(v_min_mps, 0.5 * (v_min_mps + v_max_mps)), v_max_mps)


def region_items(point_km, *, origin, altitude_rel_m: float, v_min_mps: float, v_max_mps: float,
                 loiter_radius_m: float) -> tuple:
    """Fly to ``point_km`` and loiter there."""
    return mi.surveillance_mission(np.asarray(point_km, dtype=float)[None, :], origin=origin,
                                   altitude_m=altitude_rel_m, airspeed_mps=region_speed_mps(v_min_mps, v_max_mps),
                                   loiter_radius_m=loiter_radius_m)


def lane_items(lane_waypoints_km, *, origin, altitude_rel_m: float, v_mps: float, turn_rate_dps: float,
               lead_in_km: float, loiter_radius_m: float, max_items: int) -> tuple:
    """A surveyor's lanes as a fixed-wing route flown at ``v_mps``, then a loiter. Each pass is
    flown from at least ``lead_in_km`` (and two turn radii) before its strip, so the vehicle is
    on the pass line inside it; turn arcs get fewer points when the mission would not fit in
    ``max_items``. The last lane waypoint is item ``len(items) - 2``."""
    r_km = turn_radius_km(v_mps, turn_rate_dps)
    n_pass = len(lane_waypoints_km) // 2
    arcs = next((k for k in (4, 2, 0) if (k + 2) * n_pass + 2 <= max_items), 0)
    route = fixed_wing_route(lane_waypoints_km, turn_radius_km=r_km, lead_km=max(lead_in_km, 2 * r_km),
                             arc_points=arcs)
    return mi.surveillance_mission(route, origin=origin, altitude_m=altitude_rel_m, airspeed_mps=v_mps,
                                   loiter_radius_m=loiter_radius_m)


def for_autopilot(items, profile, home) -> tuple:
    """``items`` as the autopilot of ``profile`` (:class:`gcs.autopilot.AutopilotProfile`) takes
    them: the params it does not store set to 0 (so that they read back as sent), item 0 marked
    current where the profile says the upload chooses the first item so, and a landing at
    ``home`` (a :class:`gcs.vehicle_telemetry.Position`) appended where the profile says every
    mission needs one (without a known home, none)."""
    unstored = profile.unstored_params
    items = tuple(dataclasses.replace(it, **{f"param{n}": 0.0 for c, n in unstored if c == it.command})
                  if any(c == it.command for c, _ in unstored) else it for it in items)
    if profile.marks_first_current and items:
        items = (dataclasses.replace(items[0], current=1),) + items[1:]
    if not profile.landing_required or home is None or not items:
        return items
    return mi.landing_items(items, home.lat_deg, home.lon_deg)
