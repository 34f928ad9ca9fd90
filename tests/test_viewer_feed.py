"""The feed from the GCS's news records to a real viewer (gcs.viewer_feed): the thesis scenario's
scene and the planner's graph, a re-plan that drops a vehicle (paths, region leg, candidates,
the coordination chart against the plan), a fleet status, a surveillance plan (the cheaper team
at alpha is the one chosen) and a chart that cannot be drawn."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gcs.viewer import MissionViewer
from planner.scenario import load_scenario

SC = load_scenario("thesis")
IDS = [v.id for v in SC.vehicles]


# =========================================================================== the feed: news records -> the view


def _feed_viewer():
    """A running viewer fed by a ViewerFeed of the thesis scenario and its planner's graph."""
    from gcs.viewer_feed import ViewerFeed
    from planner.rendezvous import RendezvousPlanner

    planner = RendezvousPlanner(SC)
    viewer = MissionViewer(port=0).start()
    return viewer, ViewerFeed(viewer, SC, planner.graph), planner


def _situation(planner, *, k1: float = 1.0, offset_km: float = 0.0):
    from planner.rendezvous import VehicleState

    return [VehicleState(v.id, tuple(v.base_km + np.array([offset_km, 0.0])), v.v_min_mps,
                         v.v_max_mps * (k1 if v.id == 1 else 1.0)) for v in SC.vehicles]


def _xy_segments(viewer, name: str) -> np.ndarray:
    return viewer.server.scene.get_handle_by_name(name).points


def test_feed_draws_the_scenario_and_the_planners_graph():
    from gcs.viewer_feed import RADAR_RING_KM

    viewer, _, planner = _feed_viewer()
    try:
        assert viewer.flush(10.0)
        names = set(viewer.node_names())
        assert {"/area/outline", "/radars/sites", "/target", "/region/fill",
                *(f"/bases/{i}" for i in IDS)} <= names
        g = planner.graph
        vor = _xy_segments(viewer, "/voronoi")
        assert vor.shape == (len(g.edges), 2, 3)  # every edge of the graph, nothing else
        np.testing.assert_allclose(vor[:, 0, :2], g.vertices_km[g.edges[:, 0]], atol=1e-4)
        np.testing.assert_allclose(vor[:, 1, :2], g.vertices_km[g.edges[:, 1]], atol=1e-4)
        ends = _xy_segments(viewer, "/radars/ranges").reshape(len(SC.radars_km), -1, 3)[:, :, :2]
        np.testing.assert_allclose(np.linalg.norm(ends - SC.radars_km[:, None, :], axis=2), RADAR_RING_KM, atol=1e-4)
        for v in SC.vehicles:
            np.testing.assert_allclose(viewer.server.scene.get_handle_by_name(f"/bases/{v.id}").position[:2],
                                       v.base_km, atol=1e-6)
    finally:
        viewer.stop()


def test_feed_draws_a_replan_with_its_dropped_vehicle_and_coordination_chart():
    from gcs.listeners import PlanMade

    viewer, feed, planner = _feed_viewer()
    try:
        plan = planner.plan(_situation(planner, k1=0.42, offset_km=5.0), t_s=100.0, reason="fault")
        assert plan.dropped == (1,) and plan.team == (2, 3)  # a plan that drops UAV 1
        start = np.array(plan.situation[0].position_km)
        leg = np.array([start, SC.surveillance.polygon_km.mean(axis=0)])
        feed(PlanMade(plan, plan_ms=1.0, region_legs_km={1: leg}))
        assert viewer.flush(10.0)
        for a in plan.assignments:  # the team flies its planned paths, at its flight level
            seg = _xy_segments(viewer, f"/vehicles/{a.id}/path")
            np.testing.assert_allclose(seg[:, 0, :2], a.waypoints_km[:-1], atol=1e-4)
            np.testing.assert_allclose(seg[-1, 1, :2], a.waypoints_km[-1], atol=1e-4)
            np.testing.assert_allclose(seg[:, :, 2], SC.vehicle(a.id).altitude_rel_m / 1000 + 0.05, atol=1e-4)
        np.testing.assert_allclose(_xy_segments(viewer, "/vehicles/1/path")[:, :, :2], leg[None], atol=1e-4)
        for vid, bands in plan.bands.items():  # one candidate polyline per velocity band
            n_seg = sum(len(b.waypoints_km) - 1 for b in bands)
            assert _xy_segments(viewer, f"/vehicles/{vid}/candidates").shape == (n_seg, 2, 3)

        chart = viewer.chart("coordination")
        assert chart is not None
        x = chart.columns[0]
        assert chart.labels.count("team window") == len(plan.team_windows_s)
        eta = chart.columns[1 + chart.labels.index(f"arrives at t = {plan.arrival_t_s:.1f} s")]
        assert x[np.flatnonzero(np.isfinite(eta))[0]] == pytest.approx(plan.arrival_t_s)  # mission time
        for vid in plan.team:
            # the curve through the arrival time is the vehicle's planned cost there (eq. 3.19 picks it)
            at = [chart.columns[1 + i][np.searchsorted(x, plan.arrival_t_s)]
                  for i, lab in enumerate(chart.labels) if lab.split(" (")[0] == f"UAV {vid}"]
            finite = [c for c in at if np.isfinite(c)]
            assert len(finite) == 1 and finite[0] == pytest.approx(plan.assignment(vid).cost, rel=1e-3)
        f2 = plan.coordination[2]  # and samples of the curve are f(theta) at t_s + theta
        th = np.linspace(*f2.arrival_set[0], 60)
        ser = chart.columns[1 + chart.labels.index("UAV 2")]
        np.testing.assert_allclose(ser[np.searchsorted(x, plan.t_s + th)], f2(th), rtol=1e-9)
    finally:
        viewer.stop()


def test_feed_shows_the_fleet_status():
    from gcs.listeners import StatusTick, VehicleStatus
    from gcs.phases import Phase

    viewer, feed, _ = _feed_viewer()
    try:
        rows = (VehicleStatus(1, Phase.STRIKE, 12.0, 30.0, 1000.0, 0.25, 131.5, 1.3829, 89.0, 220.0),
                VehicleStatus(2, Phase.TRANSIT, 20.0, 10.0, 1100.0, None, None, None, 89.0, 92.4),
                VehicleStatus(3, Phase.LOST, None, None, 1200.0, None, None, None, 89.0, 220.0))
        feed(StatusTick(mission_time_s=321.5, speedup=None, paused=True, team=(1,), arrival_t_s=610.2, vehicles=rows))
        assert viewer.flush(10.0)
        m1 = viewer.server.scene.get_handle_by_name("/vehicles/1/marker")
        np.testing.assert_allclose(m1.position, [12.0, 30.0, 1.0], atol=1e-6)
        np.testing.assert_allclose(m1.wxyz, [math.cos(0.125), 0, 0, math.sin(0.125)], atol=1e-6)
        m2 = viewer.server.scene.get_handle_by_name("/vehicles/2/marker")  # unknown heading: north
        np.testing.assert_allclose(m2.wxyz, [math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)], atol=1e-6)
        assert "/vehicles/3/marker" not in viewer.node_names()  # no position, no marker
        text = viewer.panel_text()
        assert "321.5 s" in text.status and "**paused**" in text.status and "610.2 s" in text.status
        assert "| 1 | strike | 131.5 | 1.3829 | 89–220 |" in text.vehicles
        assert "| 2 | transit | – | – | 89–92 |" in text.vehicles
        assert "| 3 | lost |" in text.vehicles
    finally:
        viewer.stop()


def test_feed_draws_the_surveillance_plan_and_its_cost_chart():
    from gcs.listeners import PlanMade, SurveyPlanMade
    from planner.surveillance import SurveyVehicle, choose_team

    viewer, feed, planner = _feed_viewer()
    try:
        feed(PlanMade(planner.plan(_situation(planner), t_s=0.0, reason="initial"), plan_ms=1.0))
        sv = tuple(SurveyVehicle.from_spec(v, k=0.6 if v.id == 1 else 1.0) for v in SC.vehicles)
        alpha = SC.surveillance.alpha
        chosen, other = choose_team(SC.surveillance.polygon_km, sv, alpha=alpha)
        feed(SurveyPlanMade(chosen, other, sv, SC.surveillance.polygon_km, "equal"))
        assert viewer.flush(10.0)
        names = viewer.node_names()
        assert not any(n.endswith("/path") for n in names)  # the strike paths are gone
        for vs in chosen.vehicles:
            seg = _xy_segments(viewer, f"/vehicles/{vs.id}/lanes")
            np.testing.assert_allclose(seg[:, 0, :2], vs.waypoints_km[:-1], atol=1e-4)
        chart = viewer.chart("surveillance")
        # UAV 1 is faulty: two candidate teams, and the marker at the scenario's alpha
        assert chart.labels == ("all", "healthy", f"alpha {alpha:g} (scenario)")
        mark = chart.columns[3]
        at = chart.columns[0][np.isfinite(mark)]
        assert len(at) == 2 and at[0] == alpha and at[1] == pytest.approx(alpha, abs=1e-6)
        assert sorted(mark[np.isfinite(mark)]) == list(chart.y_range)  # the chart's full height
        assert viewer.camera == "Region"  # the surveillance phase's camera preset
        i = int(np.flatnonzero(np.isclose(chart.columns[0], alpha))[0])
        at_alpha = {lab: chart.columns[1 + k][i] for k, lab in enumerate(chart.labels[:2])}
        # eq. 4.1: the team flown is the cheaper one, at the cost it was planned with
        assert min(at_alpha.values()) == pytest.approx(chosen.team_cost, rel=1e-9)
        assert max(at_alpha.values()) == pytest.approx(other.team_cost, rel=1e-9)
    finally:
        viewer.stop()


def test_feed_logs_events_and_the_end_and_never_raises_for_a_chart(caplog):
    from gcs.listeners import EventLogged, MissionEnded, StatusTick, SurveyPlanMade
    from gcs.report import MissionRecord
    from planner.surveillance import SurveyVehicle, choose_team

    viewer, feed, _ = _feed_viewer()
    try:
        feed(EventLogged(None, "discovered UAV1"))
        feed(StatusTick(mission_time_s=42.0, speedup=10.0, paused=False, team=(), arrival_t_s=None, vehicles=()))
        sv = tuple(SurveyVehicle.from_spec(v) for v in SC.vehicles)
        chosen, _ = choose_team(SC.surveillance.polygon_km, sv, alpha=0.5)
        flat = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])  # no area: the cost chart cannot be made
        feed(SurveyPlanMade(chosen, None, sv, flat, "equal"))
        record = MissionRecord(scenario=SC.name, method="exact")
        record.finish(True, "mission complete")
        feed(MissionEnded(record, succeeded=True))
        assert viewer.flush(10.0)
        assert viewer.events == [(0.0, "discovered UAV1"), (42.0, "mission succeeded: mission complete")]
        assert viewer.chart("surveillance") is None
        assert any("surveillance chart not drawn" in r.getMessage() for r in caplog.records)
        assert {f"/vehicles/{vs.id}/lanes" for vs in chosen.vehicles} <= set(viewer.node_names())
        assert "mission succeeded: mission complete" in viewer.panel_text().events
    finally:
        viewer.stop()
