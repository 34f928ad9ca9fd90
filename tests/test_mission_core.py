"""The mission core (gcs.mission_core) on fake time, with no sockets: every decision of the
flight executive, driven by hand-made fleet snapshots and telemetry events.

Expected values come from the planner run independently on the same situation, and from the
geometry of the snapshots (extrapolation along the heading, remaining path over time left).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gcs import mission_actions as act
from gcs.fleet_snapshot import FleetSnapshot, VehicleSnapshot
from gcs.listeners import EventLogged, PlanMade, SurveyPlanMade
from gcs.mission_config import MissionConfig
from gcs.mission_core import MissionCore
from gcs.phases import Phase
from gcs.telemetry_events import LimitsChanged, LinkLost, LinkRegained, MissionItemReached
from gcs.vehicle_telemetry import Position, VehicleLimits
from mission_core_helpers import first_leg_placer
from planner.rendezvous import PlanReason, RendezvousPlanner, VehicleState
from planner.scenario import load_scenario

SCENARIO = load_scenario("thesis").with_faults(())
V_MIN, V_MAX = 89.0, 220.0


class Fleet:
    """Hand-made fleet: positions, headings, clocks; mission clock zero at boot 0."""

    def __init__(self, scenario=SCENARIO):
        self.scenario = scenario
        self.t_s = 0.0
        self.pos = {v.id: tuple(v.base_km) for v in scenario.vehicles}
        tgt = scenario.target_km
        self.psi = {v.id: math.atan2(tgt[1] - v.base_km[1], tgt[0] - v.base_km[0]) for v in scenario.vehicles}
        self.gs = {v.id: 150.0 for v in scenario.vehicles}
        self.seq = {v.id: 1 for v in scenario.vehicles}
        self.active = {v.id: True for v in scenario.vehicles}
        self.started = False
        self.limits = {v.id: VehicleLimits(V_MIN, V_MAX, v.sensor_range_m) for v in scenario.vehicles}
        self.link = {v.id: True for v in scenario.vehicles}

    def snap(self, now: float) -> FleetSnapshot:
        out = {}
        for v in self.scenario.vehicles:
            lim = self.limits[v.id]
            out[v.id] = VehicleSnapshot(
                id=v.id, sysid=v.sysid, link_ok=self.link[v.id], position_km=self.pos[v.id],
                heading_rad=self.psi[v.id], airspeed_mps=self.gs[v.id], groundspeed_mps=self.gs[v.id],
                time_boot_s=self.t_s, boot_now_s=self.t_s, t0_boot_s=0.0 if self.started else None,
                mission_seq=self.seq[v.id], mission_active=self.active[v.id], v_min_mps=lim.v_min_mps,
                v_max_mps=lim.v_max_mps, sensor_range_m=lim.sensor_range_m)
        return FleetSnapshot(now, out)

    def fault(self, vid: int, v_max: float, now: float) -> LimitsChanged:
        old = self.limits[vid]
        self.limits[vid] = dataclasses.replace(old, v_max_mps=v_max)
        return LimitsChanged(vid, self.limits[vid], old, self.t_s, None, now)


def of(actions, kind):
    return [a for a in actions if isinstance(a, kind)]


def news(actions, kind):
    return [a.news for a in of(actions, act.Announce) if isinstance(a.news, kind)]


def started_core(config=None, scenario=SCENARIO):
    """A core past its initial plan, upload and start; returns (core, fleet, initial upload)."""
    fleet = Fleet(scenario)
    core = MissionCore(scenario, config or MissionConfig(survey=False))
    core.adopt_limits(fleet.snap(0.0), 0.0)
    out = core.begin(fleet.snap(0.0), 0.0)
    (up,) = of(out, act.UploadMissions)
    out = core.handle(act.UploadsDone(up), fleet.snap(0.1), 0.1)
    (start,) = of(out, act.StartMissions)
    fleet.started = True
    out = core.handle(act.MissionsStarted(start), fleet.snap(0.2), 0.2)
    assert any("started" in n.text for n in news(out, EventLogged))
    return core, fleet, up


def fly_to(fleet: Fleet, core: MissionCore, t_s: float) -> None:
    """Move every strike member along its straight line to the target to mission time t_s."""
    for v in fleet.scenario.vehicles:
        x, y = fleet.pos[v.id]
        dt = t_s - fleet.t_s
        fleet.pos[v.id] = (x + fleet.gs[v.id] * dt / 1000 * math.cos(fleet.psi[v.id]),
                           y + fleet.gs[v.id] * dt / 1000 * math.sin(fleet.psi[v.id]))
    fleet.t_s = t_s


def test_initial_plan_is_the_planners_and_every_vehicle_gets_its_mission():
    fleet = Fleet()
    core = MissionCore(SCENARIO, MissionConfig(survey=False))
    out = core.begin(fleet.snap(0.0), 0.0)
    (made,) = news(out, PlanMade)
    states = [VehicleState(v.id, tuple(v.base_km), V_MIN, V_MAX) for v in SCENARIO.vehicles]
    again = RendezvousPlanner(SCENARIO, method="exact").plan(states, t_s=0.0, reason="initial")
    assert made.plan.team == again.team and made.plan.eta_s == pytest.approx(again.eta_s, rel=1e-12)
    (up,) = of(out, act.UploadMissions)
    assert up.first and up.reason == PlanReason.INITIAL and set(up.missions) == {1, 2, 3}
    for a in again.assignments:
        items = up.missions[SCENARIO.vehicle(a.id).sysid]
        assert len(items) == len(a.waypoints_km)  # a DO_CHANGE_SPEED, then the path after the start
        assert items[0].param2 == pytest.approx(a.v_mps, rel=1e-6)
        assert items[-1].param2 == 1.0  # the target is reached on the spot
    assert all(m.phase == Phase.STRIKE for m in core.members.values())
    assert core.uploading == 1 and not of(core.poll(fleet.snap(0.05), 0.05), act.UploadMissions)


def test_initial_upload_refused_is_a_failed_mission():
    fleet = Fleet()
    core = MissionCore(SCENARIO, MissionConfig(survey=False))
    (up,) = of(core.begin(fleet.snap(0.0), 0.0), act.UploadMissions)
    attempts = 1
    while True:  # asked again (a lossy link may have lost it), all missions, until the attempts are spent
        out = core.handle(act.UploadsDone(up, {2: "DENIED"}), fleet.snap(0.1), 0.1)
        assert not of(out, act.StartMissions)
        if of(out, act.Finish):
            break
        (up,) = of(out, act.UploadMissions)
        attempts += 1
        assert up.first and set(up.missions) == {1, 2, 3} and up.attempt == attempts
    (fin,) = of(out, act.Finish)
    assert not fin.succeeded and attempts == MissionConfig().upload_attempts
    assert core.record.succeeded is False


def test_a_re_plan_upload_not_verified_is_asked_again_for_that_vehicle_only():
    core, fleet, _ = started_core()
    fly_to(fleet, core, 100.0)
    core.handle(fleet.fault(1, 0.5 * V_MAX, now=10.0), fleet.snap(10.0), 10.0)
    (up,) = of(core.poll(fleet.snap(10.05), 10.05), act.UploadMissions)
    out = core.handle(act.UploadsDone(up, {3: "no answer"}), fleet.snap(10.5), 10.5)
    (again,) = of(out, act.UploadMissions)
    assert set(again.missions) == {3} and again.attempt == 2 and again.missions[3] == up.missions[3]
    assert core.uploading == 1
    out = core.handle(act.UploadsDone(again), fleet.snap(11.0), 11.0)
    assert core.uploading == 0 and 3 in core.record.missions


def test_fault_waits_the_debounce_then_replans_from_the_fault_instant():
    core, fleet, _ = started_core()
    fly_to(fleet, core, 100.0)
    ev = fleet.fault(1, 0.545 * V_MAX, now=10.0)
    snap_at_fault = fleet.snap(10.0)
    assert not of(core.handle(ev, snap_at_fault, 10.0), act.UploadMissions)
    fleet.t_s = 100.2  # the latest positions are 0.2 s newer than the fault's stamp
    assert not of(core.poll(fleet.snap(10.02), 10.02), act.UploadMissions)  # still inside the debounce
    out = core.poll(fleet.snap(10.04), 10.04)
    (up,) = of(out, act.UploadMissions)
    (made,) = news(out, PlanMade)
    assert up.reason == PlanReason.FAULT and made.plan.t_s == pytest.approx(100.0)
    # each member is told its new speed at once, before its new mission (which may take long on a
    # lossy link) is even uploaded
    speeds = [(a.sysid, a.airspeed_mps) for a in of(out, act.ChangeSpeed)]
    assert speeds == [(core.members[a.id].sysid, a.v_mps) for a in made.plan.assignments]
    kinds = [type(a) for a in out]
    assert max(i for i, k in enumerate(kinds) if k is act.ChangeSpeed) < kinds.index(act.UploadMissions)
    situation = {s.id: s for s in made.plan.situation}
    assert situation[1].v_max_mps == pytest.approx(0.545 * V_MAX)
    assert [f["vehicle"] for f in core.record.faults] == [1]
    assert core.record.faults[0]["value"] == pytest.approx(0.545)
    # planned from where the fault found them: the positions (taken at 100.2 s) moved back 0.2 s
    for vid in (1, 2, 3):
        x, y = fleet.pos[vid]
        d = -fleet.gs[vid] * 0.2 / 1000
        assert situation[vid].position_km == pytest.approx((x + d * math.cos(fleet.psi[vid]),
                                                            y + d * math.sin(fleet.psi[vid])))
    # the fault's upload closes the latency measurement on the GCS clock
    core.handle(act.UploadsDone(up, {}, 5.0), fleet.snap(10.3), 10.3)
    assert core.record.fault_latency_ms == [pytest.approx(300.0)]


def test_positions_are_extrapolated_to_the_fault_instant():
    core, fleet, _ = started_core()
    fly_to(fleet, core, 100.0)
    ev = fleet.fault(2, 0.6 * V_MAX, now=10.0)
    ev = dataclasses.replace(ev, time_boot_s=101.5)  # the fault is stamped 1.5 s after the latest positions
    core.handle(ev, fleet.snap(10.0), 10.0)
    (made,) = news(core.poll(fleet.snap(10.1), 10.1), PlanMade)
    assert made.plan.t_s == pytest.approx(101.5)
    for s in made.plan.situation:
        x, y = fleet.pos[s.id]
        d = fleet.gs[s.id] * 1.5 / 1000
        assert s.position_km == pytest.approx((x + d * math.cos(fleet.psi[s.id]), y + d * math.sin(fleet.psi[s.id])))


def test_two_simultaneous_faults_make_one_replan():
    core, fleet, _ = started_core()
    fly_to(fleet, core, 100.0)
    core.handle(fleet.fault(1, 0.5 * V_MAX, now=10.0), fleet.snap(10.0), 10.0)
    core.handle(fleet.fault(3, 0.7 * V_MAX, now=10.01), fleet.snap(10.01), 10.01)
    out = core.poll(fleet.snap(10.05), 10.05)
    (made,) = news(out, PlanMade)
    planned = {s.id: s.v_max_mps for s in made.plan.situation}
    assert planned[1] == pytest.approx(0.5 * V_MAX) and planned[3] == pytest.approx(0.7 * V_MAX)
    (up,) = of(out, act.UploadMissions)
    core.handle(act.UploadsDone(up), fleet.snap(10.2), 10.2)
    assert not of(core.poll(fleet.snap(10.3), 10.3), act.UploadMissions)
    assert [p["reason"] for p in core.record.plans] == ["initial", "fault"]


def test_a_vehicle_that_passed_its_first_waypoints_while_its_mission_uploaded_begins_further_on():
    """A slow upload (a lossy link): the vehicle flew on meanwhile. Beginning at the first
    waypoint would turn it back; it begins at the first one it has not passed."""
    from gcs.autopilot import FlightMode

    core, fleet, _ = started_core()
    fly_to(fleet, core, 100.0)
    core.handle(fleet.fault(1, 0.545 * V_MAX, now=10.0), fleet.snap(10.0), 10.0)
    (up,) = of(core.poll(fleet.snap(10.05), 10.05), act.UploadMissions)
    wps = {sysid: np.asarray(p[0]) for sysid, p in core.strike.pending.items()}
    m1 = core.members[1]
    w = wps[m1.sysid]
    assert len(w) >= 3
    # UAV1 is now 100 m past its mission's first waypoint, on the leg to the second, heading along it;
    # UAV2 has not reached its first one
    u = (w[1] - w[0]) / np.hypot(*(w[1] - w[0]))
    fleet.pos[1], fleet.psi[1] = tuple(w[0] + 0.1 * u), math.atan2(u[1], u[0])
    w2 = wps[core.members[2].sysid]
    u2 = (w2[0] - np.asarray(fleet.pos[2])) / np.hypot(*(w2[0] - np.asarray(fleet.pos[2])))
    fleet.psi[2] = math.atan2(u2[1], u2[0])
    snap = fleet.snap(20.0)
    snap = dataclasses.replace(snap, vehicles={k: dataclasses.replace(v, mode=FlightMode.AUTO)
                                               for k, v in snap.vehicles.items()})
    out = core.handle(act.UploadsDone(up), snap, 20.0)
    (start,) = of(out, act.StartMissions)
    assert dict(start.at) == {m1.sysid: core.FIRST_WP_SEQ + 1}
    assert dict(start.starts)[m1.sysid] is act.StartBy.SET_CURRENT
    assert start.seq_of(core.members[2].sysid) == 0 and core.members[2].sysid not in dict(start.starts)
    # the set-current lost on the link: its re-send, later, joins where UAV1 is then (past the second waypoint)
    assert core.join_seq_now(m1.sysid, snap) == core.FIRST_WP_SEQ + 1
    u12 = (w[2] - w[1]) / np.hypot(*(w[2] - w[1]))
    fleet.pos[1], fleet.psi[1] = tuple(w[1] + 0.1 * u12), math.atan2(u12[1], u12[0])
    assert core.join_seq_now(m1.sysid, fleet.snap(21.0)) == core.FIRST_WP_SEQ + 2
    core.members[3].phase = Phase.TRANSIT  # a vehicle off the strike: nothing to join
    assert core.join_seq_now(core.members[3].sysid, fleet.snap(21.0)) is None


def test_each_vehicle_begins_its_re_planned_mission_as_soon_as_it_has_it():
    """A driver that reports each vehicle's verified upload (UploadTaken) has that vehicle begin
    at once; the request's UploadsDone then begins only the others."""
    from gcs.autopilot import FlightMode

    def auto(snap):  # flying AUTO, an autopilot that keeps its index across uploads (ArduPilot)
        return dataclasses.replace(snap, vehicles={k: dataclasses.replace(v, mode=FlightMode.AUTO,
                                                                          keeps_index_on_upload=True)
                                                   for k, v in snap.vehicles.items()})

    core, fleet, _ = started_core()
    fly_to(fleet, core, 100.0)
    core.handle(fleet.fault(1, 0.545 * V_MAX, now=10.0), fleet.snap(10.0), 10.0)
    (up,) = of(core.poll(fleet.snap(10.05), 10.05), act.UploadMissions)
    first, *others = sorted(up.missions)
    assert others
    out = core.handle(act.UploadTaken(up, first), auto(fleet.snap(10.2)), 10.2)
    (start,) = of(out, act.StartMissions)
    assert start.sysids == (first,) and dict(start.starts)[first] is act.StartBy.SET_CURRENT
    assert first not in core.strike.pending and all(s in core.strike.pending for s in others
                                                    if core.by_sysid[s].phase == Phase.STRIKE)
    assert not of(core.handle(act.UploadTaken(up, first), auto(fleet.snap(10.3)), 10.3), act.StartMissions)
    out = core.handle(act.UploadsDone(up), auto(fleet.snap(11.0)), 11.0)
    (rest,) = of(out, act.StartMissions)
    assert sorted(rest.sysids) == others
    assert not core.strike.pending


def test_past_waypoints_moves_on_past_the_waypoints_a_vehicle_has_visibly_passed():
    from gcs.plan_missions import past_waypoints

    w = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, -10.0], [20.0, -10.0]])
    east, south = 0.0, -math.pi / 2
    assert past_waypoints((5.0, 0.0), east, w, 1) == 1  # on its way to 1
    assert past_waypoints((10.3, -0.4), -1.2, w, 1) == 2  # turned the corner at 1, the report not in yet
    assert past_waypoints((15.0, -10.1), east, w, 2) == 3  # on the last leg: to the target
    assert past_waypoints((30.0, -10.0), east, w, 3) == 3
    assert past_waypoints((10.5, 0.2), math.pi, w, 1) == 1  # beyond it but heading back: not passed
    assert past_waypoints((10.5, 0.2), None, w, 1) == 1


def test_join_index_counts_the_waypoints_a_vehicle_has_passed():
    from gcs.plan_missions import join_index

    w = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [20.0, 10.0]])
    kw = dict(turn_rate_dps=18.0, radii=6.0)
    east, north, west = 0.0, math.pi / 2, math.pi
    assert join_index((-5.0, 0.0), east, w, 100.0, **kw) == 0  # before the first
    assert join_index((3.0, 0.0), east, w, 100.0, **kw) == 1  # past it, along the leg
    assert join_index((10.0, 4.0), north, w, 100.0, **kw) == 2  # past two
    assert join_index((10.2, 4.0), north, w, 100.0, **kw) == 2  # beside the leg, as an L1 follower flies
    assert join_index((15.0, 10.0), east, w, 100.0, **kw) == 3  # on the last leg: to the target
    assert join_index((21.0, 10.0), east, w, 100.0, **kw) == 3  # never past the target
    assert join_index((5.0, 20.0), east, w, 100.0, **kw) == 0  # on no leg (km away): the first
    assert join_index((3.0, 0.0), west, w, 100.0, **kw) == 0  # heading back: it has not passed it
    assert join_index((3.0, 0.0), None, w, 100.0, **kw) == 0
    # close behind it (within 6 turn radii of 318 m), though not along the leg: passed as well
    assert join_index((1.0, -1.0), 0.0, np.array([[0.0, 0.0], [0.0, -30.0], [5.0, -30.0]]), 100.0, **kw) == 1


def test_fault_during_an_upload_replans_when_it_is_done():
    core, fleet, _ = started_core()
    fly_to(fleet, core, 100.0)
    core.handle(fleet.fault(1, 0.5 * V_MAX, now=10.0), fleet.snap(10.0), 10.0)
    (first,) = of(core.poll(fleet.snap(10.05), 10.05), act.UploadMissions)
    fly_to(fleet, core, 101.0)
    core.handle(fleet.fault(2, 0.6 * V_MAX, now=10.2), fleet.snap(10.2), 10.2)
    for now in (10.3, 10.5, 11.0):  # the first upload is still in flight: no second one
        assert not of(core.poll(fleet.snap(now), now), act.UploadMissions)
    out = core.handle(act.UploadsDone(first), fleet.snap(11.1), 11.1) + core.poll(fleet.snap(11.1), 11.1)
    (second,) = of(out, act.UploadMissions)
    (made,) = news(out, PlanMade)
    assert second.reason == PlanReason.FAULT
    assert {s.id: s.v_max_mps for s in made.plan.situation}[2] == pytest.approx(0.6 * V_MAX)


def test_link_loss_replans_without_the_vehicle_and_regain_plans_it_back_in():
    core, fleet, _ = started_core()
    fly_to(fleet, core, 80.0)
    core.handle(LinkLost(3, 3.6, 20.0), fleet.snap(20.0), 20.0)
    assert core.members[3].phase == Phase.LOST
    out = core.poll(fleet.snap(20.01), 20.01)
    (made,) = news(out, PlanMade)
    assert made.plan.reason == PlanReason.LINK_LOSS and {s.id for s in made.plan.situation} == {1, 2}
    assert 3 not in of(out, act.UploadMissions)[0].missions
    core.handle(act.UploadsDone(of(out, act.UploadMissions)[0]), fleet.snap(20.1), 20.1)
    fly_to(fleet, core, 90.0)
    core.handle(LinkRegained(3, 5.0, 22.0), fleet.snap(22.0), 22.0)
    (made,) = news(core.poll(fleet.snap(22.01), 22.01), PlanMade)
    assert made.plan.reason == PlanReason.LINK_REGAINED and 3 in {s.id for s in made.plan.situation}
    assert [ln["event"] for ln in core.record.links] == ["lost", "regained"]


def _members_on_course(core, fleet, t_s):
    """Every member on its path's first leg, mission seq at its first waypoint."""
    fleet.t_s = t_s
    for m in core.members.values():
        wp = np.asarray(m.waypoints_km)
        fleet.pos[m.id] = tuple(wp[0] + 0.0)  # on its first waypoint...
        fleet.seq[m.id] = 2  # ...heading for the next one
        if len(wp) > 1:
            fleet.psi[m.id] = math.atan2(*(wp[1] - wp[0])[::-1])


def test_speed_commands_fly_the_remaining_path_in_the_time_left():
    from gcs.arrival import remaining_path_km, turn_radius_km

    core, fleet, _ = started_core()
    _members_on_course(core, fleet, 50.0)
    out = core.poll(fleet.snap(5.0), 5.0)
    cmds = {a.sysid: a.airspeed_mps for a in of(out, act.ChangeSpeed)}
    arrival = core.strike.arrival_t_s
    for m in core.members.values():
        if m.sysid not in cmds:
            continue
        v = cmds[m.sysid]
        d = remaining_path_km(fleet.pos[m.id], m.waypoints_km, 1, turn_radius_km=turn_radius_km(v),
                              heading_rad=fleet.psi[m.id])
        if V_MIN < v < V_MAX:  # a speed that is not clamped covers the path exactly in the time left
            assert 1000 * d / v == pytest.approx(arrival - 50.0, rel=2e-2)
    assert cmds, "no member was commanded"
    # within the dead band and the command gap, the same situation sends nothing new
    assert not of(core.poll(fleet.snap(5.1), 5.1), act.ChangeSpeed)
    # a command never acknowledged (a lossy link) is sent again at the next control period
    sysid, v = next(iter(cmds.items()))
    core.handle(act.SpeedChanged(sysid, False, v), fleet.snap(5.15), 5.15)
    again = {a.sysid: a.airspeed_mps for a in of(core.poll(fleet.snap(5.2), 5.2), act.ChangeSpeed)}
    assert again == {sysid: pytest.approx(v, rel=1e-3)}


def test_member_behind_schedule_moves_the_arrival_or_replans():
    from gcs.arrival import arrival_bounds

    core, fleet, _ = started_core()
    _members_on_course(core, fleet, 50.0)
    planned = core.strike.arrival_t_s
    push = first_leg_placer(core, fleet, 1, planned, 50.0)  # UAV1 so far back that at v_max it is extra_s late

    early = push(2.0)
    assert early == pytest.approx(planned + 2.0, abs=1e-6)
    core.poll(fleet.snap(5.0), 5.0)
    assert core.strike.arrival_t_s == pytest.approx(early)  # the whole team waits for it
    assert core.record.plans[-1]["flown_arrival_t_s"] == pytest.approx(early)
    assert not core.requests
    # far behind: later than the others can make even at v_min: no common time is left
    latest_others = min(arrival_bounds(fleet.pos[m], core.members[m].waypoints_km, 1, fleet.psi[m], 50.0,
                                       V_MIN, V_MAX)[1] for m in (2, 3))
    push(latest_others + 50.0 - planned)
    core.poll(fleet.snap(5.2), 5.2)
    assert [r.reason for r in core.requests] == [PlanReason.BEHIND_SCHEDULE]
    (made,) = news(core.poll(fleet.snap(5.3), 5.3), PlanMade)
    assert made.plan.reason == PlanReason.BEHIND_SCHEDULE
    core.poll(fleet.snap(5.5), 5.5)
    assert [p["reason"] for p in core.record.plans].count("behind-schedule") == 1


def test_an_arrival_moved_later_for_a_member_at_v_max_comes_back_when_it_can_make_an_earlier_time():
    """The member that set a later time (its earliest at v_max, turns included) is found able to
    make an earlier one (an estimate made mid-turn counted a whole turn): the team's time comes
    back to its new earliest, but never before the plan's own time."""
    core, fleet, _ = started_core()
    _members_on_course(core, fleet, 50.0)
    planned = core.strike.arrival_t_s
    place = first_leg_placer(core, fleet, 1, planned, 50.0)  # UAV1 on its first leg: at v_max extra_s late

    late = place(2.5)
    core.poll(fleet.snap(5.0), 5.0)
    assert core.strike.arrival_t_s == pytest.approx(late)
    earlier = place(1.0)  # its path ahead is shorter than estimated: it can make 1.5 s earlier
    out = core.poll(fleet.snap(5.2), 5.2)
    assert core.strike.arrival_t_s == pytest.approx(earlier)
    assert any("can make an earlier time again" in n.text for n in news(out, EventLogged))
    place(-4.0)  # able to be there before the plan's time: the plan's time, not earlier
    core.poll(fleet.snap(5.4), 5.4)
    assert core.strike.arrival_t_s == pytest.approx(planned)


def test_member_ahead_of_schedule_at_its_v_min_moves_the_arrival_earlier():
    """An autopilot that holds a little above a commanded minimum (PX4: ~3 %) runs ahead of the
    plan; the team follows it earlier, as it follows a member that falls behind."""
    from gcs.arrival import arrival_bounds

    core, fleet, _ = started_core()
    _members_on_course(core, fleet, 50.0)
    planned = core.strike.arrival_t_s
    m3 = core.members[3]
    wp = np.asarray(m3.waypoints_km)
    legs = np.hypot(*np.diff(wp, axis=0).T)

    def place(s_km):  # UAV3 s_km along its path from its first waypoint, heading along that leg
        j = int(np.searchsorted(np.cumsum(legs), s_km))
        u = (wp[j + 1] - wp[j]) / legs[j]
        fleet.pos[3] = tuple(wp[j] + u * (s_km - legs[:j].sum()))
        fleet.psi[3], fleet.seq[3] = math.atan2(u[1], u[0]), 2 + j
        return arrival_bounds(fleet.pos[3], m3.waypoints_km, 1 + j, fleet.psi[3], 50.0, V_MIN, V_MAX)[1]

    # UAV3 so far ahead that even at v_min it arrives about 3 s before `planned` (bisection)
    lo, hi = 0.0, float(legs.sum()) - 1.0
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if place(mid) > planned - 3.0 else (lo, mid)
    soon = place(hi)
    assert soon == pytest.approx(planned - 3.0, abs=0.01)
    others = [arrival_bounds(fleet.pos[m], core.members[m].waypoints_km, 1, fleet.psi[m], 50.0, V_MIN, V_MAX)[0]
              for m in (1, 2)]
    assert max(others) < soon  # the others can still make the earlier time at their v_max
    out = core.poll(fleet.snap(5.0), 5.0)
    assert core.strike.arrival_t_s == pytest.approx(soon)
    assert core.record.plans[-1]["flown_arrival_t_s"] == pytest.approx(soon)
    assert any("arrival moved" in n.text and "ahead" in n.text for n in news(out, EventLogged))
    assert not core.requests
    # the others are told to fly their remaining paths in the (shorter) time now left
    from gcs.arrival import remaining_path_km, turn_radius_km
    cmds = {a.sysid: a.airspeed_mps for a in of(out, act.ChangeSpeed)}
    for vid in (1, 2):
        m = core.members[vid]
        v = cmds[m.sysid]
        d = remaining_path_km(fleet.pos[vid], m.waypoints_km, 1, turn_radius_km=turn_radius_km(v),
                              heading_rad=fleet.psi[vid])
        assert V_MIN < v < V_MAX and 1000 * d / v == pytest.approx(soon - 50.0, rel=2e-2)


def _arrive_all(core, fleet, t_s, now):
    out = []
    for m in list(core.members.values()):
        if m.phase == Phase.STRIKE:
            pos = Position(0, 0, 0, 0, tuple(SCENARIO.target_km))
            ev = MissionItemReached(m.sysid, m.last_wp_seq, m.last_wp_seq + 1, t_s, pos, now)
            out += core.handle(ev, fleet.snap(now), now)
    return out


def test_strike_then_surveillance_then_done():
    core, fleet, _ = started_core(MissionConfig(survey=True, survey_speedup=500.0))
    fleet.t_s = core.strike.arrival_t_s
    out = _arrive_all(core, fleet, fleet.t_s, 30.0)
    assert core.strike_done and len(core.record.arrivals) == 3 and core.record.arrival_spread_s == 0.0
    assert any("strike complete" in n.text for n in news(out, EventLogged))
    out = core.poll(fleet.snap(30.1), 30.1)
    (survey,) = news(out, SurveyPlanMade)
    (up,) = of(out, act.UploadMissions)
    assert up.purpose == act.UploadPurpose.SURVEY and set(up.missions) == {1, 2, 3}
    members = set(survey.chosen.members)
    assert members == {1, 2, 3}  # a healthy team: the whole team surveys
    fleet.active = {vid: False for vid in fleet.active}  # they had finished their strike missions
    out = core.handle(act.UploadsDone(up), fleet.snap(30.5), 30.5)
    assert of(out, act.SetSpeedup)[0].speedup == 500.0
    assert set(of(out, act.StartMissions)[0].sysids) == {1, 2, 3}
    for m in core.members.values():
        assert m.survey_last_seq == len(up.missions[m.sysid]) - 2
    out = []
    for m in core.members.values():
        out += core.handle(MissionItemReached(m.sysid, m.survey_last_seq, m.survey_last_seq + 1, 9000.0, None, 40.0),
                           fleet.snap(40.0), 40.0)
    (fin,) = of(out, act.Finish)
    assert fin.succeeded and core.record.succeeded and set(core.record.survey_finished) == {1, 2, 3}


def test_an_arrival_whose_report_was_lost_is_dated_by_the_track_not_by_when_it_was_seen():
    """The target's MISSION_ITEM_REACHED lost on the link, the arrival is told from MISSION_CURRENT
    completing 5 s later: it is recorded at the instant the vehicle's track passed the target."""
    core, fleet, _ = started_core()
    m = core.members[1]
    tgt = np.asarray(m.waypoints_km[-1])
    u = np.array([1.0, 0.0])
    t_pass, now = 480.0, 50.0
    for k, t in enumerate(np.arange(470.0, 487.0, 2.0)):  # 2-s positions at 169 m/s, 30 m beside it
        fleet.t_s = float(t)
        fleet.pos[1] = tuple(tgt + u * 0.169 * (t - t_pass) + np.array([0.0, 0.03]))
        core.poll(fleet.snap(now + 0.2 * k), now + 0.2 * k)
    fleet.t_s = 485.0
    late = MissionItemReached(m.sysid, m.last_wp_seq, m.last_wp_seq + 1, 485.0, None, now + 2.0, inferred=True)
    core.handle(late, fleet.snap(now + 2.0), now + 2.0)
    assert core.record.arrivals[1] == pytest.approx(t_pass, abs=0.05)
    # a report that came is its own time
    m2 = core.members[2]
    core.handle(MissionItemReached(m2.sysid, m2.last_wp_seq, m2.last_wp_seq + 1, 481.5, None, now + 2.1),
                fleet.snap(now + 2.1), now + 2.1)
    assert core.record.arrivals[2] == pytest.approx(481.5)


def test_an_arrival_seen_before_any_position_past_the_target_is_dated_by_flying_on():
    """The target's report lost, its MISSION_CURRENT came in before any position past the target:
    the track ends 0.34 km short of it (138 m/s, every 2 s). The arrival is the track flown on
    to the target, not its last sample (2.5 s early: a CI run's arrival spread of 2.15 s)."""
    core, fleet, _ = started_core()
    m = core.members[3]
    tgt = np.asarray(m.waypoints_km[-1])
    u = np.array([0.6, -0.8])
    t_pass, now = 624.3, 50.0
    for k, t in enumerate(np.arange(611.8, 622.0, 2.0)):  # the last at 621.8 s
        fleet.t_s = float(t)
        fleet.pos[3] = tuple(tgt + u * 0.138 * (t - t_pass))
        core.poll(fleet.snap(now + 0.2 * k), now + 0.2 * k)
    late = MissionItemReached(m.sysid, m.last_wp_seq, m.last_wp_seq + 1, 624.9, None, now + 2.0, inferred=True)
    core.handle(late, fleet.snap(now + 2.0), now + 2.0)
    assert core.record.arrivals[3] == pytest.approx(t_pass, abs=0.05)


def test_an_arrival_report_without_its_stamp_is_dated_by_the_track_not_by_the_latest_time_known():
    """The target's MISSION_ITEM_REACHED came, its SYSTEM_TIME and GLOBAL_POSITION_INT lost: it
    carries the latest time known before it (the last position, 0.26 km short at 220 m/s). The
    arrival is the track flown on to the target (1.2 s later), not before that latest time, and
    not after the vehicle's clock now."""
    core, fleet, _ = started_core()
    m = core.members[2]
    tgt = np.asarray(m.waypoints_km[-1])
    u = np.array([0.34, -0.94]) / np.hypot(0.34, -0.94)
    t_pass, now = 491.7, 50.0
    for k, t in enumerate(np.arange(480.5, 491.0, 2.0)):  # the last at 490.5 s
        fleet.t_s = float(t)
        fleet.pos[2] = tuple(tgt + u * 0.215 * (t - t_pass))
        core.poll(fleet.snap(now + 0.1 * k), now + 0.1 * k)
    snap = fleet.snap(now + 1.0)
    snap = FleetSnapshot(snap.wall_s, {**snap.vehicles, 2: dataclasses.replace(snap.vehicles[2], boot_now_s=492.3)})
    bare = MissionItemReached(m.sysid, m.last_wp_seq, m.last_wp_seq + 1, 490.5, None, now + 1.0, stamped=False)
    core.handle(bare, snap, now + 1.0)
    assert core.record.arrivals[2] == pytest.approx(t_pass, abs=0.05)


def test_strike_with_every_vehicle_lost_is_a_failed_strike():
    core, fleet, _ = started_core(MissionConfig(survey=True))
    fly_to(fleet, core, 60.0)
    out = []
    for vid in (1, 2, 3):
        out += core.handle(LinkLost(vid, 3.6, 20.0 + vid), fleet.snap(20.0 + vid), 20.0 + vid)
    out += core.poll(fleet.snap(24.0), 24.0)
    assert not of(out, act.Finish)  # they may come back (a paused simulator, an outage) ...
    assert any("waiting up to 30 s" in n.text for n in news(out, EventLogged))
    out += core.poll(fleet.snap(23.0 + 29.9), 23.0 + 29.9)
    assert not of(out, act.Finish)
    out += core.poll(fleet.snap(23.0 + 30.1), 23.0 + 30.1)  # ... for lost_grace_s after the last was lost
    (fin,) = of(out, act.Finish)
    assert not fin.succeeded and "strike failed" in fin.why
    assert core.record.succeeded is False and not core.record.arrivals
    assert not of(out, act.UploadMissions)  # nothing left to plan for


def test_events_from_unknown_systems_change_nothing():
    core, fleet, _ = started_core()
    before = len(core.record.events)
    assert core.handle(LinkLost(42, 9.0, 5.0), fleet.snap(5.0), 5.0) == []
    assert core.handle(LimitsChanged(42, VehicleLimits(1, 2, 3), VehicleLimits(1, 5, 3), 1.0, None, 5.0),
                       fleet.snap(5.0), 5.0) == []
    assert len(core.record.events) == before


def test_the_vehicles_own_limits_win_and_a_scenario_it_cannot_fly_is_refused():
    fleet = Fleet()
    fleet.limits = {vid: VehicleLimits(10.0, 30.0, None) for vid in fleet.limits}  # an ArduPlane airframe
    core = MissionCore(SCENARIO, MissionConfig(survey=False))
    out = core.adopt_limits(fleet.snap(0.0), 0.0)
    (fin,) = of(out, act.Finish)
    assert not fin.succeeded and "cannot fly" in fin.why and "10-30" in fin.why and "89-220" in fin.why
    # overlapping limits: the vehicle's are planned with, the sensor range is the scenario's, said once each
    fleet = Fleet()
    fleet.limits = {vid: VehicleLimits(95.0, 200.0, None) for vid in fleet.limits}
    core = MissionCore(SCENARIO, MissionConfig(survey=False))
    out = core.adopt_limits(fleet.snap(0.0), 0.0)
    assert not of(out, act.Finish)
    texts = [n.text for n in news(out, EventLogged)]
    assert sum("95-200 m/s by its own limits" in t for t in texts) == 3
    assert sum("no sensor-range parameter" in t for t in texts) == 3
    (made,) = news(core.begin(fleet.snap(0.0), 0.0), PlanMade)
    assert {(s.v_min_mps, s.v_max_mps) for s in made.plan.situation} == {(95.0, 200.0)}
    assert core.members[1].sensor_m == SCENARIO.vehicle(1).sensor_range_m
    # a fault's k is against the vehicle's own v_max
    fleet.started = True
    core.handle(fleet.fault(1, 100.0, now=5.0), fleet.snap(5.0), 5.0)
    assert core.record.faults[0]["value"] == pytest.approx(0.5)


def test_missions_begin_as_the_autopilot_documents():
    from gcs.autopilot import FlightMode

    core, fleet, up = started_core()
    snap = fleet.snap(1.0)
    auto = {vid: dataclasses.replace(s, mode=FlightMode.AUTO, keeps_index_on_upload=True, mission_active=True)
            for vid, s in snap.vehicles.items()}
    # flying AUTO on an autopilot that keeps its index across uploads: jump to the first item
    assert core.handover.starts(up.missions, FleetSnapshot(1.0, auto), all_of_them=False) == tuple(
        (s, act.StartBy.SET_CURRENT) for s in up.missions)
    # its mission complete (RTL after the last item): set the first item, then start
    done = {vid: dataclasses.replace(s, mode=FlightMode.RTL, mission_active=False) for vid, s in auto.items()}
    assert {b for _, b in core.handover.starts(up.missions, FleetSnapshot(1.0, done), all_of_them=False)} == {
        act.StartBy.SET_CURRENT_AND_START}
    # an autopilot that switches on acceptance, flying its mission: nothing to do
    assert core.handover.starts(up.missions, snap, all_of_them=False) == ()


def test_a_vehicle_that_completes_its_mission_on_taking_a_shorter_one_is_started_again():
    """ArduPlane keeps its current index across an upload: flying AUTO at an index the new mission
    does not reach, it ends the mission on acceptance and switches to RTL, where a set-current
    alone leaves it (tests/test_sim_vehicle.py shows the simulator doing so): it is set, then
    started. At an index the new mission has (before its last item), a set-current is enough."""
    from gcs.autopilot import FlightMode

    core, fleet, up = started_core()
    snap = fleet.snap(1.0)
    n = {s: len(items) for s, items in up.missions.items()}

    def at(seq_of):
        return FleetSnapshot(1.0, {vid: dataclasses.replace(s, mode=FlightMode.AUTO, keeps_index_on_upload=True,
                                                            mission_active=True, mission_seq=seq_of(n[s.sysid]))
                                   for vid, s in snap.vehicles.items()})

    for seq_of, by in ((lambda k: 1, act.StartBy.SET_CURRENT), (lambda k: k - 2, act.StartBy.SET_CURRENT),
                       (lambda k: k - 1, act.StartBy.SET_CURRENT_AND_START),
                       (lambda k: k + 4, act.StartBy.SET_CURRENT_AND_START)):
        got = core.handover.starts(up.missions, at(seq_of), all_of_them=False, missions=up.missions)
        assert got == tuple((s, by) for s in up.missions), (seq_of(10), got)
        assert {act.join_by(v, n[v.sysid]) for v in at(seq_of).vehicles.values()} == {by}
    # an autopilot that switches to the new mission on acceptance (PX4): nothing to do, whatever its index
    switches = FleetSnapshot(1.0, {vid: dataclasses.replace(v, keeps_index_on_upload=False)
                                   for vid, v in at(lambda k: k + 4).vehicles.items()})
    assert core.handover.starts(up.missions, switches, all_of_them=False, missions=up.missions) == ()


def test_a_vehicle_begun_by_a_set_current_that_then_reports_its_mission_not_active_is_started():
    """Its index report lost, a vehicle's completing of the mission it took (RTL) was not
    foreseen: it was begun by a set-current alone, and its MISSION_CURRENT then says its mission
    is not active. Within START_WATCH_S it is set and started; later (an operator's mode change)
    it is left alone, as is one whose mission is active."""
    from gcs.autopilot import FlightMode
    from gcs.mission_handover import START_WATCH_S

    core, fleet, up = started_core()
    snap = fleet.snap(1.0)
    flying = {vid: dataclasses.replace(v, mode=FlightMode.AUTO, keeps_index_on_upload=True, mission_active=True)
              for vid, v in snap.vehicles.items()}
    s1, s2, s3 = sorted(up.missions)
    req = act.StartMissions(((s1, act.StartBy.SET_CURRENT), (s2, act.StartBy.SET_CURRENT),
                             (s3, act.StartBy.SET_CURRENT)), at=((s1, 3), (s2, 1), (s3, 2)))
    core.handle(act.MissionsStarted(req), FleetSnapshot(1.0, flying), 1.0)
    rtl = dict(flying)
    for s in (s1, s2):
        vid = core.by_sysid[s].id
        rtl[vid] = dataclasses.replace(flying[vid], mode=FlightMode.RTL, mission_active=False)
    out = core.poll(FleetSnapshot(1.5, rtl), 1.5)
    restarts = of(out, act.StartMissions)
    assert [(r.starts, r.seq_of(r.sysids[0]) >= 1) for r in restarts] == [
        (((s1, act.StartBy.SET_CURRENT_AND_START),), True), (((s2, act.StartBy.SET_CURRENT_AND_START),), True)]
    assert not of(core.poll(FleetSnapshot(1.6, rtl), 1.6), act.StartMissions)  # once each
    # after the watch: an operator's RTL is not undone
    core.handle(act.MissionsStarted(req), FleetSnapshot(2.0, flying), 2.0)
    assert not of(core.poll(FleetSnapshot(2.0 + START_WATCH_S + 0.1, rtl), 2.0 + START_WATCH_S + 0.1),
                  act.StartMissions)


def test_a_fault_no_vehicle_reports_is_detected_from_its_telemetry_and_replanned():
    """UAV1 flies its plan speed; at t = 100 s its achievable airspeed falls to 0.545 v_max with
    nothing announced: the flight data alone make the same fault re-plan a reported fault does."""
    from gcs.telemetry_events import FlightData

    core, fleet, up = started_core()
    m1 = core.members[1]
    v_plan, k = m1.v_cmd_mps, 0.545
    v_fault = k * V_MAX
    assert v_plan > v_fault + 10  # the fault limits what it was asked to fly
    out, t, now = [], 0.0, 1.0
    while t < 160.0 and not of(out, act.UploadMissions):
        t += 0.1
        now += 0.005
        fleet.t_s = t
        v = v_plan if t < 100.0 else max(v_fault, v_plan - 5.0 * (t - 100.0))  # slows at 5 m/s^2 to its limit
        throttle = 60.0 if t < 100.0 else 100.0
        for vid in (1, 2, 3):  # the others fly on, healthy
            data = FlightData(vid, t, v if vid == 1 else core.members[vid].v_cmd_mps, 0.0, throttle if vid == 1
                              else 60.0, 0.0, 0.0, 0.0, now)
            out += core.handle(data, fleet.snap(now), now)
        out += core.poll(fleet.snap(now), now)
    (fault,) = core.record.faults
    assert fault["source"] == "detected" and fault["vehicle"] == 1
    assert fault["value"] == pytest.approx(k, abs=0.05) and fault["t_s"] == pytest.approx(100.0, abs=3.0)
    assert fault["detected_at_s"] - 100.0 < 20.0  # detection latency, mission time
    (made,) = news(out, PlanMade)
    # found seconds after its instant: planned from where the vehicles were when it was found
    assert made.plan.reason == PlanReason.FAULT and fault["detected_at_s"] <= made.plan.t_s < fault["detected_at_s"] + 1.0
    assert made.plan.t_s - fault["t_s"] > MissionConfig().replan_from_past_max_s
    assert any("became known at" in n.text for n in news(out, EventLogged))
    assert {s.id: s.v_max_mps for s in made.plan.situation}[1] == pytest.approx(v_fault, abs=0.05 * V_MAX)
    assert any("detected from its telemetry" in n.text for n in news(out, EventLogged))
    # the others stayed healthy: their residuals never moved
    assert {s.id: s.v_max_mps for s in made.plan.situation}[2] == V_MAX


def test_a_reported_limit_wins_over_the_detector():
    from gcs.telemetry_events import FlightData

    core, fleet, _ = started_core()
    fleet.t_s = 100.0
    core.handle(fleet.fault(1, 0.545 * V_MAX, now=10.0), fleet.snap(10.0), 10.0)
    core.poll(fleet.snap(10.05), 10.05)
    # flying at the reported limit, full throttle: nothing more to detect
    for i in range(300):
        t = 100.0 + 0.1 * i
        fleet.t_s = t
        core.handle(FlightData(1, t, 0.545 * V_MAX, 0.0, 100.0, 0.0, 0.0, 0.0, 10.1 + i * 0.01), fleet.snap(11.0), 11.0)
    assert [f["source"] for f in core.record.faults] == ["reported"]


def test_a_vehicle_back_within_the_grace_takes_the_strike_on():
    core, fleet, _ = started_core(MissionConfig(survey=False))
    fly_to(fleet, core, 60.0)
    for vid in (1, 2, 3):
        core.handle(LinkLost(vid, 3.6, 20.0), fleet.snap(20.0), 20.0)
    core.poll(fleet.snap(21.0), 21.0)
    fly_to(fleet, core, 80.0)
    core.handle(LinkRegained(2, 20.0, 40.0), fleet.snap(40.0), 40.0)
    (made,) = news(core.poll(fleet.snap(40.1), 40.1), PlanMade)
    assert made.plan.reason == PlanReason.LINK_REGAINED and [s.id for s in made.plan.situation] == [2]
    assert not of(core.poll(fleet.snap(60.0), 60.0), act.Finish)  # the grace no longer runs
    assert core.members[2].phase == Phase.STRIKE and core.finished is None


def test_items_of_the_old_mission_do_not_count_while_the_new_one_uploads():
    """A re-plan's missions are adopted when the vehicle takes them: until then an item reached
    with the new target's seq is an item of the old mission, not an arrival."""
    core, fleet, first = started_core()
    fly_to(fleet, core, 100.0)
    core.handle(fleet.fault(1, 0.5 * V_MAX, now=10.0), fleet.snap(10.0), 10.0)
    (up,) = of(core.poll(fleet.snap(10.05), 10.05), act.UploadMissions)
    m = next(x for x in core.members.values() if len(up.missions[x.sysid]) - 1 != x.last_wp_seq)
    old_last, new_last = m.last_wp_seq, len(up.missions[m.sysid]) - 1
    seq = new_last  # an item of the old mission (its target is old_last) with the new target's seq
    ev = MissionItemReached(m.sysid, seq, seq + 1, 100.5, None, 10.1)
    core.handle(ev, fleet.snap(10.1), 10.1)
    assert m.phase == Phase.STRIKE and m.id not in core.record.arrivals
    assert m.last_wp_seq == old_last  # still steering by the mission it flies
    core.handle(act.UploadsDone(up), fleet.snap(10.3), 10.3)
    assert m.last_wp_seq == new_last and np.allclose(m.waypoints_km[-1], SCENARIO.target_km)


def test_a_start_not_answered_is_asked_again_then_fails_the_mission():
    fleet = Fleet()
    core = MissionCore(SCENARIO, MissionConfig(survey=False))
    core.adopt_limits(fleet.snap(0.0), 0.0)
    (up,) = of(core.begin(fleet.snap(0.0), 0.0), act.UploadMissions)
    (start,) = of(core.handle(act.UploadsDone(up), fleet.snap(0.1), 0.1), act.StartMissions)
    out = core.handle(act.MissionsStarted(start, {2: "no answer"}), fleet.snap(0.2), 0.2)
    (again,) = of(out, act.StartMissions)
    assert again.sysids == (2,) and again.mission_zero and again.attempt == 2 and not of(out, act.Finish)
    for k in range(2, MissionConfig().upload_attempts):
        (again,) = of(core.handle(act.MissionsStarted(again, {2: "no answer"}), fleet.snap(0.3), 0.3),
                      act.StartMissions)
    (fin,) = of(core.handle(act.MissionsStarted(again, {2: "no answer"}), fleet.snap(0.4), 0.4), act.Finish)
    assert not fin.succeeded and "started" in fin.why
