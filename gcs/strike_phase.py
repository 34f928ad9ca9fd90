"""The strike phase of the mission core: plans flown, and arrival control while en route.

:meth:`StrikeFlight.plan` runs the rendezvous planner (thesis eqs. 3.12-3.20) from the
vehicles' situation at mission time ``t_s`` (their positions extrapolated to that instant),
turns the plan into missions (:mod:`gcs.plan_missions`) and asks for their upload; vehicles
dropped from the team fly to the border region. The team's arrival time is moved later when
turns make it unflyable for a member (:func:`gcs.arrival.flyable_arrival`). Each vehicle is
planned with the strike range its fuel leaves (:mod:`gcs.egress_flight`); one dropped for its
range, or dropped when egress is on and no surveillance follows, flies home instead.

:meth:`StrikeFlight.control` (once per control period): each member's speed is re-commanded so
that it flies its remaining path in the time left to its own arrival (the team's T_S plus its
offset with tight or loose sequencing, :func:`gcs.arrival.solve_speed`); when a
member can no longer make the team's time but all can make a later one, the arrival moves
there; when no common time is left, the coordination manager decides again (a re-plan, once
per plan: ``behind-schedule``). A member whose throttle hints at a loss its speed cannot show
is flown at its v_max for a while instead (:mod:`gcs.speed_probe`). The log says a move once
the time has moved :data:`ARRIVAL_MOVE_LOGGED_S` since the last it said; the report's plans
keep every move (``flown_arrival_t_s``), and :meth:`StrikeFlight.conclude` logs the time the
team flew to when the strike ends, so the log's last word agrees with the plans table.

Part of :class:`gcs.mission_core.MissionCore` (it records, announces and asks for uploads
through it); sans-I/O like it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable

import numpy as np

from gcs import mission_actions as act
from gcs.arrival import arrival_bounds, flyable_arrival, remaining_path_km, solve_speed, turn_radius_km
from gcs.fleet_snapshot import FleetSnapshot
from gcs.listeners import PlanMade
from gcs.phases import Phase
from gcs.plan_missions import join_index, past_waypoints, region_items, region_waypoint_km, skip_behind, strike_items
from planner.errors import NoTeamError
from planner.rendezvous import PlanReason, RendezvousPlan, VehicleState

if TYPE_CHECKING:
    from gcs.mission_config import Member
    from gcs.mission_core import MissionCore

__all__ = ["StrikeFlight"]

#: the arrival control leaves a member alone this close to the time or the target
CONTROL_MIN_LEFT_S = 2.0
CONTROL_MIN_KM = 0.2
ARRIVAL_MOVE_MIN_S = 0.05
#: the log says a move in flight once the arrival has moved this much since it last said one
ARRIVAL_MOVE_LOGGED_S = 1.0


class StrikeFlight:
    def __init__(self, core: "MissionCore", perf_clock: Callable[[], float]):
        self.core = core
        self.perf_clock = perf_clock
        self.plan_in_force: RendezvousPlan | None = None
        self.arrival_t_s: float | None = None  # the team's arrival time as flown (mission time)
        self.logged_arrival_t_s: float | None = None  # the last one the log said
        self.late_replanned = False
        self.pending: dict[int, tuple] = {}  # system id -> (waypoints, last seq, speed) not yet taken
        self.offset_s: dict[int, float] = {}  # vehicle id -> its arrival after arrival_t_s (sequencing)

    @property
    def config(self):
        return self.core.config

    def adopt(self, sysids, *, failed=()) -> None:
        """These vehicles took their new strike missions: steer and count arrivals by them (those
        that did not keep their old ones)."""
        for sysid in failed:
            self.pending.pop(sysid, None)
        for sysid in sysids:
            if sysid in self.pending:
                m = self.core.by_sysid[sysid]
                m.waypoints_km, m.last_wp_seq, m.v_cmd_mps = self.pending.pop(sysid)
                m.last_cmd_at_s = float("-inf")

    def joins(self, sysids, snap: FleetSnapshot) -> dict[int, int]:
        """System id -> the plan seq a vehicle that just took its new strike mission begins at,
        for those that passed its leading waypoints since the plan (:func:`join_index`)."""
        out = {}
        for sysid in sysids:
            m = self.core.by_sysid[sysid]
            s = snap.get(m.id)
            if m.phase != Phase.STRIKE or m.waypoints_km is None or s is None or s.position_km is None:
                continue
            j = join_index(s.position_km, s.heading_rad, m.waypoints_km, m.v_cmd_mps or m.v_max_mps,
                           turn_rate_dps=self.config.turn_rate_dps, radii=self.config.skip_behind_radii)
            if j > 0:
                out[sysid] = self.core.FIRST_WP_SEQ + j
        return out

    # ------------------------------------------------------------------ planning

    def plan(self, snap: FleetSnapshot, ids, *, t_s: float, reason: PlanReason, first: bool = False) -> None:
        core = self.core
        states = []
        for vid in ids:
            m = core.members[vid]
            states.append(VehicleState(vid, snap[vid].position_at(t_s), m.v_min_mps, m.v_max_mps,
                                       strike_range_km=core.egress.strike_range_km(m)))
        t0 = self.perf_clock()
        try:
            plan = core.planner.plan(states, t_s=t_s, reason=reason, start_t_s=self._anchored_start())
        except NoTeamError as exc:  # nobody has the range: no strike, everyone home
            core.say(f"no strike: {exc}", t_s)
            core.strike_done = core.strike_failed = True
            core.egress.send_home([core.members[i] for i in ids], snap, t_s, "short of range", first=first)
            return
        plan_ms = 1000 * (self.perf_clock() - t0)
        self._announce(plan, plan_ms, snap)
        self._fly(plan, snap, first=first)

    def _announce(self, plan: RendezvousPlan, plan_ms: float, snap: FleetSnapshot) -> None:
        core = self.core
        self.plan_in_force = plan
        self.late_replanned = False
        core.record.add_plan(plan, plan_ms=plan_ms)
        speeds = ", ".join(f"UAV{a.id} {a.v_mps:.1f} m/s" for a in plan.assignments)
        core.say(f"plan ({plan.reason}): team {list(plan.team)} ETA {plan.eta_s:.2f} s "
                 f"(arrive at t={plan.arrival_t_s:.2f} s), team cost {plan.team_cost:.4f}; {speeds}"
                 + (f"; dropped {list(plan.dropped)}" if plan.dropped else "")
                 + f"  [{plan_ms:.1f} ms]", plan.t_s)
        legs = {}
        for vid in plan.dropped:  # the dropped vehicles' way home or to the border region
            pos = snap[vid].position_km
            if pos is not None and core.egress.goes_home(vid, plan):
                path = core.egress.path_for(core.members[vid], snap, plan.t_s)
                if path is not None:
                    legs[vid] = path.waypoints_km
            elif pos is not None and core.scenario.surveillance is not None:
                legs[vid] = np.array([pos, self._region_point(core.members[vid], snap)])
        core.emit(act.Announce(PlanMade(plan, plan_ms, legs)))

    def _fly(self, plan: RendezvousPlan, snap: FleetSnapshot, *, first: bool) -> None:
        """Missions for the plan's team (and region missions for the dropped)."""
        core, cfg = self.core, self.config
        self.arrival_t_s = self.logged_arrival_t_s = self._flyable_arrival(plan, snap)
        missions = {}
        for a in plan.assignments:
            m = core.members[a.id]
            core.probes.stop(a.id, plan.t_s, "a new plan took over its speed")
            wps = np.asarray(a.waypoints_km, dtype=float)
            if not first:
                wps = skip_behind(wps, snap[a.id].heading_rad, a.v_mps, turn_rate_dps=cfg.turn_rate_dps,
                                  radii=cfg.skip_behind_radii)
            items = strike_items(wps, origin=core.scenario.origin, altitude_rel_m=m.altitude_rel_m,
                                 airspeed_mps=a.v_mps)
            missions[m.sysid] = items
            m.phase = Phase.STRIKE
            core.record.rejoin(a.id)  # dropped before, planned back in (after a repair)
            # the vehicle flies its old mission until it takes this one: its items, seqs and
            # path are adopted then (a reached event or a seq of the old one must not count)
            self.pending[m.sysid] = (wps[1:], len(items) - 1, a.v_mps)
        home = False
        for vid in plan.dropped:
            m = core.members[vid]
            core.probes.stop(vid, plan.t_s, "dropped from the strike team")
            if m.phase.in_strike and core.egress.goes_home(vid, plan):
                core.record.drop(vid)
                why = "short of range for a strike path and the way home" if vid in plan.fuel_short else \
                    "dropped from the strike team"
                items = core.egress.mission(m, snap, plan.t_s, why)
                if items is not None:
                    missions[m.sysid], home = items, True
                    continue
            if m.phase.in_strike:
                missions[m.sysid] = self.region_mission(m, snap)
                m.phase = Phase.TRANSIT
                core.record.drop(vid)
                core.say(f"UAV{vid} dropped from the strike team: to the border region", plan.t_s)
        if home:
            core.egress.announce()
        if not first:  # the new speeds at once: a vehicle flies its old mission until it takes the new one
            for a in plan.assignments:
                m, s = core.members[a.id], snap.get(a.id)
                if s is not None and s.takes_speed_commands:
                    m.v_cmd_mps, m.last_cmd_at_s = a.v_mps, snap.wall_s
                    core.emit(act.ChangeSpeed(m.sysid, a.v_mps))
        core.upload(missions, act.UploadPurpose.STRIKE, plan.reason, first=first)

    def _flyable_arrival(self, plan: RendezvousPlan, snap: FleetSnapshot) -> float:
        self.offset_s = {a.id: a.offset_s for a in plan.assignments}
        need = []
        for a in plan.assignments:
            m = self.core.members[a.id]
            d_km = remaining_path_km(a.waypoints_km[0], a.waypoints_km[1:], 0,
                                     turn_radius_km=turn_radius_km(m.v_max_mps, self.config.turn_rate_dps),
                                     heading_rad=snap[a.id].heading_rad)
            need.append((d_km, m.v_min_mps, m.v_max_mps))
        t = flyable_arrival(plan.arrival_t_s, plan.t_s, need, [a.offset_s for a in plan.assignments])
        if t != plan.arrival_t_s:
            self.core.say(f"arrival moved from t={plan.arrival_t_s:.2f} s to t={t:.2f} s: turns make the planned "
                          f"time unflyable for the team's slowest member", plan.t_s)
            self.core.record.flown_arrival(t)
        return t

    def _region_point(self, m: "Member", snap: FleetSnapshot) -> np.ndarray:
        spec = self.core.scenario.surveillance
        return region_waypoint_km(snap[m.id].position_km, None if spec is None else spec.polygon, m.base_km)

    def region_mission(self, m: "Member", snap: FleetSnapshot) -> tuple:
        return region_items(self._region_point(m, snap), origin=self.core.scenario.origin,
                            altitude_rel_m=m.altitude_rel_m, v_min_mps=m.v_min_mps, v_max_mps=m.v_max_mps,
                            loiter_radius_m=self.config.region_loiter_radius_m)

    def planned_with_current_limits(self, ids) -> bool:
        """The plan in force used these vehicles' current limits (a fault already planned for)."""
        if self.plan_in_force is None:
            return False
        planned = {s.id: (s.v_min_mps, s.v_max_mps) for s in self.plan_in_force.situation}
        members = self.core.members
        return all(planned.get(i) == (members[i].v_min_mps, members[i].v_max_mps) for i in ids)

    def _anchored_start(self) -> float | None:
        """Tight / loose sequencing once a member has arrived: the sequence start T_S is history
        (the re-planned vehicles keep their slots from it); None otherwise."""
        plan = self.plan_in_force
        if plan is None or not plan.timing.sequenced or self.arrival_t_s is None:
            return None
        if not any(m.phase == Phase.ARRIVED for m in self.core.members.values()):
            return None
        return self.arrival_t_s

    def member_arrival_t_s(self, vid: int) -> float | None:
        """The mission time this member flies to: the team's (T_S) plus its offset (sequencing)."""
        return None if self.arrival_t_s is None else self.arrival_t_s + self.offset_s.get(vid, 0.0)

    def team_arrival_t_s(self) -> float | None:
        """The arrival time the strike team flies to (the plan's, or moved later for turns)."""
        if any(m.phase == Phase.STRIKE for m in self.core.members.values()) and self.arrival_t_s:
            return self.arrival_t_s
        return self.plan_in_force.arrival_t_s if self.plan_in_force is not None else None

    # ------------------------------------------------------------------ arrival control

    def _flying(self, snap: FleetSnapshot):
        """(member, snapshot, mission time of its latest position) of each member under control."""
        out = []
        for m in self.core.members.values():
            s = snap.get(m.id)
            if m.phase != Phase.STRIKE or m.waypoints_km is None or self.arrival_t_s is None or s is None:
                continue
            if s.position_km is None or s.mission_seq is None or s.mission_seq < self.core.FIRST_WP_SEQ:
                continue
            if s.sample_t_s is not None:
                out.append((m, s, s.sample_t_s))
        return out

    def control(self, snap: FleetSnapshot, now: float) -> None:
        if self.pending:  # a new plan's missions are on their way: nothing to steer by until taken
            return
        todo = self._flying(snap)
        self._move_arrival(todo)
        cfg = self.config
        for m, s, t_s in todo:
            if not s.takes_speed_commands:  # not in a mode that takes DO_CHANGE_SPEED as a command
                continue
            cmd = self.core.probes.speed(m, s, t_s, self.member_arrival_t_s(m.id))  # gcs.speed_probe
            if cmd is None:
                cmd = solve_speed(s.position_km, m.waypoints_km, self.next_index(m, s), s.heading_rad,
                                  self.member_arrival_t_s(m.id) - t_s, m.v_cmd_mps or m.v_max_mps, m.v_min_mps,
                                  m.v_max_mps, cfg.turn_rate_dps)
            if cmd is None:
                continue
            if m.v_cmd_mps is None or (abs(cmd - m.v_cmd_mps) > cfg.speed_deadband_mps
                                       and now - m.last_cmd_at_s > cfg.speed_command_gap_s):
                m.v_cmd_mps, m.last_cmd_at_s = cmd, now
                self.core.emit(act.ChangeSpeed(m.sysid, cmd))

    def next_index(self, m: "Member", s) -> int:
        """The waypoint (index into its path) a member flies to: the one its autopilot reports,
        or a later one it has visibly passed (:func:`gcs.plan_missions.past_waypoints`)."""
        return past_waypoints(s.position_km, s.heading_rad, m.waypoints_km, s.mission_seq - self.core.FIRST_WP_SEQ)

    def _move_arrival(self, todo) -> None:
        """The window each member can still make, [at v_max, at v_min], turns included; the team
        follows the latest earliest time when a member can no longer make the team's time at
        its v_max, or the earliest latest time when one is ahead of it at its v_min (an autopilot
        that holds a little above a commanded minimum, or switches waypoints early, runs ahead of
        the plan), if everyone can still make the new time; a time moved later than the plan's
        comes back to the latest earliest time when that is earlier again (the turn losses of a
        member at its v_max, estimated mid-turn, were too high: it would arrive early alone);
        else, late, it re-plans (once per plan).  Sequencing: the bounds less each member's offset, so moving T_S keeps the intervals."""
        earliest, latest = [], []
        for m, s, t_s in todo:
            early, late, d_km = arrival_bounds(s.position_km, m.waypoints_km, self.next_index(m, s),
                                               s.heading_rad, t_s, m.v_min_mps, m.v_max_mps, self.config.turn_rate_dps)
            off = self.offset_s.get(m.id, 0.0)
            if self.arrival_t_s + off - t_s > CONTROL_MIN_LEFT_S and d_km > CONTROL_MIN_KM:
                earliest.append(early - off)
                latest.append(late - off)
        current = not any(self._planned_v_max_differs(m) for m, *_ in todo)
        if not earliest or len(earliest) != len(todo) or not current or self.core.requests:
            return
        target, late, soon = self.arrival_t_s, max(earliest), min(latest)
        fixed = self._anchored_start() is not None  # sequencing: T_S cannot move once a member has arrived
        if not fixed and target + ARRIVAL_MOVE_MIN_S < late <= soon:  # everyone can still make the later time
            self._moved_arrival(late, "a member can no longer make the earlier time at its v_max, turns included",
                                todo)
        elif not fixed and late <= soon < target - ARRIVAL_MOVE_MIN_S:  # everyone can still make the earlier time
            self._moved_arrival(soon, "a member is ahead of the later time at its v_min", todo)
        elif not fixed and (back := max(late, self.plan_in_force.arrival_t_s)) < target - ARRIVAL_MOVE_MIN_S \
                and back <= soon:
            # moved later for a member at its v_max whose turns cost less than the estimate said (one
            # made mid-turn counts a whole turn): back to the earliest it can make now, at most to the plan's
            self._moved_arrival(back, "the member that set it can make an earlier time again, turns included", todo)
        elif late > target + self.config.replan_when_late_s and not self.late_replanned:
            # no common time left for the team as flown: the coordination manager decides again
            self.late_replanned = True
            self.core.requests.append(act.ReplanRequest(PlanReason.BEHIND_SCHEDULE))

    def _moved_arrival(self, t: float, why: str, todo) -> None:
        target = self.arrival_t_s
        self.arrival_t_s = t
        self.core.record.flown_arrival(t)
        said = self.logged_arrival_t_s
        if said is None or abs(t - said) >= ARRIVAL_MOVE_LOGGED_S:
            self.logged_arrival_t_s = t
            self.core.say(f"arrival moved from t={target if said is None else said:.2f} s to t={t:.2f} s: {why}",
                          max(t_s for *_, t_s in todo))

    def conclude(self, t_s: float | None) -> None:
        """The strike is over: one log line with the arrival time the team flew to at the end
        (moves under :data:`ARRIVAL_MOVE_LOGGED_S` were not logged on the way)."""
        if self.plan_in_force is None or self.arrival_t_s is None:
            return
        said = self.logged_arrival_t_s
        unsaid = "" if said is None or abs(self.arrival_t_s - said) < 0.005 else \
            f" (the log last said t={said:.2f} s: moves under {ARRIVAL_MOVE_LOGGED_S:.0f} s are not logged in flight)"
        seq = " + each member's offset" if self.plan_in_force.timing.sequenced else ""
        self.core.say(f"strike over: the team flew to arrive at t={self.arrival_t_s:.2f} s{seq}{unsaid}", t_s)

    def _planned_v_max_differs(self, m: "Member") -> bool:
        planned = {x.id: x.v_max_mps for x in self.plan_in_force.situation} if self.plan_in_force else {}
        return planned.get(m.id) != m.v_max_mps
