"""The mission view as a listener of the flight executive: news records in, viewer calls out.

:class:`ViewerFeed` draws the scenario's scene when it is made and then turns each record of
:mod:`gcs.listeners` into :class:`gcs.viewer.MissionViewer` calls; the viewer itself knows
nothing of the GCS.  What each record becomes:

- :class:`~gcs.listeners.PlanMade`: every team member's planned path, the way each vehicle
  dropped from the team takes to the border region, each vehicle's candidate paths (one per
  velocity band, thesis Section 3.3.2) and the coordination-function chart (eqs.
  3.15-3.19) in mission time with the team window and the arrival time ("arrives at t");
- :class:`~gcs.listeners.SurveyPlanMade`: the chosen team's lanes (Chapter 4), no strike
  paths, the team cost (eq. 4.1) versus alpha for the whole team and the healthy one with a
  marker at the scenario's alpha, the camera over the border region; from then on the panel
  shows the surveillance team and how much of each strip is swept;
- :class:`~gcs.listeners.SurveyCoverage`: the panel's swept share becomes the region's, and
  the outline of what is left of the region is drawn (it shrinks as the lanes are flown and
  shows what a re-plan is given);
- :class:`~gcs.listeners.StatusTick`: vehicle poses and the panel's mission line and table
  (with each vehicle's lat/lon);
- :class:`~gcs.listeners.EventLogged`: a line of the event log;
- :class:`~gcs.listeners.MissionEnded`: a last event-log line with the outcome, the final
  status marked "ended" and the mission's summary (:mod:`gcs.viewer_summary`).

A chart that cannot be drawn is logged, never raised: it is not worth stopping a mission.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

import numpy as np

from gcs.listeners import (EgressPlanned, EventLogged, MissionEnded, News, PlanMade, StatusTick, SurveyCoverage,
                           SurveyPlanMade, ThreatFound, VehicleStatus)
from gcs.viewer import MissionViewer
from gcs.viewer_geometry import edge_segments_km
from gcs.viewer_records import VehiclePose, VehicleRow
from gcs.viewer_summary import mission_summary
from planner.geodesy import enu_km_to_geodetic
from planner.rendezvous import RendezvousPlan
from planner.scenario import Origin, Scenario
from planner.surveillance import ALPHAS, SurveyVehicle, healthy_members, survey_team
from planner.threat_graph import ThreatGraph

__all__ = ["ViewerFeed", "RADAR_RING_KM", "CURVE_SAMPLES", "coordination_curves", "sequence_marks", "surveillance_costs",
           "vehicle_pose", "vehicle_row"]

log = logging.getLogger(__name__)

RADAR_RING_KM = 2.0  # ring drawn around each radar: a landmark (the 1/d^4 exposure of eq. 3.9 has no cutoff)
CURVE_SAMPLES = 60  # samples of each interval of a coordination function's arrival set
NORTH_RAD = math.pi / 2  # psi of a vehicle whose heading is unknown: drawn pointing north


def sequence_marks(plan: RendezvousPlan) -> dict:
    """Tight / loose sequencing (Fig. 3.5): each member's own arrival (mission time) and, for
    loose sequencing, its window [T_S + Delta_i, T_S + Delta_i + tau_i]; nothing when simultaneous."""
    if not plan.timing.sequenced:
        return {}
    arrivals = {a.id: plan.vehicle_arrival_t_s(a.id) for a in plan.assignments}
    windows = {}
    for a in plan.assignments:
        slot = plan.timing.slot(a.id)
        if slot.tau_s > 0:
            lo = plan.arrival_t_s + slot.delta_s
            windows[a.id] = (lo, lo + slot.tau_s)
    return {"arrivals_s": arrivals, "vehicle_windows_s": windows}


def coordination_curves(plan: RendezvousPlan, *, samples: int = CURVE_SAMPLES) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Each vehicle's coordination function in mission time: {id: (theta_s, cost)}, every
    interval [a, b] of its arrival set sampled at ``samples`` times ``plan.t_s + theta``, a
    NaN after each interval (the viewer's gap marker)."""
    curves = {}
    for vid, f in plan.coordination.items():
        ths, cs = [], []
        for a, b in f.arrival_set:
            th = np.linspace(a, b, samples)
            ths += list(plan.t_s + th) + [np.nan]
            cs += list(np.asarray(f(th), dtype=float)) + [np.nan]
        if ths:
            curves[vid] = (np.asarray(ths), np.asarray(cs))
    return curves


def surveillance_costs(region_km: np.ndarray, vehicles: tuple[SurveyVehicle, ...], *,
                       split: str) -> tuple[tuple[float, ...], dict[str, list[float]]]:
    """(alphas, {team: cost per alpha}): eq. 4.1 over ALPHAS for "all" the vehicles and, when
    some are faulty, the "healthy" ones (lanes are not laid out: only the cost is wanted)."""
    teams = {"all": tuple(vehicles), "healthy": healthy_members(vehicles)}
    costs = {}
    for label, members in teams.items():
        if members and (label == "all" or len(members) < len(vehicles)):
            costs[label] = [survey_team(region_km, members, alpha=a, split=split, lanes=False).team_cost
                            for a in ALPHAS]
    return ALPHAS, costs


def vehicle_pose(s: VehicleStatus) -> VehiclePose | None:
    """Where the vehicle is drawn (None: position unknown)."""
    if s.x_km is None or s.y_km is None:
        return None
    return VehiclePose(s.x_km, s.y_km, s.altitude_rel_m, NORTH_RAD if s.heading_rad is None else s.heading_rad,
                       s.airspeed_mps)


def vehicle_row(s: VehicleStatus, origin: Origin | None = None) -> VehicleRow:
    """The panel's row of a vehicle; with ``origin``, its lat/lon too."""
    lat = lon = None
    if origin is not None and s.x_km is not None and s.y_km is not None:
        la, lo, _ = enu_km_to_geodetic(origin, (s.x_km, s.y_km))
        lat, lon = float(la), float(lo)
    mul = None if not (s.sensor_range_m and s.sensor_nominal_m) else s.sensor_range_m / s.sensor_nominal_m
    return VehicleRow(s.id, s.phase.value, s.airspeed_mps, s.cost, s.v_min_mps, s.v_max_mps, s.coverage, lat, lon,
                      s.v_max_nominal_mps, mul)


class ViewerFeed:
    """``ViewerFeed(viewer, scenario, graph)``: draws the scene now; then a listener
    (``feed(news)``) that keeps ``viewer`` up to date.  ``graph`` is the planner's threat
    graph, whose edges are drawn as the Voronoi layer."""

    def __init__(self, viewer: MissionViewer, scenario: Scenario, graph: ThreatGraph, *,
                 radar_ring_km: float = RADAR_RING_KM) -> None:
        self.viewer = viewer
        self._origin = scenario.origin
        self._mission_time_s = 0.0
        self._phase = "strike"
        self._phase_team: tuple[int, ...] = ()
        self._last_tick: StatusTick | None = None
        self._handlers: dict[type, Callable] = {
            PlanMade: self._plan, SurveyPlanMade: self._survey, StatusTick: self._status,
            EventLogged: self._event, MissionEnded: self._ended, ThreatFound: self._threat,
            EgressPlanned: self._egress, SurveyCoverage: self._coverage,
        }
        self._swept: float | None = None  # share of the region swept, as last announced
        self._paths: dict[int, object] = {}  # the planned paths drawn: strike, region legs, egress
        region = None if scenario.surveillance is None else scenario.surveillance.polygon_km
        viewer.set_scene(area_km=scenario.area_km, radars_km=scenario.radars_km, radar_range_km=radar_ring_km,
                         target_km=scenario.target_km, bases_km={v.id: v.base_km for v in scenario.vehicles},
                         region_km=region, voronoi_segments_km=edge_segments_km(graph.vertices_km, graph.edges),
                         vehicle_ids=[v.id for v in scenario.vehicles],
                         altitudes_rel_m={v.id: v.altitude_rel_m for v in scenario.vehicles})

    def __call__(self, news: News) -> None:
        handler = self._handlers.get(type(news))
        if handler is not None:
            handler(news)

    def _plan(self, news: PlanMade) -> None:
        plan = news.plan
        paths = {a.id: a.waypoints_km for a in plan.assignments}
        paths.update(news.region_legs_km)
        self._paths = dict(paths)
        self.viewer.set_paths(paths)
        # on demand (a layer toggle): every band's best path of every vehicle planned for
        self.viewer.set_paths({vid: [b.waypoints_km for b in bands] for vid, bands in plan.bands.items() if bands},
                              kind="candidate")
        self._chart("coordination", lambda: self.viewer.set_coordination_plot(
            coordination_curves(plan), window_s=[(plan.t_s + a, plan.t_s + b) for a, b in plan.team_windows_s],
            arrival_t_s=plan.arrival_t_s, **sequence_marks(plan)))

    def _threat(self, news: ThreatFound) -> None:
        g = news.graph
        self.viewer.add_radar(news.position_km, news.range_km,
                              voronoi_segments_km=None if g is None else edge_segments_km(g.vertices_km, g.edges))

    def _egress(self, news: EgressPlanned) -> None:
        self._paths.update(news.paths_km)
        self.viewer.set_paths(self._paths)

    def _survey(self, news: SurveyPlanMade) -> None:
        self._phase, self._phase_team = "surveillance", tuple(news.chosen.members)
        self.viewer.set_lanes({vs.id: vs.waypoints_km for vs in news.chosen.vehicles})
        self.viewer.set_paths({})
        self.viewer.set_camera("Region")
        self._chart("surveillance", lambda: self.viewer.set_surveillance_plot(
            *surveillance_costs(news.region_km, news.vehicles, split=news.split), alpha=news.chosen.alpha))

    def _coverage(self, news: SurveyCoverage) -> None:
        self._swept = news.fraction
        self.viewer.set_remaining(news.remaining_km)
        if self._last_tick is not None:
            self._show_status(self._last_tick)

    def _status(self, tick: StatusTick) -> None:
        self._mission_time_s = tick.mission_time_s
        self._last_tick = tick
        poses = {s.id: p for s in tick.vehicles if (p := vehicle_pose(s)) is not None}
        if poses:
            self.viewer.update_vehicles(poses)
        self._show_status(tick)

    def _show_status(self, tick: StatusTick) -> None:
        team = tick.team if self._phase == "strike" else self._phase_team or tick.team
        self.viewer.set_status(mission_time_s=tick.mission_time_s, speedup=tick.speedup or 0.0, paused=tick.paused,
                               team=team, arrival_t_s=tick.arrival_t_s, phase=self._phase,
                               vehicles=[vehicle_row(s, self._origin) for s in tick.vehicles],
                               swept=None if self._phase == "strike" else self._swept)

    def _event(self, news: EventLogged) -> None:
        if news.t_s is not None:
            self._mission_time_s = max(self._mission_time_s, news.t_s)
        self.viewer.log_event(0.0 if news.t_s is None else news.t_s, news.text)

    def _ended(self, news: MissionEnded) -> None:
        verdict = "succeeded" if news.succeeded else "failed"
        self.viewer.log_event(self._mission_time_s, f"mission {verdict}: {news.record.outcome}")
        team_phase, self._phase = self._phase, "ended"
        if self._last_tick is not None:
            if team_phase == "strike":
                self._phase_team = self._last_tick.team
            self._show_status(self._last_tick)
        self.viewer.show_summary(mission_summary(news.record, news.succeeded))

    @staticmethod
    def _chart(name: str, draw: Callable[[], None]) -> None:
        try:
            draw()
        except Exception as exc:  # a chart is never worth stopping the mission
            log.warning("%s chart not drawn: %s", name, exc)
