"""The flight executive's driver: the mission core (:mod:`gcs.mission_core`) on a real link.

The driver only does I/O. It builds one :class:`gcs.fleet_snapshot.FleetSnapshot` per event or
tick from the client's telemetry, hands the core each telemetry event (``handle``) and the clock
(``poll``), performs the actions the core returns through :class:`gcs.vehicle_client.GcsClient`
(uploads, starts and speed commands run as tasks, every one of which it keeps and awaits), feeds
back their outcomes, and passes the core's news to its listeners (:mod:`gcs.listeners`: the
console, the viewer feed, a test). Controls for a user (the viewer's buttons, from
:mod:`gcs.flight_controls`): :meth:`pause`, :meth:`resume`, :meth:`set_speedup`,
:meth:`inject_fault`, :meth:`inject_sensor_fault`, :meth:`repair`. A mission is begun, and its
clock's zero stamped, by :func:`gcs.mission_start.start_mission`; the tasks are a
:class:`gcs.task_set.TaskSet`; the vehicles are found first by :func:`gcs.fleet_discovery.discover`.

A failure performing an action, or handling an event, is reported in the event log and never
stops the mission; the mission fails (:class:`MissionFailed`) when the core says so (the initial
missions not taken, every strike vehicle lost) or the wall-clock limit passes.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import time
from dataclasses import dataclass, field
from typing import Callable, Iterable

from gcs import mission_actions as act
from gcs.fleet_discovery import POSITION_WAIT_S, TELEMETRY_HZ, TELEMETRY_MESSAGES, VehiclesNotFound, discover
from gcs.fleet_snapshot import FleetClocks, FleetSnapshot
from gcs.flight_controls import FlightControls
from gcs.listeners import Listener, MissionEnded
from gcs.mission_config import MissionConfig
from gcs.mission_core import MissionCore
from gcs.mission_start import start_mission
from gcs.preflight import PreflightError, Target, prepare
from gcs.report import MissionRecord
from gcs.mission_upload import FleetUploadError
from gcs.task_set import TaskSet
from gcs.vehicle_client import GcsClient
from planner.scenario import Scenario

__all__ = ["ExecutiveConfig", "ExecutiveError", "MissionFailed", "FlightExecutive",
           "POSITION_WAIT_S", "TELEMETRY_HZ", "TELEMETRY_MESSAGES"]  # the last three: gcs.fleet_discovery's

log = logging.getLogger(__name__)

EVENT_WAIT_S = 0.2  # wall: longest sleep of the main loop


class ExecutiveError(Exception):
    """The mission cannot go on (no vehicles, no position, ...)."""


class MissionFailed(ExecutiveError):
    """The mission ended without success; ``record`` holds what happened."""

    def __init__(self, why: str, record: MissionRecord):
        super().__init__(why)
        self.record = record


@dataclass(frozen=True)
class ExecutiveConfig:
    mission: MissionConfig = field(default_factory=MissionConfig)
    discover_timeout_s: float = 20.0  # wall
    mission_timeout_s: float = 1800.0  # wall, whole run
    strike_speedup: float | None = None  # SIM_SPEEDUP set at the start (simulators only)
    #: the speed-up set once the first missions have started: until then the run's own simulator
    #: waits at its starting state, so the initial plan is made from it (the demo)
    start_speedup: float | None = None
    preflight_timeout_s: float = 180.0  # wall: every vehicle circling its base


class FlightExecutive(FlightControls):
    """Flies one scenario with the vehicles reachable through ``client``."""

    def __init__(self, client: GcsClient, scenario: Scenario, config: ExecutiveConfig | None = None, *,
                 listeners: Iterable[Listener] = (), clock: Callable[[], float] = time.monotonic,
                 speedup_control: Callable[[float], None] | None = None, resume_from: MissionRecord | None = None):
        self.client = client
        self.scenario = scenario
        self.config = config or ExecutiveConfig()
        self.clock = clock
        self.core = MissionCore(scenario, self.config.mission)
        self.clocks = FleetClocks({v.id: v.sysid for v in scenario.vehicles})
        self.listeners: list[Listener] = list(listeners)
        self.speedup: float | None = None  # the speed-up as last set
        self.speedup_control = speedup_control
        self.resume_from = resume_from  # an interrupted run's record to go on with (gcs.resume)
        self.paused = False
        self._resume_speedup: float | None = None
        self._started_once = False  # config.start_speedup applied
        self._tasks = TaskSet(lambda name, exc: self._perform(self.core.log(f"{name} failed: {exc}")))
        self._speed_tasks: dict[int, asyncio.Task] = {}  # system id -> its speed command under way
        self._last_status_s = float("-inf")
        self._performers = {act.UploadMissions: self._upload, act.StartMissions: self._start,
                            act.ChangeSpeed: self._change_speed,
                            act.SetSpeedup: lambda a: self.set_speedup(a.speedup)}

    @property
    def record(self) -> MissionRecord:
        return self.core.record

    def record_ref(self) -> MissionRecord:
        """The record as it stands (the core may replace it, on a resume)."""
        return self.core.record

    @property
    def planner(self):
        return self.core.planner

    def add_listener(self, listener: Listener) -> None:
        self.listeners.append(listener)

    def snapshot(self) -> FleetSnapshot:
        return self.clocks.snapshot(self.client.state, self.clock())

    def team_time(self) -> float:
        return self.core.team_time(self.snapshot())

    # ------------------------------------------------------------------ run

    async def run(self) -> MissionRecord:
        remove = self.client.link.add_handler(self.clocks.on_message)
        events = self.client.subscribe()
        try:
            await self._discover()
            self._perform(self.core.adopt_limits(self.snapshot(), self.clock()))
            if self.core.finished is not None:
                raise MissionFailed(self.core.finished.why, self.record)
            if self.resume_from is None:
                await self._preflight()
                self._perform(self.core.begin(self.snapshot(), self.clock()))
            else:
                await self._resume(self.resume_from)
            deadline = self.clock() + self.config.mission_timeout_s
            while self.core.finished is None:
                if self.clock() > deadline:
                    why = f"mission not finished after {self.config.mission_timeout_s:.0f} s wall"
                    self._perform(self.core.log(why))
                    self.record.finish(False, why)
                    raise MissionFailed(why, self.record)
                due = self.core.next_due_s(self.clock())
                wait = EVENT_WAIT_S if due is None else min(EVENT_WAIT_S, max(0.0, due - self.clock()))
                try:
                    self._handle(await events.get(timeout_s=wait))
                except (asyncio.TimeoutError, TimeoutError):
                    pass
                while not events.empty():
                    self._handle(events.get_nowait())
                self._poll()
            self.record.link_stats = dataclasses.asdict(self.client.link.stats)
            self._tell(self.core.status(self.snapshot(), speedup=self.speedup, paused=self.paused))  # the final state
            self._tell(MissionEnded(self.record, self.core.finished.succeeded))
            if not self.core.finished.succeeded:
                raise MissionFailed(self.core.finished.why, self.record)
            return self.record
        finally:
            await self._tasks.stop()
            events.close()
            remove()

    async def _discover(self) -> None:
        """Every vehicle found, its limits read, a position, its telemetry rates (:mod:`gcs.fleet_discovery`)."""
        try:
            await discover(self.client, [(m.id, m.sysid) for m in self.core.members.values()],
                           position_km=lambda vid: self.snapshot()[vid].position_km, clock=self.clock,
                           say=lambda text: self._perform(self.core.log(text)),
                           timeout_s=self.config.discover_timeout_s)
        except VehiclesNotFound as exc:
            raise ExecutiveError(str(exc)) from None
        if self.config.strike_speedup is not None:
            await self.set_speedup(self.config.strike_speedup)

    async def _resume(self, record: MissionRecord) -> None:
        """Go on with an interrupted run's mission: its clock zeros, the missions the vehicles hold."""
        for m in self.core.members.values():
            if m.id in record.mission_zero_boot_s:
                self.clocks.t0_boot_s[m.sysid] = record.mission_zero_boot_s[m.id]
        held = {}
        for m in self.core.members.values():
            try:
                held[m.sysid] = await self.client.download_mission(m.sysid)
            except Exception as exc:
                log.info("mission of system %d not read back: %s", m.sysid, exc)
                held[m.sysid] = None
        self._perform(self.core.resume(record, held, self.snapshot(), self.clock()))

    async def _preflight(self) -> None:
        """Every vehicle to circling its base at its altitude (:mod:`gcs.preflight`)."""
        def say(text: str) -> None:
            self._perform(self.core.log(text))

        targets = [Target(m.id, m.sysid, m.base_km, m.altitude_rel_m) for m in self.core.members.values()]
        try:
            await asyncio.gather(*(prepare(self.client, t, origin=self.scenario.origin,
                                           loiter_radius_m=self.core.config.region_loiter_radius_m,
                                           timeout_s=self.config.preflight_timeout_s, say=say, clock=self.clock)
                                   for t in targets))
        except PreflightError as exc:
            self.record.finish(False, str(exc))
            raise MissionFailed(str(exc), self.record) from None

    # ------------------------------------------------------------------ the core's loop

    def _handle(self, event) -> None:
        """What a vehicle reports never stops the mission: a failure handling one event is logged."""
        try:
            self._perform(self.core.handle(event, self.snapshot(), self.clock()))
        except Exception as exc:
            log.exception("handling %r", event)
            self._perform(self.core.log(f"could not handle {type(event).__name__} from system "
                                        f"{getattr(event, 'sysid', '?')}: {exc}"))

    def _poll(self) -> None:
        snap = self.snapshot()
        self._perform(self.core.poll(snap, snap.wall_s))
        if snap.wall_s - self._last_status_s >= self.core.config.control_period_s and self.listeners:
            self._last_status_s = snap.wall_s
            self._tell(self.core.status(snap, speedup=self.speedup, paused=self.paused))

    def _perform(self, actions) -> None:
        for a in actions:
            if isinstance(a, act.Announce):
                self._tell(a.news)
            elif type(a) in self._performers:
                self.spawn(self._performers[type(a)](a), type(a).__name__)

    def _feed(self, outcome) -> None:
        """An action's outcome back into the core; then the clock's decisions it may unblock."""
        self._handle(outcome)
        self._poll()

    def _tell(self, news) -> None:
        for listener in list(self.listeners):
            try:
                listener(news)
            except Exception as exc:  # a listener's failure is its own
                log.warning("listener %r failed on %s: %s", listener, type(news).__name__, exc)

    def spawn(self, coro, name: str) -> None:
        """Run ``coro`` as a task the driver keeps, reports if it fails and cancels at the end."""
        self._tasks.spawn(coro, name)

    # ------------------------------------------------------------------ actions

    async def _upload(self, a: act.UploadMissions) -> None:
        """Upload and verify; a re-planned strike's vehicles are told one by one as each accepts
        its mission (UploadTaken, before its read back), then the whole request's outcome
        (UploadsDone: what was verified)."""
        t0 = self.clock()
        failed: dict[int, str] = {}
        if a.first or a.purpose != act.UploadPurpose.STRIKE or len(a.missions) < 2:
            try:
                await self.client.upload_missions(dict(a.missions), verify=True)
            except FleetUploadError as exc:
                failed = {s: str(err) for s, err in exc.errors.items()}
            except Exception as exc:  # the link itself failed: no vehicle took its mission
                failed = {s: str(exc) for s in a.missions}
        else:
            async def one(sysid: int) -> None:  # begun once accepted; the read back goes on meanwhile
                await self.client.upload_mission(sysid, a.missions[sysid], verify=True,
                                                 on_accepted=lambda: self._feed(act.UploadTaken(a, sysid)))

            sysids = list(a.missions)
            results = await asyncio.gather(*(one(s) for s in sysids), return_exceptions=True)
            for s, r in zip(sysids, results):
                if isinstance(r, asyncio.CancelledError):
                    raise r
                if isinstance(r, BaseException):
                    failed[s] = str(r)
        self._feed(act.UploadsDone(a, failed, 1000.0 * (self.clock() - t0)))

    async def _start(self, a: act.StartMissions) -> None:
        results = await asyncio.gather(*(self._start_one(s, by, a.mission_zero, a.seq_of(s)) for s, by in a.starts),
                                       return_exceptions=True)
        failed = {s: str(r) for s, r in zip(a.sysids, results) if isinstance(r, BaseException)}
        spread = max([r for r in results if isinstance(r, float)], default=0.0)
        self.record.mission_zero_boot_s.update({m.id: self.clocks.t0_boot_s[m.sysid] for m in self.core.members.values()
                                                if m.sysid in self.clocks.t0_boot_s})
        self._feed(act.MissionsStarted(a, failed, spread))
        if self.config.start_speedup is not None and not failed and not self._started_once:
            self._started_once = True
            await self.set_speedup(self.config.start_speedup)

    async def _start_one(self, sysid: int, by: act.StartBy, mission_zero: bool, seq: int = 0) -> float:
        """:func:`gcs.mission_start.start_mission`, a re-send joining where the vehicle is then."""
        def seq_now() -> int | None:  # a re-send joins where the vehicle is then
            return None if mission_zero else self.core.join_seq_now(sysid, self.snapshot())

        return await start_mission(self.client, self.clocks, sysid, by, mission_zero=mission_zero, seq=seq,
                                   seq_now=seq_now, clock=self.clock)

    async def _change_speed(self, a: act.ChangeSpeed) -> None:
        """DO_CHANGE_SPEED; a newer speed for the vehicle supersedes one still waiting for its ACK
        (one command per vehicle at a time: on a lossy link they would queue up behind it)."""
        me, prev = asyncio.current_task(), self._speed_tasks.get(a.sysid)
        self._speed_tasks[a.sysid] = me
        if prev is not None and not prev.done():
            prev.cancel()
        try:
            await self.client.change_speed(a.sysid, a.airspeed_mps)
            ok = True
        except asyncio.CancelledError:
            raise
        except Exception as exc:
            log.info("speed change on %d failed: %s", a.sysid, exc)
            ok = False
        finally:
            if self._speed_tasks.get(a.sysid) is me:
                del self._speed_tasks[a.sysid]
        self._feed(act.SpeedChanged(a.sysid, ok, a.airspeed_mps))
