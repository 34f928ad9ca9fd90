"""Lock-step missions: the simulated vehicles and the mission core in simulated time, with no
sockets and no wall clock, deterministic.

:class:`LockstepMission` flies one scenario the way ``uavcoord demo`` does, but in one thread
and on one clock. A :class:`mavlink_sim.Simulator` in lock-step mode (nothing sent: no GCS
address, its I/O thread never started) moves only when told to; the executive's decisions are
the sans-I/O :class:`gcs.mission_core.MissionCore`'s, driven here as :mod:`gcs.executive` drives
it on a live link: a snapshot (:class:`gcs.lockstep_telemetry.SimWatch`) with every telemetry
event (items reached, limits changed, pop-up threats found: the scenario's ``known = false``
radars are the simulator's hidden threats, as in the live demo) and with every ``poll``, and the actions it returns
carried out on the simulator directly:

- ``UploadMissions``: each vehicle's plan items, home in front (ArduPilot's item 0), installed
  by :meth:`Simulator.load_mission` (as if uploaded, verified and accepted), then ``UploadsDone``;
- ``StartMissions``: :meth:`Simulator.start_mission` at plan item 0, then ``MissionsStarted``;
- ``ChangeSpeed``: a MAV_CMD_DO_CHANGE_SPEED COMMAND_LONG, encoded and decoded by pymavlink,
  through the vehicle's own message handler; its COMMAND_ACK gives ``SpeedChanged``;
- ``SetSpeedup``: not sent to the simulator; it sets how many simulated seconds pass per second
  of the GCS clock (below), and the simulator's step becomes ``fast_dt_s``; ``Announce``: kept
  as the run's news; ``Finish``: ends the run.

Clocks: the GCS clock ``now_s`` (the core's ``now``: its control period, fault debounce and
speed-command gap) advances by simulated time / ``speedup``, as a GCS watching a simulator at
that speed-up would see it (the demo's 20x by default; the core's ``survey_speedup`` during
the surveillance). Simulated time advances in steps of ``dt_s`` to the next instant anything
is due: the core's next decision (``next_due_s``), an action's outcome, a scheduled fault (its
instant is a step boundary, so the fault is seen, and stamped, at the instant it happens); while
a pop-up threat is hidden, step by step, so the core sees a vehicle's report at the step it is made.
Actions take no time unless the run says so: ``upload_s`` for every verified upload, plus the
retries of a lossy link (:class:`gcs.lockstep_link.LossyLink`, seeded).

Same scenario, configuration and options: the same record, bit for bit (the planning times
the record keeps come from a fake clock and are 0).
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import math
from dataclasses import dataclass
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs import mission_actions as act
from gcs.commands import COMMAND_TIMEOUT_S
from gcs.fleet import sim_configs, sim_faults, sim_threats
from gcs.lockstep_link import LossyLink
from gcs.lockstep_telemetry import HOME_OFFSET, SimWatch
from gcs.mission_config import MissionConfig
from gcs.mission_core import MissionCore
from gcs.mission_items import renumber
from gcs.mission_transfer import RETRIES
from gcs.report import MissionRecord
from mavlink_sim import Instant, Simulator
from planner.rendezvous import RendezvousPlanner
from planner.scenario import Scenario

__all__ = ["LockstepOptions", "LockstepResult", "LockstepMission", "fly_lockstep"]

GCS_SYSID, GCS_COMPID = 255, 190
GCS_ADDRESS = ("127.0.0.1", 14550)  # where the vehicles believe the commands came from (nothing is sent)
_AFTER_S = 1e-9  # GCS s: how long after its due time a decision is taken


@dataclass(frozen=True)
class LockstepOptions:
    dt_s: float = 0.1  # simulator step (simulated s)
    speedup: float = 20.0  # simulated s per GCS-clock s during the strike (the demo's default)
    t_max_s: float = 86400.0  # simulated s: the run ends here if the mission has not
    upload_s: float = 0.0  # GCS-clock s of every verified upload on a lossless link
    loss_rate: float = 0.0  # messages lost each way (modelled: :mod:`gcs.lockstep_link`)
    seed: int = 0  # of the loss draws
    fast_dt_s: float | None = 0.25  # simulator step once the core asks for a speed-up (the surveillance)

    def __post_init__(self):
        for name in ("dt_s", "speedup", "t_max_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: expected a positive number, got {v!r}")


@dataclass(frozen=True, eq=False)
class LockstepResult:
    record: MissionRecord  # what the core decided and measured
    finished: bool  # the core ended the mission (False: t_max_s came first)
    t_end_s: float  # simulated time at the end
    gcs_end_s: float  # GCS clock at the end
    steps: int  # simulator steps
    news: tuple  # every Announce's news, in order
    messages_lost: int  # by the modelled link


class LockstepMission:
    """One mission flown in lock-step; :meth:`run` once."""

    def __init__(self, scenario: Scenario, config: MissionConfig | None = None,
                 options: LockstepOptions | None = None, *, planner: RendezvousPlanner | None = None):
        self.scenario = scenario
        self.options = options or LockstepOptions()
        self.core = MissionCore(scenario, config or MissionConfig(), planner=planner, perf_clock=lambda: 0.0)
        self.sim = Simulator(sim_configs(scenario), gcs_address=None, lockstep=True, dt_s=self.options.dt_s,
                             telemetry_hz=0.0, faults=sim_faults(scenario), threats=sim_threats(scenario))
        self.watch = SimWatch(self.sim, scenario)
        self.link = LossyLink(self.options.loss_rate, seed=self.options.seed, upload_base_s=self.options.upload_s)
        self.codec = mavlink.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=GCS_COMPID)
        self.now_s = 0.0
        self.speedup = float(self.options.speedup)
        self.news: list = []
        self._due: list[tuple[float, int, Callable[[], object]]] = []  # (GCS s, order, outcome maker)
        self._order = itertools.count()
        self._performers = {act.UploadMissions: self._upload, act.StartMissions: self._start,
                            act.ChangeSpeed: self._change_speed, act.SetSpeedup: self._set_speedup,
                            act.Announce: lambda a: self.news.append(a.news), act.Finish: lambda a: None}

    # ------------------------------------------------------------------ the loop

    def run(self) -> LockstepResult:
        core = self.core
        try:
            self._perform(core.adopt_limits(self._snap(), self.now_s))
            if core.finished is None:
                self._perform(core.begin(self._snap(), self.now_s))
                self._settle()
            while core.finished is None and self.sim.t_s < self.options.t_max_s:
                self._advance_to(self._next_due_s())
                for ev in self.watch.events(self.now_s):
                    self._perform(core.handle(ev, self._snap(), self.now_s))
                self._settle()
                self._perform(core.poll(self._snap(), self.now_s))
                self._settle()
            return LockstepResult(core.record, core.finished is not None, self.sim.t_s, self.now_s,
                                  self.sim.steps, tuple(self.news), self.link.lost)
        finally:
            self.sim.stop()

    def _snap(self):
        return self.watch.snapshot(self.now_s)

    def _next_due_s(self) -> float:
        """GCS time of the next thing due: a decision of the core, an outcome, a fault."""
        now, step_s = self.now_s, self.options.dt_s / self.speedup
        # a decision due at t is taken just after it (the core compares elapsed times with >=)
        due = [d + _AFTER_S for d in (self.core.next_due_s(now), self._due[0][0] if self._due else None)
               if d is not None]
        for sysid in self.sim.sysids:
            t = self.sim.vehicle(sysid).pending_fault_time_s()
            if t is not None:  # exactly at the fault's instant
                due.append(now + max(0.0, t - self.sim.t_s) / self.speedup)
        later = [d for d in due if d > now]
        return min(later + [now + max(step_s, (self.options.t_max_s - self.sim.t_s) / self.speedup)])

    def _advance_to(self, gcs_s: float) -> None:
        self.watch.expect_faults()
        if self._threats_hidden():
            self._advance_to_a_threat(gcs_s)
            return
        self.sim.advance(max(0.0, (gcs_s - self.now_s) * self.speedup))
        self.now_s = gcs_s

    def _threats_hidden(self) -> bool:
        """A pop-up threat no vehicle has found yet."""
        found = self.sim.threats.found
        return found.shape[1] > 0 and not bool(found.any(axis=0).all())

    def _advance_to_a_threat(self, gcs_s: float) -> None:
        """Step by step towards ``gcs_s``, stopping at the step a vehicle reports a threat: the
        core sees it then, as a live GCS sees the report the instant it is sent."""
        reports = lambda: sum(len(self.sim.threat_reports(s)) for s in self.sim.sysids)  # noqa: E731
        before, t0 = reports(), self.sim.t_s
        end_s = t0 + max(0.0, (gcs_s - self.now_s) * self.speedup)
        while self.sim.t_s < end_s and reports() == before:
            self.sim.advance(min(self.sim.dt_s, end_s - self.sim.t_s))
        self.now_s = gcs_s if reports() == before else self.now_s + (self.sim.t_s - t0) / self.speedup

    def _settle(self) -> None:
        """Feed back every outcome due by now (each may bring more actions, and more outcomes)."""
        while self._due and self._due[0][0] <= self.now_s:
            _, _, make = heapq.heappop(self._due)
            outcome = make()
            self._perform(self.core.handle(outcome, self._snap(), self.now_s))
            self._perform(self.core.poll(self._snap(), self.now_s))

    def _perform(self, actions) -> None:
        for a in actions:
            self._performers[type(a)](a)

    def _later(self, delay_s: float, make: Callable[[], object]) -> None:
        heapq.heappush(self._due, (self.now_s + delay_s, next(self._order), make))

    # ------------------------------------------------------------------ actions

    def _upload(self, a: act.UploadMissions) -> None:
        # one upload per vehicle, all at once: the slowest decides
        delay_s = max([self.link.upload_s(len(items)) for items in a.missions.values()], default=0.0)

        def done():
            failed = {}
            for sysid, items in a.missions.items():
                try:
                    home = self.sim.mission_items(sysid)[0]
                    self.sim.load_mission(sysid, (home,) + renumber(items, HOME_OFFSET))
                except ValueError as exc:  # the vehicle refuses it (too many items, a bad item)
                    failed[sysid] = str(exc)
            return act.UploadsDone(a, failed, 1000.0 * delay_s)
        self._later(delay_s, done)

    def _start(self, a: act.StartMissions) -> None:
        delays = [self.link.command_s() for _ in a.starts]
        lost = {s for (s, _), d in zip(a.starts, delays) if d is None}

        def done():
            failed = {s: "no COMMAND_ACK" for s in lost}
            for sysid, _ in a.starts:  # every StartBy begins at its plan item (wire seq + 1)
                if sysid not in lost and not self.sim.start_mission(sysid, HOME_OFFSET + a.seq_of(sysid)):
                    failed[sysid] = "refused"
            return act.MissionsStarted(a, failed, 0.0)
        self._later(max([d for d in delays if d is not None], default=0.0), done)

    def _change_speed(self, a: act.ChangeSpeed) -> None:
        delay_s = self.link.command_s()
        if delay_s is None:
            self._later((RETRIES + 1) * COMMAND_TIMEOUT_S, lambda: act.SpeedChanged(a.sysid, False))
            return
        self._later(delay_s, lambda: act.SpeedChanged(a.sysid, self._command_speed(a.sysid, a.airspeed_mps)))

    def _command_speed(self, sysid: int, airspeed_mps: float) -> bool:
        """DO_CHANGE_SPEED (airspeed) through the vehicle's message handler; True if ACCEPTED."""
        cmd = mavlink.MAVLink_command_long_message(sysid, 1, mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, 0.0,
                                                   float(airspeed_mps), -1.0, 0.0, 0.0, 0.0, 0.0)
        (msg,) = self.codec.parse_buffer(cmd.pack(self.codec))
        out = self.sim.vehicle(sysid).on_message(msg, GCS_ADDRESS, Instant(self.sim.t_s, self.now_s))
        return any(m.get_type() == "COMMAND_ACK" and m.command == mavlink.MAV_CMD_DO_CHANGE_SPEED
                   and m.result == mavlink.MAV_RESULT_ACCEPTED for m in out.messages())

    def _set_speedup(self, a: act.SetSpeedup) -> None:
        if a.speedup > 0:  # 0 would pause: in lock-step nothing waits for a user
            self.speedup = float(a.speedup)
            if self.options.fast_dt_s is not None:  # as SIM_RATE_HZ 4 at the demo's 1000x
                self.sim.set_dt(self.options.fast_dt_s)


def fly_lockstep(scenario: Scenario, config: MissionConfig | None = None, options: LockstepOptions | None = None,
                 **option_changes) -> LockstepResult:
    """Fly ``scenario`` in lock-step (``option_changes`` replace fields of ``options``)."""
    options = dataclasses.replace(options or LockstepOptions(), **option_changes)
    return LockstepMission(scenario, config, options).run()
