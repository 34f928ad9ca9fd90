"""The mission core: every decision of the flight executive, sans-I/O, on an injected clock.

The whole thesis mission (Sections 3.3-3.4, Ch. 4): the initial strike plan, re-plans on
faults (loss of effectiveness: a vehicle's AIRSPEED_MAX falls, thesis 3.4.2) and on link loss
or regain, simultaneous arrival (:mod:`gcs.arrival`), the vehicles dropped from the team sent
to the border region, then the surveillance phase (:mod:`gcs.survey_phase`, eq. 4.1); pop-up
radars found in flight (:mod:`gcs.popup_threats`, a re-plan like a fault's) and the vehicles sent
home by planned egress paths (:mod:`gcs.egress_flight`). Its parts: the strike and survey phases
(:mod:`gcs.strike_phase`, :mod:`gcs.survey_phase`), faults (:mod:`gcs.fault_watch`), link loss and
regain (:mod:`gcs.link_response`), the uploads, their outcomes and the starts (:mod:`gcs.mission_handover`).

``handle(event, snapshot, now)`` takes a telemetry event (:mod:`gcs.telemetry`) or an outcome
of an earlier action (:mod:`gcs.mission_actions`); ``poll(snapshot, now)`` runs the clock's
decisions (the fault debounce, re-plans, arrival control, track sampling). Both return the
actions to perform. ``now`` is the GCS clock (s); mission times come from the vehicles' own
clocks in the :class:`gcs.fleet_snapshot.FleetSnapshot`. The core keeps the
:class:`gcs.report.MissionRecord` of what it decided.

Re-plans: a fault's request waits ``fault_debounce_s`` (faults of the same instant share one
re-plan), and none starts while an upload is in flight; several requests make one re-plan, and
faults that the plan in force already used make none. A plan is flown from the fault instant:
the faulty vehicle's stamp, the others' positions extrapolated to it.
"""

from __future__ import annotations

import time
from typing import Callable

from gcs import mission_actions as act
from gcs.fault_watch import FaultResponse, FaultWatch
from gcs.arrival import passing_time_s
from gcs.egress_flight import EgressFlight
from gcs.fleet_snapshot import FleetSnapshot
from gcs.limits import adopt_limits
from gcs.link_response import NO_STRIKE_LINK, LinkResponse
from gcs.listeners import EventLogged, StatusTick, VehicleStatus
from gcs.mission_config import Member, MissionConfig
from gcs.mission_handover import FIRST_WP_SEQ, MissionHandover
from gcs.phases import Phase
from gcs.popup_threats import PopupThreats
from gcs.report import MissionRecord
from gcs.resume import resume as resume_mission
from gcs.speed_probe import SpeedProbes
from gcs.strike_phase import StrikeFlight
from gcs.survey_phase import SurveyFlight
from gcs.telemetry_events import FlightData, LimitsChanged, LinkLost, LinkRegained, MissionItemReached, ThreatReported
from planner.rendezvous import PlanReason, RendezvousPlanner
from planner.scenario import Scenario

__all__ = ["MissionCore", "NO_STRIKE_LINK"]


class MissionCore:
    FIRST_WP_SEQ = FIRST_WP_SEQ  # strike missions: a DO_CHANGE_SPEED first, then the waypoints

    def __init__(self, scenario: Scenario, config: MissionConfig | None = None, *,
                 planner: RendezvousPlanner | None = None, perf_clock: Callable[[], float] = time.perf_counter):
        self.scenario = scenario
        self.config = config or MissionConfig()
        self.planner = planner or RendezvousPlanner(scenario, method=self.config.method)
        self.record = MissionRecord(scenario=scenario.name, method=str(self.config.method))
        self.members = {v.id: Member(v.id, v.sysid, v.altitude_rel_m, tuple(v.base_km), v.v_min_mps, v.v_max_mps,
                                     v.sensor_range_m, v.v_min_mps, v.v_max_mps, v.sensor_range_m)
                        for v in scenario.vehicles}
        self.by_sysid = {m.sysid: m for m in self.members.values()}
        self.watch = FaultWatch(self.members, accel_max_mps2=self.config.accel_max_mps2,
                                enabled=self.config.detect_faults)
        self.faults = FaultResponse(self)
        self.probes = SpeedProbes(self)  # v_max flown when the throttle hints at a hidden loss
        self.strike = StrikeFlight(self, perf_clock)
        self.survey = SurveyFlight(self, perf_clock)
        self.egress = EgressFlight(self)  # vehicles sent home (gcs.egress_flight)
        self.threats = PopupThreats(self)  # radars found in flight (gcs.popup_threats)
        self.links = LinkResponse(self)  # link loss and regain (gcs.link_response)
        self.tracks: dict[int, list[tuple[float, float, float]]] = {vid: [] for vid in self.members}
        self.strike_done = False
        self.strike_failed = False
        self.finished: act.Finish | None = None
        self.requests: list[act.ReplanRequest] = []
        self.survey_due = False
        self.all_lost_since_s: float | None = None  # GCS clock: every strike vehicle lost since
        self.fault_seen_at_s: float | None = None  # GCS clock of the first fault not yet planned for
        self._last_control_s = float("-inf")
        self._team_t_s = 0.0  # the last team_time() of a vehicle in contact
        self._out: list = []
        self._on_vehicle = {LimitsChanged: self._on_limits, MissionItemReached: self._on_reached,
                            LinkLost: self.links.on_lost, LinkRegained: self.links.on_regained,
                            FlightData: self.faults.on_flight_data}
        self._on_vehicle[ThreatReported] = self.threats.on_threat
        self.handover = MissionHandover(self)  # uploads and starts (gcs.mission_handover)
        self._on_outcome = {act.UploadsDone: self.handover.on_uploads_done, act.MissionsStarted:
                            self.handover.on_started, act.SpeedChanged: self._on_speed_changed,
                            act.UploadTaken: self.handover.on_upload_taken}

    # ------------------------------------------------------------------ the core's three entries

    def adopt_limits(self, snap: FleetSnapshot, now: float) -> list:
        """All vehicles discovered: their own limits win (:mod:`gcs.limits`); a vehicle that
        cannot fly the scenario's speeds ends the mission before take-off."""
        for m in self.members.values():
            s = snap[m.id]
            got = adopt_limits(m.id, (m.v_min_nominal_mps, m.v_max_nominal_mps), m.sensor_nominal_m,
                               (s.v_min_mps, s.v_max_mps), s.sensor_range_m)
            for note in got.notes:
                self.say(note)
            if got.refusal is not None:
                self._finish(False, got.refusal)
            m.v_min_nominal_mps, m.v_max_nominal_mps, m.sensor_nominal_m = got.v_min_mps, got.v_max_mps, \
                got.sensor_range_m
            m.v_min_mps, m.v_max_mps, m.sensor_m = got.v_min_mps, got.v_max_mps, got.sensor_range_m
        self.watch.reset_limits(self.members)
        self.say("all vehicles discovered: " + ", ".join(
            f"UAV{m.id} v={m.v_min_mps:.0f}-{m.v_max_mps:.0f} m/s" for m in self.members.values()))
        return self._take()

    def begin(self, snap: FleetSnapshot, now: float) -> list:
        """Every vehicle circling its base: make the initial plan, upload it."""
        self.strike.plan(snap, sorted(self.members), t_s=0.0, reason=PlanReason.INITIAL, first=True)
        return self._take()

    def resume(self, record: MissionRecord, held, snap: FleetSnapshot, now: float) -> list:
        """Instead of :meth:`begin`, after a GCS restart: go on with ``record``'s mission
        (:mod:`gcs.resume`); ``held``: system id -> the plan items each vehicle holds."""
        resume_mission(self, record, held, snap)
        return self._take()

    def handle(self, event, snap: FleetSnapshot, now: float) -> list:
        """A telemetry event of a scenario vehicle (others are ignored), or an action's outcome."""
        self.team_time(snap)  # the mission time an upload asked for now is recorded at (UploadMissions.t_s)
        if type(event) in self._on_outcome:
            self._on_outcome[type(event)](event, snap, now)
        elif type(event) in self._on_vehicle and getattr(event, "sysid", None) in self.by_sysid:
            self._on_vehicle[type(event)](self.by_sysid[event.sysid], event, snap, now)
        return self._take()

    def poll(self, snap: FleetSnapshot, now: float) -> list:
        if self.finished is None:
            self.team_time(snap)  # as in handle()
            if self.all_lost_since_s is not None and not self.strike_done:
                self._check_phase_end(snap)  # the grace for the lost may be over
            self._sample_tracks(snap)
            self._drain_requests(snap, now)
            self.handover.poll(snap, now)
            self.survey.poll(snap, now)
            if now - self._last_control_s >= self.config.control_period_s:
                self._last_control_s = now
                self.strike.control(snap, now)
        return self._take()

    def next_due_s(self, now: float) -> float | None:
        """GCS time at which ``poll`` has a decision to make (the debounce's end, the next
        control period), None if nothing waits on the clock."""
        due = [self._last_control_s + self.config.control_period_s]
        if self.fault_seen_at_s is not None and self.requests:
            due.append(self.fault_seen_at_s + self.config.fault_debounce_s)
        if self.survey.next_due_s() is not None:
            due.append(self.survey.next_due_s())
        return min(due)

    # ------------------------------------------------------------------ output

    def emit(self, action) -> None:
        self._out.append(action)

    def say(self, text: str, t_s: float | None = None) -> None:
        self.record.event(t_s, text)
        self.emit(act.Announce(EventLogged(t_s, text)))

    def log(self, text: str, t_s: float | None = None) -> list:
        """A line of the event log from the driver (discovery, a failure): its actions."""
        self.say(text, t_s)
        return self._take()

    def _take(self) -> list:
        out, self._out = self._out, []
        return out

    def _finish(self, succeeded: bool, why: str) -> None:
        if self.finished is None:
            self.survey.conclude()
            for vid, tr in self.tracks.items():
                self.record.tracks[vid] = tr
            self.finished = act.Finish(succeeded, why)
            self.record.finish(succeeded, why)
            self.emit(self.finished)

    # ------------------------------------------------------------------ clocks

    def team_time(self, snap: FleetSnapshot) -> float:
        """Mission time now: the mean over the vehicles in contact whose clock is known (the last
        such mean while none is)."""
        ts = [snap[m.id].mission_time_s for m in self.members.values() if m.phase != Phase.LOST and m.id in
              snap.vehicles]
        ts = [t for t in ts if t is not None]
        if ts:
            self._team_t_s = sum(ts) / len(ts)
        return self._team_t_s  # none in contact (a GCS link cut): the last known, not 0

    def _sample_tracks(self, snap: FleetSnapshot) -> None:
        for vid, tr in self.tracks.items():
            s = snap.get(vid)
            t_s = None if s is None else s.sample_t_s
            if t_s is None or s.position_km is None:
                continue
            if not tr or t_s - tr[-1][0] >= self.config.track_period_s:
                tr.append((t_s, *s.position_km))

    # ------------------------------------------------------------------ events

    def _on_reached(self, m: Member, ev: MissionItemReached, snap: FleetSnapshot, now: float) -> None:
        s = snap.get(m.id)
        t_s = None if s is None else s.mission_time_at(ev.time_boot_s)
        at_target = m.phase == Phase.STRIKE and m.last_wp_seq is not None and ev.seq == m.last_wp_seq
        if at_target and (ev.inferred or not ev.stamped) and t_s is not None and m.waypoints_km is not None \
                and len(m.waypoints_km):
            t_s = self._passed_target(m, s, ev, t_s)
        elif ev.stamped and ev.position is not None and ev.position.xy_km is not None and t_s is not None:
            self.tracks[m.id].append((t_s, *ev.position.xy_km))
        if at_target and t_s is not None:
            m.phase = Phase.ARRIVED
            planned = self.strike.member_arrival_t_s(m.id)  # its own time (T_S + offset when sequenced)
            self.record.arrival(m.id, t_s, planned_t_s=planned)
            plan_t = planned if planned is not None else float("nan")
            self.say(f"UAV{m.id} at the target (planned t={plan_t:.2f} s, error {t_s - plan_t:+.2f} s)", t_s)
            self.egress.after_arrival(m, snap, t_s)
            self._check_phase_end(snap)
        elif m.phase == Phase.HOMEBOUND and self.egress.reached_home(m, ev.seq, t_s):
            self._check_phase_end(snap)
        elif m.phase == Phase.SURVEY and m.survey_last_seq is not None and ev.seq == m.survey_last_seq:
            m.phase = Phase.DONE
            self.record.survey_done(m.id, t_s)
            self.say(f"UAV{m.id} finished its surveillance lanes", t_s)
            self._check_phase_end(snap)

    def _passed_target(self, m: Member, s, ev: MissionItemReached, t_s: float) -> float:
        """When a vehicle whose arrival report was lost (told from MISSION_CURRENT: seen by
        ``t_s``) or came without its stamp (after ``t_s``, the latest time known before it, by
        now) reached the target: when its track passed it, with its latest position."""
        track = self.tracks[m.id]
        if s.position_km is not None and s.sample_t_s is not None and (not track or s.sample_t_s > track[-1][0]):
            track = [*track, (s.sample_t_s, *s.position_km)]  # its latest position, between track samples
        now_s = s.mission_time_s
        until, bound = (t_s, min) if ev.inferred else (t_s if now_s is None else max(now_s, t_s), max)
        passed = passing_time_s(track, m.waypoints_km[-1], until)
        return t_s if passed is None else bound(passed, t_s)

    def _on_limits(self, m: Member, ev: LimitsChanged, snap: FleetSnapshot, now: float) -> None:
        self.faults.on_limits(m, ev, snap, now)
        if self.strike_done:
            self.survey.on_limits(m, ev, snap, now)  # a surveillance re-plan of what is left

    # ------------------------------------------------------------------ outcomes (gcs.mission_handover)

    @property
    def uploading(self) -> int:
        """Uploads in flight."""
        return self.handover.in_flight

    def upload(self, missions: dict, purpose: act.UploadPurpose, reason: PlanReason | None = None,
               first: bool = False) -> None:
        self.handover.upload(missions, purpose, reason, first)

    def join_seq_now(self, sysid: int, snap: FleetSnapshot) -> int | None:
        """:meth:`gcs.mission_handover.MissionHandover.join_seq_now`."""
        return self.handover.join_seq_now(sysid, snap)

    def _on_speed_changed(self, ev: act.SpeedChanged, snap: FleetSnapshot, now: float) -> None:
        m = self.by_sysid.get(ev.sysid)
        if not ev.ok and m is not None and ev.airspeed_mps is not None and m.v_cmd_mps == ev.airspeed_mps:
            m.v_cmd_mps = None  # never acknowledged: the next control period sends the speed again
        if ev.ok:
            self.record.speed_corrections += 1
            m = self.by_sysid.get(ev.sysid)
            if m is not None and ev.airspeed_mps is not None and snap.get(m.id) is not None:
                self.watch.commanded(m.id, snap[m.id].mission_time_s, ev.airspeed_mps)

    # ------------------------------------------------------------------ phases

    def _check_phase_end(self, snap: FleetSnapshot) -> None:
        if not self.strike_done and self.strike.plan_in_force is not None:
            if any(m.phase.in_strike for m in self.members.values()):
                self.all_lost_since_s = None
                return
            arrivals = self.record.arrivals
            t_s = self.team_time(snap)
            if not arrivals and self._waiting_for_the_lost(snap.wall_s, t_s):
                return
            self.strike_done = True
            self.strike.conclude(t_s)  # the arrival time flown, as the plans table has it
            if arrivals:
                spread = max(arrivals.values()) - min(arrivals.values())
                plan = self.strike.plan_in_force
                errors = [abs(t - self.record.planned_arrivals[v]) for v, t in arrivals.items()
                          if v in self.record.planned_arrivals]
                seq = (f"; {plan.timing.mode} sequencing, largest error against a vehicle's own time "
                       f"{max(errors):.3f} s" if plan is not None and plan.timing.sequenced and errors else "")
                self.say(f"strike complete: {len(arrivals)} vehicles at the target, arrival spread "
                         f"{spread:.3f} s{seq}", t_s)
            else:
                self.strike_failed = True
                self.say("strike failed: no vehicle was seen reaching the target", t_s)
            if self.config.survey and self.scenario.surveillance is not None:
                self.survey_due = True
            elif not self.egress.homebound():
                self.end()
        elif self.strike_done and self._survey_over() and not self.egress.homebound():
            self.end()  # the lanes flown (or none to fly) and the last vehicle sent home is home

    def _survey_over(self) -> bool:
        sv = self.survey
        if sv.plan_in_force is not None:
            return not sv.busy and not any(m.phase == Phase.SURVEY for m in self.members.values())
        return sv.nobody or not self.egress.survey_follows()

    def _waiting_for_the_lost(self, now: float, t_s: float) -> bool:
        """Nobody at the target and the strike vehicles lost: wait ``lost_grace_s`` for one to
        come back (a paused simulator, a link outage) before calling the strike failed."""
        if not any(m.phase == Phase.LOST for m in self.members.values()):
            return False
        if self.all_lost_since_s is None:
            self.all_lost_since_s = now
            self.say(f"every strike vehicle is lost: waiting up to {self.config.lost_grace_s:.0f} s for one to "
                     f"come back", t_s)
        return now - self.all_lost_since_s < self.config.lost_grace_s

    def end(self) -> None:
        if self.strike_failed:
            self._finish(False, "the strike failed: no vehicle was seen reaching the target")
        else:
            self._finish(True, "mission complete")

    def _drain_requests(self, snap: FleetSnapshot, now: float) -> None:
        if not (self.requests or self.survey_due) or self.uploading:
            return
        if (self.fault_seen_at_s is not None and any(r.reason == PlanReason.FAULT for r in self.requests)
                and now - self.fault_seen_at_s < self.config.fault_debounce_s):
            return  # let faults of the same instant arrive: one re-plan for all of them
        reasons, self.requests = self.requests, []
        if self.survey_due:
            self.survey_due = False
            self.survey.plan(snap)
            return
        if self.strike_done:
            return
        if all(r.reason == PlanReason.FAULT for r in reasons) and self.strike.planned_with_current_limits(
                {r.vehicle_id for r in reasons}):
            self.fault_seen_at_s = None
            return  # the plan in force already used these limits (simultaneous faults)
        ids = sorted(vid for vid, m in self.members.items() if m.phase.in_strike)
        if not ids:
            return
        fault = next((r for r in reasons if r.fault_t_s is not None), None)
        now_t = self.team_time(snap)
        t_s = fault.fault_t_s if fault is not None else now_t
        if fault is not None and now_t - t_s > self.config.replan_from_past_max_s:
            self.say(f"the fault of t={t_s:.2f} s became known at t={now_t:.2f} s: planned from there, where "
                     f"the vehicles are", now_t)
            t_s = now_t
        self.strike.plan(snap, ids, t_s=t_s, reason=reasons[0].reason)

    # ------------------------------------------------------------------ status

    def status(self, snap: FleetSnapshot, *, speedup: float | None, paused: bool) -> StatusTick:
        plan = self.strike.plan_in_force
        rows = []
        for m in self.members.values():
            s = snap.get(m.id)
            pos = None if s is None else s.position_km
            cost = plan.assignment(m.id).cost if plan is not None and m.id in plan.team else None
            rows.append(VehicleStatus(m.id, m.phase, None if pos is None else pos[0], None if pos is None else pos[1],
                                      m.altitude_rel_m, None if s is None else s.heading_rad,
                                      None if s is None else s.airspeed_mps, cost, m.v_min_mps, m.v_max_mps,
                                      self.survey.coverage(m, s), m.v_max_nominal_mps, m.sensor_m,
                                      m.sensor_nominal_m))
        return StatusTick(self.team_time(snap), speedup, paused, tuple(plan.team) if plan is not None else (),
                          self.strike.team_arrival_t_s(), tuple(rows))

