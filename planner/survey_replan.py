"""Re-planning the surveillance of what is left (thesis Ch. 4 applied to the remaining area).

Chapter 4 chooses the surveillance team once, for the whole region. When a surveyor degrades
(actuator k, sensor m), is lost or comes back during the lane phase, the same choice is made
again over the area still to cover (:func:`planner.coverage.remaining_area`):

- eq. 4.1, J_team = sum_i J_sm_i, for the whole team (the degraded vehicles included) and for
  the healthy-only team, each member's J_sm (eqs. 4.2-4.8) at its least-cost grid velocity over
  its share of the remainder, D_i = A_i / SR_i + W_i (eq. 4.4 for a polygon: A_i its area, W_i
  its across-track extent, SR_i the sensor range the vehicle has *now*); the cheaper team flies
  (on an exact tie, the healthy one), as :func:`planner.surveillance.choose_team`;
- the remainder is cut across the *region's* length (its frame, so the new passes lie along the
  old ones and fill the unswept bands between them) into ``equal`` areas or ``balanced`` ones
  (eqs. 4.4/4.5 equal for all members, :func:`planner.lanes.balanced_cuts`);
- lanes are spaced by each member's current sensor range, starting at the corner nearest the
  vehicle (its current position), and members take the strips in the order of their positions
  along the length (as :func:`planner.surveillance.survey_team`).

:func:`balance_flown` (for ``balanced``): eq. 4.5 leaves out the fixed wing's way of flying the
lanes -- the transit to the first pass, the lead-in of 2 R before each pass and the turn of
about pi R after it (R = v / omega, :func:`planner.lanes.fixed_wing_route`). These take every
member about the same time per pass (R / v = 1 / omega), while eq. 4.4's turn term W / v does
not, so strips balanced by eq. 4.5 finish some seconds apart. :func:`balance_flown` moves the
cuts (Newton steps on each strip's flown time, the best of a few iterations kept) until the
routes as flown -- transit from the vehicle's position plus the fixed-wing route, at the chosen
speed -- take the same time. The team's costs stay those of eq. 4.1 (the choice is the thesis's).

Passes over the remainder (:func:`remainder_passes`) are those of :func:`planner.lanes.generate_passes`
with two changes that matter to a fixed wing: the pieces of one row are flown as one pass when
they are less than :data:`MERGE_GAP_KM` apart (what the others swept across a band, e.g. a turn
through the region, would otherwise cost two lead-ins and a turn per piece), and a band meeting
less than ``sliver_km`` of the remainder across is not flown.

Deviations: a strip of the remainder narrower than one lane gets one pass down its middle (a
band of width SR - 2 m left of a pass is one pass, not an error); pieces of the remainder
narrower than ``sliver_km`` (default a fifth of the smallest sensor range) are not re-flown.

Examples
--------
>>> from shapely.geometry import box
>>> from planner.surveillance import SurveyVehicle
>>> team = [SurveyVehicle(1, 89, 220, 50, 220, 100), SurveyVehicle(2, 89, 220, 100, 220, 100)]
>>> plan = plan_remainder(box(0, 0, 4, 1), box(0, 0, 4, 0.5), team, alpha=0.5,
...                       entry_km={1: (0, 0), 2: (4, 1)})
>>> plan.chosen.members, round(plan.coverage, 3)
((2,), 0.5)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

from planner import lanes as _lanes
from planner import overlay
from planner.coverage import coverage_fraction, remaining_area
from planner.lanes import LaneFrame, Split
from planner.surveillance import (SpeedRule, SurveyVehicle, TeamSurvey, VehicleSurvey, choose_speed, fuel_cost,
                                  healthy_members, mission_time_h, sm_cost)

__all__ = ["FlownRoutes", "RemainderPlan", "remainder_team", "remainder_passes", "plan_remainder", "balance_flown",
           "flown_time_s", "MERGE_GAP_KM"]

_S_PER_H = 3600.0
BALANCE_ITERATIONS = 12
BALANCE_TOLERANCE = 1e-3  # relative spread of the flown times at which the cuts are good enough


@dataclass(frozen=True)
class FlownRoutes:
    """How lanes become a fixed-wing route (:func:`planner.lanes.fixed_wing_route`): the turn rate
    the vehicles fly (R = v / omega), the least lead-in before each pass (at least 2 R is used),
    the points on each turn arc."""

    turn_rate_dps: float = 18.0
    lead_in_km: float = 0.5
    arc_points: int = 4

    def turn_radius_km(self, v_mps: float) -> float:
        return float(v_mps) / math.radians(self.turn_rate_dps) / 1000.0

    def route_km(self, lane_waypoints_km: np.ndarray, v_mps: float) -> np.ndarray:
        r = self.turn_radius_km(v_mps)
        return _lanes.fixed_wing_route(lane_waypoints_km, turn_radius_km=r, lead_km=max(self.lead_in_km, 2 * r),
                                       arc_points=self.arc_points)


@dataclass(frozen=True)
class RemainderPlan:
    """A re-plan of the remainder: the team flown and its alternative (eq. 4.1), the area left
    (km, local frame) and the share of the region swept when it was planned."""

    chosen: TeamSurvey
    other: TeamSurvey | None
    remaining: Polygon | MultiPolygon
    coverage: float


def _order(vs: tuple[SurveyVehicle, ...], frame: LaneFrame, entry_km) -> tuple[SurveyVehicle, ...]:
    """Members in the order of their positions along the length (all known), else as given."""
    if entry_km is None or not all(entry_km.get(v.id) is not None for v in vs):
        return vs
    pts = np.asarray([entry_km[v.id] for v in vs], dtype=float).reshape(len(vs), 2)
    if not np.all(np.isfinite(pts)):
        raise ValueError("entry_km: expected one finite (x, y) km position per vehicle")
    along = frame.to_aligned(pts)[:, 0]
    return tuple(vs[i] for i in np.argsort(along, kind="stable"))


def _cuts(aligned, vs, split: Split, speeds_mps=None) -> np.ndarray:
    if split is Split.EQUAL or len(vs) == 1:
        return _lanes.equal_cuts(aligned, len(vs))
    kmph = [v * _S_PER_H / 1000.0 for v in speeds_mps]
    try:
        return _lanes.balanced_cuts(aligned, kmph, [v.sensor_range_km for v in vs])
    except ValueError:  # a member too slow for a strip of its own: equal areas
        return _lanes.equal_cuts(aligned, len(vs))


#: pieces of one pass row closer than this are flown as one pass (leaving the row and coming back
#: costs a fixed wing two lead-ins of 2 R and a turn: more than flying over the swept gap)
MERGE_GAP_KM = 3.0


def remainder_passes(strip_aligned, sensor_range_km: float, *, sliver_km: float) -> np.ndarray:
    """(M, 2, 2) passes over a strip of the remainder (aligned frame, sorted by (y, x)): as
    :func:`planner.lanes.generate_passes`, except that the part of the remainder a swath band
    meets must be at least ``sliver_km`` across (a remainder band a few metres off the pass grid
    leaves a sliver in the next band, not worth a pass), and the pieces of one row closer than
    :data:`MERGE_GAP_KM` are one pass. A strip narrower than one lane gets one pass."""
    if strip_aligned.is_empty or strip_aligned.area <= 0:
        return np.zeros((0, 2, 2))
    x0, y0, x1, y1 = strip_aligned.bounds
    sr = min(sensor_range_km, y1 - y0)
    ys = _lanes.pass_offsets_km(y0, y1, sr)
    bands = shapely.box(x0 - 1.0, ys - sr / 2, x1 + 1.0, ys + sr / 2)
    pieces = overlay.intersection(strip_aligned, bands)
    rows = []
    for y, piece in zip(ys, pieces):
        parts = [p for p in shapely.get_parts(piece) if p.area > 0]
        b = [shapely.bounds(p) for p in parts if shapely.bounds(p)[3] - shapely.bounds(p)[1] >= sliver_km]
        if not b:
            continue
        spans = sorted((float(q[0]), float(q[2])) for q in b)
        merged = [list(spans[0])]
        for lo, hi in spans[1:]:
            if lo - merged[-1][1] <= MERGE_GAP_KM:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        rows += [[[lo, y], [hi, y]] for lo, hi in merged]
    return np.asarray(rows, dtype=float).reshape(-1, 2, 2)


def _lanes_of(strip: _lanes.Strip, v: SurveyVehicle, frame: LaneFrame, entry, sliver_km: float = 0.0):
    """The boustrophedon route over ``strip`` (start corner as :func:`planner.lanes.plan_lanes`)."""
    passes = remainder_passes(strip.aligned, v.sensor_range_km, sliver_km=sliver_km)
    if passes.shape[0] == 0:
        return _lanes.LanePlan(np.zeros((0, 2, 2)), np.zeros((0, 2)), 0.0, v.sensor_range_km)
    p0 = None if entry is None else frame.to_aligned(np.asarray(entry, dtype=float).reshape(1, 2))[0]
    best = None
    for from_top in (False, True):
        for first_reverse in (False, True):
            w = _lanes.order_passes(passes, from_top=from_top, first_reverse=first_reverse)
            score = _lanes.route_length_km(w) + (0.0 if p0 is None else float(np.hypot(*(w[0] - p0))))
            if best is None or score < best[0] - 1e-12:
                best = (score, w)
    w = frame.from_aligned(best[1])
    return _lanes.LanePlan(w.reshape(-1, 2, 2), w, _lanes.route_length_km(best[1]), v.sensor_range_km)


def remainder_team(remaining, vehicles: Sequence[SurveyVehicle], *, frame: LaneFrame, alpha: float,
                   split: Split | str = Split.EQUAL, speed_rule: SpeedRule | str = SpeedRule.LEAST,
                   entry_km: Mapping[int, Sequence[float] | None] | None = None, lanes: bool = True,
                   sliver_km: float = 0.0) -> TeamSurvey:
    """The surveillance of ``remaining`` (km, local frame; any polygon or multipolygon) by all
    ``vehicles``, cut across the length of ``frame`` (see the module doc). ``members`` and
    ``vehicles`` keep the input order."""
    given = tuple(vehicles)
    if not given:
        raise ValueError("remainder_team: expected at least one vehicle")
    split = Split.parse(split, name="split")
    speed_rule = SpeedRule.parse(speed_rule, name="speed_rule")
    rest = _lanes.as_region(remaining)
    vs = _order(given, frame, entry_km)
    aligned = frame.geom_to_aligned(rest)
    strips = _lanes.cut_strips(rest, frame, _lanes.equal_cuts(aligned, len(vs)))
    dist = [_distance(s, v) for s, v in zip(strips, vs)]
    choices = [choose_speed(v, d, alpha, speed_rule=speed_rule) for v, d in zip(vs, dist)]
    if split is Split.BALANCED and len(vs) > 1:
        strips = _lanes.cut_strips(rest, frame, _cuts(aligned, vs, split, [c.v_mps for c in choices]))
        dist = [_distance(s, v) for s, v in zip(strips, vs)]
    out = {}
    for s, v, d, c in zip(strips, vs, dist, choices):
        if lanes and s.area_km2 > 0:
            plan = _lanes_of(s, v, frame, None if entry_km is None else entry_km.get(v.id), sliver_km)
            wps, lane_km = plan.waypoints_km, plan.length_km
        else:
            wps, lane_km = np.zeros((0, 2)), float("nan")
        out[v.id] = VehicleSurvey(
            id=v.id, v_mps=c.v_mps, cost=float(sm_cost(c.v_mps, d, alpha, c.beta)) if d > 0 else 0.0,
            fuel=float(fuel_cost(c.v_mps, d)), time_h=float(mission_time_h(c.v_mps, d)),
            strip_length_km=s.length_km, distance_km=d, strip_km=s.ring_km, waypoints_km=wps, lane_km=lane_km,
            beta=c.beta, sensor_range_m=float(v.sensor_range_m))
    rows = [out[v.id] for v in given]
    return TeamSurvey(members=tuple(v.id for v in given), split=split, alpha=float(alpha),
                      team_cost=float(sum(x.cost for x in rows)), completion_h=float(max(x.time_h for x in rows)),
                      vehicles=tuple(rows), angle_rad=frame.angle_rad)


def _distance(strip: _lanes.Strip, v: SurveyVehicle) -> float:
    """Eq. 4.4 over a strip of the remainder (A / SR + W); a strip narrower than one lane is one pass."""
    if strip.area_km2 <= 0:
        return 1e-9  # nothing of the remainder in this strip: no distance (choose_speed needs > 0)
    if strip.width_km < v.sensor_range_km:
        return strip.area_km2 / strip.width_km + strip.width_km
    return _lanes.strip_distance_km(strip.area_km2, strip.width_km, v.sensor_range_km)


def plan_remainder(region, swept, vehicles: Sequence[SurveyVehicle], *, alpha: float,
                   split: Split | str = Split.EQUAL, speed_rule: SpeedRule | str = SpeedRule.LEAST,
                   entry_km: Mapping[int, Sequence[float] | None] | None = None, sliver_km: float | None = None,
                   flown: FlownRoutes | None = None) -> RemainderPlan | None:
    """Eq. 4.1 over what ``swept`` leaves of ``region``: the whole team of ``vehicles`` against
    the healthy-only team (None when nothing is left). With ``flown`` and ``balanced``, the
    chosen team's cuts are moved so that its routes as flown end together (:func:`balance_flown`)."""
    vs = tuple(vehicles)
    if not vs:
        raise ValueError("plan_remainder: expected at least one vehicle")
    region = _lanes.as_region(region)
    frame = _lanes.lane_frame(region)
    if sliver_km is None:
        sliver_km = 0.2 * min(v.sensor_range_km for v in vs)
    rest = remaining_area(region, swept, sliver_km=sliver_km)
    if rest.is_empty or rest.area <= 1e-9 * region.area:
        return None
    kw = dict(frame=frame, alpha=alpha, split=split, speed_rule=speed_rule, entry_km=entry_km, sliver_km=sliver_km)
    whole = remainder_team(rest, vs, lanes=False, **kw)
    healthy = healthy_members(vs)
    other = None
    chosen_vs = vs
    if healthy and len(healthy) < len(vs):
        part = remainder_team(rest, healthy, lanes=False, **kw)
        chosen_vs, other = (healthy, whole) if part.team_cost <= whole.team_cost else (vs, part)
    chosen = remainder_team(rest, chosen_vs, **kw)
    if flown is not None and chosen.split is Split.BALANCED and len(chosen.members) > 1:
        chosen = balance_flown(chosen, rest, chosen_vs, frame=frame, entry_km=entry_km, flown=flown,
                               sliver_km=sliver_km)
    return RemainderPlan(chosen, other, rest, coverage_fraction(region, swept))


def flown_time_s(waypoints_km: np.ndarray, v_mps: float, entry_km, flown: FlownRoutes) -> float:
    """Seconds to fly lanes ``waypoints_km`` as a fixed-wing route at ``v_mps``, from ``entry_km``
    (straight to the route's first point; None: from there)."""
    w = np.asarray(waypoints_km, dtype=float)
    if len(w) == 0:
        return 0.0
    route = flown.route_km(w, v_mps)
    km = _lanes.route_length_km(route)
    if entry_km is not None:
        km += float(np.hypot(*(route[0] - np.asarray(entry_km, dtype=float))))
    return 1000.0 * km / v_mps


def balance_flown(team: TeamSurvey, remaining, vehicles: Sequence[SurveyVehicle], *, frame: LaneFrame,
                  entry_km: Mapping[int, Sequence[float] | None] | None, flown: FlownRoutes,
                  sliver_km: float = 0.0) -> TeamSurvey:
    """``team`` with its cuts moved so that the members' routes as flown take the same time (see
    the module doc); speeds, costs and the choice are unchanged."""
    rest = _lanes.as_region(remaining)
    by_id = {v.id: v for v in vehicles}
    vs = _order(tuple(by_id[i] for i in team.members), frame, entry_km)
    rows = {x.id: x for x in team.vehicles}
    speed = [rows[v.id].v_mps for v in vs]
    entry = [None if entry_km is None else entry_km.get(v.id) for v in vs]
    aligned = frame.geom_to_aligned(rest)

    def times(cuts):
        strips = _lanes.cut_strips(rest, frame, cuts)
        plans = [_lanes_of(s, v, frame, e, sliver_km) if s.area_km2 > 0 else None
                 for s, v, e in zip(strips, vs, entry)]
        t = [0.0 if p is None else flown_time_s(p.waypoints_km, sp, e, flown)
             for p, sp, e in zip(plans, speed, entry)]
        return np.asarray(t), strips, plans

    cuts = _cuts(aligned, vs, Split.BALANCED, speed)
    best = None
    for _ in range(BALANCE_ITERATIONS):
        t, strips, plans = times(cuts)
        spread = float(t.max() - t.min()) / max(float(t.mean()), 1e-9)
        if best is None or spread < best[0]:
            best = (spread, strips, plans)
        if spread < BALANCE_TOLERANCE:
            break
        lengths = np.diff(cuts)
        slopes = []
        for i in range(len(vs)):  # seconds per km of strip, at its own start
            d = max(0.02 * lengths[i], 1e-4)
            lo, hi = cuts[i], cuts[i + 1]
            probe = np.array([lo, hi + d] if i < len(vs) - 1 else [lo - d, hi])
            (tp,) = _probe(rest, frame, probe, vs[i], speed[i], entry[i], flown, sliver_km)
            slopes.append(max((tp - t[i]) / d, 1e-6))
        slopes = np.asarray(slopes)
        target = float(np.sum(t / slopes) / np.sum(1.0 / slopes))
        new = np.maximum(lengths + (target - t) / slopes, 0.02 * lengths)
        new *= (cuts[-1] - cuts[0]) / new.sum()
        cuts = np.concatenate([[cuts[0]], cuts[0] + np.cumsum(new)])
    _, strips, plans = best
    out = dict(rows)
    for s, v, p in zip(strips, vs, plans):
        wps = np.zeros((0, 2)) if p is None else p.waypoints_km
        out[v.id] = dataclasses.replace(rows[v.id], strip_km=s.ring_km, strip_length_km=s.length_km,
                                        waypoints_km=wps, lane_km=0.0 if p is None else p.length_km)
    return dataclasses.replace(team, vehicles=tuple(out[i] for i in team.members))


def _probe(rest, frame, cuts, v, v_mps, entry, flown, sliver_km) -> tuple[float]:
    (s,) = _lanes.cut_strips(rest, frame, cuts)
    if s.area_km2 <= 0:
        return (0.0,)
    return (flown_time_s(_lanes_of(s, v, frame, entry, sliver_km).waypoints_km, v_mps, entry, flown),)
