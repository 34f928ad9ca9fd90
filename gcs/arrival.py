"""Arrival control for simultaneous and sequenced arrivals: pure functions, no I/O.

The planner (thesis eq. 3.15) flies each vehicle at v_i = L_i / ETA on its straight-leg path.
A fixed wing also loses path in its turns; while en route the executive therefore re-issues
DO_CHANGE_SPEED so that each vehicle covers its *remaining* path, turn losses included, in the
time left to the team's arrival (:func:`speed_command`), and moves the team's arrival time
later when a member can no longer make it, or earlier when one runs ahead of it even at its
v_min (:func:`flyable_arrival`, :func:`arrival_bounds`, used by :mod:`gcs.strike_phase`).
With tight or loose sequencing (thesis Section 3.1) each vehicle flies to its own time
T_S + offset_i; moving the team's time moves T_S, so every interval is kept.

Conventions: positions in km east/north of the scenario origin; ``psi`` (heading) in radians
counter-clockwise from east, as the planner's geometry; compass headings (degrees clockwise
from north, as MAVLink reports them) are converted once, by :func:`psi_from_compass_deg`.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["TURN_LOSS_TABLE", "DEFAULT_TURN_RATE_DPS", "turn_radius_km", "psi_from_compass_deg",
           "turn_loss_km", "remaining_path_km", "speed_command", "solve_speed", "arrival_bounds",
           "flyable_arrival", "passing_time_s"]

#: extra distance flown at a waypoint turn of angle phi, in turn radii R = v / turn rate, for a
#: fly-over L1 follower (the vehicle passes the waypoint, then turns onto the next leg), as
#: measured on mavlink_sim's kinematics (tests/test_arrival.py re-measures it)
TURN_LOSS_TABLE = ((0.0, 0.0), (45.0, 0.0), (60.0, 0.07), (90.0, 0.59), (120.0, 1.54),
                   (150.0, 2.77), (170.0, 7.85), (180.0, 12.0))
DEFAULT_TURN_RATE_DPS = 18.0

#: below these the remaining path says nothing useful about the speed to fly
NEAR_KM = 0.2
LAST_SECOND_S = 1.0


def turn_radius_km(v_mps: float, turn_rate_dps: float = DEFAULT_TURN_RATE_DPS) -> float:
    """Turn radius R = v / omega (km) of a vehicle flying ``v_mps`` at ``turn_rate_dps``."""
    return float(v_mps) / math.radians(turn_rate_dps) / 1000.0


def psi_from_compass_deg(heading_deg: float | None) -> float | None:
    """Compass heading (deg, clockwise from north) -> psi (rad, counter-clockwise from east)."""
    return None if heading_deg is None else math.pi / 2 - math.radians(heading_deg)


def turn_loss_km(phi_rad, turn_radius_km: float) -> np.ndarray:
    """Extra path (km) of turns of ``phi_rad`` (array) with radius ``turn_radius_km`` (TURN_LOSS_TABLE)."""
    deg, f = np.asarray(TURN_LOSS_TABLE).T
    return np.interp(np.degrees(np.abs(phi_rad)), deg, f) * turn_radius_km


def remaining_path_km(position_km, waypoints_km: np.ndarray, next_index: int, *,
                      turn_radius_km: float = 0.0, heading_rad: float | None = None) -> float:
    """Length of the path still to fly: position -> waypoints[next_index] -> ... -> last (km),
    plus the turn losses (:func:`turn_loss_km`) at the waypoints still to turn at and, given the
    vehicle's heading (psi), the turn onto the first leg."""
    wps = np.asarray(waypoints_km, dtype=float)
    j = min(max(int(next_index), 0), len(wps) - 1)
    p = np.asarray(position_km, dtype=float)
    pts = np.vstack([p[None, :], wps[j:]])
    legs = np.diff(pts, axis=0)
    d = float(np.sum(np.hypot(legs[:, 0], legs[:, 1])))
    if turn_radius_km > 0 and len(legs) > 1:
        h = np.arctan2(legs[:, 1], legs[:, 0])
        phi = np.angle(np.exp(1j * np.diff(h)))
        d += float(np.sum(turn_loss_km(phi, turn_radius_km)))
    # the turn onto the first leg, unless the waypoint is so close that the bearing to it says
    # nothing about the turn still to fly (the vehicle is passing beside it)
    if turn_radius_km > 0 and heading_rad is not None and len(legs) and np.hypot(*legs[0]) > 2 * turn_radius_km:
        phi0 = np.angle(np.exp(1j * (np.arctan2(legs[0, 1], legs[0, 0]) - heading_rad)))
        d += float(turn_loss_km(phi0, turn_radius_km))
    return d


def speed_command(remaining_km: float, time_left_s: float, v_min_mps: float, v_max_mps: float) -> float:
    """Airspeed (m/s) that covers ``remaining_km`` in ``time_left_s``, clamped to [v_min, v_max]."""
    if time_left_s <= 0:
        return float(v_max_mps)
    v = 1000.0 * remaining_km / time_left_s
    return float(min(max(v, v_min_mps), v_max_mps))


def solve_speed(position_km, waypoints_km, next_index: int, heading_rad: float | None, time_left_s: float,
                v_now_mps: float, v_min_mps: float, v_max_mps: float,
                turn_rate_dps: float = DEFAULT_TURN_RATE_DPS) -> float | None:
    """The airspeed that flies the remaining path (turn losses at the radius of that same speed)
    in ``time_left_s``; None when the vehicle is too close to the target, or too near the time,
    for a command to mean anything."""
    cmd = v_now_mps
    for _ in range(3):  # the turn radius depends on the speed being solved for
        d_km = remaining_path_km(position_km, waypoints_km, next_index,
                                 turn_radius_km=turn_radius_km(cmd, turn_rate_dps), heading_rad=heading_rad)
        if time_left_s < LAST_SECOND_S or d_km < NEAR_KM:
            return None
        cmd = speed_command(d_km, time_left_s, v_min_mps, v_max_mps)
    return cmd


def arrival_bounds(position_km, waypoints_km, next_index: int, heading_rad: float | None, t_s: float,
                   v_min_mps: float, v_max_mps: float,
                   turn_rate_dps: float = DEFAULT_TURN_RATE_DPS) -> tuple[float, float, float]:
    """(earliest, latest, remaining km): the mission times a vehicle at ``t_s`` can still reach
    the target at, flying its remaining path at v_max (turn radius of v_max) or at v_min."""
    d_km = remaining_path_km(position_km, waypoints_km, next_index,
                             turn_radius_km=turn_radius_km(v_max_mps, turn_rate_dps), heading_rad=heading_rad)
    return t_s + 1000.0 * d_km / v_max_mps, t_s + 1000.0 * d_km / v_min_mps, d_km


def flyable_arrival(arrival_t_s: float, t_s: float, members, offsets_s=None) -> float:
    """The team's arrival time, moved later when a member cannot make the planned one.

    ``members``: per team member (path_km incl. turn losses, v_min_mps, v_max_mps) from the
    plan's instant ``t_s``. A member planned at (or near) its v_max would arrive late alone;
    instead the whole team aims at the earliest time that member can make, if every other
    member can still slow down to it (v >= v_min); otherwise the planned time stands.
    ``offsets_s``: each member's arrival after the team's time (sequencing; default 0): the
    team's time T_S moves and every member keeps its offset.
    """
    members = list(members)
    if not members:
        return arrival_t_s
    offs = [0.0] * len(members) if offsets_s is None else [float(o) for o in offsets_s]
    latest = max(t_s + 1000.0 * d_km / v_max - o for (d_km, _, v_max), o in zip(members, offs))
    if latest <= arrival_t_s:
        return arrival_t_s
    if any(1000.0 * d_km / (latest + o - t_s) < v_min for (d_km, v_min, _), o in zip(members, offs)):
        return arrival_t_s
    return latest


#: how far (km) from a point a track's closest approach may pass and still date the point's reaching
PASSING_MAX_KM = 0.5


def passing_time_s(track, point_km, until_s: float, samples: int = 30) -> float | None:
    """Mission time a vehicle passed closest to ``point_km``, from its last ``samples`` track
    points (t, x_km, y_km) up to ``until_s``: the closest approach of the track's segments, each
    flown at constant speed; a point ahead of the track's last point (the vehicle reached it
    after its last sample, and no later one is in yet) by the last segment flown on, at most
    PASSING_MAX_KM further, and not later than ``until_s``. For a waypoint whose
    MISSION_ITEM_REACHED was lost (the instant the next MISSION_CURRENT showed it is later, by the
    telemetry's period or more); None when the track has no segment, or passes further than
    PASSING_MAX_KM."""
    a = np.asarray([p for p in track if p[0] <= until_s][-samples:], dtype=float).reshape(-1, 3)
    if len(a) < 2:
        return None
    t, xy = a[:, 0], a[:, 1:]
    p0, seg = xy[:-1], np.diff(xy, axis=0)
    q = np.asarray(point_km, dtype=float)
    f = np.clip(np.einsum("ij,ij->i", q - p0, seg) / np.maximum(np.einsum("ij,ij->i", seg, seg), 1e-12), 0.0, 1.0)
    d = np.hypot(*(p0 + f[:, None] * seg - q).T)
    k = int(np.argmin(d))
    if k == len(seg) - 1 and f[k] >= 1.0:  # ahead of the last point: flown on along the last segment
        length, r = float(np.hypot(*seg[k])), q - xy[-1]
        ahead = float(r @ seg[k]) / max(length, 1e-12)
        beside = abs(float(seg[k][0] * r[1] - seg[k][1] * r[0])) / max(length, 1e-12)
        if 0.0 < ahead <= PASSING_MAX_KM and beside <= PASSING_MAX_KM and length > 0.0:
            return min(float(t[-1] + ahead / length * (t[-1] - t[-2])), float(until_s))
    if d[k] > PASSING_MAX_KM:
        return None
    return float(t[k] + f[k] * (t[k + 1] - t[k]))
