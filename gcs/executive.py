"""The flight executive: the whole thesis mission over MAVLink (SPEC 7, thesis Sections 3.3-3.4, Ch. 4).

Data flows one way: scenario -> :class:`planner.rendezvous.RendezvousPlanner` (plans as plain
data) -> MAVLink mission items (:mod:`gcs.mission_items`) -> vehicles (:class:`gcs.vehicle_client.GcsClient`)
-> telemetry and fault status -> re-plan from the vehicles' current state (SPEC 4.5).

Phases of one vehicle (:class:`Phase`): WAITING (discovered, circling its base), STRIKE (flying
its strike mission), ARRIVED (reached the target), TRANSIT (dropped from the strike team: flying
to the border region and holding there), SURVEY (flying its surveillance lanes, Chapter 4),
STANDBY (not chosen for the surveillance team: holding at the region), DONE (lanes flown), LOST.

Mission time t: seconds since the strike mission started (MAV_CMD_MISSION_START), on each
vehicle's own simulated clock; the GCS estimates a vehicle's clock between messages from the
``time_boot_ms`` stamps it receives (:class:`VehicleClock`), and takes event instants (item
reached, fault) from the stamps the vehicle sends with them (SPEC 6.2).

Fault response: a change of a vehicle's AIRSPEED_MAX / AIRSPEED_MIN (loss of effectiveness,
thesis 3.4.2) or of its sensor range parameter (Section 4.5) re-plans: positions of all strike
vehicles at the fault instant (others extrapolated along their heading), elapsed mission time,
the planner's coordination manager and resource allocation (3.15-3.20); new missions go to every
vehicle whose plan changed; dropped vehicles fly to the border region.  Link loss (no HEARTBEAT
for ``link_lost_s``) re-plans without the vehicle; a vehicle that comes back is offered work.

Simultaneous arrival: while en route the executive re-issues DO_CHANGE_SPEED so that each
vehicle's remaining path length over the time left to the team's arrival time is flown
(:func:`speed_command`): turns and acceleration limits then do not spoil the rendezvous.

After the strike (every team member arrived or lost), the surveillance team is chosen
(:func:`planner.surveillance.choose_team`, whole team vs healthy-only, eq. 4.1) and flies its
boustrophedon lanes, then loiters.  The run ends when every surveillance member flew its lanes.
"""

from __future__ import annotations

import asyncio
import dataclasses
import enum
import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import shapely
from shapely.ops import nearest_points
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs import mission_items as mi
from gcs.report import MissionRecord
from gcs.telemetry import LimitsChanged, LinkLost, LinkRegained, MissionItemReached
from gcs.vehicle_client import FleetUploadError, GcsClient
from planner.rendezvous import RendezvousPlan, RendezvousPlanner, VehicleState
from planner.scenario import Scenario
from planner.lanes import fixed_wing_route
from planner.surveillance import SurveyVehicle, choose_team, survey_team

__all__ = ["Phase", "ExecutiveConfig", "FlightExecutive", "speed_command", "remaining_path_km", "turn_loss_km",
           "TURN_LOSS_TABLE",
           "VehicleClock", "ExecutiveError"]

log = logging.getLogger(__name__)


class ExecutiveError(Exception):
    """The mission cannot go on (no vehicles, a vehicle refused every upload, ...)."""


class Phase(enum.Enum):
    WAITING = "waiting"
    STRIKE = "strike"
    ARRIVED = "arrived"
    TRANSIT = "transit"
    SURVEY = "survey"
    STANDBY = "standby"
    DONE = "done"
    LOST = "lost"


@dataclass
class ExecutiveConfig:
    method: str = "exact"
    split: str = "equal"  # surveillance region division (SPEC 5)
    discover_timeout_s: float = 20.0  # wall
    control_period_s: float = 0.1  # wall, speed-correction loop
    speed_deadband_mps: float = 0.25
    survey_speedup: float | None = None  # SIM_SPEEDUP set for the surveillance phase (simulators only)
    strike_speedup: float | None = None  # SIM_SPEEDUP set at the start (simulators only)
    mission_timeout_s: float = 1800.0  # wall, whole run
    survey: bool = True  # fly the surveillance phase after the strike
    region_loiter_radius_m: float = 600.0
    track_period_s: float = 1.0  # simulated seconds between recorded track points
    lane_lead_in_km: float = 0.5  # each lane pass is flown from at least this far before to this far
    # after its strip (and at least one turn radius), so the vehicle is on the pass line inside it
    turn_rate_dps: float = 18.0  # assumed vehicle turn rate, for turn radius R = v / rate of the lane route
    max_mission_items: int = 1000
    skip_behind_radii: float = 6.0  # re-planned path vertices behind the vehicle within this many turn radii
    # are not flown back to (a fixed wing would loop); see FlightExecutive._skip_behind
    replan_when_late_s: float = 3.0  # re-plan when a member cannot make the team's time by this much
    fault_debounce_s: float = 0.03  # wall: faults reported within this of each other share one re-plan


# --------------------------------------------------------------------------- pure helpers


#: extra distance flown at a waypoint turn of angle phi, in turn radii R = v / turn rate, for a
#: fly-over L1 follower (the vehicle passes the waypoint, then turns onto the next leg), as
#: measured on mavlink_sim's kinematics (tests/test_executive.py re-measures it)
TURN_LOSS_TABLE = ((0.0, 0.0), (45.0, 0.0), (60.0, 0.07), (90.0, 0.59), (120.0, 1.54),
                   (150.0, 2.77), (170.0, 7.85), (180.0, 12.0))


def turn_loss_km(phi_rad, turn_radius_km: float) -> np.ndarray:
    """Extra path (km) of turns of ``phi_rad`` (array) with radius ``turn_radius_km`` (TURN_LOSS_TABLE)."""
    deg, f = np.asarray(TURN_LOSS_TABLE).T
    return np.interp(np.degrees(np.abs(phi_rad)), deg, f) * turn_radius_km


def remaining_path_km(position_km, waypoints_km: np.ndarray, next_index: int, *,
                      turn_radius_km: float = 0.0, heading_rad: float | None = None) -> float:
    """Length of the path still to fly: position -> waypoints[next_index] -> ... -> last (km),
    plus the turn losses (:func:`turn_loss_km`) at the waypoints still to turn at and, given the
    vehicle's heading (psi, counter-clockwise from east), the turn onto the first leg."""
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


class VehicleClock:
    """Estimate of one vehicle's simulated clock from the ``time_boot_ms`` stamps it sends.

    The rate (the simulator's speed-up) is measured over the last few wall seconds, so a
    change of speed-up is followed within about ``window_s``.
    """

    def __init__(self, window_s: float = 2.0):
        self.window_s = window_s
        self._samples: list[tuple[float, float]] = []  # (wall, boot)
        self.rate = 1.0

    def add(self, wall_s: float, boot_s: float) -> None:
        if self._samples and boot_s < self._samples[-1][1] - 1.0:  # vehicle rebooted
            self._samples.clear()
        self._samples.append((wall_s, boot_s))
        cut = wall_s - self.window_s
        while len(self._samples) > 2 and self._samples[0][0] < cut:
            self._samples.pop(0)
        (w0, b0), (w1, b1) = self._samples[0], self._samples[-1]
        if w1 - w0 > 0.2:
            self.rate = max(0.0, (b1 - b0) / (w1 - w0))

    def now(self, wall_s: float) -> float | None:
        if not self._samples:
            return None
        w, b = self._samples[-1]
        return b + self.rate * max(0.0, wall_s - w)


# --------------------------------------------------------------------------- executive


@dataclass
class _Vehicle:
    id: int
    sysid: int
    altitude_m: float
    v_min_nominal_mps: float
    v_max_nominal_mps: float
    sensor_nominal_m: float
    phase: Phase = Phase.WAITING
    t0_boot_s: float | None = None  # vehicle clock at the strike mission's start
    clock: VehicleClock = field(default_factory=VehicleClock)
    waypoints_km: np.ndarray | None = None  # strike path (start excluded): items 1..n
    first_wp_seq: int = 1
    last_wp_seq: int | None = None
    arrival_t_s: float | None = None
    v_cmd_mps: float | None = None
    last_cmd_wall: float = 0.0
    survey_last_seq: int | None = None
    v_min_mps: float = 0.0
    v_max_mps: float = 0.0
    sensor_m: float = 0.0
    track: list = field(default_factory=list)
    want_t0: bool = False  # the next SYSTEM_TIME is the answer stamped at the mission start


class FlightExecutive:
    """Flies one scenario with the vehicles reachable through ``client``."""

    def __init__(self, client: GcsClient, scenario: Scenario, config: ExecutiveConfig | None = None, *,
                 viewer: Any = None, console: Any = None, clock: Callable[[], float] = time.monotonic):
        self.client = client
        self.scenario = scenario
        self.config = config or ExecutiveConfig()
        self.viewer = viewer
        self.console = console
        self.clock = clock
        self.planner = RendezvousPlanner(scenario, method=self.config.method)
        self.record = MissionRecord(scenario=scenario.name, method=self.config.method)
        self.vehicles: dict[int, _Vehicle] = {
            v.id: _Vehicle(v.id, v.sysid, v.altitude_m, v.v_min_mps, v.v_max_mps, v.sensor_range_m,
                           v_min_mps=v.v_min_mps, v_max_mps=v.v_max_mps, sensor_m=v.sensor_range_m)
            for v in scenario.vehicles}
        self.by_sysid = {v.sysid: v for v in self.vehicles.values()}
        self.plan: RendezvousPlan | None = None
        self.survey_plan = None
        self._replan_reasons: list[tuple[str, int | None, float | None]] = []
        self._finished = asyncio.Event()
        self._strike_done = False
        self._speedup_now: float | None = None
        self._paused = False
        self._remove_handler = None
        self._fault_seen_wall: float | None = None
        self._late_replanned = False

    # ------------------------------------------------------------------ output

    def say(self, text: str, t_s: float | None = None) -> None:
        stamp = "" if t_s is None else f"t={t_s:8.2f}s  "
        self.record.event(t_s, text)
        if self.console is not None:
            self.console.print(f"[dim]{stamp}[/dim]{text}")
        if self.viewer is not None:
            self.viewer.log_event(t_s if t_s is not None else 0.0, text)

    # ------------------------------------------------------------------ clocks

    def _on_message(self, msg, now: float) -> None:
        v = self.by_sysid.get(msg.get_srcSystem())
        if v is None:
            return
        tb = getattr(msg, "time_boot_ms", None)
        kind = msg.get_type()
        if tb is not None and kind in ("SYSTEM_TIME", "GLOBAL_POSITION_INT", "ATTITUDE"):
            v.clock.add(now, tb / 1000.0)
            if kind == "SYSTEM_TIME" and v.want_t0:
                v.want_t0 = False
                if v.t0_boot_s is None:
                    v.t0_boot_s = tb / 1000.0

    def mission_time(self, v: _Vehicle, boot_s: float | None = None) -> float | None:
        if v.t0_boot_s is None:
            return None
        b = v.clock.now(self.clock()) if boot_s is None else boot_s
        return None if b is None else b - v.t0_boot_s

    def team_time(self) -> float:
        """Mission time now: the mean over vehicles whose clock is known."""
        ts = [self.mission_time(v) for v in self.vehicles.values() if v.phase != Phase.LOST]
        ts = [t for t in ts if t is not None]
        return float(np.mean(ts)) if ts else 0.0

    # ------------------------------------------------------------------ state

    def _position_km(self, v: _Vehicle, at_boot_s: float | None = None) -> tuple[float, float] | None:
        st = self.client.state(v.sysid)
        if st.position is None or st.position.xy_km is None:
            return None
        x, y = st.position.xy_km
        if at_boot_s is not None and st.time_boot_s is not None and st.groundspeed_mps and st.heading_deg is not None:
            dt = at_boot_s - st.time_boot_s  # extrapolate along the heading to the instant asked
            if 0 < dt < 30:
                h = math.radians(st.heading_deg)
                x += st.groundspeed_mps * dt / 1000.0 * math.sin(h)
                y += st.groundspeed_mps * dt / 1000.0 * math.cos(h)
        return (float(x), float(y))

    def _limits(self, v: _Vehicle) -> None:
        lim = self.client.state(v.sysid).limits
        if lim.v_min_mps is not None:
            v.v_min_mps = float(lim.v_min_mps)
        if lim.v_max_mps is not None:
            v.v_max_mps = float(lim.v_max_mps)
        if lim.sensor_range_m is not None:
            v.sensor_m = float(lim.sensor_range_m)
        # an actuator so degraded that k * v_max < v_min still flies at v_min (the vehicle clamps)
        v.v_max_mps = max(v.v_max_mps, v.v_min_mps)

    # ------------------------------------------------------------------ run

    async def run(self) -> MissionRecord:
        self._remove_handler = self.client.link.add_handler(self._on_message)
        events = self.client.subscribe()
        control = None
        try:
            await self._discover()
            await self._initial_plan_and_start()
            control = asyncio.create_task(self._control_loop(), name="speed-control")
            deadline = self.clock() + self.config.mission_timeout_s
            while not self._finished.is_set():
                if self.clock() > deadline:
                    raise ExecutiveError(f"mission not finished after {self.config.mission_timeout_s:.0f} s wall")
                if control.done():
                    control.result()  # re-raise a crash of the control loop
                try:
                    await self._handle_safely(await events.get(timeout_s=0.2))
                except (asyncio.TimeoutError, TimeoutError):
                    pass
                while not events.empty():
                    await self._handle_safely(events.get_nowait())
                await self._drain_requests()
            self._finish()
            return self.record
        finally:
            if control is not None:
                control.cancel()
                try:
                    await control
                except (asyncio.CancelledError, Exception):
                    pass
            events.close()
            if self._remove_handler is not None:
                self._remove_handler()

    async def _discover(self) -> None:
        sysids = [v.sysid for v in self.vehicles.values()]
        self.say(f"waiting for {len(sysids)} vehicles (system ids {sysids})")
        try:
            await self.client.wait_for_vehicles(sysids, timeout_s=self.config.discover_timeout_s)
        except Exception as exc:
            raise ExecutiveError(f"vehicles not found: {exc}") from None
        for v in self.vehicles.values():  # read limits (PARAM_VALUE) and wait for a position
            for name in ("AIRSPEED_MIN", "AIRSPEED_MAX"):
                try:
                    await self.client.param_get(v.sysid, name)
                except Exception:
                    pass
            deadline = self.clock() + 5.0
            while self._position_km(v) is None and self.clock() < deadline:
                await asyncio.sleep(0.05)
            if self._position_km(v) is None:
                raise ExecutiveError(f"vehicle {v.id}: no position from system {v.sysid}")
            self._limits(v)
        self.say("all vehicles discovered: " + ", ".join(
            f"UAV{v.id} v={v.v_min_mps:.0f}-{v.v_max_mps:.0f} m/s" for v in self.vehicles.values()))
        if self.config.strike_speedup is not None:
            await self.set_speedup(self.config.strike_speedup)

    async def set_speedup(self, speedup: float) -> None:
        """SIM_SPEEDUP on every vehicle (simulators; 0 pauses), with a step rate SIM_RATE_HZ fit
        for it (mavlink_sim: 4-5 Hz at 500-1000x). Vehicles without these parameters ignore them."""
        self._speedup_now = speedup
        live = [v for v in self.vehicles.values() if v.phase != Phase.LOST]
        if speedup > 0:
            rate = 10.0 if speedup <= 200 else 5.0
            await asyncio.gather(*(self._param_set_quiet(v.sysid, "SIM_RATE_HZ", rate) for v in live))
        await asyncio.gather(*(self._param_set_quiet(v.sysid, "SIM_SPEEDUP", speedup) for v in live))

    async def _param_set_quiet(self, sysid: int, name: str, value: float) -> None:
        try:
            await self.client.param_set(sysid, name, value)
        except Exception as exc:
            log.info("param %s on %d not set: %s", name, sysid, exc)

    def _states(self, ids, at_boot: dict[int, float] | None = None) -> list[VehicleState]:
        out = []
        for vid in ids:
            v = self.vehicles[vid]
            pos = self._position_km(v, None if at_boot is None else at_boot.get(vid))
            out.append(VehicleState(vid, pos, v.v_min_mps, v.v_max_mps))
        return out

    async def _initial_plan_and_start(self) -> None:
        ids = sorted(self.vehicles)
        states = self._states(ids)
        t_plan = time.perf_counter()
        plan = self.planner.plan(states, t_s=0.0, reason="initial")
        dt_ms = 1000 * (time.perf_counter() - t_plan)
        self._announce(plan, dt_ms)
        await self._fly_plan(plan, start=True)

    def _announce(self, plan: RendezvousPlan, plan_ms: float) -> None:
        self.plan = plan
        self._late_replanned = False
        self.record.add_plan(plan, plan_ms=plan_ms)
        speeds = ", ".join(f"UAV{a.id} {a.v_mps:.1f} m/s" for a in plan.assignments)
        self.say(f"plan ({plan.reason}): team {list(plan.team)} ETA {plan.eta_s:.2f} s "
                 f"(arrive at t={plan.arrival_t_s:.2f} s), team cost {plan.team_cost:.4f}; {speeds}"
                 + (f"; dropped {list(plan.dropped)}" if plan.dropped else "")
                 + f"  [{plan_ms:.1f} ms]", plan.t_s)
        if self.viewer is not None:
            self._view_plan(plan)

    async def _fly_plan(self, plan: RendezvousPlan, *, start: bool) -> None:
        """Upload the strike missions of the plan's team (and region missions of the dropped)."""
        missions: dict[int, tuple] = {}
        arrival_t_s = self._flyable_arrival(plan)
        for a in plan.assignments:
            v = self.vehicles[a.id]
            wps = self._skip_behind(v, np.asarray(a.waypoints_km, dtype=float), a.v_mps) if not start \
                else np.asarray(a.waypoints_km, dtype=float)
            items = mi.strike_mission(wps, origin=self.scenario.origin, altitude_m=v.altitude_m,
                                      airspeed_mps=a.v_mps)
            # the target is reached on the spot (1 m), so its MISSION_ITEM_REACHED times the arrival
            items = items[:-1] + (dataclasses.replace(items[-1], param2=1.0),)
            missions[v.sysid] = items
            v.waypoints_km = wps[1:]
            v.first_wp_seq = 1
            v.last_wp_seq = len(items) - 1
            v.arrival_t_s = arrival_t_s
            v.v_cmd_mps = a.v_mps
            v.phase = Phase.STRIKE
        for vid in plan.dropped:
            v = self.vehicles[vid]
            if v.phase in (Phase.STRIKE, Phase.WAITING):
                missions[v.sysid] = self._region_mission(v)
                v.phase = Phase.TRANSIT
                v.arrival_t_s = None
                self.record.drop(vid)
                self.say(f"UAV{vid} dropped from the strike team: to the border region", plan.t_s)
        t0 = self.clock()
        done = await self._upload(missions, plan.t_s)
        self.record.upload_latency(plan.reason, 1000 * (self.clock() - t0))
        if start:
            if set(done) != set(missions):
                raise ExecutiveError("the initial missions could not be uploaded to every vehicle")
            await asyncio.gather(*(self._start(self.by_sysid[s]) for s in missions))
            self.say("missions uploaded, verified and started", 0.0)
        else:
            await self._ensure_active(done)

    async def _upload(self, missions: dict, t_s: float | None) -> list[int]:
        """Concurrent verified uploads; returns the system ids that took their mission. A vehicle
        that refuses or does not answer keeps the mission in force (reported, never fatal)."""
        try:
            await self.client.upload_missions(missions, verify=True)
            return list(missions)
        except FleetUploadError as exc:
            for sysid, err in sorted(exc.errors.items()):
                self.say(f"mission upload to system {sysid} failed ({err}); it keeps its mission in force", t_s)
            return [s for s in missions if s not in exc.errors]

    async def _ensure_active(self, sysids) -> None:
        """Vehicles flying AUTO switch to a new mission on acceptance; one that is not (holding,
        mission complete) is started."""
        for s in sysids:
            if self.client.state(s).mission_state not in (None, mavlink.MISSION_STATE_ACTIVE):
                try:
                    await self.client.start_mission(s)
                except Exception as exc:
                    self.say(f"system {s} did not start its mission: {exc}")

    def _skip_behind(self, v: _Vehicle, wps: np.ndarray, v_mps: float) -> np.ndarray:
        """A re-planned path starts where the vehicle is; its first graph vertex may lie just behind
        the vehicle (the one it passed). Flying back to it would cost a full loop of a fixed wing,
        so leading vertices within ``skip_behind_radii`` turn radii and more than 90 deg off the
        heading are left out: the vehicle joins the path at the next vertex. (The speed control
        then works on the path actually flown.)"""
        st = self.client.state(v.sysid)
        if st.heading_deg is None or len(wps) < 3:
            return wps
        psi = math.pi / 2 - math.radians(st.heading_deg)
        hd = np.array([math.cos(psi), math.sin(psi)])
        r_km = v_mps / math.radians(self.config.turn_rate_dps) / 1000.0
        keep = 1
        while keep < len(wps) - 1:
            d = wps[keep] - wps[0]
            dist = float(np.hypot(*d))
            if dist < self.config.skip_behind_radii * r_km and float(d @ hd) < 0:
                keep += 1
                continue
            break
        return np.vstack([wps[:1], wps[keep:]])

    def _flyable_arrival(self, plan: RendezvousPlan) -> float:
        """The team's arrival time, moved later when a member cannot make the planned one.

        The planner (thesis eq. 3.15) assumes T = L / v on the straight-leg path; a fixed wing
        also loses time in its turns (:func:`turn_loss_km`).  A member planned at (or near) its
        v_max would then arrive late alone; instead the whole team aims at the earliest time that
        member can make, if every other member can still slow down to it (v >= v_min).
        """
        t = plan.arrival_t_s
        need, slow_ok = [], True
        for a in plan.assignments:
            v = self.vehicles[a.id]
            st = self.client.state(v.sysid)
            psi = None if st.heading_deg is None else math.pi / 2 - math.radians(st.heading_deg)
            r_km = v.v_max_mps / math.radians(self.config.turn_rate_dps) / 1000.0
            d_km = remaining_path_km(a.waypoints_km[0], a.waypoints_km[1:], 0, turn_radius_km=r_km, heading_rad=psi)
            need.append((plan.t_s + 1000.0 * d_km / v.v_max_mps, d_km, v))
        latest = max(n[0] for n in need)
        if latest <= t:
            return t
        for _, d_km, v in need:
            if 1000.0 * d_km / (latest - plan.t_s) < v.v_min_mps:
                slow_ok = False
        if not slow_ok:
            return t
        self.say(f"arrival moved from t={t:.2f} s to t={latest:.2f} s: turns make the planned time unflyable "
                 f"for the team's slowest member", plan.t_s)
        self.record.flown_arrival(latest)
        return latest

    async def _start(self, v: _Vehicle) -> None:
        """MAV_CMD_MISSION_START. The mission clock's zero is the vehicle's SYSTEM_TIME asked for
        (MAV_CMD_REQUEST_MESSAGE) right behind the start command, so the vehicle stamps it at the
        instant it started; a vehicle that does not answer gets the clock estimate between the
        command's sending and its ACK."""
        sent = self.clock()
        start = asyncio.ensure_future(self.client.start_mission(v.sysid))
        await asyncio.sleep(0)  # the start command goes out first
        v.want_t0 = True
        self.client.send(mavlink.MAVLink_command_long_message(
            v.sysid, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0, mavlink.MAVLINK_MSG_ID_SYSTEM_TIME, 0, 0, 0, 0, 0, 0),
            v.sysid)
        await start
        acked = self.clock()
        deadline = acked + 0.5
        while v.want_t0 and self.clock() < deadline:
            await asyncio.sleep(0.005)
        if v.want_t0:  # no answer: estimate
            v.want_t0 = False
            b0, b1 = v.clock.now(sent), v.clock.now(acked)
            if b0 is not None and v.t0_boot_s is None:
                v.t0_boot_s = 0.5 * (b0 + b1)
                self.record.start_uncertainty_s = max(self.record.start_uncertainty_s, 0.5 * (b1 - b0))

    def _region_mission(self, v: _Vehicle):
        region = self.scenario.surveillance.polygon if self.scenario.surveillance is not None else None
        pos = self._position_km(v)
        if region is None:  # no region: return to base
            target = np.asarray(self.scenario.vehicle(v.id).base_km, dtype=float)
        else:
            target = np.asarray(nearest_points(region, shapely.Point(pos))[0].coords[0])
        return mi.surveillance_mission(target[None, :], origin=self.scenario.origin, altitude_m=v.altitude_m,
                                       airspeed_mps=min(max(v.v_min_mps, 0.5 * (v.v_min_mps + v.v_max_mps)),
                                                        v.v_max_mps),
                                       loiter_radius_m=self.config.region_loiter_radius_m)

    # ------------------------------------------------------------------ events

    async def _handle_safely(self, ev) -> None:
        """What a vehicle reports never stops the mission: a failure handling one event is logged."""
        try:
            await self._handle(ev)
        except (ExecutiveError, asyncio.CancelledError):
            raise
        except Exception as exc:
            log.exception("handling %r", ev)
            self.say(f"could not handle {type(ev).__name__} from system {getattr(ev, 'sysid', '?')}: {exc}")

    async def _handle(self, ev) -> None:
        v = self.by_sysid.get(getattr(ev, "sysid", None))
        if v is None:
            return
        if isinstance(ev, LimitsChanged):
            await self._on_limits(v, ev)
        elif isinstance(ev, MissionItemReached):
            self._on_reached(v, ev)
        elif isinstance(ev, LinkLost):
            if v.phase != Phase.LOST:
                prev = v.phase
                v.phase = Phase.LOST
                self.record.link_event(v.id, "lost", self.team_time())
                self.say(f"UAV{v.id} link lost (silent {ev.silent_s:.1f} s)", self.team_time())
                if prev == Phase.STRIKE:
                    self._replan_reasons.append(("link-loss", v.id, None))
                self._check_phase_end()
        elif isinstance(ev, LinkRegained):
            if v.phase == Phase.LOST:
                self.record.link_event(v.id, "regained", self.team_time())
                self.say(f"UAV{v.id} link regained after {ev.outage_s:.1f} s", self.team_time())
                self._limits(v)
                if not self._strike_done:
                    v.phase = Phase.WAITING
                    self._replan_reasons.append(("link-regained", v.id, None))
                elif self.survey_plan is None:
                    v.phase = Phase.ARRIVED
                else:
                    v.phase = Phase.STANDBY
                    await self._ensure_active(await self._upload({v.sysid: self._region_mission(v)}, None))

    async def _on_limits(self, v: _Vehicle, ev: LimitsChanged) -> None:
        """A vehicle's speed-limit / sensor-range parameters changed: a fault (SPEC 6.4)."""
        self._limits(v)
        old, new = ev.previous, ev.limits
        if v.t0_boot_s is None or old is None:
            return
        t_s = self.mission_time(v, ev.time_boot_s)
        speed_changed = (old.v_max_mps, old.v_min_mps) != (new.v_max_mps, new.v_min_mps) \
            and None not in (old.v_max_mps, new.v_max_mps)
        if speed_changed:
            k = new.v_max_mps / v.v_max_nominal_mps
            self.record.fault(t_s, v.id, "actuator", k)
            self.say(f"FAULT UAV{v.id}: loss of effectiveness k={k:.3f}, v_max {old.v_max_mps:.1f} -> "
                     f"{new.v_max_mps:.1f} m/s", t_s)
        if None not in (old.sensor_range_m, new.sensor_range_m) and old.sensor_range_m != new.sensor_range_m:
            m = new.sensor_range_m / v.sensor_nominal_m
            self.record.fault(t_s, v.id, "sensor", m)
            self.say(f"FAULT UAV{v.id}: sensor range {old.sensor_range_m:.0f} -> {new.sensor_range_m:.0f} m "
                     f"(x{m:.3f})", t_s)
        if speed_changed and not self._strike_done and v.phase in (Phase.STRIKE, Phase.WAITING):
            self._replan_reasons.append(("fault", v.id, ev.time_boot_s))
            if self._fault_seen_wall is None:
                self._fault_seen_wall = ev.at_s  # GCS clock when the PARAM_VALUE arrived

    def _on_reached(self, v: _Vehicle, ev: MissionItemReached) -> None:
        t_s = self.mission_time(v, ev.time_boot_s)
        if ev.position is not None and ev.position.xy_km is not None and t_s is not None:
            v.track.append((t_s, *ev.position.xy_km))
        if v.phase == Phase.STRIKE and v.last_wp_seq is not None and ev.seq == v.last_wp_seq:
            v.phase = Phase.ARRIVED
            self.record.arrival(v.id, t_s)
            plan_t = v.arrival_t_s if v.arrival_t_s is not None else float("nan")
            self.say(f"UAV{v.id} at the target (planned t={plan_t:.2f} s, error {t_s - plan_t:+.2f} s)", t_s)
            self._check_phase_end()
        elif v.phase == Phase.SURVEY and v.survey_last_seq is not None and ev.seq == v.survey_last_seq:
            v.phase = Phase.DONE
            self.record.survey_done(v.id, t_s)
            self.say(f"UAV{v.id} finished its surveillance lanes", t_s)
            self._check_phase_end()

    def _check_phase_end(self) -> None:
        if not self._strike_done and self.plan is not None:
            if not any(v.phase in (Phase.STRIKE, Phase.WAITING) for v in self.vehicles.values()):
                self._strike_done = True
                arrivals = self.record.arrivals
                if arrivals:
                    spread = max(arrivals.values()) - min(arrivals.values())
                    self.say(f"strike complete: {len(arrivals)} vehicles at the target, arrival spread "
                             f"{spread:.3f} s", self.team_time())
                if self.config.survey and self.scenario.surveillance is not None:
                    self._replan_reasons.append(("surveillance", None, None))
                else:
                    self._finished.set()
        elif self.survey_plan is not None:
            if not any(v.phase == Phase.SURVEY for v in self.vehicles.values()):
                self._finished.set()

    async def _drain_requests(self) -> None:
        if not self._replan_reasons:
            return
        if (self._fault_seen_wall is not None and any(r[0] == "fault" for r in self._replan_reasons)
                and self.clock() - self._fault_seen_wall < self.config.fault_debounce_s):
            return  # let faults of the same instant arrive: one re-plan for all of them
        reasons, self._replan_reasons = self._replan_reasons, []
        if any(r[0] == "surveillance" for r in reasons):
            await self._plan_surveillance()
            return
        if self._strike_done:
            return
        fault_boots = [r for r in reasons if r[2] is not None]
        if self.plan is not None and all(r[0] == "fault" for r in reasons):
            planned = {s.id: (s.v_min_mps, s.v_max_mps) for s in self.plan.situation}
            if all(planned.get(r[1]) == (self.vehicles[r[1]].v_min_mps, self.vehicles[r[1]].v_max_mps)
                   for r in reasons):
                return  # the plan in force already used these limits (simultaneous faults)
        reason = reasons[0][0]
        await self._replan(reason, fault_boots[0] if fault_boots else None)

    async def _replan(self, reason: str, fault: tuple | None) -> None:
        ids = sorted(vid for vid, v in self.vehicles.items() if v.phase in (Phase.STRIKE, Phase.WAITING))
        if not ids:
            return
        if fault is not None:  # plan from the fault instant: its vehicle's stamp, others extrapolated
            fv = self.vehicles[fault[1]]
            t_s = self.mission_time(fv, fault[2])
            at_boot = {}
            for vid in ids:
                v = self.vehicles[vid]
                at_boot[vid] = (t_s + v.t0_boot_s) if v.t0_boot_s is not None else None
        else:
            t_s = self.team_time()
            at_boot = {vid: (t_s + self.vehicles[vid].t0_boot_s) for vid in ids
                       if self.vehicles[vid].t0_boot_s is not None}
        for vid in ids:
            self._limits(self.vehicles[vid])
        states = self._states(ids, at_boot)
        t_plan = time.perf_counter()
        plan = self.planner.plan(states, t_s=t_s, reason=reason)
        dt_ms = 1000 * (time.perf_counter() - t_plan)
        self._announce(plan, dt_ms)
        await self._fly_plan(plan, start=False)
        if self._fault_seen_wall is not None:  # SPEC 11: fault PARAM_VALUE -> all new missions acknowledged
            self.record.fault_latency_ms.append(1000.0 * (self.clock() - self._fault_seen_wall))
            self._fault_seen_wall = None

    # ------------------------------------------------------------------ speed control

    async def _control_loop(self) -> None:
        """Re-issue DO_CHANGE_SPEED so each strike vehicle flies its remaining path (with its turn
        losses) in the time left to the team's arrival; when a member can no longer make that time
        even at v_max, the whole team's arrival time moves to the earliest it can make (so the
        members still arrive together rather than one of them late)."""
        while True:
            await asyncio.sleep(self.config.control_period_s)
            now = self.clock()
            todo = []
            for v in self.vehicles.values():
                self._sample_track(v)
                if v.phase != Phase.STRIKE or v.waypoints_km is None or v.arrival_t_s is None:
                    continue
                st = self.client.state(v.sysid)
                if st.position is None or st.position.xy_km is None or st.time_boot_s is None:
                    continue
                if st.mission_seq is None or st.mission_seq < v.first_wp_seq:
                    continue
                t_s = self.mission_time(v, st.time_boot_s)
                if t_s is None:
                    continue
                psi = None if st.heading_deg is None else math.pi / 2 - math.radians(st.heading_deg)
                todo.append((v, st, t_s, psi))
            # earliest arrival each member can still make at its v_max
            earliest, latest = [], []
            for v, st, t_s, psi in todo:
                r_km = v.v_max_mps / math.radians(self.config.turn_rate_dps) / 1000.0
                d_km = remaining_path_km(st.position.xy_km, v.waypoints_km, st.mission_seq - v.first_wp_seq,
                                         turn_radius_km=r_km, heading_rad=psi)
                if v.arrival_t_s - t_s > 2.0 and d_km > 0.2:
                    earliest.append(t_s + 1000.0 * d_km / v.v_max_mps)
                    latest.append(t_s + 1000.0 * d_km / v.v_min_mps)
            planned = {x.id: x.v_max_mps for x in self.plan.situation} if self.plan is not None else {}
            current = all(planned.get(v.id) == v.v_max_mps for v, *_ in todo)
            if earliest and len(earliest) == len(todo) and current and not self._replan_reasons:
                target = todo[0][0].arrival_t_s
                late = max(earliest)
                if target + 0.05 < late <= min(latest):  # everyone can still make the later time
                    for v, *_ in todo:
                        v.arrival_t_s = late
                    self.record.flown_arrival(late)
                elif late > target + self.config.replan_when_late_s and not self._late_replanned:
                    # no common time left for the team as flown: the coordination manager decides
                    # again from where the vehicles are (once per plan)
                    self._late_replanned = True
                    self._replan_reasons.append(("behind-schedule", None, None))
            for v, st, t_s, psi in todo:
                left = v.arrival_t_s - t_s
                cmd = v.v_cmd_mps or v.v_max_mps
                d_km = 0.0
                for _ in range(3):  # the turn radius depends on the speed being solved for
                    r_km = cmd / math.radians(self.config.turn_rate_dps) / 1000.0
                    d_km = remaining_path_km(st.position.xy_km, v.waypoints_km, st.mission_seq - v.first_wp_seq,
                                             turn_radius_km=r_km, heading_rad=psi)
                    if left < 1.0 or d_km < 0.2:
                        break
                    cmd = speed_command(d_km, left, v.v_min_mps, v.v_max_mps)
                if left < 1.0 or d_km < 0.2:
                    continue
                if v.v_cmd_mps is None or (abs(cmd - v.v_cmd_mps) > self.config.speed_deadband_mps
                                           and now - v.last_cmd_wall > 0.2):
                    v.v_cmd_mps = cmd
                    v.last_cmd_wall = now
                    asyncio.ensure_future(self._change_speed(v.sysid, cmd))
            if self.viewer is not None:
                self._view_status()

    async def _change_speed(self, sysid: int, v_mps: float) -> None:
        try:
            await self.client.change_speed(sysid, v_mps)
            self.record.speed_corrections += 1
        except Exception as exc:
            log.info("speed change on %d failed: %s", sysid, exc)

    def _sample_track(self, v: _Vehicle) -> None:
        try:
            st = self.client.state(v.sysid)
        except Exception:
            return
        if st.position is None or st.position.xy_km is None or st.time_boot_s is None:
            return
        t_s = self.mission_time(v, st.time_boot_s)
        if t_s is None:
            return
        if not v.track or t_s - v.track[-1][0] >= self.config.track_period_s:
            v.track.append((t_s, *st.position.xy_km))

    # ------------------------------------------------------------------ surveillance

    async def _plan_surveillance(self) -> None:
        avail = [v for v in self.vehicles.values() if v.phase not in (Phase.LOST,)]
        if not avail:
            self._finished.set()
            return
        for v in avail:
            self._limits(v)
        sv = [SurveyVehicle(v.id, v.v_min_mps, v.v_max_mps, v.sensor_m, v.v_max_nominal_mps, v.sensor_nominal_m)
              for v in avail]
        entry = {v.id: self._position_km(v) for v in avail}
        spec = self.scenario.surveillance
        t_plan = time.perf_counter()
        chosen, other = choose_team(spec.polygon_km, sv, alpha=spec.alpha, split=self.config.split,
                                    entry_km=entry)
        dt_ms = 1000 * (time.perf_counter() - t_plan)
        self.survey_plan = chosen
        self.record.surveillance_plan(chosen, other, plan_ms=dt_ms)
        t_s = self.team_time()
        self.say(f"surveillance ({chosen.split} split, alpha={chosen.alpha}): team {list(chosen.members)} "
                 f"cost {chosen.team_cost:.3f}"
                 + (f" vs {list(other.members)} cost {other.team_cost:.3f}" if other is not None else "")
                 + f"; completion {chosen.completion_h:.2f} h", t_s)
        missions = {}
        for vs in chosen.vehicles:
            v = self.vehicles[vs.id]
            r_km = vs.v_mps / math.radians(self.config.turn_rate_dps) / 1000.0
            n_pass = len(vs.waypoints_km) // 2
            arcs = next((k for k in (4, 2, 0) if (k + 2) * n_pass + 2 <= self.config.max_mission_items), 0)
            route = fixed_wing_route(vs.waypoints_km, turn_radius_km=r_km,
                                     lead_km=max(self.config.lane_lead_in_km, 2 * r_km), arc_points=arcs)
            items = mi.surveillance_mission(route, origin=self.scenario.origin, altitude_m=v.altitude_m,
                                            airspeed_mps=vs.v_mps,
                                            loiter_radius_m=self.config.region_loiter_radius_m)
            missions[v.sysid] = items
            v.survey_last_seq = len(items) - 2  # the last lane waypoint (a loiter follows)
            v.phase = Phase.SURVEY
        for v in avail:
            if v.id not in chosen.members:
                missions[v.sysid] = self._region_mission(v)
                v.phase = Phase.STANDBY
        if self.viewer is not None:
            self.viewer.set_lanes({vs.id: vs.waypoints_km for vs in chosen.vehicles})
            self.viewer.set_paths({})
            try:
                self._view_surveillance_costs(spec, sv)
            except ValueError as exc:  # a plot is never worth stopping the mission
                log.info("surveillance plot: %s", exc)
        done = await self._upload(missions, t_s)
        for s in set(missions) - set(done):  # no lanes: it cannot take part
            v = self.by_sysid[s]
            if v.phase == Phase.SURVEY:
                v.phase = Phase.STANDBY
        await self._ensure_active(done)
        self._check_phase_end()
        if self.config.survey_speedup is not None:
            await self.set_speedup(self.config.survey_speedup)

    # ------------------------------------------------------------------ end

    def _finish(self) -> None:
        for v in self.vehicles.values():
            self.record.tracks[v.id] = v.track
        self.record.link_stats = dataclasses.asdict(self.client.link.stats)

    # ------------------------------------------------------------------ viewer

    def _view_plan(self, plan: RendezvousPlan) -> None:
        paths = {a.id: a.waypoints_km for a in plan.assignments}
        for vid in plan.dropped:  # the dropped vehicles' way to the border region
            v = self.vehicles[vid]
            pos = self._position_km(v)
            if pos is not None and self.scenario.surveillance is not None:
                to = nearest_points(self.scenario.surveillance.polygon, shapely.Point(pos))[0].coords[0]
                paths[vid] = np.array([pos, to])
        self.viewer.set_paths(paths)
        # candidates on demand (layer toggle): every band's best path of every vehicle planned for
        self.viewer.set_paths({vid: [b.waypoints_km for b in bands] for vid, bands in plan.bands.items() if bands},
                              kind="candidate")
        curves = {}
        for vid, f in plan.coordination.items():
            ths, cs = [], []
            for a, b in f.arrival_set:  # mission time: the plan's t_s + theta
                th = np.linspace(a, b, 60)
                ths += list(plan.t_s + th) + [np.nan]
                cs += list(np.asarray(f(th), dtype=float)) + [np.nan]
            if ths:
                curves[vid] = (np.asarray(ths), np.asarray(cs))
        try:
            self.viewer.set_coordination_plot(curves, window_s=[(plan.t_s + a, plan.t_s + b)
                                                                for a, b in plan.team_windows_s],
                                              eta_s=plan.arrival_t_s)
        except Exception as exc:  # a plot is never worth stopping the mission
            log.info("coordination plot: %s", exc)

    def _view_surveillance_costs(self, spec, sv) -> None:
        """Team cost (4.1) vs alpha for the whole team and the healthy-only team."""
        alphas = [round(0.1 * k, 1) for k in range(1, 10)]
        teams = {"all": sv, "healthy": [x for x in sv if not x.faulty]}
        costs = {}
        for label, members in teams.items():
            if members and (label == "all" or len(members) < len(sv)):
                costs[label] = [survey_team(spec.polygon_km, members, alpha=a, split=self.config.split,
                                            lanes=False).team_cost for a in alphas]
        self.viewer.set_surveillance_plot(alphas, costs)

    def _view_status(self) -> None:
        rows, states = [], {}
        for v in self.vehicles.values():
            try:
                st = self.client.state(v.sysid)
            except Exception:
                continue
            if st.position is not None and st.position.xy_km is not None:
                hdg = st.heading_deg or 0.0
                states[v.id] = dict(x_km=st.position.xy_km[0], y_km=st.position.xy_km[1], alt_m=v.altitude_m,
                                    heading_rad=math.pi / 2 - math.radians(hdg),
                                    speed_mps=st.airspeed_mps or 0.0)
            cost = None
            if self.plan is not None and v.id in self.plan.team:
                cost = self.plan.assignment(v.id).cost
            rows.append(dict(id=v.id, speed_mps=st.airspeed_mps, cost=cost, v_min_mps=v.v_min_mps,
                             v_max_mps=v.v_max_mps, state=v.phase.value))
        if states:
            self.viewer.update_vehicles(states)
        self.viewer.set_status(mission_time_s=self.team_time(), speedup=self._speedup_now or 0.0,
                               paused=self._paused, team=list(self.plan.team) if self.plan else [],
                               eta_s=self._team_arrival_t_s(), vehicles=rows)

    def _team_arrival_t_s(self) -> float | None:
        """The arrival time the strike team is flying to (the plan's, or moved later for turns)."""
        flying = [v.arrival_t_s for v in self.vehicles.values() if v.phase == Phase.STRIKE and v.arrival_t_s]
        if flying:
            return max(flying)
        return self.plan.arrival_t_s if self.plan is not None else None
