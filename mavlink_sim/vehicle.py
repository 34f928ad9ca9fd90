"""One simulated vehicle's autopilot as a sans-I/O core (SPEC 6.2-6.4).

:class:`SimVehicle` consumes messages and time and returns an
:class:`mavlink_sim.outbox.Outbox` of the messages it wants sent (each with its
destination: a reply to the sender, or a broadcast to whoever receives its unsolicited
messages) and of the shared settings it asks its simulator to change (SIM_SPEEDUP,
SIM_RATE_HZ). It holds no socket, no clock and no simulator: time comes in as an
:class:`mavlink_sim.clock.Instant` (simulated s for stamps and mission time, wall s for
link timeouts and telemetry rates), and it flies through its
:class:`mavlink_sim.airframe.Airframe`, its row of the simulator's vectorised Fleet.

Entry points: :meth:`~SimVehicle.on_message`, :meth:`~SimVehicle.poll` (mission-protocol
retries), :meth:`~SimVehicle.due_streams` + :meth:`~SimVehicle.stream_messages`
(telemetry), :meth:`~SimVehicle.on_leg_complete` (the Fleet reports a leg ended inside a
step), :meth:`~SimVehicle.fire_due_faults`, and the local API (load_mission,
start_mission, inject_fault).

It presents as ArduPlane: MAV_AUTOPILOT_ARDUPILOTMEGA, ArduPlane's modes
(:mod:`mavlink_sim.plane_modes`), home as mission item 0, ArduPilot's mission protocol and
command results.

Parts: :mod:`mavlink_sim.navigation` (modes, arming, takeoff, legs, mission state),
:mod:`mavlink_sim.commands` (COMMAND_LONG / COMMAND_INT), :mod:`mavlink_sim.mission_protocol`
(upload / download) and :mod:`mavlink_sim.mission_store` (items as stored),
:mod:`mavlink_sim.params` (PARAM_*), :mod:`mavlink_sim.streams` (rates) and
:mod:`mavlink_sim.telemetry` (the messages). Also handled here: MISSION_SET_CURRENT,
SET_MODE (no answer, as ArduPilot: the next HEARTBEAT shows the mode), REQUEST_DATA_STREAM.
Messages whose target system or component is another one are ignored and counted.

Faults (SPEC 6.4): scheduled in mission time, injected, or set by PARAM_SET of
SIM_ENGINE_MUL / SIM_SENSOR_MUL. Each is reported when it happens: unsolicited PARAM_VALUEs,
a STATUSTEXT, SYS_STATUS with the health bits cleared, and the event stamp (SYSTEM_TIME and
GLOBAL_POSITION_INT at that simulated instant) -- unless the vehicle's faults are silent
(``VehicleConfig.silent_faults``): then only the kinematics change (and the throttle shows
it); AIRSPEED_MAX / SENSOR_RANGE keep their nominal values, SYS_STATUS stays healthy, nothing
is broadcast, and a PARAM_SET of SIM_ENGINE_MUL / SIM_SENSOR_MUL is only acknowledged to
its sender. No message a peer sends may stop the
vehicle: a handler that raises is counted in ``handler_errors`` and what it had already
produced is still returned.
"""

from __future__ import annotations

from typing import Iterable, Sequence

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mavlink_sim import commands, telemetry
from mavlink_sim.airframe import Airframe, KinematicState
from mavlink_sim.clock import Instant
from mavlink_sim.config import ScheduledFault, StartState, VehicleConfig
from mavlink_sim.geo import LocalFrame
from mavlink_sim.mission_protocol import VehicleMissionProtocol
from mavlink_sim.mission_store import home_item
from mavlink_sim.navigation import Navigator
from mavlink_sim.outbox import Address, Outbox
from mavlink_sim.params import ParamTable, rate_hz_of_dt
from mavlink_sim.plane_modes import PlaneMode
from mavlink_sim.sender_policy import SenderPolicy
from mavlink_sim.streams import StreamSchedule
from mavwire import MissionItem
from mavwire.faults import FaultKind
from mavwire.threat_report import THREAT_SEVERITY

__all__ = ["SimVehicle", "PlaneMode"]

_NOT_MISSION_PROTOCOL = ("MISSION_SET_CURRENT", "MISSION_CURRENT", "MISSION_ITEM_REACHED")
# the parameters a fault report sends; setting the first one injects the fault
_FAULT_REPORTS = {FaultKind.ACTUATOR: ("SIM_ENGINE_MUL", "AIRSPEED_MAX"),
                  FaultKind.SENSOR: ("SIM_SENSOR_MUL", "SENSOR_RANGE")}
_FAULT_PARAMS = {names[0]: kind for kind, names in _FAULT_REPORTS.items()}


class SimVehicle:
    """The autopilot of one vehicle (not thread-safe: its simulator calls it under a lock).

    ``epoch_us``: wall clock (us since 1970) at simulated t = 0; ``speedup`` and ``dt_s``:
    the simulator's shared settings at construction; ``stream_phase``: stagger of the first
    telemetry, a fraction of each interval; ``faults``: this vehicle's schedule.
    """

    def __init__(self, cfg: VehicleConfig, airframe: Airframe, *, epoch_us: int, telemetry_hz: float = 10.0,
                 faults: Iterable[ScheduledFault] = (), speedup: float = 1.0, dt_s: float = 0.1,
                 stream_phase: float = 0.0, compid: int = mavlink.MAV_COMP_ID_AUTOPILOT1):
        faults = sorted(faults, key=lambda f: f.t_s)
        if any(f.sysid != cfg.sysid for f in faults):
            raise ValueError(f"faults: expected faults of sysid {cfg.sysid} only")
        self.cfg = cfg
        self.sysid, self.compid = cfg.sysid, compid
        self.epoch_us = int(epoch_us)
        self.airframe = airframe
        self.frame = LocalFrame(float(cfg.home_lat_deg), float(cfg.home_lon_deg), float(cfg.home_alt_m))
        self.faults = faults
        self.k = 1.0
        self.sensor_mul = 1.0
        self.ignored_messages = 0  # valid messages addressed to another system
        self.handler_errors = 0  # messages whose handling raised (a bug; the vehicle carries on)
        self.threat_log: list[tuple[str, float]] = []  # (STATUSTEXT text, simulated instant) of each threat report
        self.params = ParamTable({
            "AIRSPEED_MIN": cfg.v_min_mps,
            "AIRSPEED_MAX": cfg.v_max_mps,
            "AIRSPEED_CRUISE": cfg.cruise,
            "SENSOR_RANGE": cfg.sensor_range_m,
            "SIM_ENGINE_MUL": 1.0,
            "SIM_SENSOR_MUL": 1.0,
            "SIM_SPEEDUP": speedup,
            "SIM_RATE_HZ": rate_hz_of_dt(dt_s),
            "SIM_VMAX_NOM": cfg.v_max_mps,
            "SIM_SENSOR_NOM": cfg.sensor_range_m,
            "SIM_TURN_RATE": cfg.turn_rate_max_dps,
            "SIM_ACCEL_MAX": cfg.accel_max_mps2,
            "WP_RADIUS": cfg.acceptance_radius_m,
            "WP_LOITER_RAD": cfg.loiter_radius_m,
            "SYSID_THISMAV": float(cfg.sysid),
        })
        self.policy = SenderPolicy(cfg.sysid, self.params)  # who it listens to: SYSID_MYGCS / SYSID_ENFORCE
        self.mission = VehicleMissionProtocol(
            sysid=cfg.sysid, home=home_item(cfg.home_lat_deg, cfg.home_lon_deg, cfg.home_alt_m))
        self._mission_gen = self.mission.generation
        self._upload_addr: Address | None = None
        self.streams = StreamSchedule(telemetry_hz=telemetry_hz, phase=stream_phase)
        self.nav = Navigator(airframe, self.params, self.frame, self._event_tail, altitude_m=cfg.altitude_m,
                             airborne=cfg.start is StartState.AIRBORNE)
        self.nav.replace_mission(self.mission.items, 0.0, Outbox())  # home only

    # ================================================================== state
    @property
    def nav_mode(self) -> PlaneMode:
        return self.nav.mode

    @property
    def reached_log(self) -> list[tuple[int, float]]:
        """(seq, simulated instant) of every MISSION_ITEM_REACHED sent."""
        return self.nav.reached_log

    def mission_time_s(self, t_s: float) -> float | None:
        """Mission time at simulated instant t_s (None before the first start)."""
        return self.nav.mission_time_s(t_s)

    def limits(self) -> dict[str, float]:
        """v_min_mps, v_max_mps (k v_max_nominal), k, sensor_range_m, sensor_mul."""
        cfg = self.cfg
        return {"v_min_mps": cfg.v_min_mps, "v_max_mps": self.k * cfg.v_max_mps, "k": self.k,
                "sensor_range_m": self.sensor_mul * cfg.sensor_range_m, "sensor_mul": self.sensor_mul}

    def next_deadline_s(self) -> float | None:
        """Wall time at which :meth:`poll` has work (a mission upload in progress), or None."""
        return self.mission.next_deadline_s()

    def store_shared(self, *, speedup: float | None = None, dt_s: float | None = None) -> None:
        """The simulator's shared settings changed: SIM_SPEEDUP, SIM_RATE_HZ (= 1 / dt_s)."""
        if speedup is not None:
            self.params.store("SIM_SPEEDUP", speedup)
        if dt_s is not None:
            self.params.store("SIM_RATE_HZ", rate_hz_of_dt(dt_s))

    # ================================================================== telemetry
    def _snapshot(self, t_s: float, lat_deg: float, lon_deg: float) -> telemetry.Snapshot:
        nav = self.nav
        return telemetry.Snapshot(
            cfg=self.cfg, epoch_us=self.epoch_us, t_s=t_s, lat_deg=lat_deg, lon_deg=lon_deg,
            state=self.airframe.state(), u1_rps=self.airframe.turn_rate_rps(), custom_mode=int(nav.mode),
            auto=nav.auto, mission_seq=nav.current_seq, mission_total=max(len(nav.items) - 1, 0),
            mission_state=nav.mission_state, k=self._announced()[0], sensor_mul=self._announced()[1],
            throttle_frac=self.airframe.throttle_frac(), wind_en_mps=self.airframe.wind_en_mps(),
            armed=nav.armed, airborne=nav.airborne, alt_rel_m=nav.altitude_rel_m())

    def build(self, msg_id: int, t_s: float, lat_deg: float | None = None, lon_deg: float | None = None):
        """Message ``msg_id`` for the state at simulated t_s (None if not one we make);
        lat/lon of the current position when not given."""
        if lat_deg is None or lon_deg is None:
            lat_deg, lon_deg = self.frame.to_geodetic(*self.airframe.xy_m())
        return telemetry.build(msg_id, self._snapshot(t_s, lat_deg, lon_deg))

    def due_streams(self, now_wall: float) -> list[int]:
        return self.streams.due(now_wall)

    def next_stream_due_s(self) -> float | None:
        return self.streams.next_due_s()

    def stream_messages(self, ids: Sequence[int], t_s: float, lat_deg: float, lon_deg: float) -> Outbox:
        """The streamed messages ``ids`` (from :meth:`due_streams`), broadcast."""
        out = Outbox()
        snap = self._snapshot(t_s, lat_deg, lon_deg)
        out.broadcast([telemetry.build(m, snap) for m in ids])
        return out

    def _event_tail(self, t_s: float, state: KinematicState) -> list:
        lat, lon = self.frame.to_geodetic(state.x_m, state.y_m)
        return telemetry.event_tail(self.cfg, self.epoch_us, t_s, lat, lon, state, self.airframe.wind_en_mps(),
                                    self.nav.altitude_rel_m())

    def _announced(self) -> tuple[float, float]:
        """(k, m) as the vehicle tells them: the true values, or healthy ones when its faults are silent."""
        return (1.0, 1.0) if self.cfg.silent_faults else (self.k, self.sensor_mul)

    def _sys_status(self):
        return telemetry.sys_status(*self._announced())

    # ================================================================== local API
    def load_mission(self, items: Sequence[MissionItem], t_s: float = 0.0) -> Outbox:
        """Install a mission directly (as if uploaded and accepted at simulated t_s; item 0 is home)."""
        out = Outbox()
        self.mission.replace(tuple(items))
        self._mission_replaced(out, t_s)
        return out

    def start_mission(self, first: int, now: Instant) -> tuple[bool, Outbox]:
        out = Outbox()
        return self.nav.start_mission(first, now.sim_s, out), out

    def on_leg_complete(self, t_s: float, state: KinematicState) -> Outbox:
        """The Fleet says this vehicle's leg ended at simulated instant t_s, in ``state``."""
        out = Outbox()
        self.nav.on_leg_complete(t_s, state, out)
        return out

    # ================================================================== faults
    def pending_fault_time_s(self) -> float | None:
        """Simulated instant of this vehicle's next scheduled fault (None if none / not started)."""
        if not self.faults or self.nav.mission_t0_s is None:
            return None
        return self.nav.mission_t0_s + self.faults[0].t_s

    def fire_due_faults(self, now: Instant) -> Outbox:
        """Apply every scheduled fault due at simulated instant ``now.sim_s``."""
        out = Outbox()
        while True:
            t = self.pending_fault_time_s()
            if t is None or t > now.sim_s + 1e-9:
                return out
            f = self.faults.pop(0)
            self._apply_fault(f.kind, f.value, now.sim_s, self.airframe.state(), out)

    def inject_fault(self, kind: FaultKind | str, value: float, now: Instant) -> Outbox:
        """Apply a fault now, reported as scheduled ones (ValueError for a kind or value out of range)."""
        f = ScheduledFault(self.sysid, 0.0, kind, value)  # validates
        out = Outbox()
        self._apply_fault(f.kind, f.value, now.sim_s, self.airframe.state(), out)
        return out

    def report_threat(self, text: str, t_s: float) -> Outbox:
        """A threat its sensor found at simulated t_s (:mod:`mavlink_sim.threats`): the STATUSTEXT of
        :mod:`mavwire.threat_report`, then the event stamp."""
        self.threat_log.append((text, t_s))
        out = Outbox()
        out.broadcast([mavlink.MAVLink_statustext_message(THREAT_SEVERITY, text.encode("ascii")[:50], 0, 0),
                       *self._event_tail(t_s, self.airframe.state())])
        return out

    def _set_effectiveness(self, k: float) -> tuple[str, int]:
        """Actuator effectiveness k; the STATUSTEXT text and severity that report it."""
        self.k = k
        self.airframe.set_effectiveness(k)
        vmax = k * self.cfg.v_max_mps
        self.params.store("SIM_ENGINE_MUL", k)
        if not self.cfg.silent_faults:
            self.params.store("AIRSPEED_MAX", vmax)
        self.nav.reapply_cruise()
        if k < 1.0:
            return f"Actuator fault: k={k:.3f}, AIRSPEED_MAX {vmax:.1f} m/s", mavlink.MAV_SEVERITY_WARNING
        return f"Actuator restored: AIRSPEED_MAX {vmax:.1f} m/s", mavlink.MAV_SEVERITY_INFO

    def _set_sensor_mul(self, m: float) -> tuple[str, int]:
        """Sensor-range multiplier m; the STATUSTEXT text and severity that report it."""
        self.sensor_mul = m
        rng = m * self.cfg.sensor_range_m
        self.params.store("SIM_SENSOR_MUL", m)
        if not self.cfg.silent_faults:
            self.params.store("SENSOR_RANGE", rng)
        if m < 1.0:
            return f"Sensor fault: m={m:.3f}, SENSOR_RANGE {rng:.1f} m", mavlink.MAV_SEVERITY_WARNING
        return f"Sensor range: m={m:.3f}, {rng:.1f} m", mavlink.MAV_SEVERITY_INFO

    def _apply_fault(self, kind: FaultKind, value: float, t_s: float, state: KinematicState, out: Outbox,
                     reply_to: Address | None = None) -> None:
        """Set k (actuator) or m (sensor) at simulated instant t_s and report it (SPEC 6.4);
        a silent vehicle only acknowledges a PARAM_SET to its sender."""
        if kind == FaultKind.ACTUATOR:
            text, severity = self._set_effectiveness(float(value))
        else:
            text, severity = self._set_sensor_mul(float(value))
        if self.cfg.silent_faults:
            if reply_to is not None:
                out.reply([self.params.value_msg(_FAULT_REPORTS[kind][0])], reply_to)
            return
        msgs = [self.params.value_msg(n) for n in _FAULT_REPORTS[kind]]
        msgs.append(mavlink.MAVLink_statustext_message(severity, text.encode("ascii")[:50], 0, 0))
        msgs.append(self._sys_status())
        msgs.extend(self._event_tail(t_s, state))
        out.broadcast_and_reply(msgs, reply_to)

    # ================================================================== messages
    def poll(self, now: Instant) -> Outbox:
        """Time-driven mission-protocol work (re-requests, cancel), sent to the uploader."""
        out = Outbox()
        msgs = self.mission.poll(now.wall_s)
        if msgs and self._upload_addr is not None:
            out.reply(msgs, self._upload_addr)
        return out

    def _addressed_here(self, msg) -> bool:
        tgt = getattr(msg, "target_system", None)
        if tgt is not None and tgt not in (0, self.sysid):
            return False
        comp = getattr(msg, "target_component", None)
        return comp is None or comp in (0, self.compid)

    def on_message(self, msg, addr: Address, now: Instant) -> Outbox:
        """Handle one decoded message from ``addr``."""
        out = Outbox()
        if not self._addressed_here(msg):
            self.ignored_messages += 1
            return out
        try:
            t = msg.get_type()
            if t.startswith("MISSION_") and t not in _NOT_MISSION_PROTOCOL:
                self._on_mission_protocol(msg, addr, now, out)
            else:
                handler = _HANDLERS.get(t)
                if handler is not None:
                    handler(self, msg, addr, now, out)
        except Exception:  # noqa: BLE001 - a peer's message must not stop the vehicle (SPEC 10)
            self.handler_errors += 1
        return out

    def _mission_replaced(self, out: Outbox, t_s: float) -> None:
        self._mission_gen = self.mission.generation
        self.nav.replace_mission(self.mission.items, t_s, out)

    def _on_mission_protocol(self, msg, addr: Address, now: Instant, out: Outbox) -> None:
        if msg.get_type() == "MISSION_COUNT":
            self._upload_addr = addr
        running = self.nav.auto and self.nav.mission_state == mavlink.MISSION_STATE_ACTIVE
        out.reply(self.mission.handle(msg, now.wall_s, running=running), addr)
        if self.mission.generation != self._mission_gen:
            self._mission_replaced(out, now.sim_s)

    def _on_mission_set_current(self, msg, addr: Address, now: Instant, out: Outbox) -> None:
        if not self.nav.set_current(int(msg.seq), now.sim_s, out):
            out.reply([mavlink.MAVLink_statustext_message(
                mavlink.MAV_SEVERITY_WARNING, f"Mission seq {msg.seq} out of range".encode(), 0, 0)], addr)
        out.reply([self.nav.mission_current()], addr)

    def request_mode(self, base_mode: int, custom_mode: int, now: Instant, out: Outbox) -> int:
        """SET_MODE / MAV_CMD_DO_SET_MODE as ArduPilot's _set_mode_common: the MAV_RESULT."""
        if base_mode < 0 or not base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return mavlink.MAV_RESULT_DENIED
        mode = PlaneMode.of(custom_mode)
        if mode is None or not self.nav.set_mode(mode, now.sim_s, out):
            return mavlink.MAV_RESULT_FAILED
        return mavlink.MAV_RESULT_ACCEPTED

    def _on_set_mode(self, msg, addr: Address, now: Instant, out: Outbox) -> None:
        self.request_mode(int(msg.base_mode), int(msg.custom_mode), now, out)  # no answer, as ArduPilot

    def _on_request_data_stream(self, msg, addr: Address, now: Instant, out: Outbox) -> None:
        self.streams.request_data_stream(int(msg.req_stream_id), msg.req_message_rate, msg.start_stop != 0)

    def _on_command(self, msg, addr: Address, now: Instant, out: Outbox) -> None:
        commands.handle_command(self, msg, addr, now, out)

    # ---------------------------------------------------------------- parameters
    def _on_param_request_list(self, msg, addr: Address, now: Instant, out: Outbox) -> None:
        out.reply([self.params.value_msg(n) for n in self.params.names], addr)

    def _on_param_request_read(self, msg, addr: Address, now: Instant, out: Outbox) -> None:
        if msg.param_index >= 0:
            if msg.param_index < len(self.params.names):
                out.reply([self.params.value_msg(self.params.names[msg.param_index])], addr)
            return
        name = ParamTable.decode_id(msg.param_id)
        if name in self.params:
            out.reply([self.params.value_msg(name)], addr)

    def _on_param_set(self, msg, addr: Address, now: Instant, out: Outbox) -> None:
        name = ParamTable.decode_id(msg.param_id)
        if name not in self.params:
            return  # unknown parameter: no PARAM_VALUE (as ArduPilot)
        value = float(msg.param_value)
        if not self.params.accepts(name, value):
            out.reply([self.params.value_msg(name)], addr)
            return
        if name in _FAULT_PARAMS:
            self._apply_fault(_FAULT_PARAMS[name], value, now.sim_s, self.airframe.state(), out, addr)
            return
        if name == "SIM_SPEEDUP":  # shared by every vehicle: the simulator applies it
            out.speedup = value
            self.store_shared(speedup=value)
        elif name == "SIM_RATE_HZ":
            out.dt_s = 1.0 / value
            self.store_shared(dt_s=out.dt_s)
        else:
            self.params.store(name, value)
            if name == "AIRSPEED_CRUISE":
                self.nav.reapply_cruise()
            elif name == "WP_LOITER_RAD":
                self.nav.loiter_radius_changed(value)
        out.reply([self.params.value_msg(name)], addr)


_HANDLERS = {
    "COMMAND_LONG": SimVehicle._on_command,
    "COMMAND_INT": SimVehicle._on_command,
    "MISSION_SET_CURRENT": SimVehicle._on_mission_set_current,
    "SET_MODE": SimVehicle._on_set_mode,
    "REQUEST_DATA_STREAM": SimVehicle._on_request_data_stream,
    "PARAM_REQUEST_LIST": SimVehicle._on_param_request_list,
    "PARAM_REQUEST_READ": SimVehicle._on_param_request_read,
    "PARAM_SET": SimVehicle._on_param_set,
}
