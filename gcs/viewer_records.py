"""What the mission viewer is fed, as typed records: a vehicle's pose and its panel row.

Plain values in the scene frame (x east km, y north km, z up from home), never planner or
executive objects; a feed (:mod:`gcs.viewer_feed`) converts the GCS's news into these.
NamedTuples, because ``update_vehicles`` may be called at MAVLink rates.
"""

from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ["VehiclePose", "VehicleRow", "PanelStatus", "MissionSummary", "checked_pose"]


class VehiclePose(NamedTuple):
    """Where a vehicle is and where it points: its marker and the end of its trail."""

    x_km: float
    y_km: float
    altitude_rel_m: float  # above home (the scene's z = 0)
    heading_rad: float  # psi of thesis eq. 3.6: counter-clockwise from east
    speed_mps: float | None = None


class VehicleRow(NamedTuple):
    """One row of the panel's vehicle table (None: unknown, shown as an en dash)."""

    id: int
    state: str  # e.g. the vehicle's mission phase
    speed_mps: float | None = None
    cost: float | None = None
    v_min_mps: float | None = None
    v_max_mps: float | None = None
    coverage: float | None = None  # fraction of its surveillance strip swept (None: not surveying)
    lat_deg: float | None = None
    lon_deg: float | None = None
    v_max_nominal_mps: float | None = None  # healthy v_max: the fault controls' k = v_max / this
    sensor_mul: float | None = None  # sensor range / nominal


class PanelStatus(NamedTuple):
    """The panel's mission line and vehicle table, as one ``set_status`` call gave them."""

    mission_time_s: float
    speedup: float  # simulated seconds per wall second (0: unknown)
    paused: bool
    team: tuple[int, ...]
    arrival_t_s: float | None  # mission time the strike team flies to arrive at
    vehicles: tuple[VehicleRow, ...]
    phase: str = ""  # the mission phase whose team is shown ("strike", "surveillance", "ended")
    swept: float | None = None  # share of the border region swept (None: the mean of the rows' strips)


class MissionSummary(NamedTuple):
    """What the panel shows once the mission is over: a headline and a few lines (markdown)."""

    succeeded: bool
    headline: str
    lines: tuple[str, ...] = ()


def checked_pose(vid: int, pose: VehiclePose) -> VehiclePose:
    """``pose`` if it is a VehiclePose of finite numbers; ValueError naming ``vid`` otherwise."""
    if not isinstance(pose, VehiclePose):
        raise ValueError(f"update_vehicles[{vid}]: expected a VehiclePose, got {type(pose).__name__}")
    isfinite = math.isfinite
    if not (isfinite(pose.x_km) and isfinite(pose.y_km) and isfinite(pose.altitude_rel_m)
            and isfinite(pose.heading_rad)):
        raise ValueError(f"update_vehicles[{vid}]: expected finite x_km, y_km, altitude_rel_m and "
                         f"heading_rad, got {tuple(pose[:4])}")
    return pose
