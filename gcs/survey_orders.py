"""The surveillance phase's orders, from the vehicles available (thesis Ch. 4): pure, no I/O.

:func:`plan_survey` takes every :class:`Candidate` (a vehicle still reachable and not sent
home, where it will be when the plan is flown) and returns :class:`SurveyOrders`: the team
chosen by eq. 4.1 between the whole team and the healthy-only team
(:func:`planner.surveillance.choose_team`), with ``balanced`` its cuts moved so that the routes
as flown end together (:func:`planner.survey_replan.balance_flown`); given the area swept so
far, the team and lanes of what is left (:func:`planner.survey_replan.plan_remainder`). Its
members fly their boustrophedon lanes from where they are (:func:`gcs.plan_missions.lane_items`),
the others hold at the region (:func:`gcs.plan_missions.region_items`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from gcs.plan_missions import lane_items, region_items, region_waypoint_km
from gcs.survey_progress import LaneProgress, lane_progress
from planner.lanes import Split, lane_frame
from planner.surveillance import SurveyVehicle, TeamSurvey, choose_team
from planner.survey_replan import FlownRoutes, balance_flown, plan_remainder

__all__ = ["Candidate", "SurveyOrders", "plan_survey"]


@dataclass(frozen=True)
class Candidate:
    """A vehicle available for the surveillance phase, as it is now."""

    id: int
    sysid: int
    position_km: tuple[float, float] | None
    altitude_rel_m: float
    base_km: tuple[float, float]
    v_min_mps: float
    v_max_mps: float
    sensor_range_m: float
    v_max_nominal_mps: float
    sensor_range_nominal_m: float

    def survey_vehicle(self) -> SurveyVehicle:
        return SurveyVehicle(self.id, self.v_min_mps, self.v_max_mps, self.sensor_range_m, self.v_max_nominal_mps,
                             self.sensor_range_nominal_m)


@dataclass(frozen=True, eq=False)
class SurveyOrders:
    """A plan of the phase: the team chosen (and the one it beat) and every candidate's mission."""

    chosen: TeamSurvey
    other: TeamSurvey | None
    vehicles: tuple[SurveyVehicle, ...]
    missions: Mapping[int, tuple]  # system id -> items
    last_lane_seq: Mapping[int, int]  # member id -> seq of its last lane waypoint
    progress: Mapping[int, LaneProgress]  # member id -> how far its mission sweeps its strip


def plan_survey(scenario, candidates: list[Candidate], *, split: str, turn_rate_dps: float, lead_in_km: float,
                loiter_radius_m: float, max_items: int, swept=None) -> SurveyOrders | None:
    """The team, its lanes and every candidate's mission; with ``swept`` (the area swept so
    far), of what is left of the region (None: nothing is)."""
    spec = scenario.surveillance
    sv = tuple(c.survey_vehicle() for c in candidates)
    entry = {c.id: c.position_km for c in candidates}
    flown = FlownRoutes(turn_rate_dps=turn_rate_dps, lead_in_km=lead_in_km)
    if swept is None:
        chosen, other = choose_team(spec.polygon_km, sv, alpha=spec.alpha, split=split, entry_km=entry)
        if chosen.split is Split.BALANCED and len(chosen.members) > 1:
            chosen = balance_flown(chosen, spec.polygon, [v for v in sv if v.id in chosen.members],
                                   frame=lane_frame(spec.polygon), entry_km=entry, flown=flown)
    else:
        again = plan_remainder(spec.polygon, swept, sv, alpha=spec.alpha, split=split, entry_km=entry, flown=flown)
        if again is None:
            return None
        chosen, other = again.chosen, again.other
    by_id = {c.id: c for c in candidates}
    missions, last, progress = {}, {}, {}
    for vs in chosen.vehicles:
        c = by_id[vs.id]
        if len(vs.waypoints_km) < 2:  # nothing of the remainder in its strip
            continue
        items = lane_items(vs.waypoints_km, origin=scenario.origin, altitude_rel_m=c.altitude_rel_m, v_mps=vs.v_mps,
                           turn_rate_dps=turn_rate_dps, lead_in_km=lead_in_km, loiter_radius_m=loiter_radius_m,
                           max_items=max_items)
        missions[c.sysid] = items
        last[c.id] = len(items) - 2  # the last lane waypoint (a loiter follows)
        progress[c.id] = lane_progress(items, vs.waypoints_km, origin=scenario.origin)
    for c in candidates:
        if c.id not in last:  # not in the team, or nothing left in its strip: holds at the region
            missions[c.sysid] = region_items(region_waypoint_km(c.position_km, spec.polygon, c.base_km),
                                             origin=scenario.origin, altitude_rel_m=c.altitude_rel_m,
                                             v_min_mps=c.v_min_mps, v_max_mps=c.v_max_mps,
                                             loiter_radius_m=loiter_radius_m)
    return SurveyOrders(chosen, other, sv, missions, last, progress)
