"""The mission core flying tight and loose sequences on fake time (no sockets): each vehicle is
steered to its own arrival T_S + Delta_i, a fault re-plan keeps the timing mode, T_S is kept
once the first vehicle has arrived, and the report holds each arrival against its plan.

Expected arrivals are the scenario's own intervals (40 s, 90 s after T_S) on T_S of the planner
run independently on the same situation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gcs import mission_actions as act
from gcs.arrival import remaining_path_km, turn_radius_km
from gcs.listeners import PlanMade
from gcs.mission_config import MissionConfig
from gcs.mission_core import MissionCore
from gcs.phases import Phase
from gcs.telemetry_events import MissionItemReached
from gcs.vehicle_telemetry import Position, VehicleLimits
from planner.rendezvous import PlanReason, RendezvousPlanner
from planner.scenario import load_scenario
from planner.timing import TimingMode
from test_mission_core import Fleet, news, of

DELTA = {1: 0.0, 2: 40.0, 3: 90.0}


def started(name="thesis-tight"):
    scenario = load_scenario(name)
    fleet = Fleet(scenario)
    fleet.limits = {v.id: VehicleLimits(v.v_min_mps, v.v_max_mps, v.sensor_range_m) for v in scenario.vehicles}
    core = MissionCore(scenario, MissionConfig(survey=False))
    core.adopt_limits(fleet.snap(0.0), 0.0)
    out = core.begin(fleet.snap(0.0), 0.0)
    (up,) = of(out, act.UploadMissions)
    (made,) = news(out, PlanMade)
    out = core.handle(act.UploadsDone(up), fleet.snap(0.1), 0.1)
    (start,) = of(out, act.StartMissions)
    fleet.started = True
    core.handle(act.MissionsStarted(start), fleet.snap(0.2), 0.2)
    return scenario, core, fleet, made.plan


def on_course(core, fleet, t_s):
    fleet.t_s = t_s
    for m in core.members.values():
        wp = np.asarray(m.waypoints_km)
        fleet.pos[m.id] = tuple(wp[0] + 0.0)
        fleet.seq[m.id] = 2
        fleet.psi[m.id] = float(np.arctan2(*(wp[1] - wp[0])[::-1]))


def test_each_vehicle_is_steered_to_its_own_time():
    scenario, core, fleet, plan = started()
    ref = RendezvousPlanner(scenario).plan(list(plan.situation))  # the planner alone
    assert ref.arrival_t_s == pytest.approx(450.0, abs=0.5)
    on_course(core, fleet, 50.0)
    cmds = {a.sysid: a.airspeed_mps for a in of(core.poll(fleet.snap(5.0), 5.0), act.ChangeSpeed)}
    assert set(cmds) == {1, 2, 3}
    t_s = core.strike.arrival_t_s  # T_S as flown (moved later only for turns: all move together)
    assert t_s >= ref.arrival_t_s - 1e-9
    for m in core.members.values():
        v = cmds[m.sysid]
        d = remaining_path_km(fleet.pos[m.id], m.waypoints_km, 1, turn_radius_km=turn_radius_km(v),
                              heading_rad=fleet.psi[m.id])
        if m.v_min_mps < v < m.v_max_mps:
            assert 1000 * d / v == pytest.approx(t_s + DELTA[m.id] - 50.0, rel=2e-2)


def test_a_fault_re_plan_keeps_the_sequence():
    scenario, core, fleet, _ = started()
    on_course(core, fleet, 100.0)
    ev = fleet.fault(3, 170.0, now=10.0)
    core.handle(ev, fleet.snap(10.0), 10.0)
    (made,) = news(core.poll(fleet.snap(10.05), 10.05), PlanMade)
    plan = made.plan
    assert plan.reason == PlanReason.FAULT and plan.timing.mode is TimingMode.TIGHT
    ref = RendezvousPlanner(scenario).plan(list(plan.situation), t_s=plan.t_s)
    assert plan.arrival_t_s == pytest.approx(ref.arrival_t_s, abs=1e-9)
    assert {a.id: plan.vehicle_arrival_t_s(a.id) - plan.arrival_t_s for a in plan.assignments} == \
        pytest.approx({i: DELTA[i] for i in plan.team})


def _arrive(core, fleet, vid, t_s, now):
    m = core.members[vid]
    fleet.t_s = t_s
    pos = Position(0, 0, 0, 0, tuple(core.scenario.target_km))
    return core.handle(MissionItemReached(m.sysid, m.last_wp_seq, m.last_wp_seq + 1, t_s, pos, now),
                       fleet.snap(now), now)


def back_from_target(waypoints_km, d_km):
    """The point of the path (its last vertex the target) d_km before its end."""
    wp = np.asarray(waypoints_km, dtype=float)[::-1]
    for a, b in zip(wp[:-1], wp[1:]):
        leg = float(np.hypot(*(b - a)))
        if d_km <= leg:
            return tuple(a + (b - a) * (d_km / leg))
        d_km -= leg
    return tuple(wp[-1])


def arrived_then_slowed():
    """UAV1 at the target 0.3 s after T_S, then UAV2 loses speed (150 m/s) with UAV2 and UAV3 where
    they can still make their slots: 39 s and 89 s out at 130 m/s. (scenario, core, fleet, T_S,
    the poll's output after the fault)."""
    scenario, core, fleet, _ = started()
    on_course(core, fleet, 300.0)
    core.poll(fleet.snap(5.0), 5.0)
    t_s = core.strike.arrival_t_s
    _arrive(core, fleet, 1, t_s + 0.3, 20.0)
    assert core.members[1].phase == Phase.ARRIVED
    fleet.t_s = t_s + 1.0
    for vid, left_s in ((2, 39.0), (3, 89.0)):
        fleet.pos[vid] = back_from_target(core.members[vid].waypoints_km, left_s * 0.130)
    core.handle(fleet.fault(2, 150.0, now=21.0), fleet.snap(21.0), 21.0)
    return scenario, core, fleet, t_s, core.poll(fleet.snap(21.05), 21.05)


def test_after_the_first_arrival_t_s_stays_and_the_report_holds_arrival_against_plan():
    # UAV2 loses speed after UAV1 is at the target: the re-plan keeps T_S (the sequence's start is history)
    scenario, core, fleet, t_s, out = arrived_then_slowed()
    (made,) = news(out, PlanMade)
    assert made.plan.arrival_t_s == pytest.approx(t_s, abs=1e-9)
    free = RendezvousPlanner(scenario).plan(list(made.plan.situation), t_s=made.plan.t_s)
    assert abs(free.arrival_t_s - t_s) > 1.0  # a free T_S would have broken UAV1's interval
    assert set(made.plan.team) | set(made.plan.dropped) == {2, 3}
    for a in made.plan.assignments:
        assert made.plan.vehicle_arrival_t_s(a.id) == pytest.approx(t_s + DELTA[a.id], abs=1e-9)
    (up,) = of(out, act.UploadMissions)
    core.handle(act.UploadsDone(up), fleet.snap(21.1), 21.1)
    for vid in made.plan.team:
        _arrive(core, fleet, vid, t_s + DELTA[vid] - 0.2, 30.0 + vid)
    rec = core.record.to_json()
    assert rec["planned_arrivals"]["1"] == pytest.approx(t_s)
    assert rec["arrival_errors_s"]["1"] == pytest.approx(0.3)
    for vid in made.plan.team:
        assert rec["planned_arrivals"][str(vid)] == pytest.approx(t_s + DELTA[vid])
        assert rec["arrival_errors_s"][str(vid)] == pytest.approx(-0.2)
    assert rec["plans"][0]["timing"]["mode"] == "tight"
    assert [v["offset_s"] for v in rec["plans"][0]["vehicles"]] == pytest.approx([0.0, 40.0, 90.0])


def test_a_late_member_moves_t_s_and_every_interval_is_kept():
    from gcs.arrival import arrival_bounds

    scenario, core, fleet, _ = started("thesis-loose")
    on_course(core, fleet, 50.0)
    core.poll(fleet.snap(5.0), 5.0)
    planned = core.strike.arrival_t_s
    offs = dict(core.strike.offset_s)
    m3 = core.members[3]
    wp = np.asarray(m3.waypoints_km)
    back = (wp[0] - wp[1]) / np.hypot(*(wp[0] - wp[1]))
    early0 = arrival_bounds(tuple(wp[0]), m3.waypoints_km, 1, fleet.psi[3], 50.0, m3.v_min_mps, m3.v_max_mps)[0]
    # UAV3 pushed back so that at v_max it arrives 2 s after its own planned time
    fleet.pos[3] = tuple(wp[0] + back * ((planned + offs[3] + 2.0 - early0) * m3.v_max_mps / 1000))
    early = arrival_bounds(fleet.pos[3], m3.waypoints_km, 1, fleet.psi[3], 50.0, m3.v_min_mps, m3.v_max_mps)[0]
    core.poll(fleet.snap(6.0), 6.0)
    assert core.strike.arrival_t_s == pytest.approx(early - offs[3], abs=1e-6)
    assert core.strike.arrival_t_s == pytest.approx(planned + 2.0, abs=1e-3)
    for vid in (1, 2, 3):  # everyone moves with it: the windows move, the offsets stay
        assert core.strike.member_arrival_t_s(vid) - core.strike.arrival_t_s == pytest.approx(offs[vid])
