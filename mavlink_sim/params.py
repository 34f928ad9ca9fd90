"""Parameters of a simulated vehicle and the MAVLink parameter protocol (SPEC 6.3, 6.4).

All parameters are MAV_PARAM_TYPE_REAL32 on the wire. Names follow ArduPlane / ArduPilot SITL
where one exists; SYSID_MYGCS and SYSID_ENFORCE are integers there, and a value set is cut to a
whole number as ArduPilot's ``AP_Param::set_float`` does (v + 0.01 towards v's sign, truncated):

=================  =====  ===  ==========================================================
name               unit   rw   meaning
=================  =====  ===  ==========================================================
AIRSPEED_MIN       m/s    ro   lower airspeed limit v_min (ArduPlane)
AIRSPEED_MAX       m/s    ro   upper airspeed limit k * v_max_nominal: drops on an actuator
                               fault and is then sent unsolicited (ArduPlane)
AIRSPEED_CRUISE    m/s    rw   airspeed used with no speed command, e.g. before a mission
SENSOR_RANGE       m      ro   sensor range m * nominal: drops on a sensor fault and is
                               then sent unsolicited
SIM_ENGINE_MUL     1      rw   actuator effectiveness k in (0, 1] (ArduPilot SITL); setting
                               it injects a loss-of-effectiveness fault
SIM_SENSOR_MUL     1      rw   sensor-range multiplier m > 0; setting it injects a sensor fault
SIM_SPEEDUP        1      rw   simulation speed-up, shared by all vehicles of a simulator;
                               0 pauses (ArduPilot SITL)
SIM_RATE_HZ        Hz     rw   control/integration rate 1 / dt_s, shared by all vehicles of a
                               simulator (ArduPilot SITL's name); lower it (e.g. 4) for
                               speed-ups of 500x and more
SIM_VMAX_NOM       m/s    ro   nominal v_max (k = 1)
SIM_SENSOR_NOM     m      ro   nominal sensor range (m = 1)
SIM_TURN_RATE      deg/s  ro   turn-rate limit |u1| (eq. 3.6)
SIM_ACCEL_MAX      m/s^2  ro   acceleration limit |u2| (eq. 3.6)
WP_RADIUS          m      rw   waypoint acceptance radius when an item's param2 is 0 (ArduPlane)
WP_LOITER_RAD      m      rw   loiter radius (raised to 1.1 x the turn radius) (ArduPlane)
SYSID_THISMAV      1      ro   MAVLink system id (ArduPilot)
SYSID_MYGCS        1      rw   the GCS's system id, 1..255, default 255 (ArduPilot)
SYSID_ENFORCE      1      rw   1: accept MAVLink only from SYSID_MYGCS and this system;
                               0 (default): from any system (ArduPilot;
                               :mod:`mavlink_sim.sender_policy`)
=================  =====  ===  ==========================================================

Names travel as :mod:`mavwire.param_id` encodes and decodes them (the GCS uses the same module).
PARAM_SET of a read-only name or of a value out of range is refused: the vehicle answers
with PARAM_VALUE carrying the unchanged value (the protocol's way to say "not set").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mavwire.param_id import decode_param_id, encode_param_id

__all__ = ["ParamSpec", "PARAM_SPECS", "ParamTable", "rate_hz_of_dt"]


@dataclass(frozen=True)
class ParamSpec:
    name: str
    unit: str
    writable: bool
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    integer: bool = False  # an integer parameter on ArduPilot: stored as a whole number
    default: float | None = None  # the value a vehicle starts with unless its config gives one


PARAM_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("AIRSPEED_MIN", "m/s", False),
    ParamSpec("AIRSPEED_MAX", "m/s", False),
    ParamSpec("AIRSPEED_CRUISE", "m/s", True, 0.0, math.inf, True),
    ParamSpec("SENSOR_RANGE", "m", False),
    ParamSpec("SIM_ENGINE_MUL", "", True, 0.0, 1.0, True),
    ParamSpec("SIM_SENSOR_MUL", "", True, 0.0, 100.0, True),
    ParamSpec("SIM_SPEEDUP", "", True, 0.0, 1e6),
    ParamSpec("SIM_RATE_HZ", "Hz", True, 1.0, 100.0),
    ParamSpec("SIM_VMAX_NOM", "m/s", False),
    ParamSpec("SIM_SENSOR_NOM", "m", False),
    ParamSpec("SIM_TURN_RATE", "deg/s", False),
    ParamSpec("SIM_ACCEL_MAX", "m/s/s", False),
    ParamSpec("WP_RADIUS", "m", True, 0.0, 1e5),
    ParamSpec("WP_LOITER_RAD", "m", True, 0.0, 1e5),
    ParamSpec("SYSID_THISMAV", "", False),
    ParamSpec("SYSID_MYGCS", "", True, 1.0, 255.0, integer=True, default=255.0),
    ParamSpec("SYSID_ENFORCE", "", True, 0.0, 1.0, integer=True, default=0.0),
)


def rate_hz_of_dt(dt_s: float) -> float:
    """SIM_RATE_HZ for the step dt_s (one formula for the simulator and every vehicle)."""
    return 1.0 / dt_s


class ParamTable:
    """Ordered parameter values with range checks; encodes PARAM_VALUE messages."""

    def __init__(self, values: dict[str, float]):
        self.specs = {s.name: s for s in PARAM_SPECS}
        self.names = [s.name for s in PARAM_SPECS]
        values = {**{s.name: s.default for s in PARAM_SPECS if s.default is not None}, **values}
        missing = set(self.names) - set(values)
        extra = set(values) - set(self.names)
        if missing or extra:
            raise ValueError(f"parameter values: missing {sorted(missing)}, unknown {sorted(extra)}")
        self._values = {n: self._as_stored(n, values[n]) for n in self.names}

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def __contains__(self, name: str) -> bool:
        return name in self._values

    def accepts(self, name: str, value: float) -> bool:
        """True when a peer may set ``name`` to ``value`` (writable, finite, in range)."""
        spec = self.specs.get(name)
        if spec is None or not spec.writable or not math.isfinite(value):
            return False
        if value < spec.lo or (spec.lo_open and value == spec.lo) or value > spec.hi:
            return False
        return True

    def _as_stored(self, name: str, value: float) -> float:
        v = float(value)
        if self.specs[name].integer and math.isfinite(v):
            return float(math.trunc(v + math.copysign(0.01, v)))  # AP_Param::set_float's rounding
        return v

    def get(self, name: str, default: float | None = None) -> float | None:
        return self._values.get(name, default)

    def store(self, name: str, value: float) -> bool:
        """Set a value (no permission check; an integer parameter cut as ArduPilot does); True when
        it changed."""
        v = self._as_stored(name, value)
        changed = self._values[name] != v
        self._values[name] = v
        return changed

    def index(self, name: str) -> int:
        return self.names.index(name)

    def value_msg(self, name: str):
        return mavlink.MAVLink_param_value_message(
            encode_param_id(name), self._values[name], mavlink.MAV_PARAM_TYPE_REAL32,
            len(self.names), self.names.index(name))

    #: PARAM_* ``param_id`` field (bytes or str) -> the name (:func:`mavwire.param_id.decode_param_id`)
    decode_id = staticmethod(decode_param_id)
