"""``uavcoord run --resume`` after a tight sequence was re-planned from its fixed start (fake time).

UAV1 reaches the target, then UAV2 loses speed: the re-plan keeps T_S (the sequence's start is
history) and gives UAV2 and UAV3 their slots from it. A GCS restarted with that report must go
on with the same plan: T_S and each vehicle's own time T_S + Delta_i (the scenario's 40 s and
90 s), not a plan whose T_S is chosen again from the recorded situation (which the test shows
would move it by seconds).
"""

from __future__ import annotations

import json

import pytest

from gcs import mission_actions as act
from gcs.listeners import PlanMade
from gcs.mission_config import MissionConfig
from gcs.mission_core import MissionCore
from gcs.phases import Phase
from gcs.report import MissionRecord
from gcs.resume import item_of_row
from planner.rendezvous import PlanReason, RendezvousPlanner
from test_mission_core import news, of
from test_mission_core_sequencing import DELTA, arrived_then_slowed


def interrupted_after_an_anchored_replan():
    scenario, core, fleet, t_s, out = arrived_then_slowed()
    (made,) = news(out, PlanMade)
    assert made.plan.arrival_t_s == pytest.approx(t_s, abs=1e-9)  # T_S kept (tests/test_mission_core_sequencing)
    (up,) = of(out, act.UploadMissions)
    core.handle(act.UploadsDone(up), fleet.snap(21.1), 21.1)
    report = json.loads(json.dumps(core.record.to_json()))  # as written to disk
    return scenario, fleet, report, t_s, made.plan


def resumed(scenario, fleet, report, held_changed=()):
    record = MissionRecord.from_json(report)
    core = MissionCore(scenario, MissionConfig(survey=False))
    core.adopt_limits(fleet.snap(30.0), 30.0)
    missions = {vid: tuple(item_of_row(r) for r in rows) for vid, rows in record.missions.items()}
    held = {core.members[vid].sysid: (None if vid in held_changed else items) for vid, items in missions.items()}
    core.resume(record, held, fleet.snap(30.0), 30.0)
    return core


def test_a_resumed_sequence_keeps_its_fixed_start_and_each_vehicles_own_time():
    scenario, fleet, report, t_s, plan = interrupted_after_an_anchored_replan()
    # independently: the planner choosing T_S again from the recorded situation moves it
    last = report["plans"][-1]
    free = RendezvousPlanner(scenario).plan(list(plan.situation), t_s=last["t_s"])
    assert abs(free.arrival_t_s - t_s) > 1.0
    core = resumed(scenario, fleet, report)
    assert core.members[1].phase == Phase.ARRIVED and not core.requests  # the plan in force goes on
    assert core.strike.plan_in_force.arrival_t_s == pytest.approx(t_s, abs=1e-9)
    assert set(core.strike.plan_in_force.team) == set(last["team"])
    for vid in last["team"]:
        assert core.strike.member_arrival_t_s(vid) == pytest.approx(t_s + DELTA[vid], abs=1e-9)
        assert core.strike.offset_s[vid] == pytest.approx(DELTA[vid], abs=1e-9)


def test_a_resumed_sequence_re_planned_keeps_t_s_too():
    scenario, fleet, report, t_s, _ = interrupted_after_an_anchored_replan()
    core = resumed(scenario, fleet, report, held_changed=(3,))  # UAV3's mission could not be read back
    assert [r.reason for r in core.requests] == [PlanReason.RESUMED]
    out = core.poll(fleet.snap(30.1), 30.1)
    (made,) = news(out, PlanMade)
    assert made.plan.reason == PlanReason.RESUMED and made.plan.arrival_t_s == pytest.approx(t_s, abs=1e-9)
    for a in made.plan.assignments:
        assert made.plan.vehicle_arrival_t_s(a.id) == pytest.approx(t_s + DELTA[a.id], abs=1e-9)
