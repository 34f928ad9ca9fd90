"""The mission core: every decision of the flight executive, sans-I/O, on an injected clock.

The whole thesis mission (Sections 3.3-3.4, Ch. 4): the initial strike plan, re-plans on
faults (loss of effectiveness: a vehicle's AIRSPEED_MAX falls, thesis 3.4.2) and on link loss
or regain, simultaneous arrival (:mod:`gcs.arrival`), the vehicles dropped from the team sent
to the border region, then the surveillance phase (:mod:`gcs.survey_phase`, eq. 4.1); pop-up
radars found in flight (:mod:`gcs.popup_threats`, a re-plan like a fault's) and the vehicles sent
home by planned egress paths (:mod:`gcs.egress_flight`).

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

import dataclasses
import time
from typing import Callable

from gcs import mission_actions as act
from gcs.fault_watch import FaultResponse, FaultWatch
from gcs.arrival import passing_time_s
from gcs.egress_flight import EgressFlight
from gcs.fleet_snapshot import FleetSnapshot
from gcs.limits import adopt_limits
from gcs.listeners import EventLogged, StatusTick, VehicleStatus
from gcs.mission_config import Member, MissionConfig
from gcs.phases import Phase
from gcs.popup_threats import PopupThreats
from gcs.report import MissionRecord
from gcs.resume import item_row
from gcs.resume import resume as resume_mission
from gcs.speed_probe import SpeedProbes
from gcs.strike_phase import StrikeFlight
from gcs.survey_phase import SurveyFlight
from gcs.telemetry_events import FlightData, LimitsChanged, LinkLost, LinkRegained, MissionItemReached, ThreatReported
from planner.rendezvous import PlanReason, RendezvousPlanner
from planner.scenario import Scenario

__all__ = ["MissionCore"]


#: said when the last strike vehicle in contact is lost: from then on the central GCS cannot re-plan
NO_STRIKE_LINK = ("no link to any strike vehicle: the GCS can neither see a fault nor upload a re-plan, so a fault "
                  "from now on cannot be flown (the vehicles fly the plan in force until a link is back)")


class MissionCore:
    FIRST_WP_SEQ = 1  # strike missions: a DO_CHANGE_SPEED first, then the waypoints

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
        self.tracks: dict[int, list[tuple[float, float, float]]] = {vid: [] for vid in self.members}
        self.strike_done = False
        self.strike_failed = False
        self.finished: act.Finish | None = None
        self.requests: list[act.ReplanRequest] = []
        self.survey_due = False
        self.all_lost_since_s: float | None = None  # GCS clock: every strike vehicle lost since
        self.uploading = 0  # uploads in flight
        self.fault_seen_at_s: float | None = None  # GCS clock of the first fault not yet planned for
        self._last_control_s = float("-inf")
        self._team_t_s = 0.0  # the last team_time() of a vehicle in contact
        self._out: list = []
        self._on_vehicle = {LimitsChanged: self._on_limits, MissionItemReached: self._on_reached,
                            LinkLost: self._on_link_lost, LinkRegained: self._on_link_regained,
                            FlightData: self.faults.on_flight_data}
        self._on_vehicle[ThreatReported] = self.threats.on_threat
        self._on_outcome = {act.UploadsDone: self._on_uploads_done, act.MissionsStarted: self._on_started,
                            act.SpeedChanged: self._on_speed_changed, act.UploadTaken: self._on_upload_taken}
        self._begun_early: dict[int, set] = {}  # id of an UploadMissions -> the vehicles begun before it was done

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
        if type(event) in self._on_outcome:
            self._on_outcome[type(event)](event, snap, now)
        elif type(event) in self._on_vehicle and getattr(event, "sysid", None) in self.by_sysid:
            self._on_vehicle[type(event)](self.by_sysid[event.sysid], event, snap, now)
        return self._take()

    def poll(self, snap: FleetSnapshot, now: float) -> list:
        if self.finished is None:
            if self.all_lost_since_s is not None and not self.strike_done:
                self._check_phase_end(snap)  # the grace for the lost may be over
            self._sample_tracks(snap)
            self._drain_requests(snap, now)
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
        if at_target and ev.inferred and t_s is not None and m.waypoints_km is not None and len(m.waypoints_km):
            # its report lost: it reached the target when its track passed it, not when that was seen
            passed = passing_time_s(self.tracks[m.id], m.waypoints_km[-1], t_s)
            t_s = t_s if passed is None else min(passed, t_s)
        elif ev.position is not None and ev.position.xy_km is not None and t_s is not None:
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

    def _on_limits(self, m: Member, ev: LimitsChanged, snap: FleetSnapshot, now: float) -> None:
        self.faults.on_limits(m, ev, snap, now)
        if self.strike_done:
            self.survey.on_limits(m, ev, snap, now)  # a surveillance re-plan of what is left

    def _on_link_lost(self, m: Member, ev: LinkLost, snap: FleetSnapshot, now: float) -> None:
        if m.phase == Phase.LOST:
            return
        self.watch.let_go(m.id)
        prev, m.phase = m.phase, Phase.LOST
        t_s = self.team_time(snap)
        self.record.link_event(m.id, "lost", t_s)
        self.say(f"UAV{m.id} link lost (silent {ev.silent_s:.1f} s)", t_s)
        if prev == Phase.STRIKE:
            self.requests.append(act.ReplanRequest(PlanReason.LINK_LOSS, m.id))
        if prev.in_strike and not self.strike_done and not any(x.phase.in_strike for x in self.members.values()):
            self.say(NO_STRIKE_LINK, t_s)  # a GCS link cut: the team cannot re-plan (docs/distributed.md)
        if self.strike_done:
            self.survey.on_lost(m, prev, now)
        self._check_phase_end(snap)

    def _on_link_regained(self, m: Member, ev: LinkRegained, snap: FleetSnapshot, now: float) -> None:
        if m.phase != Phase.LOST:
            return
        t_s = self.team_time(snap)
        self.record.link_event(m.id, "regained", t_s)
        self.say(f"UAV{m.id} link regained after {ev.outage_s:.1f} s", t_s)
        s = snap.get(m.id)
        if s is not None:
            m.take_limits(s.v_min_mps, s.v_max_mps, s.sensor_range_m)
        if self.egress.phase_of(m.id) is not None:
            m.phase = self.egress.phase_of(m.id)  # it flew on with its egress mission: still sent home
        elif not self.strike_done:
            m.phase = Phase.WAITING
            self.requests.append(act.ReplanRequest(PlanReason.LINK_REGAINED, m.id))
        elif self.survey.plan_in_force is None:
            m.phase = Phase.ARRIVED
        else:
            self.survey.on_regained(m, snap, now)

    # ------------------------------------------------------------------ outcomes

    def upload(self, missions: dict, purpose: act.UploadPurpose, reason: PlanReason | None = None,
               first: bool = False) -> None:
        self.uploading += 1
        self.emit(act.UploadMissions(missions, purpose, reason, first))

    def _on_upload_taken(self, ev: act.UploadTaken, snap: FleetSnapshot, now: float) -> None:
        """A re-planned strike mission accepted by one vehicle: it flies it now (its start, and
        the arrival control by it), not when its read back or the slowest vehicle's upload is done."""
        req = ev.request
        if req.first or req.purpose != act.UploadPurpose.STRIKE or ev.sysid not in req.missions:
            return
        begun = self._begun_early.setdefault(id(req), set())
        if ev.sysid in begun:
            return
        begun.add(ev.sysid)
        self.record.missions[self.by_sysid[ev.sysid].id] = [item_row(it) for it in req.missions[ev.sysid]]
        self.strike.adopt((ev.sysid,))
        self.faults.plan_speeds_commanded((ev.sysid,), snap, None)
        self._begin((ev.sysid,), snap)

    def _begin(self, sysids, snap: FleetSnapshot) -> None:
        """Start what these vehicles took: at their first items, or past those a strike vehicle
        flew by while its mission uploaded (:meth:`gcs.strike_phase.StrikeFlight.joins`)."""
        starts = dict(self._starts(sysids, snap, all_of_them=False))
        at = self.strike.joins(sysids, snap)  # passed its first waypoints while the mission uploaded
        for s in sysids:
            if s in at:
                starts[s] = act.join_by(snap.get(self.by_sysid[s].id))
            elif starts.get(s) in (act.StartBy.SET_CURRENT, act.StartBy.SET_CURRENT_AND_START) and \
                    self.by_sysid[s].phase == Phase.STRIKE:
                # its first waypoint, not the speed item before it (the plan's speed went at once):
                # the vehicle stays on a waypoint long enough for MISSION_CURRENT to confirm the set
                at[s] = self.FIRST_WP_SEQ
        if starts:
            self.emit(act.StartMissions(tuple(sorted(starts.items())), at=tuple(sorted(at.items()))))

    def join_seq_now(self, sysid: int, snap: FleetSnapshot) -> int | None:
        """The plan seq a strike vehicle begun on its re-planned mission joins at now (a lost
        set-current is re-sent there: the vehicle flew on meanwhile); None for any other."""
        m = self.by_sysid.get(sysid)
        if m is None or m.phase != Phase.STRIKE or self.strike.pending.get(sysid) is not None:
            return None
        return self.strike.joins((sysid,), snap).get(sysid, self.FIRST_WP_SEQ)

    def _on_uploads_done(self, ev: act.UploadsDone, snap: FleetSnapshot, now: float) -> None:
        self.uploading = max(0, self.uploading - 1)
        req = ev.request
        begun = self._begun_early.pop(id(req), set())
        t_s = None if req.first else self.team_time(snap)
        again = {s: req.missions[s] for s in ev.failed if self.by_sysid[s].phase != Phase.LOST}
        if again and req.attempt < self.config.upload_attempts:  # a lossy link: ask again
            self.say(f"mission upload to system(s) {sorted(again)} not verified (attempt {req.attempt}): again", t_s)
            self.uploading += 1
            self.emit(dataclasses.replace(req, missions=dict(req.missions) if req.first else again,
                                          attempt=req.attempt + 1))
            if req.first:
                return
            ev = dataclasses.replace(ev, request=dataclasses.replace(req, missions={
                s: m for s, m in req.missions.items() if s not in again}), failed={})
            req = ev.request
        for sysid, err in sorted(ev.failed.items()):
            self.say(f"mission upload to system {sysid} failed ({err}); it keeps its mission in force", t_s)
        for sysid in ev.took:
            self.record.missions[self.by_sysid[sysid].id] = [item_row(it) for it in req.missions[sysid]]
        if req.purpose == act.UploadPurpose.STRIKE:
            self.strike.adopt(ev.took, failed=ev.failed)
        if req.purpose == act.UploadPurpose.SURVEY:
            self.survey.adopt(req.missions, ev.took, ev.failed, self.team_time(snap))
        if req.purpose == act.UploadPurpose.STRIKE:
            self.record.upload_latency(str(req.reason), ev.elapsed_ms)
        if req.first:
            if ev.failed:
                self._finish(False, "the initial missions could not be uploaded to every vehicle")
            else:
                self.emit(act.StartMissions(self._starts(req.missions, snap, all_of_them=True), mission_zero=True))
            return
        if req.purpose == act.UploadPurpose.STRIKE:
            self.faults.plan_speeds_commanded([s for s in ev.took if s not in begun], snap, None)
        if req.purpose == act.UploadPurpose.STRIKE and self.fault_seen_at_s is not None:
            # fault PARAM_VALUE -> all new missions acknowledged
            self.record.fault_latency_ms.append(1000.0 * (now - self.fault_seen_at_s))
            self.fault_seen_at_s = None
        for sysid in ev.failed:  # no lanes: it cannot take part
            m = self.by_sysid[sysid]
            if req.purpose == act.UploadPurpose.SURVEY and m.phase == Phase.SURVEY:
                m.phase = Phase.STANDBY
        if req.purpose == act.UploadPurpose.STRIKE:
            self._begin([s for s in ev.took if s not in begun], snap)
        else:
            starts = self._starts(ev.took, snap, all_of_them=False)
            if starts:
                self.emit(act.StartMissions(starts))
        if req.purpose == act.UploadPurpose.SURVEY:
            self._check_phase_end(snap)
            if self.config.survey_speedup is not None and not self.record.surveillance.get("replans"):
                self.emit(act.SetSpeedup(self.config.survey_speedup))

    def _starts(self, sysids, snap: FleetSnapshot, *, all_of_them: bool) -> tuple:
        """How each vehicle begins its new mission (:func:`gcs.mission_actions.start_by`)."""
        out = ((s, act.start_by(snap.get(self.by_sysid[s].id), all_of_them)) for s in sysids)
        return tuple((s, by) for s, by in out if by is not None)

    def _on_started(self, ev: act.MissionsStarted, snap: FleetSnapshot, now: float) -> None:
        self.record.start_uncertainty_s = max(self.record.start_uncertainty_s, ev.start_uncertainty_s)
        req = ev.request
        if ev.failed and req.attempt < self.config.upload_attempts:  # a lossy link: ask again
            self.say(f"system(s) {sorted(ev.failed)} did not answer the start (attempt {req.attempt}): again")
            self.emit(dataclasses.replace(req, starts=tuple((s, by) for s, by in req.starts if s in ev.failed),
                                          attempt=req.attempt + 1))
            if req.mission_zero and len(ev.failed) == len(req.starts):
                return
            ev = dataclasses.replace(ev, failed={}, request=dataclasses.replace(
                req, starts=tuple((s, by) for s, by in req.starts if s not in ev.failed)))
        for sysid, err in sorted(ev.failed.items()):
            self.say(f"system {sysid} did not start its mission: {err}")
        if ev.request.mission_zero:
            if ev.failed:
                self._finish(False, "the initial missions could not be started on every vehicle")
            elif ev.request.attempt == 1:
                self.say("missions uploaded, verified and started", 0.0)
        self.faults.plan_speeds_commanded(ev.request.sysids, snap, 0.0 if ev.request.mission_zero else None)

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

