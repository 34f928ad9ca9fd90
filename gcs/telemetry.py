"""Per-vehicle telemetry state, sans-I/O (SPEC 7 "Links", 6.2 event timing, 6.4 fault status).

:class:`TelemetryStore` is fed every accepted message (``update(msg, now) -> list[event]``) and
the clock (``poll(now) -> list[event]``); ``now`` is the GCS's monotonic clock in seconds; the
events are those of :mod:`gcs.telemetry_events` and ``state(sysid)`` is a
:class:`gcs.vehicle_telemetry.VehicleTelemetry` snapshot.
It keeps, per system id: autopilot and link health (discovered by HEARTBEAT; *lost* after
``link_lost_s`` = 3.5 s, QGroundControl's figure, without any message from it: on a lossy link
the heartbeats, one a second, are lost long before the 10 Hz telemetry is; *regained* on the next), position
(GLOBAL_POSITION_INT, plus local east-north km when an origin is given: :func:`gcs.local_plane.plane_km`, the
inverse of :func:`planner.geodesy.enu_km_to_geodetic` as mission items use it), heading,
air/ground speed (VFR_HUD), the vehicle's simulated time (``time_boot_ms`` of SYSTEM_TIME and
the stamped messages), mission progress (MISSION_CURRENT, MISSION_ITEM_REACHED), parameters
(PARAM_VALUE, decoded as the vehicle's autopilot encodes it: :func:`gcs.params.param_value_of`),
the pop-up threats it reports (a STATUSTEXT of :mod:`mavwire.threat_report` is a
:class:`gcs.telemetry_events.ThreatReported` as well as a StatusText) and its limits: the
speed-limit parameters its autopilot's profile names (:mod:`gcs.autopilot`:
AIRSPEED_MIN / AIRSPEED_MAX on ArduPilot, FW_AIRSPD_MIN / FW_AIRSPD_MAX on PX4; m/s) and the
sensor-range parameter (:data:`SENSOR_RANGE_PARAMS`).

MISSION_ITEM_REACHED is one event per item reached, a repeated report dropped and one lost on
the link told from MISSION_CURRENT (:mod:`gcs.item_progress`; stamped as the next stamped message
says). A MISSION_STATE_UNKNOWN (PX4 v1.15 sends 0) is ``mission_state`` None: not reported.

Event time stamps (SPEC 6.2): a MISSION_ITEM_REACHED, fault PARAM_VALUE or STATUSTEXT is held
until the SYSTEM_TIME and GLOBAL_POSITION_INT that stamp it arrive, at most ``event_hold_s``
(:mod:`gcs.held_events`), and carries their time and position.

ArduPilot keeps home at mission item 0: every mission seq this module reports
(``mission_seq``, ``MissionItemReached.seq``) is a *plan* seq (:mod:`gcs.plan_seq`; ``raw_seq``
keeps the wire value).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.autopilot import AutopilotProfile, profile_for
from gcs.held_events import HeldEvents
from gcs.item_progress import ItemProgress
from gcs.local_plane import plane_km
from gcs.params import decode_param_id, param_value_of
from gcs.plan_seq import home_offset, plan_seq, plan_total
from gcs.telemetry_events import (
    FlightData,
    LimitsChanged,
    LinkLost,
    LinkRegained,
    MissionItemReached,
    MissionProgress,
    ParamChanged,
    StatusText,
    ThreatReported,
    VehicleDiscovered,
)
from gcs.vehicle_telemetry import Position, VehicleLimits, VehicleTelemetry
from mavwire.threat_report import parse_threat_report
from planner.scenario import Origin

__all__ = [
    "LINK_LOST_S",
    "EVENT_HOLD_S",
    "SENSOR_RANGE_PARAMS",
    "SPEED_MIN_PARAM",
    "SPEED_MAX_PARAM",
    "TelemetryStore",
    "plane_km",
]

LINK_LOST_S = 3.5
EVENT_HOLD_S = 0.5
SPEED_MIN_PARAM = "AIRSPEED_MIN"  # where the autopilot's profile names none (gcs.autopilot.GENERIC)
SPEED_MAX_PARAM = "AIRSPEED_MAX"
#: sensor-range parameter names understood, first match wins (m)
SENSOR_RANGE_PARAMS = ("SENSOR_RANGE", "SENSOR_RANGE_M")  # mavlink_sim: SENSOR_RANGE


@dataclass
class _Record:
    sysid: int
    component_id: int = 1
    autopilot: int | None = None
    vehicle_type: int | None = None
    last_hb: float | None = None
    last_rx: float | None = None  # any message: a sign of life (a lossy link loses heartbeats first)
    link_ok: bool = False
    lost_at: float | None = None
    time_boot_s: float | None = None
    gpi: tuple | None = None  # (lat_e7, lon_e7, alt_mm, rel_alt_mm, hdg_cdeg)
    gpi_time_s: float | None = None  # its time_boot_ms, s
    heading_deg: float | None = None
    airspeed: float | None = None
    groundspeed: float | None = None
    progress: ItemProgress = field(default_factory=ItemProgress)  # MISSION_CURRENT, items reached (wire seqs)
    reached_time_s: float | None = None
    params: dict = field(default_factory=dict)
    home: tuple | None = None  # (lat_e7, lon_e7, alt_mm)
    system_status: int | None = None
    sensors_health: int | None = None
    base_mode: int | None = None
    custom_mode: int | None = None
    roll_rad: float | None = None
    yawspeed_rps: float | None = None
    held: HeldEvents = field(default_factory=HeldEvents)  # events waiting for their stamp (gcs.held_events)

    @property
    def seq_offset(self) -> int:
        return home_offset(self.autopilot)

    @property
    def profile(self) -> AutopilotProfile:
        return profile_for(self.autopilot, self.vehicle_type)


class TelemetryStore:
    """Vehicle states from messages; events returned by ``update``/``poll`` in order of occurrence."""

    def __init__(self, *, origin: Origin | None = None, link_lost_s: float = LINK_LOST_S,
                 event_hold_s: float = EVENT_HOLD_S, sensor_range_params: tuple[str, ...] = SENSOR_RANGE_PARAMS,
                 own_system: int = 255):
        if not link_lost_s > 0:
            raise ValueError(f"link_lost_s: expected > 0, got {link_lost_s}")
        self.origin = origin
        self.link_lost_s = float(link_lost_s)
        self.event_hold_s = float(event_hold_s)
        self.sensor_range_params = tuple(sensor_range_params)
        self.own_system = own_system
        self._rec: dict[int, _Record] = {}
        self._handlers = {
            "HEARTBEAT": self._heartbeat,
            "GLOBAL_POSITION_INT": self._gpi,
            "SYSTEM_TIME": self._system_time,
            "VFR_HUD": self._vfr_hud,
            "ATTITUDE": self._attitude,
            "MISSION_CURRENT": self._mission_current,
            "MISSION_ITEM_REACHED": self._reached,
            "PARAM_VALUE": self._param_value,
            "STATUSTEXT": self._statustext,
            "HOME_POSITION": self._home,
            "SYS_STATUS": self._sys_status,
        }

    # ------------------------------------------------------------------ queries

    @property
    def sysids(self) -> list[int]:
        """Discovered vehicles (HEARTBEAT seen), sorted."""
        return sorted(s for s, r in self._rec.items() if r.last_hb is not None)

    def __contains__(self, sysid: int) -> bool:
        r = self._rec.get(sysid)
        return r is not None and r.last_hb is not None

    def is_ardupilot(self, sysid: int) -> bool:
        r = self._rec.get(sysid)
        return r is not None and r.seq_offset == 1

    def param(self, sysid: int, name: str) -> float | None:
        r = self._rec.get(sysid)
        return None if r is None else r.params.get(name)

    def params(self, sysid: int) -> dict[str, float]:
        r = self._rec.get(sysid)
        return {} if r is None else dict(r.params)

    def limits(self, sysid: int) -> VehicleLimits:
        r = self._rec.get(sysid)
        return VehicleLimits() if r is None else self._limits(r)

    def _limits(self, r: _Record) -> VehicleLimits:
        sr = next((r.params[n] for n in self.sensor_range_params if n in r.params), None)
        prof = r.profile
        return VehicleLimits(r.params.get(prof.speed_min_param or SPEED_MIN_PARAM),
                             r.params.get(prof.speed_max_param or SPEED_MAX_PARAM), sr)

    def mission_replaced(self, sysid: int) -> None:
        """The GCS has given ``sysid`` a new mission (uploaded and verified): the next report of
        any item is news, even of the item last reported."""
        r = self._rec.get(sysid)
        if r is not None:
            r.progress.replaced()

    def expect_jump(self, sysid: int, raw_seq: int) -> None:
        """The GCS sets item ``raw_seq`` (wire seq) current: the current item moving there is that
        command, not items flown past."""
        r = self._rec.get(sysid)
        if r is not None:
            r.progress.expect_jump(raw_seq)

    def _position(self, gpi: tuple | None) -> Position | None:
        if gpi is None:
            return None
        lat, lon, alt_m, rel_m = gpi[0] / 1e7, gpi[1] / 1e7, gpi[2] / 1000.0, gpi[3] / 1000.0
        xy = None
        if self.origin is not None:
            xy = plane_km(self.origin, lat, lon)
        return Position(lat, lon, alt_m, rel_m, xy)

    def state(self, sysid: int, now: float | None = None) -> VehicleTelemetry:
        r = self._rec.get(sysid)
        if r is None:
            raise KeyError(f"no telemetry from system {sysid}")
        off, p = r.seq_offset, r.progress
        home = None
        if r.home is not None:
            home = self._position((r.home[0], r.home[1], r.home[2], 0))
        return VehicleTelemetry(
            sysid=r.sysid, component_id=r.component_id, autopilot=r.autopilot, vehicle_type=r.vehicle_type,
            is_ardupilot=off == 1, link_ok=r.link_ok, discovered=r.last_hb is not None,
            last_heartbeat_at_s=r.last_hb,
            silent_s=None if (r.last_rx is None or now is None) else max(0.0, now - r.last_rx),
            time_boot_s=r.time_boot_s, position=self._position(r.gpi), heading_deg=r.heading_deg,
            airspeed_mps=r.airspeed, groundspeed_mps=r.groundspeed,
            mission_seq=None if p.mission_seq_raw is None else plan_seq(p.mission_seq_raw, off),
            mission_total=None if p.mission_total_raw is None else plan_total(p.mission_total_raw, off),
            mission_state=None if p.mission_state == mavlink.MISSION_STATE_UNKNOWN else p.mission_state,
            last_reached_seq=None if p.reached_raw is None else plan_seq(p.reached_raw, off),
            last_reached_time_boot_s=r.reached_time_s, limits=self._limits(r), home=home,
            system_status=r.system_status, sensors_health=r.sensors_health, base_mode=r.base_mode,
            custom_mode=r.custom_mode, position_time_boot_s=r.gpi_time_s,
        )

    def states(self, now: float | None = None) -> dict[int, VehicleTelemetry]:
        return {s: self.state(s, now) for s in self.sysids}

    # ------------------------------------------------------------------ feeding

    def update(self, msg, now: float) -> list:
        """Take one accepted message; returns the events it completes (possibly none)."""
        src = msg.get_srcSystem()
        if src == self.own_system or src == 0:
            return []
        kind = msg.get_type()
        if kind == "HEARTBEAT" and (msg.type == mavlink.MAV_TYPE_GCS or msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID):
            return []  # another GCS or a non-autopilot component
        r = self._rec.get(src)
        if r is None:
            r = self._rec[src] = _Record(sysid=src, component_id=msg.get_srcComponent())
        events: list = []
        if r.last_hb is not None:
            r.last_rx = now
            if not r.link_ok and r.lost_at is not None:  # any message after an outage: it is back
                events.append(LinkRegained(r.sysid, now - r.lost_at, now))
                r.link_ok, r.lost_at = True, None
        handler = self._handlers.get(kind)
        if r.held.released_by(kind):
            events += self._flush(r)
        if handler is not None:
            events += handler(r, msg, now) or []
        return events

    def poll(self, now: float) -> list:
        """Link-loss detection and release of held events; call a few times per second."""
        events: list = []
        for r in self._rec.values():
            if r.held.overdue(now, self.event_hold_s):
                events += self._flush(r)
            if r.link_ok and r.last_rx is not None and now - r.last_rx > self.link_lost_s:
                r.link_ok = False
                r.lost_at = now
                events.append(LinkLost(r.sysid, now - r.last_rx, now))
        return events

    # ------------------------------------------------------------------ stamped events

    def _flush(self, r: _Record, position: Position | None = None) -> list:
        out = r.held.release(r.time_boot_s, position if position is not None else self._position(r.gpi))
        for ev in out:
            if isinstance(ev, MissionItemReached):
                r.reached_time_s = ev.time_boot_s
        return out

    # ------------------------------------------------------------------ message handlers

    def _heartbeat(self, r: _Record, m, now: float):
        first = r.last_hb is None
        r.autopilot, r.vehicle_type = m.autopilot, m.type
        r.system_status = m.system_status
        r.base_mode, r.custom_mode = m.base_mode, m.custom_mode
        r.component_id = m.get_srcComponent()
        r.last_hb = r.last_rx = now
        out = []
        if first:
            out.append(VehicleDiscovered(r.sysid, m.autopilot, m.type, now))
        if not r.link_ok:
            if not first and r.lost_at is not None:
                out.append(LinkRegained(r.sysid, now - r.lost_at, now))
            r.link_ok = True
            r.lost_at = None
        return out

    def _stamp(self, r: _Record, time_boot_ms: int) -> None:
        r.time_boot_s = time_boot_ms / 1000.0

    def _gpi(self, r: _Record, m, now: float):
        r.gpi = (m.lat, m.lon, m.alt, m.relative_alt)
        r.gpi_time_s = m.time_boot_ms / 1000.0
        if m.hdg != 65535:
            r.heading_deg = m.hdg / 100.0
        self._stamp(r, m.time_boot_ms)
        if r.held:
            r.held.stamp(m.time_boot_ms / 1000.0)
            return self._flush(r, self._position(r.gpi))
        return None

    def _system_time(self, r: _Record, m, now: float):
        self._stamp(r, m.time_boot_ms)
        r.held.stamp(m.time_boot_ms / 1000.0)
        return None

    def _vfr_hud(self, r: _Record, m, now: float):
        r.airspeed, r.groundspeed = float(m.airspeed), float(m.groundspeed)
        if r.heading_deg is None:
            r.heading_deg = float(m.heading)
        return [FlightData(r.sysid, r.time_boot_s, r.airspeed, r.groundspeed, float(m.throttle), float(m.climb),
                           r.roll_rad, r.yawspeed_rps, now)]

    def _attitude(self, r: _Record, m, now: float):
        self._stamp(r, m.time_boot_ms)
        r.roll_rad, r.yawspeed_rps = float(m.roll), float(m.yawspeed)
        if r.gpi is None:
            r.heading_deg = math.degrees(m.yaw) % 360.0
        return None

    def _mission_current(self, r: _Record, m, now: float):
        total, state = getattr(m, "total", 0), getattr(m, "mission_state", 0)
        reached, changed = r.progress.current(m.seq, total, state, repeats_reached=r.profile.repeats_reached)
        off = r.seq_offset
        for item in reached:  # its MISSION_ITEM_REACHED lost on the link (gcs.item_progress)
            r.held.hold(MissionItemReached, now, sysid=r.sysid, seq=plan_seq(item, off), raw_seq=item, inferred=True)
        if changed:
            return [MissionProgress(r.sysid, plan_seq(m.seq, off), plan_total(total, off), state, now)]
        return None

    def _reached(self, r: _Record, m, now: float):
        if r.progress.reached(m.seq, repeats_reached=r.profile.repeats_reached):
            r.held.hold(MissionItemReached, now, sysid=r.sysid, seq=plan_seq(m.seq, r.seq_offset), raw_seq=m.seq)
        return None

    def _param_value(self, r: _Record, m, now: float):
        name = decode_param_id(m.param_id)
        value = param_value_of(m, bytewise=r.profile.params_bytewise)
        prev = r.params.get(name)
        if prev == value:
            return None
        before = self._limits(r)
        r.params[name] = value
        r.held.hold(ParamChanged, now, sysid=r.sysid, name=name, value=value, previous=prev)
        after = self._limits(r)
        if after != before:
            r.held.hold(LimitsChanged, now, sysid=r.sysid, limits=after, previous=before)
        return None

    def _statustext(self, r: _Record, m, now: float):
        text = m.text.decode("utf-8", "replace") if isinstance(m.text, bytes) else str(m.text)
        text = text.rstrip("\x00")
        r.held.hold(StatusText, now, sysid=r.sysid, severity=m.severity, text=text)
        threat = parse_threat_report(text)
        if threat is not None:  # a pop-up threat (mavwire.threat_report)
            xy = None if self.origin is None else plane_km(self.origin, threat.lat_deg, threat.lon_deg)
            r.held.hold(ThreatReported, now, sysid=r.sysid, lat_deg=threat.lat_deg, lon_deg=threat.lon_deg,
                       range_m=threat.range_m, xy_km=xy)
        return None

    def _home(self, r: _Record, m, now: float):
        r.home = (m.latitude, m.longitude, m.altitude)
        return None

    def _sys_status(self, r: _Record, m, now: float):
        r.sensors_health = m.onboard_control_sensors_health
        return None
