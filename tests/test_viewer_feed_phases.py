"""The feed across the mission's phases (gcs.viewer_feed, gcs.viewer_summary): the strike team with
its ETA, then the surveillance team with each vehicle's swept share and its lat/lon, then the
final state marked "Mission over" with the mission's summary -- every figure from the news records."""

from __future__ import annotations

import pytest

from gcs.listeners import EventLogged, MissionEnded, PlanMade, StatusTick, SurveyPlanMade, VehicleStatus
from gcs.phases import Phase
from gcs.report import MissionRecord
from gcs.viewer import MissionViewer
from gcs.viewer_feed import ViewerFeed
from gcs.viewer_summary import mission_summary
from planner.geodesy import enu_km_to_geodetic
from planner.rendezvous import RendezvousPlanner
from planner.scenario import load_scenario
from planner.surveillance import SurveyVehicle, choose_team

SC = load_scenario("thesis")


def _tick(t_s: float, phases: dict[int, Phase], cover: dict[int, float | None], team=(1, 2, 3)) -> StatusTick:
    rows = tuple(VehicleStatus(v.id, phases[v.id], 10.0 * v.id, 62.0, 1000.0, 0.0, 120.0, None, 89.0, 220.0,
                               cover.get(v.id), 220.0, 100.0, 100.0) for v in SC.vehicles)
    return StatusTick(t_s, 1000.0, False, team, 600.0, rows)


@pytest.fixture()
def fed():
    planner = RendezvousPlanner(SC)
    viewer = MissionViewer(port=0).start()
    try:
        yield viewer, ViewerFeed(viewer, SC, planner.graph), planner
    finally:
        viewer.stop()


def test_the_panel_follows_the_phase_and_ends_with_the_summary(fed):
    viewer, feed, planner = fed
    plan = planner.plan(planner.healthy_states())
    feed(PlanMade(plan, plan_ms=1.0))
    feed(_tick(100.0, {1: Phase.STRIKE, 2: Phase.STRIKE, 3: Phase.STRIKE}, {}, team=(1, 2)))
    assert viewer.flush(10.0)
    text = viewer.panel_text()
    assert "**Strike** team 1, 2 · **arrives at** t = 600.0 s" in text.status
    sv = tuple(SurveyVehicle.from_spec(v) for v in SC.vehicles)
    chosen, other = choose_team(SC.surveillance.polygon_km, sv, alpha=SC.surveillance.alpha)
    feed(SurveyPlanMade(chosen, other, sv, SC.surveillance.polygon_km, "equal"))
    feed(_tick(900.0, {1: Phase.SURVEY, 2: Phase.SURVEY, 3: Phase.DONE}, {1: 0.25, 2: None, 3: 1.0}, team=(1, 2)))
    assert viewer.flush(10.0)
    text = viewer.panel_text()
    # the surveillance team, not the strike team of the tick; the mean of the known shares
    assert "**Surveillance** team 1, 2, 3 · **swept** 62 %" in text.status
    assert "| 1 | survey |" in text.vehicles and text.vehicles.splitlines()[2].endswith("| 25 % |")
    assert text.vehicles.splitlines()[3].endswith("| – |") and text.vehicles.splitlines()[4].endswith("| 100 % |")
    lat, lon, _ = enu_km_to_geodetic(SC.origin, (10.0, 62.0))  # UAV 1, the selected one
    assert f"{float(lat):.5f}° N, {abs(float(lon)):.5f}° W" in text.selected
    record = MissionRecord(scenario=SC.name, method="exact")
    record.add_plan(plan, plan_ms=1.0)
    record.arrival(1, 610.0)
    record.arrival(2, 610.25)
    record.surveillance_plan(chosen, other, plan_ms=1.0)
    record.survey_done(3, 20000.0)
    record.finish(True, "mission complete")
    feed(EventLogged(20010.0, "UAV1 finished its surveillance lanes"))
    feed(MissionEnded(record, succeeded=True))
    assert viewer.flush(10.0)
    text = viewer.panel_text()
    assert text.status.splitlines()[-1].startswith("**Mission over** team 1, 2, 3")
    assert "#### ✓ Mission complete" in text.summary
    assert "arrival spread 0.250 s" in text.summary and "1 plan: initial" in text.summary
    assert "lanes done by t = 20000 s (UAV3)" in text.summary


def test_a_failed_mission_says_why_and_what_happened():
    record = MissionRecord(scenario=SC.name, method="exact")
    record.fault(100.0, 1, "actuator", 0.545)
    record.fault(120.0, 2, "sensor", 0.5)
    record.finish(False, "the strike failed: no vehicle reached the target")
    s = mission_summary(record, succeeded=False)
    assert not s.succeeded and s.headline == "Mission failed: the strike failed: no vehicle reached the target"
    assert s.lines == ("faults: UAV1 k=0.545 at t = 100.0 s; UAV2 sensor x0.500 at t = 120.0 s",)


def test_a_repair_is_summed_up_as_one_not_as_a_fault():
    record = MissionRecord(scenario=SC.name, method="exact")
    record.fault(100.0, 1, "actuator", 0.545)
    record.repair(140.0, 1, "actuator", 1.0)
    record.finish(True, "mission complete")
    s = mission_summary(record, succeeded=True)
    assert s.lines == ("faults: UAV1 k=0.545 at t = 100.0 s", "repairs: UAV1 actuator at t = 140.0 s")
