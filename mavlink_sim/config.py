"""Vehicle configuration and fault schedule of the simulator (SPEC 6.1, 6.4).

:class:`VehicleConfig` describes one simulated fixed-wing vehicle: its MAVLink system id,
its home (WGS-84 degrees; the vehicle's local east-north frame is centred there), its
constant flight altitude (m above home: altitude separation, SPEC 6.1) and the limits of
the kinematic model, thesis eq. 3.6: airspeed in [v_min, k * v_max] (k = loss-of-
effectiveness coefficient, SPEC 6.4), turn rate |u1| <= turn_rate_max, acceleration
|u2| <= accel_max.

``start``: airborne at its home (armed, LOITER; the default, the thesis's start) or on the
ground there (disarmed, MANUAL), as ArduPlane boots: the GCS arms it and takes off.

With ``silent_faults`` the vehicle's faults change what it can do but announce nothing (no
AIRSPEED_MAX / SENSOR_RANGE change, no STATUSTEXT, healthy SYS_STATUS), as ArduPlane SITL's
SIM_ENGINE_MUL: the GCS has to see them in the telemetry.

:class:`ScheduledFault` is one entry of a fault schedule. Its time ``t_s`` is in the
vehicle's *mission time*: seconds of simulated time since the vehicle first accepted
MAV_CMD_MISSION_START (or first switched to AUTO) -- the thesis's t, and the convention of
a scenario file's ``[[fault]] t_s``. A fault scheduled before the mission starts waits for it.
"""

from __future__ import annotations

import enum
import math
import re
from dataclasses import dataclass

from mavwire.faults import FaultKind  # the GCS's vocabulary too: actuator (k), sensor (m > 0 here)

__all__ = ["VehicleConfig", "StartState", "ScheduledFault", "FaultKind", "FAULT_KINDS", "parse_fault_spec", "check_fleet"]


class StartState(enum.StrEnum):
    """How a vehicle starts (equal to its name as a string: "airborne", "ground")."""

    AIRBORNE = "airborne"  # armed, flying LOITER around its home at its altitude (the thesis's start)
    GROUND = "ground"  # disarmed on the ground at home in MANUAL: arm, then take off (as ArduPlane boots)


FAULT_KINDS = tuple(k.value for k in FaultKind)


def _finite(name: str, value: float) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise ValueError(f"{name}: expected a finite number, got {value!r}")


@dataclass(frozen=True)
class VehicleConfig:
    """One simulated vehicle.  Speeds in m/s, angles in degrees, distances in m."""

    sysid: int
    home_lat_deg: float
    home_lon_deg: float
    altitude_m: float  # flight altitude above home (constant, eq. 3.6: h' = 0)
    v_min_mps: float
    v_max_mps: float  # nominal (k = 1)
    sensor_range_m: float  # nominal (multiplier 1)
    turn_rate_max_dps: float = 18.0  # |psi'| limit; 18 deg/s at 150 m/s is a 477 m turn radius
    accel_max_mps2: float = 5.0  # |V'| limit
    cruise_mps: float | None = None  # airspeed before a mission / with no speed command; None: mid-range
    initial_heading_deg: float = 0.0  # compass heading (deg from north, clockwise) at boot
    home_alt_m: float = 0.0  # home altitude above mean sea level (GLOBAL_POSITION_INT.alt)
    loiter_radius_m: float = 600.0  # default WP_LOITER_RAD (raised to 1.1 x the turn radius)
    acceptance_radius_m: float = 50.0  # default WP_RADIUS, used when an item's param2 is 0
    start: StartState = StartState.AIRBORNE  # airborne at its home, or on the ground there
    silent_faults: bool = False  # faults change the vehicle but are not announced (ArduPlane SITL's SIM_ENGINE_MUL)

    def __post_init__(self):
        if self.start not in tuple(StartState):
            raise ValueError(f"start: expected one of {[s.value for s in StartState]}, got {self.start!r}")
        object.__setattr__(self, "start", StartState(self.start))
        if not isinstance(self.silent_faults, bool):
            raise ValueError(f"silent_faults: expected True or False, got {self.silent_faults!r}")
        if isinstance(self.sysid, bool) or not isinstance(self.sysid, int) or not 1 <= self.sysid <= 254:
            raise ValueError(f"sysid: expected an integer in 1..254, got {self.sysid!r}")
        for name in ("home_lat_deg", "home_lon_deg", "altitude_m", "v_min_mps", "v_max_mps",
                     "sensor_range_m", "turn_rate_max_dps", "accel_max_mps2",
                     "initial_heading_deg", "home_alt_m", "loiter_radius_m", "acceptance_radius_m"):
            _finite(name, getattr(self, name))
        if not -90.0 <= self.home_lat_deg <= 90.0:
            raise ValueError(f"home_lat_deg: expected -90..90, got {self.home_lat_deg}")
        if not -180.0 <= self.home_lon_deg <= 180.0:
            raise ValueError(f"home_lon_deg: expected -180..180, got {self.home_lon_deg}")
        if not 0.0 < self.v_min_mps <= self.v_max_mps:
            raise ValueError(
                f"expected 0 < v_min_mps <= v_max_mps, got {self.v_min_mps}, {self.v_max_mps}")
        for name in ("sensor_range_m", "turn_rate_max_dps", "accel_max_mps2"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}: expected > 0, got {getattr(self, name)}")
        if self.loiter_radius_m < 0 or self.acceptance_radius_m < 0:
            raise ValueError("loiter_radius_m and acceptance_radius_m must be >= 0")
        if self.cruise_mps is not None:
            _finite("cruise_mps", self.cruise_mps)
            if not self.v_min_mps <= self.cruise_mps <= self.v_max_mps:
                raise ValueError(
                    f"cruise_mps: expected within [{self.v_min_mps}, {self.v_max_mps}], got {self.cruise_mps}")

    @property
    def cruise(self) -> float:
        """Cruise airspeed (m/s): ``cruise_mps`` or the middle of [v_min, v_max]."""
        if self.cruise_mps is not None:
            return float(self.cruise_mps)
        return 0.5 * (self.v_min_mps + self.v_max_mps)


@dataclass(frozen=True)
class ScheduledFault:
    """A fault of vehicle ``sysid`` at its mission time ``t_s``.

    kind "actuator": ``value`` is the loss-of-effectiveness coefficient k in (0, 1]
    (v_max = k * v_max_nominal); kind "sensor": ``value`` is the sensor-range multiplier m > 0.
    ``kind`` may be given as a string; it is stored as a :class:`FaultKind`.
    """

    sysid: int
    t_s: float
    kind: FaultKind
    value: float

    def __post_init__(self):
        _finite("t_s", self.t_s)
        _finite("value", self.value)
        if self.t_s < 0:
            raise ValueError(f"t_s: expected >= 0 (mission time, s), got {self.t_s}")
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"kind: expected one of {FAULT_KINDS}, got {self.kind!r}")
        object.__setattr__(self, "kind", FaultKind(self.kind))
        if self.kind is FaultKind.ACTUATOR and not 0.0 < self.value <= 1.0:
            raise ValueError(f"actuator fault: expected k in (0, 1], got {self.value}")
        if self.kind is FaultKind.SENSOR and not self.value > 0.0:
            raise ValueError(f"sensor fault: expected a multiplier > 0, got {self.value}")


def check_fleet(configs: tuple, faults: tuple) -> None:
    """ValueError unless ``configs`` are VehicleConfigs (at least one, distinct sysids) and
    every fault is a ScheduledFault of one of them."""
    if not configs:
        raise ValueError("configs: expected at least one VehicleConfig")
    if not all(isinstance(c, VehicleConfig) for c in configs):
        raise ValueError("configs: expected VehicleConfig instances")
    sysids = [c.sysid for c in configs]
    if len(set(sysids)) != len(sysids):
        raise ValueError(f"configs: duplicate sysid in {sysids}")
    for f in faults:
        if not isinstance(f, ScheduledFault):
            raise ValueError(f"faults: expected ScheduledFault entries, got {f!r}")
        if f.sysid not in sysids:
            raise ValueError(f"faults: no vehicle with sysid {f.sysid} (sysids {sysids})")


_FAULT_RE = re.compile(r"^\s*(\d+)\s*@\s*([0-9.eE+-]+)\s*:\s*([km])\s*=\s*([0-9.eE+-]+)\s*$")


def parse_fault_spec(text: str) -> tuple[int, float, FaultKind, float]:
    """Parse ``VEHICLE@T:k=K`` (actuator) or ``VEHICLE@T:m=M`` (sensor multiplier).

    Returns (vehicle, t_s, kind, value); raises ValueError with what was expected.
    """
    m = _FAULT_RE.match(text)
    if not m:
        raise ValueError(f"bad fault {text!r}: expected VEHICLE@T:k=K or VEHICLE@T:m=M, e.g. 1@100:k=0.545")
    try:
        t_s, value = float(m.group(2)), float(m.group(4))
    except ValueError:
        raise ValueError(f"bad fault {text!r}: T and the value must be numbers") from None
    kind = FaultKind.ACTUATOR if m.group(3) == "k" else FaultKind.SENSOR
    ScheduledFault(1, t_s, kind, value)  # validates ranges
    return int(m.group(1)), t_s, kind, value
