"""The simulator: N kinematic fixed-wing vehicles, each a MAVLink 2 UDP endpoint (SPEC 6).

The driver of sans-I/O parts. Each vehicle is a :class:`mavlink_sim.vehicle.SimVehicle`
that consumes messages and time and returns an outbox; the :class:`Simulator` owns what
does I/O or keeps time -- one :class:`mavlink_sim.endpoint.UdpEndpoint` per vehicle, the
:class:`mavlink_sim.kinematics.Fleet` (all vehicles as numpy arrays, thesis eq. 3.6), the
:class:`mavlink_sim.stepping.Stepper` (simulated time), the clock -- and carries the
outboxes out: shared settings first, then the messages, in order, each to its destination.

One thread (:mod:`mavlink_sim.io_thread`) runs one selector loop over every socket: it
hands messages to their vehicle, repeats mission requests, advances simulated time to
follow wall time x speed-up, and sends telemetry at per-WALL-second rates (a 1000x
simulation does not flood the link). In lock-step mode the loop only does I/O and
simulated time moves only by :meth:`Simulator.step` / :meth:`Simulator.advance`,
deterministically: the same configuration and inputs give bit-for-bit the same trajectory.

Time stamps carry simulated time t (s since boot): time_boot_ms = t * 1000 and
SYSTEM_TIME.time_unix_usec = (wall clock at boot) + t. Events (MISSION_ITEM_REACHED, a
fault's report) go out at the simulated instant they happen, each followed by SYSTEM_TIME
and GLOBAL_POSITION_INT stamped at that instant, so a GCS learns arrival times to a few ms
at any speed-up.

Speed-up: ``speedup`` at construction, :meth:`set_speedup`, or PARAM_SET of SIM_SPEEDUP
on any vehicle (shared by all vehicles; 0 pauses). The step: ``dt_s``, :meth:`set_dt` or
SIM_RATE_HZ (= 1 / dt_s, shared); 0.1 s costs ~35 us per step for 3 vehicles, so use
0.2-0.25 s (SIM_RATE_HZ 4-5) at 500-1000x. If the stepper cannot keep up, the backlog is
dropped rather than chased and :meth:`achieved_speedup` reports what was reached.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Callable, Iterable, Sequence

import numpy as np

from mavlink_sim.airframe import Airframe
from mavlink_sim.clock import Instant, SimClock
from mavlink_sim.config import ScheduledFault, VehicleConfig, check_fleet
from mavlink_sim.endpoint import LinkCounters, UdpEndpoint, open_endpoints
from mavlink_sim.io_thread import IoThread
from mavlink_sim.kinematics import Fleet
from mavlink_sim.outbox import Outbox
from mavlink_sim.stepping import Stepper, check_dt
from mavlink_sim.tcp_link import TcpLinks
from mavlink_sim.threats import HiddenThreat, ThreatWatch
from mavlink_sim.vehicle import SimVehicle
from mavlink_sim.views import SimulatorViews
from mavwire import MissionItem
from mavwire.faults import FaultKind
from mavwire.threat_report import format_threat_report

__all__ = ["Simulator"]

_TICK_S = 0.005  # wall period of the real-time stepper
_STEP_BUDGET_S = 0.05  # wall time one loop iteration may spend stepping before rebasing
_STREAM_STAGGER = 0.137  # vehicle i's telemetry starts (i * this) mod 1 of an interval late


def _check_args(configs: tuple, dt_s, ports, telemetry_hz: float, faults: tuple) -> None:
    check_fleet(configs, faults)
    check_dt(dt_s)
    if not (math.isfinite(telemetry_hz) and 0 <= telemetry_hz <= 50):
        raise ValueError(f"telemetry_hz: expected 0..50 Hz, got {telemetry_hz!r}")
    if ports is not None and len(ports) != len(configs):
        raise ValueError(f"ports: expected {len(configs)} ports, got {len(ports)}")


def _fleet(configs) -> Fleet:
    """Every vehicle at its home, heading and cruise speed."""
    n = len(configs)
    psi0 = np.radians(90.0 - np.array([c.initial_heading_deg for c in configs]))
    cruise = np.array([c.cruise for c in configs])
    fleet = Fleet(
        x_m=np.zeros(n), y_m=np.zeros(n), psi_rad=psi0, v_mps=cruise,
        v_min_mps=[c.v_min_mps for c in configs], v_max_nom_mps=[c.v_max_mps for c in configs],
        turn_rate_max_rps=np.radians([c.turn_rate_max_dps for c in configs]),
        accel_max_mps2=[c.accel_max_mps2 for c in configs])
    fleet.v_cmd[:] = cruise
    return fleet


class Simulator(SimulatorViews):
    """Simulated vehicles as real MAVLink endpoints.

    configs: one :class:`VehicleConfig` per vehicle (distinct sysids).
    gcs_address: where unsolicited messages go (udpout); None sends only to peers that
        talked to a vehicle. bind_host: address every vehicle socket binds (port 0 =
        ephemeral unless ``ports`` gives one port per vehicle).
    speedup: simulated seconds per wall second (0 = paused). lockstep: time moves only
        by step()/advance(). dt_s: control/integration step (simulated s).
    telemetry_hz: per-wall-second rate of GLOBAL_POSITION_INT, ATTITUDE, VFR_HUD
        (HEARTBEAT, SYS_STATUS, SYSTEM_TIME, MISSION_CURRENT are 1 Hz).
    faults: :class:`ScheduledFault` entries, in each vehicle's mission time.
    signing_key: 32-byte MAVLink 2 signing key shared with the GCS, or None; signing_clock:
        the wall clock (Unix s) outgoing signing timestamps follow (injectable for tests).
    tcp_listen / tcp_connect: (host, port) to serve every vehicle on TCP as well (tcpin), or
        to connect to a GCS listening on TCP (tcp); see :mod:`mavlink_sim.tcp_link`.
    threats: :class:`mavlink_sim.threats.HiddenThreat` sites the vehicles find in flight (pop-up
        threats), each reported by a STATUSTEXT (:mod:`mavwire.threat_report`).
    """

    def __init__(self, configs: Sequence[VehicleConfig], *,
                 gcs_address: tuple[str, int] | None = ("127.0.0.1", 14550),
                 bind_host: str = "127.0.0.1", ports: Sequence[int] | None = None,
                 speedup: float = 1.0, lockstep: bool = False, dt_s: float = 0.1,
                 telemetry_hz: float = 10.0, faults: Iterable[ScheduledFault] = (),
                 signing_key: bytes | None = None, signing_clock: Callable[[], float] = time.time,
                 tcp_listen: tuple[str, int] | None = None, tcp_connect: tuple[str, int] | None = None,
                 threats: Iterable[HiddenThreat] = ()):
        configs, faults = tuple(configs), tuple(faults)
        _check_args(configs, dt_s, ports, telemetry_hz, faults)
        self.configs = configs
        self.lockstep = bool(lockstep)
        self.clock = SimClock(speedup=speedup, lockstep=lockstep)
        self.epoch_us = int(time.time() * 1e6)
        self._lock = threading.RLock()
        self._closed = False
        self._achieved = (time.monotonic(), 0.0)  # (wall, sim) at the last measurement reset
        self.fleet = _fleet(configs)
        self._stepper = Stepper(self.fleet, float(dt_s))
        self._lat0 = np.array([c.home_lat_deg for c in configs])
        self._lon0 = np.array([c.home_lon_deg for c in configs])
        self._h0 = np.array([c.home_alt_m for c in configs])
        self.vehicles = [
            SimVehicle(c, Airframe(self.fleet, i), epoch_us=self.epoch_us, telemetry_hz=telemetry_hz,
                       faults=[f for f in faults if f.sysid == c.sysid], speedup=self.clock.speedup,
                       dt_s=self.dt_s, stream_phase=(i * _STREAM_STAGGER) % 1.0)
            for i, c in enumerate(configs)]
        policies = [v.policy for v in self.vehicles]  # each vehicle's SYSID_MYGCS / SYSID_ENFORCE
        self._links = open_endpoints([c.sysid for c in configs], bind_host=bind_host, ports=ports,
                                     gcs_address=gcs_address, signing_key=signing_key,
                                     signing_clock=signing_clock, policies=policies)
        self._tcp = None
        if tcp_listen is not None or tcp_connect is not None:
            try:
                self._tcp = TcpLinks(sysids=[c.sysid for c in configs], listen=tcp_listen, connect=tcp_connect,
                                     signing_key=signing_key, signing_clock=signing_clock, policies=policies)
            except BaseException:
                for link in self._links:
                    link.close()
                raise
        self._by_sysid = {c.sysid: i for i, c in enumerate(configs)}
        self.threats = ThreatWatch(threats, len(configs))
        self._next_fault_s: float | None = None
        self._telemetry_due_s = 0.0  # wall time of the earliest due telemetry message
        self._io = IoThread([link.sock for link in self._links], lock=self._lock,
                            on_readable=self._on_readable, on_tick=self._on_tick,
                            extra=self._tcp.sockets if self._tcp is not None else None)

    # ================================================================ lifecycle
    def __enter__(self) -> "Simulator":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def start(self) -> None:
        """Start the I/O (and, unless lock-step, real-time stepping) thread."""
        if self._closed:
            raise RuntimeError("simulator was stopped; create a new one")
        if self._io.started:
            return
        with self._lock:
            self.clock.rebase(self.t_s)
            self._achieved = (time.monotonic(), self.t_s)
        self._io.start()

    def stop(self) -> None:
        """Stop the thread (joined) and close every socket. Idempotent."""
        self._io.stop()
        if not self._closed:
            self._closed = True
            for link in self._links:
                link.close()
            if self._tcp is not None:
                self._tcp.close()
            self._io.close()

    close = stop

    @property
    def running(self) -> bool:
        return self._io.running

    @property
    def loop_error(self) -> BaseException | None:
        """The bug that ended the I/O thread, if one did."""
        return self._io.loop_error

    # ================================================================ accessors
    @property
    def sysids(self) -> list[int]:
        return [c.sysid for c in self.configs]

    def index(self, sysid: int) -> int:
        try:
            return self._by_sysid[sysid]
        except KeyError:
            raise ValueError(f"no vehicle with sysid {sysid} (sysids {self.sysids})") from None

    def vehicle(self, sysid: int) -> SimVehicle:
        return self.vehicles[self.index(sysid)]

    def endpoint(self, sysid: int) -> UdpEndpoint:
        """Vehicle ``sysid``'s UDP socket and codec."""
        return self._links[self.index(sysid)]

    def port(self, sysid: int) -> int:
        """Local UDP port of vehicle ``sysid``."""
        return self.endpoint(sysid).port

    @property
    def ports(self) -> list[int]:
        return [link.port for link in self._links]

    @property
    def tcp(self) -> TcpLinks | None:
        """The TCP links (``address`` listened on, ``peers``, ``counters``), or None."""
        return self._tcp

    def counters(self, sysid: int) -> LinkCounters:
        with self._lock:
            return self.endpoint(sysid).counters()

    def speedup(self) -> float:
        return self.clock.speedup

    def achieved_speedup(self, reset: bool = False) -> float:
        """Simulated s per wall s since start (or the last reset)."""
        with self._lock:
            w0, s0 = self._achieved
            now = time.monotonic()
            r = (self.t_s - s0) / max(now - w0, 1e-9)
            if reset:
                self._achieved = (now, self.t_s)
            return r

    # ================================================================ control (local API)
    def set_speedup(self, speedup: float) -> None:
        """Change the speed-up (0 = paused); also SIM_SPEEDUP of every vehicle."""
        with self._lock:
            self.clock.set_speedup(speedup, self.t_s)
            for v in self.vehicles:
                v.store_shared(speedup=self.clock.speedup)
        self._io.wake()

    def set_dt(self, dt_s: float) -> None:
        """Change the control/integration step (simulated s, 0 < dt_s <= 1); also the
        SIM_RATE_HZ parameter (= 1 / dt_s) of every vehicle. Steps stay on the grid k * dt_s."""
        dt_s = check_dt(dt_s)
        with self._lock:
            self._stepper.dt_s = dt_s
            for v in self.vehicles:
                v.store_shared(dt_s=self.dt_s)

    def load_mission(self, sysid: int, items: Sequence[MissionItem]) -> None:
        """Install a mission directly (as if uploaded and accepted)."""
        with self._lock:
            i = self.index(sysid)
            self._carry_out(i, self.vehicles[i].load_mission(items, self.t_s), time.monotonic())

    def start_mission(self, sysid: int, first: int = 0) -> bool:
        with self._lock:
            i, now = self.index(sysid), time.monotonic()
            ok, out = self.vehicles[i].start_mission(first, Instant(self.t_s, now))
            self._carry_out(i, out, now)
            return ok

    def inject_fault(self, sysid: int, kind: FaultKind | str, value: float) -> None:
        """Apply a fault now (kind "actuator": k; "sensor": multiplier), reported as scheduled ones."""
        with self._lock:
            i, now = self.index(sysid), time.monotonic()
            self._carry_out(i, self.vehicles[i].inject_fault(kind, value, Instant(self.t_s, now)), now)

    # ================================================================ vehicles' outboxes
    def _carry_out(self, i: int, out: Outbox, now_wall: float) -> None:
        """Do what vehicle i asked: the shared settings first, then send its messages in order."""
        if out.speedup is not None:
            self.set_speedup(out.speedup)
        if out.dt_s is not None:
            self.set_dt(out.dt_s)
        self._links[i].send_outgoing(out.sends, now_wall, self._tcp)

    def _deliver(self, i: int, msg, addr, now_wall: float) -> None:
        v = self.vehicles[i]
        self._carry_out(i, v.on_message(msg, addr, Instant(self.t_s, now_wall)), now_wall)
        due = v.next_stream_due_s()  # a stream rate may have changed
        if due is not None and due < self._telemetry_due_s:
            self._telemetry_due_s = due

    def _poll_all(self, now_wall: float) -> None:
        now = Instant(self.t_s, now_wall)
        for i, v in enumerate(self.vehicles):
            self._carry_out(i, v.poll(now), now_wall)

    def _send_telemetry(self, now_wall: float) -> None:
        if now_wall < self._telemetry_due_s:
            return
        due = [v.due_streams(now_wall) for v in self.vehicles]
        if any(due):
            lat, lon = self._geodetic_all()
            for i, ids in enumerate(due):
                if ids:
                    out = self.vehicles[i].stream_messages(ids, self.t_s, float(lat[i]), float(lon[i]))
                    self._carry_out(i, out, now_wall)
        ds = [d for d in (v.next_stream_due_s() for v in self.vehicles) if d is not None]
        self._telemetry_due_s = min(ds) if ds else now_wall + 0.25

    # ================================================================ stepping
    @property
    def t_s(self) -> float:
        """Simulated time since boot (s); :meth:`time_s` reads it under the lock."""
        return self._stepper.t_s

    @property
    def dt_s(self) -> float:
        """Control/integration step (simulated s)."""
        return self._stepper.dt_s

    @property
    def steps(self) -> int:
        """Kinematic steps taken so far (each steps all vehicles)."""
        return self._stepper.steps

    def _refresh_next_fault(self) -> None:
        ts = [t for t in (v.pending_fault_time_s() for v in self.vehicles) if t is not None]
        self._next_fault_s = min(ts) if ts else None

    def _fire_faults_if_due(self, now_wall: float) -> None:
        if self._next_fault_s is None or self._next_fault_s > self.t_s + 1e-9:
            return
        now = Instant(self.t_s, now_wall)
        for i, v in enumerate(self.vehicles):
            self._carry_out(i, v.fire_due_faults(now), now_wall)
        self._refresh_next_fault()

    def _advance_to(self, target_s: float, now_wall: float, *, budget_s: float | None = None,
                    exact_end: bool) -> None:
        """Step up to target_s on the grid (exact_end: also a final partial step to target_s),
        a scheduled fault's instant being a step boundary (see :mod:`mavlink_sim.stepping`)."""
        t_start = time.monotonic()
        self._refresh_next_fault()  # a mission may have started since
        self._fire_faults_if_due(now_wall)  # e.g. a fault at mission time 0
        while (end := self._stepper.next_end_s(target_s, exact_end=exact_end,
                                               split_at_s=self._next_fault_s)) is not None:
            for e in self._stepper.step_to(end):
                self._carry_out(e.index, self.vehicles[e.index].on_leg_complete(e.t_s, e.state), now_wall)
            self._fire_faults_if_due(now_wall)
            self._find_threats(now_wall)
            if budget_s is not None and time.monotonic() - t_start > budget_s:
                self.clock.rebase(self.t_s)  # cannot keep up: drop the backlog
                break

    def _find_threats(self, now_wall: float) -> None:
        """Hidden threats a vehicle's sensor footprint now reaches: reported by that vehicle."""
        if not self.threats:
            return
        lat, lon = self._geodetic_all()
        footprint = [v.limits()["sensor_range_m"] for v in self.vehicles]
        for i, j in self.threats.newly_found(lat, lon, footprint):
            t = self.threats.threats[j]
            self._carry_out(i, self.vehicles[i].report_threat(
                format_threat_report(t.lat_deg, t.lon_deg, t.range_m), self.t_s), now_wall)

    def step(self, n: int = 1) -> None:
        """Lock-step: advance n steps of dt_s (sending the events they produce)."""
        if n < 0:
            raise ValueError(f"n: expected >= 0, got {n}")
        with self._lock:
            self._advance_to(self.t_s + n * self.dt_s, time.monotonic(), exact_end=True)

    def advance(self, t_s: float) -> None:
        """Lock-step: advance simulated time by t_s seconds (steps of dt_s, last one partial)."""
        if not (math.isfinite(t_s) and t_s >= 0):
            raise ValueError(f"t_s: expected a finite duration >= 0, got {t_s!r}")
        with self._lock:
            self._advance_to(self.t_s + t_s, time.monotonic(), exact_end=True)

    # ================================================================ I/O loop
    def _next_wakeup(self, now_wall: float) -> float:
        ds = [now_wall + 0.25, self._telemetry_due_s]
        ds.extend(d for d in (v.next_deadline_s() for v in self.vehicles) if d is not None)
        if not self.lockstep and self.clock.speedup > 0:
            ds.append(now_wall + _TICK_S)
        return max(min(ds) - now_wall, 0.0)

    def _on_readable(self, i, now_wall: float) -> None:
        """Vehicle i's UDP socket, or a TCP socket (whose messages go to every vehicle)."""
        if isinstance(i, int):
            for msg, addr in self._links[i].receive(now_wall):
                self._deliver(i, msg, addr, now_wall)
            return
        for msg, addr in self._tcp.on_readable(i):
            for k in range(len(self.vehicles)):
                if self._tcp.admits(k, msg):
                    self._deliver(k, msg, addr, now_wall)

    def _on_tick(self, now_wall: float) -> float:
        """After the messages: protocol retries, real-time stepping, telemetry; the next wait (s)."""
        self._poll_all(now_wall)
        if self._tcp is not None:
            self._tcp.poll(now_wall)
        if not self.lockstep and self.clock.speedup > 0:
            self._advance_to(self.clock.target_s(), now_wall, budget_s=_STEP_BUDGET_S, exact_end=False)
        self._send_telemetry(time.monotonic())
        return min(self._next_wakeup(time.monotonic()), 0.25)
