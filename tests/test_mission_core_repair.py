"""Repairs in the mission core (gcs.fault_watch), on fake time, no sockets: a limit back at its
nominal value is logged and recorded as a repair, never as a fault, and the team re-plans with
it while the strike is ahead -- a vehicle dropped for its fault is planned for again, and the
planner (run independently here on the same situation) decides whether it rejoins. And the
strike's end logs the arrival time the team flew to, moves under a second included.
"""

from __future__ import annotations

import dataclasses
import json

import pytest

from gcs import mission_actions as act
from gcs.listeners import EventLogged, PlanMade
from gcs.phases import Phase
from gcs.report import MissionRecord
from gcs.strike_phase import ARRIVAL_MOVE_LOGGED_S
from mission_core_helpers import first_leg_placer
from planner.rendezvous import PlanReason, RendezvousPlanner, VehicleState
from test_mission_core import SCENARIO, V_MAX, _arrive_all, _members_on_course, fly_to, news, of, started_core


def texts(out):
    return [n.text for n in news(out, EventLogged)]


def _faulted(k: float, vid: int = 1):
    """A started core whose UAV ``vid`` had a fault k at t = 100 s, the re-plan uploaded."""
    core, fleet, _ = started_core()
    fly_to(fleet, core, 100.0)
    core.handle(fleet.fault(vid, k * V_MAX, now=10.0), fleet.snap(10.0), 10.0)
    out = core.poll(fleet.snap(10.05), 10.05)
    (up,) = of(out, act.UploadMissions)
    core.handle(act.UploadsDone(up), fleet.snap(10.3), 10.3)
    (made,) = news(out, PlanMade)
    return core, fleet, made.plan


def test_a_limit_back_at_nominal_is_a_repair_and_the_team_replans_with_it():
    core, fleet, plan = _faulted(0.545)
    assert 1 in plan.team
    fly_to(fleet, core, 110.0)
    out = core.handle(fleet.fault(1, V_MAX, now=12.0), fleet.snap(12.0), 12.0)  # SIM_ENGINE_MUL back to 1
    said = texts(out)
    assert "REPAIR UAV1: v_max back to 220.0 m/s (from 119.9 m/s)" in said
    assert not any(t.startswith("FAULT") for t in said)
    assert [(f["vehicle"], f["kind"]) for f in core.record.faults] == [(1, "actuator")]  # the fault only
    assert core.record.repairs == [{"t_s": pytest.approx(110.0), "vehicle": 1, "kind": "actuator",
                                    "value": pytest.approx(1.0)}]
    out = core.poll(fleet.snap(12.01), 12.01)  # no debounce for a repair: planned at the next poll
    (made,) = news(out, PlanMade)
    assert made.plan.reason == PlanReason.REPAIR and made.plan.t_s == pytest.approx(110.0)
    assert {s.id: s.v_max_mps for s in made.plan.situation}[1] == pytest.approx(V_MAX)
    assert core.record.plans[-1]["reason"] == "repair"
    again = MissionRecord.from_json(json.loads(json.dumps(core.record.to_json())))  # as a report file holds it
    assert again.repairs == core.record.repairs and again.faults == core.record.faults
    # the sensor's repair: recorded as one, no fault
    lim = fleet.limits[1]
    nominal_m = SCENARIO.vehicle(1).sensor_range_m
    fleet.limits[1] = dataclasses.replace(lim, sensor_range_m=0.5 * nominal_m)
    core.handle(act_limits(fleet, 1, lim, 13.0), fleet.snap(13.0), 13.0)
    back = fleet.limits[1]
    fleet.limits[1] = dataclasses.replace(back, sensor_range_m=nominal_m)
    out = core.handle(act_limits(fleet, 1, back, 13.5), fleet.snap(13.5), 13.5)
    assert f"REPAIR UAV1: sensor range back to {nominal_m:.0f} m (from {0.5 * nominal_m:.0f} m)" in texts(out)
    assert [f["kind"] for f in core.record.faults] == ["actuator", "sensor"]
    assert [r["kind"] for r in core.record.repairs] == ["actuator", "sensor"]


def act_limits(fleet, vid, old, now):
    from gcs.telemetry_events import LimitsChanged

    return LimitsChanged(vid, fleet.limits[vid], old, fleet.t_s, None, now)


def test_a_vehicle_dropped_for_its_fault_is_planned_for_again_when_repaired_before_the_strike():
    core, fleet, plan = _faulted(0.4)  # v_max 88 m/s, below v_min: UAV1 dropped to the region
    assert plan.dropped == (1,) and core.members[1].phase == Phase.TRANSIT and core.record.dropped == [1]
    fly_to(fleet, core, 120.0)
    out = core.handle(fleet.fault(1, V_MAX, now=14.0), fleet.snap(14.0), 14.0)
    assert any(t.startswith("UAV1 repaired before the strike: planned for again") for t in texts(out))
    assert core.members[1].phase == Phase.WAITING
    out = core.poll(fleet.snap(14.01), 14.01)
    (made,) = news(out, PlanMade)
    assert made.plan.reason == PlanReason.REPAIR and {s.id for s in made.plan.situation} == {1, 2, 3}
    # the planner, on its own, from the same situation: the same team
    states = [VehicleState(s.id, tuple(s.position_km), s.v_min_mps, s.v_max_mps) for s in made.plan.situation]
    again = RendezvousPlanner(SCENARIO, method="exact").plan(states, t_s=made.plan.t_s, reason="repair")
    assert made.plan.team == again.team and made.plan.arrival_t_s == pytest.approx(again.arrival_t_s, rel=1e-9)
    (up,) = of(out, act.UploadMissions)
    assert 1 in again.team  # at 220 m/s again it can make the team's window from there
    assert core.members[1].phase == Phase.STRIKE and core.record.dropped == []  # back in: no longer dropped
    assert set(up.missions) == {v.sysid for v in SCENARIO.vehicles}


def test_a_repair_after_a_member_reached_the_target_does_not_bring_a_dropped_vehicle_back():
    core, fleet, _ = _faulted(0.4)
    core.members[2].phase = Phase.ARRIVED  # (as _on_reached leaves it)
    out = core.handle(fleet.fault(1, V_MAX, now=14.0), fleet.snap(14.0), 14.0)
    assert "UAV1 stays out of the strike team: a member has reached the target already" in texts(out)
    assert core.members[1].phase == Phase.TRANSIT and not core.requests
    assert len(core.record.repairs) == 1 and len(core.record.faults) == 1


def test_the_strike_end_logs_the_arrival_time_flown_moves_under_a_second_included():
    core, fleet, _ = started_core()
    _members_on_course(core, fleet, 50.0)
    planned = core.strike.arrival_t_s
    early = first_leg_placer(core, fleet, 1, planned, 50.0)(0.6)  # UAV1 0.6 s late at v_max
    assert 0.05 < early - planned < ARRIVAL_MOVE_LOGGED_S
    out = core.poll(fleet.snap(5.0), 5.0)
    assert core.strike.arrival_t_s == pytest.approx(early)
    assert not any("arrival moved" in t for t in texts(out))  # under a second: not logged in flight
    fleet.t_s = early
    out = _arrive_all(core, fleet, early, 30.0)
    said = texts(out)
    line = (f"strike over: the team flew to arrive at t={early:.2f} s (the log last said t={planned:.2f} s: "
            f"moves under 1 s are not logged in flight)")
    assert line in said and said.index(line) < next(i for i, t in enumerate(said) if t.startswith("strike complete"))
    assert f"{core.record.plans[-1]['flown_arrival_t_s']:.2f}" == f"{early:.2f}"  # what the plans table prints
