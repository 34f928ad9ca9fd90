"""Autopilot profiles: what the GCS does differently for each autopilot, as that autopilot documents it.

The GCS learns what it talks to from HEARTBEAT.autopilot, which chooses the profile here, and
from AUTOPILOT_VERSION, asked for at discovery (:mod:`gcs.autopilot_version`: the firmware
version it says, and the capability bits it checks against what the GCS does); it follows that
autopilot's documented behaviour. The project's simulator presents as ArduPlane and gets the
ArduPilot profile like any ArduPlane. No case is keyed on "is it ours".

:data:`ARDUPILOT_PLANE` (ArduPilot's Plane: ``ArduPlane/mode.h``, ``GCS_Mavlink.cpp``,
``libraries/GCS_MAVLink/MissionItemProtocol*.cpp``):

- mission item 0 is home; the plan starts at item 1;
- custom modes MANUAL 0, CIRCLE 1, AUTO 10, RTL 11, LOITER 12, TAKEOFF 13, GUIDED 15, set by
  MAV_CMD_DO_SET_MODE (param1 = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, param2 = custom mode);
- MAV_CMD_MISSION_START takes first/last = 0/0 only, and needs the vehicle armed;
- a mission re-uploaded in AUTO keeps the current index: MAV_CMD_DO_SET_MISSION_CURRENT chooses
  where the new one starts;
- on read-back, positions sent in the ``*_INT`` frames come back in the float frames
  (GLOBAL_RELATIVE_ALT_INT 6 -> GLOBAL_RELATIVE_ALT 3, GLOBAL_INT 5 -> GLOBAL 0) and items
  without a position in MAV_FRAME_MISSION 2 come back in frame 0;
- MAV_CMD_DO_CHANGE_SPEED as a command is taken in AUTO and GUIDED only;
- airspeed limits AIRSPEED_MIN / AIRSPEED_MAX (m/s); after the last mission item it flies RTL;
- parameter values are C-cast to the float field (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST).

:data:`PX4_PLANE` (PX4 v1.15 fixed wing: ``src/modules/commander/px4_custom_mode.h``,
``src/modules/mavlink/mavlink_mission.cpp``, ``mavlink_parameters.cpp``,
``src/modules/navigator/navigator_main.cpp``, ``MissionFeasibility/FeasibilityChecker.cpp``):

- mission item 0 is the plan's first item (no home item);
- modes are main / sub modes, ``custom_mode = main << 16 | sub << 24`` (px4_custom_mode):
  AUTO.MISSION 4/4, AUTO.LOITER 4/3, AUTO.RTL 4/5, AUTO.TAKEOFF 4/2, AUTO.LAND 4/6, MANUAL 1/0,
  set by MAV_CMD_DO_SET_MODE (param1 base mode with the custom flag, param2 main, param3 sub);
- MAV_CMD_MISSION_START switches to AUTO.MISSION and arms the vehicle ("Armed by mission
  start"); refused while the pre-arm checks fail (the GCS tries again). Its param1 sets the
  current item (navigator), which is how the current item is set: v1.15 answers
  MAV_CMD_DO_SET_MISSION_CURRENT with UNSUPPORTED;
- an uploaded mission begins at the item marked ``current`` in the upload; with none marked, the
  old index is kept (clamped to the new mission: ``mission_base.cpp``), so a re-plan shorter
  than the mission in force would begin at its end -- at the landing. The GCS marks item 0, and
  PX4 flies a new mission from its first item on acceptance;
- a fixed-wing mission must contain a landing (MIS_TKO_LAND_REQ = 2): without one the upload is
  ACCEPTED but the navigator rejects it ("Landing waypoint/pattern required") and loiters. The
  GCS ends every mission with an approach waypoint and NAV_LAND at home
  (:func:`gcs.mission_items.landing_items`), which a mission ending in NAV_LOITER_UNLIM never
  reaches;
- read-back returns the items as sent, but for the params PX4 keeps no field for (NAV_TAKEOFF's
  param1, the minimum pitch: format_mavlink_mission_item returns it 0; a fixed wing climbs out
  at FW_TKO_PITCH_MIN), which the GCS sends as 0; MAV_CMD_DO_CHANGE_SPEED is taken in every mode;
- airspeed limits FW_AIRSPD_MIN / FW_AIRSPD_MAX (cruise FW_AIRSPD_TRIM), m/s;
- integer parameters travel byte-wise in PARAM_VALUE's float (INT32 bits in the float's bytes,
  MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE, which PX4's AUTOPILOT_VERSION announces);
- MISSION_ITEM_REACHED is sent once and then "another 10 times" (mavlink_mission.cpp), about
  once a second, until another item is reached or the mission changes: the telemetry reports
  it once (:mod:`gcs.telemetry`); a waypoint followed by DO items is reported with the seq of
  the last of them (so no mission the GCS makes puts a DO item after its last waypoint);
- MISSION_CURRENT.mission_state is not filled in (MISSION_STATE_UNKNOWN, read as "not reported").

:data:`GENERIC` (any other MAVLink autopilot): plan from item 0, frames compared as sent.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["FlightMode", "ModeEncoding", "AutopilotProfile", "ARDUPILOT_PLANE", "PX4_PLANE", "GENERIC",
           "profile_for", "px4_custom_mode"]


class FlightMode(enum.Enum):
    MANUAL = "manual"
    CIRCLE = "circle"
    AUTO = "auto"
    RTL = "rtl"
    LOITER = "loiter"
    TAKEOFF = "takeoff"
    GUIDED = "guided"
    LAND = "land"


class ModeEncoding(enum.Enum):
    """How MAV_CMD_DO_SET_MODE carries a custom mode."""

    NUMBER = "param2 = custom mode"  # ArduPilot
    PX4_MAIN_SUB = "param2 = main mode, param3 = sub mode"  # PX4


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """HEARTBEAT.custom_mode of a PX4 main / sub mode (px4_custom_mode.h: the union's bytes 2 and 3)."""
    return (main & 0xFF) << 16 | (sub & 0xFF) << 24


@dataclass(frozen=True)
class AutopilotProfile:
    name: str
    home_offset: int  # wire seq of plan item 0
    custom_modes: dict[FlightMode, int] = field(default_factory=dict)
    mode_encoding: ModeEncoding = ModeEncoding.NUMBER
    speed_min_param: str | None = None
    speed_max_param: str | None = None
    speed_trim_param: str | None = None  # the cruise airspeed (read, not planned with)
    sensor_range_param: str | None = "SENSOR_RANGE"  # asked once; the scenario's value where absent
    #: wire frame sent -> frame the autopilot may report it back in
    readback_frames: dict[int, int] = field(default_factory=dict)
    speed_command_modes: frozenset[FlightMode] = frozenset()
    set_current_after_upload: bool = False  # the current index survives a re-upload in AUTO
    rtl_after_last_item: bool = False
    params_bytewise: bool = False  # integer parameter values travel as their bytes in the float
    landing_required: bool = False  # every mission ends with a landing (appended by the GCS)
    start_arms: bool = False  # MAV_CMD_MISSION_START arms the vehicle itself
    set_current_by_start: bool = False  # the current item is set by MAV_CMD_MISSION_START's param1
    repeats_reached: bool = False  # MISSION_ITEM_REACHED is sent again for the same item
    #: (command, param number) the autopilot does not store: sent as 0, as it reads back
    unstored_params: frozenset[tuple[int, int]] = frozenset()
    marks_first_current: bool = False  # the upload marks item 0 current: it begins there on acceptance
    #: mission items requested at once on download (1: one at a time; ArduPilot answers each
    #: MISSION_REQUEST_INT on its own, MissionItemProtocol::handle_mission_request_int)
    download_window: int = 1

    def mode_of(self, custom_mode: int | None) -> FlightMode | None:
        for mode, number in self.custom_modes.items():
            if number == custom_mode:
                return mode
        return None

    def set_mode_params(self, mode: FlightMode) -> tuple[float, ...] | None:
        """MAV_CMD_DO_SET_MODE's params for ``mode`` (None: this autopilot has no such mode)."""
        number = self.custom_modes.get(mode)
        if number is None:
            return None
        flag = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.mode_encoding is ModeEncoding.PX4_MAIN_SUB:
            return (flag, (number >> 16) & 0xFF, (number >> 24) & 0xFF)
        return (flag, number)

    def same_frame(self, sent: int, got: int) -> bool:
        """Does a read-back frame ``got`` stand for the frame ``sent``?"""
        return sent == got or self.readback_frames.get(sent) == got

    def takes_speed_commands(self, custom_mode: int | None) -> bool:
        return not self.speed_command_modes or self.mode_of(custom_mode) in self.speed_command_modes

    @property
    def limit_params(self) -> tuple[str, ...]:
        """The speed-limit parameters to read (min, max, then the cruise speed where there is one)."""
        return tuple(n for n in (self.speed_min_param, self.speed_max_param, self.speed_trim_param) if n)


ARDUPILOT_PLANE = AutopilotProfile(
    name="ArduPlane", home_offset=1,
    custom_modes={FlightMode.MANUAL: 0, FlightMode.CIRCLE: 1, FlightMode.AUTO: 10, FlightMode.RTL: 11,
                  FlightMode.LOITER: 12, FlightMode.TAKEOFF: 13, FlightMode.GUIDED: 15},
    speed_min_param="AIRSPEED_MIN", speed_max_param="AIRSPEED_MAX",
    readback_frames={mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                     mavlink.MAV_FRAME_GLOBAL_INT: mavlink.MAV_FRAME_GLOBAL,
                     mavlink.MAV_FRAME_MISSION: mavlink.MAV_FRAME_GLOBAL},
    speed_command_modes=frozenset({FlightMode.AUTO, FlightMode.GUIDED}),
    set_current_after_upload=True, rtl_after_last_item=True, download_window=8)

_PX4_MAIN_MANUAL, _PX4_MAIN_AUTO = 1, 4
_PX4_AUTO_TAKEOFF, _PX4_AUTO_LOITER, _PX4_AUTO_MISSION, _PX4_AUTO_RTL, _PX4_AUTO_LAND = 2, 3, 4, 5, 6

PX4_PLANE = AutopilotProfile(
    name="PX4", home_offset=0,
    custom_modes={FlightMode.MANUAL: px4_custom_mode(_PX4_MAIN_MANUAL),
                  FlightMode.AUTO: px4_custom_mode(_PX4_MAIN_AUTO, _PX4_AUTO_MISSION),
                  FlightMode.LOITER: px4_custom_mode(_PX4_MAIN_AUTO, _PX4_AUTO_LOITER),
                  FlightMode.RTL: px4_custom_mode(_PX4_MAIN_AUTO, _PX4_AUTO_RTL),
                  FlightMode.TAKEOFF: px4_custom_mode(_PX4_MAIN_AUTO, _PX4_AUTO_TAKEOFF),
                  FlightMode.LAND: px4_custom_mode(_PX4_MAIN_AUTO, _PX4_AUTO_LAND)},
    mode_encoding=ModeEncoding.PX4_MAIN_SUB,
    speed_min_param="FW_AIRSPD_MIN", speed_max_param="FW_AIRSPD_MAX", speed_trim_param="FW_AIRSPD_TRIM",
    sensor_range_param=None, params_bytewise=True, landing_required=True, start_arms=True,
    set_current_by_start=True, repeats_reached=True,
    unstored_params=frozenset({(mavlink.MAV_CMD_NAV_TAKEOFF, 1)}), marks_first_current=True)

GENERIC = AutopilotProfile(name="generic MAVLink", home_offset=0, speed_min_param="AIRSPEED_MIN",
                           speed_max_param="AIRSPEED_MAX")


def profile_for(autopilot: int | None, vehicle_type: int | None = None) -> AutopilotProfile:
    """The profile of HEARTBEAT.autopilot (``vehicle_type``: HEARTBEAT.type)."""
    if autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return ARDUPILOT_PLANE
    if autopilot == mavlink.MAV_AUTOPILOT_PX4:
        return PX4_PLANE
    return GENERIC
