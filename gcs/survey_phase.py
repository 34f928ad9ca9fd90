"""The surveillance phase, after the strike (thesis Ch. 4): pure, no I/O.

Every vehicle still reachable and not sent home (:mod:`gcs.egress_flight`) is a candidate; the
team, its lanes and every candidate's mission come from :func:`gcs.survey_orders.plan_survey`.
With ``balanced``, while the lanes are flown the members' airspeeds are paced to one finish
(:mod:`gcs.survey_pace`).

:class:`SurveyFlight` is the mission core's part that does this when the strike is over, and
keeps doing it while the lanes are flown: the area swept so far is kept from the tracks
(:class:`gcs.survey_ledger.CoverageLedger`, each footprint at the sensor range in force), and
when a candidate's limits or sensor range change, a surveyor stays lost for the core's
``lost_grace_s``, or a vehicle comes back, what is left is planned again
(:func:`planner.survey_replan.plan_remainder`: eq. 4.1 over the remainder, its split, lanes at
the current ranges, routes from where the vehicles are). A surveyor that leaves the team goes
to the border region's loiter point, as a vehicle dropped from the strike. Requests wait
``fault_debounce_s`` (events of one instant make one re-plan) and no upload in flight.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable, Mapping

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs import mission_actions as act
from gcs.fault_watch import at_nominal
from gcs.listeners import SurveyCoverage, SurveyPlanMade
from gcs.phases import Phase
from gcs.survey_ledger import CoverageLedger, route_of_items
from gcs.survey_orders import Candidate, SurveyOrders, plan_survey
from gcs.survey_pace import Pacing, pace_speeds
from gcs.survey_progress import LaneProgress
from planner import overlay
from planner.coverage import coverage_fraction, remaining_area
from planner.lanes import Split
from planner.rendezvous import PlanReason
from planner.surveillance import TeamSurvey

if TYPE_CHECKING:
    from gcs.mission_core import MissionCore

__all__ = ["Candidate", "SurveyOrders", "plan_survey", "SurveyFlight"]

NOT_CANDIDATES = (Phase.LOST, Phase.HOMEBOUND, Phase.HOME)  # out of contact, or sent home by egress


#: mission seconds between two points of the report's coverage curve, and GCS-clock seconds at
#: least (the union of the footprints grows with the survey: at 1000x, every 5 mission seconds
#: would be every 5 ms)
COVERAGE_PERIOD_S = 5.0
COVERAGE_GCS_PERIOD_S = 1.0


class SurveyFlight:
    """The surveillance phase of :class:`gcs.mission_core.MissionCore` (it records, announces
    and asks for uploads through it)."""

    def __init__(self, core: "MissionCore", perf_clock: Callable[[], float]):
        self.core = core
        self.perf_clock = perf_clock
        self.plan_in_force: TeamSurvey | None = None
        self.progress: Mapping[int, LaneProgress] = {}
        self.ledger: CoverageLedger | None = None
        self.swept_fraction: float | None = None  # share of the region swept, as last computed
        self.requests: list[tuple[PlanReason, int]] = []  # (why, vehicle id) not yet planned for
        self.request_at_s: float | None = None  # GCS clock of the first of them
        self.lost_since: dict[int, float] = {}  # surveyor id -> GCS clock it went silent at
        self.pending: dict[int, int] = {}  # system id -> last lane seq of the lanes on their way
        self.on_lanes: set[int] = set()  # ids whose mission in force is lanes
        self._coverage_due_s: float | None = None
        self._coverage_gcs_due_s = float("-inf")
        self._planned_t_s: float | None = None  # mission time of the last plan uploaded
        self.lead_s = 0.0  # mission seconds from a plan to its lanes being flown (the last upload's)
        self._paced_at_s = float("-inf")  # GCS clock of the last finish-together control
        self.nobody = False  # the strike ended with no candidate: no survey is flown

    @property
    def busy(self) -> bool:
        """A re-plan is asked for, or a surveyor's grace runs: the survey is not over."""
        return bool(self.requests or self.lost_since)

    def next_due_s(self) -> float | None:
        cfg, due = self.core.config, []
        if self.requests and self.request_at_s is not None:
            due.append(self.request_at_s + cfg.fault_debounce_s)
        due += [t + cfg.lost_grace_s for t in self.lost_since.values()]
        return min(due) if due else None

    def coverage(self, m, s) -> float | None:
        """Fraction of member ``m``'s strip swept (``s``: its snapshot); None: not a surveyor."""
        p = self.progress.get(m.id)
        if p is None or m.phase not in (Phase.SURVEY, Phase.DONE):
            return None
        if m.phase == Phase.DONE:
            return 1.0
        return None if s is None else p.fraction(s.mission_seq, s.position_km)

    # ------------------------------------------------------------------ plans

    def _candidates(self, snap):
        """Every vehicle in contact, where it will be when a plan made now is flown: the vehicles
        fly their missions in force while it is planned and uploaded (``lead_s``)."""
        core = self.core
        t_s = core.team_time(snap)
        out = []
        for m in core.members.values():
            if m.phase in NOT_CANDIDATES:
                continue
            s = snap[m.id]
            pos = s.position_km
            if self.ledger is not None and m.id in self.on_lanes and s.airspeed_mps:
                pos = self.ledger.ahead(m.id, t_s, pos, s.airspeed_mps * self.lead_s / 1000.0)
            out.append(Candidate(m.id, m.sysid, pos, m.altitude_rel_m, m.base_km, m.v_min_mps, m.v_max_mps,
                                 m.sensor_m, m.v_max_nominal_mps, m.sensor_nominal_m))
        return out

    def _orders(self, snap, swept):
        cfg = self.core.config
        t0 = self.perf_clock()
        orders = plan_survey(self.core.scenario, self._candidates(snap), split=cfg.split,
                             turn_rate_dps=cfg.turn_rate_dps, lead_in_km=cfg.lane_lead_in_km,
                             loiter_radius_m=cfg.region_loiter_radius_m, max_items=cfg.max_mission_items, swept=swept)
        return orders, 1000 * (self.perf_clock() - t0)

    def plan(self, snap) -> None:
        """The first plan, when the strike is over."""
        core, cfg = self.core, self.core.config
        avail = [m for m in core.members.values() if m.phase not in NOT_CANDIDATES]
        if not avail:
            self.nobody = True  # nothing to survey with: the mission ends when the homebound are home
            core._check_phase_end(snap)
            return
        orders, plan_ms = self._orders(snap, None)
        chosen, other = orders.chosen, orders.other
        t_s = core.team_time(snap)
        self.ledger = CoverageLedger(core.scenario.surveillance.polygon, t0_s=t_s,
                                     max_gap_s=3.0 * cfg.track_period_s, turn_rate_dps=cfg.turn_rate_dps)
        for m in avail:
            self.ledger.begin(m.id, m.sensor_m)
        core.record.surveillance_plan(chosen, other, plan_ms=plan_ms)
        core.record.surveillance["t_s"] = t_s
        core.record.survey_coverage(t_s, 0.0)
        self.swept_fraction, self._coverage_due_s = 0.0, t_s + COVERAGE_PERIOD_S
        self._announce_coverage(t_s, None)
        core.say(f"surveillance ({chosen.split} split, alpha={chosen.alpha}): team {list(chosen.members)} "
                 f"cost {chosen.team_cost:.3f}"
                 + (f" vs {list(other.members)} cost {other.team_cost:.3f}" if other is not None else "")
                 + f"; completion {chosen.completion_h:.2f} h", t_s)
        for m in avail:
            m.phase = Phase.SURVEY if m.id in orders.last_lane_seq else Phase.STANDBY
            m.survey_last_seq = None
            if m.id in orders.last_lane_seq:
                self.pending[m.sysid] = orders.last_lane_seq[m.id]
        self._install(orders)
        self._planned_t_s = t_s
        core.upload(dict(orders.missions), act.UploadPurpose.SURVEY)

    def _install(self, orders) -> None:
        self._planned_t_s = None
        self.plan_in_force = orders.chosen
        self.progress = dict(orders.progress)
        self.core.emit(act.Announce(SurveyPlanMade(orders.chosen, orders.other, orders.vehicles,
                                                   self.core.scenario.surveillance.polygon_km,
                                                   str(self.core.config.split))))

    def replan(self, snap, reasons) -> None:
        """What is left of the region, planned again (see the module doc)."""
        core = self.core
        t_s = core.team_time(snap)
        why = ", ".join(f"{r} UAV{vid}" for r, vid in reasons)
        ledger = self._ledger(snap)
        swept = ledger.swept(core.tracks)
        frac = self._announce_coverage(t_s, swept)
        avail = [m for m in core.members.values() if m.phase not in NOT_CANDIDATES]
        orders, plan_ms = (None, 0.0) if not avail else self._orders(snap, swept)
        region = core.scenario.surveillance.polygon
        if orders is None:
            core.record.survey_replan(t_s, reasons, None, None, coverage=frac, remaining_km2=0.0, plan_ms=plan_ms)
            core.say(f"surveillance re-plan ({why}): {100 * frac:.1f}% swept, nothing left that "
                     + ("a vehicle can fly" if not avail else "needs a pass of its own")
                     + "; the lanes in force go on", t_s)
            core._check_phase_end(snap)
            return
        chosen, other = orders.chosen, orders.other
        rest_km2 = region.area - overlay.intersection(region, swept).area
        core.record.survey_replan(t_s, reasons, chosen, other, coverage=frac, remaining_km2=rest_km2, plan_ms=plan_ms)
        core.record.survey_coverage(t_s, frac)
        core.say(f"surveillance re-plan ({why}): {100 * frac:.1f}% swept; team {list(chosen.members)} cost "
                 f"{chosen.team_cost:.3f}" + (f" vs {list(other.members)} cost {other.team_cost:.3f}"
                                              if other is not None else "") + f" over the remaining "
                 f"{rest_km2:.2f} km2  [{plan_ms:.0f} ms]", t_s)
        missions = {}
        for m in avail:
            if m.id in orders.last_lane_seq:
                missions[m.sysid] = orders.missions[m.sysid]
                m.phase, m.survey_last_seq = Phase.SURVEY, None
                self.pending[m.sysid] = orders.last_lane_seq[m.id]
            elif m.id in self.on_lanes:  # leaves the team (or has nothing left): holds at the region
                missions[m.sysid] = core.strike.region_mission(m, snap)
                self.on_lanes.discard(m.id)
                m.phase, m.survey_last_seq = Phase.STANDBY, None
                core.say(f"UAV{m.id} leaves the surveillance team: to the border region", t_s)
        self._install(orders)
        if missions:
            self._planned_t_s = t_s
            core.upload(missions, act.UploadPurpose.SURVEY)
        else:
            core._check_phase_end(snap)

    def _ledger(self, snap) -> CoverageLedger:
        if self.ledger is None:  # a resumed run: what was swept before the restart is not known
            self.ledger = CoverageLedger(self.core.scenario.surveillance.polygon, t0_s=self.core.team_time(snap),
                                         max_gap_s=3.0 * self.core.config.track_period_s,
                                         turn_rate_dps=self.core.config.turn_rate_dps)
        for m in self.core.members.values():
            self.ledger.begin(m.id, m.sensor_m)
        return self.ledger

    def adopt(self, missions, took, failed, t_s: float) -> None:
        """The survey upload is done: the vehicles that took lanes fly them from now."""
        if self._planned_t_s is not None and took:
            self.lead_s = max(0.0, t_s - self._planned_t_s)
        for sysid in failed:
            self.pending.pop(sysid, None)
        for sysid in took:
            m = self.core.by_sysid[sysid]
            if sysid in self.pending:
                m.survey_last_seq = self.pending.pop(sysid)
                self.on_lanes.add(m.id)
                if self.ledger is not None:
                    items = missions[sysid]
                    v_mps = items[0].param2 if items and items[0].command == mavlink.MAV_CMD_DO_CHANGE_SPEED else 0.0
                    m.v_cmd_mps = v_mps or None
                    self.ledger.route(m.id, t_s, route_of_items(items, self.core.scenario.origin), v_mps)
            elif self.ledger is not None:  # to the region, or home: no lanes to join its samples along
                self.ledger.route(m.id, t_s, None, 0.0)

    # ------------------------------------------------------------------ events

    def request(self, reason: PlanReason, vid: int, now: float) -> None:
        if self.plan_in_force is None:
            return
        if not self.requests:
            self.request_at_s = now
        self.requests.append((reason, vid))

    def on_limits(self, m, ev, snap, now: float) -> None:
        """A candidate's limits or sensor range changed (after the core recorded the fault)."""
        s = snap.get(m.id)
        old, new = ev.previous, ev.limits
        if self.plan_in_force is None or m.phase == Phase.LOST or old is None or s is None or s.t0_boot_s is None:
            return
        t_s = s.mission_time_at(ev.time_boot_s)
        speed = (old.v_max_mps, old.v_min_mps) != (new.v_max_mps, new.v_min_mps) and None not in (old.v_max_mps,
                                                                                                 new.v_max_mps)
        sensor = None not in (old.sensor_range_m, new.sensor_range_m) and old.sensor_range_m != new.sensor_range_m
        if sensor and self.ledger is not None and t_s is not None:
            self.ledger.sensor(m.id, t_s, new.sensor_range_m)
        if speed or sensor:
            # every limit that changed came back to nominal: a repair (the fault watch logged one)
            repaired = (not speed or at_nominal(new.v_max_mps, m.v_max_nominal_mps)) and \
                (not sensor or at_nominal(new.sensor_range_m, m.sensor_nominal_m))
            self.request(PlanReason.REPAIR if repaired else PlanReason.FAULT, m.id, now)

    def on_lost(self, m, was: Phase, now: float) -> None:
        if self.plan_in_force is not None and was == Phase.SURVEY:
            self.lost_since[m.id] = now  # the core's grace before its lanes are given to others

    def on_regained(self, m, snap, now: float) -> None:
        t_s = self.core.team_time(snap)
        if self.lost_since.pop(m.id, None) is not None:
            m.phase = Phase.SURVEY  # back within the grace: it kept flying its lanes
            self.core.say(f"UAV{m.id} back within the grace: it goes on with its lanes", t_s)
            return
        m.phase = Phase.STANDBY
        self.request(PlanReason.LINK_REGAINED, m.id, now)

    # ------------------------------------------------------------------ clock

    def poll(self, snap, now: float) -> None:
        core, cfg = self.core, self.core.config
        if self.plan_in_force is None:
            return
        for vid, since in list(self.lost_since.items()):
            if now - since >= cfg.lost_grace_s:
                del self.lost_since[vid]
                self.on_lanes.discard(vid)
                core.say(f"UAV{vid} lost for {cfg.lost_grace_s:.0f} s: what it had left is planned again",
                         core.team_time(snap))
                self.request(PlanReason.LINK_LOSS, vid, now)
        self._sample_coverage(snap, now)
        if cfg.split == Split.BALANCED and now - self._paced_at_s >= cfg.control_period_s:
            self._paced_at_s = now
            self._pace(snap, now)
        if self.requests and not core.uploading and now - self.request_at_s >= cfg.fault_debounce_s:
            reasons, self.requests, self.request_at_s = self.requests, [], None
            self.replan(snap, reasons)

    def _pace(self, snap, now: float) -> None:
        """``balanced``: the members on their lanes paced to finish together (:mod:`gcs.survey_pace`)."""
        core, cfg, plan = self.core, self.core.config, self.plan_in_force
        if plan is None or self.ledger is None or self.pending or core.uploading:
            return
        planned, team_t_s, members = {v.id: v.v_mps for v in plan.vehicles}, core.team_time(snap), {}
        for vid in plan.members:
            m, s = core.members[vid], snap.get(vid)
            v = self.ledger.vehicles.get(vid)
            r = None if v is None else v.route_at(team_t_s)
            if vid not in self.on_lanes or m.phase != Phase.SURVEY or r is None or s is None or \
                    s.position_km is None or s.mission_seq is None or s.mission_seq < core.FIRST_WP_SEQ:
                return  # one member not followed: no common finish to keep
            members[vid] = Pacing(s.position_km, r[1][:-1], s.mission_seq - core.FIRST_WP_SEQ, s.heading_rad,
                                  planned[vid], m.v_cmd_mps or planned[vid], m.v_min_mps, m.v_max_mps)
        for vid, cmd in pace_speeds(members, turn_rate_dps=cfg.turn_rate_dps).items():
            m = core.members[vid]
            if snap[vid].takes_speed_commands and (m.v_cmd_mps is None or (
                    abs(cmd - m.v_cmd_mps) > cfg.speed_deadband_mps and now - m.last_cmd_at_s > cfg.speed_command_gap_s)):
                m.v_cmd_mps, m.last_cmd_at_s = cmd, now
                core.emit(act.ChangeSpeed(m.sysid, cmd))
                self.ledger.speed(vid, team_t_s, cmd)

    def _sample_coverage(self, snap, now: float) -> None:
        if self.ledger is None or self._coverage_due_s is None:
            return
        t_s = self.core.team_time(snap)
        if t_s >= self._coverage_due_s and now >= self._coverage_gcs_due_s:
            self._coverage_due_s, self._coverage_gcs_due_s = t_s + COVERAGE_PERIOD_S, now + COVERAGE_GCS_PERIOD_S
            self._announce_coverage(t_s, self.ledger.swept(self.core.tracks))
            self.core.record.survey_coverage(t_s, self.swept_fraction)

    def conclude(self) -> None:
        """The mission ends: the coverage as it ends."""
        if self.ledger is None or self.core.record.surveillance is None:
            return
        last = [tr[-1][0] for tr in self.core.tracks.values() if tr]
        self._announce_coverage(max(last) if last else None, self.ledger.swept(self.core.tracks))
        self.core.record.survey_coverage(max(last) if last else None, self.swept_fraction)

    def _announce_coverage(self, t_s, swept) -> float:
        """The share of the region ``swept`` (None: nothing yet), kept and announced with the
        outline of what is left (parts thinner than a fifth of the smallest sensor range dropped)."""
        region = self.core.scenario.surveillance.polygon
        ranges_m = [m.sensor_m for m in self.core.members.values() if m.sensor_m]
        if swept is None:
            frac, rest = 0.0, region
        else:
            frac = coverage_fraction(region, swept)
            rest = remaining_area(region, swept, sliver_km=0.2e-3 * min(ranges_m) if ranges_m else 0.0)
        parts = [p.simplify(0.01) for p in getattr(rest, "geoms", [rest]) if not p.is_empty]
        rings = tuple(np.asarray(r.coords, dtype=float) for p in parts for r in (p.exterior, *p.interiors))
        self.swept_fraction = frac
        self.core.emit(act.Announce(SurveyCoverage(t_s, frac, rings)))
        return frac
