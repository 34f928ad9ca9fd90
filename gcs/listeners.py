"""What the flight executive tells its listeners: typed records, one per kind of news.

The mission driver (:mod:`gcs.executive`) emits these to every listener it was given (the
console, the viewer feed, a test); a listener is any callable taking one record. Listeners
never reach back into the executive: everything they show is in the record.

- :class:`EventLogged`: one line of the mission's event log (also in the report).
- :class:`PlanMade`: a strike plan was made (initial or re-plan), with the way each vehicle
  dropped from the team takes to the border region.
- :class:`SurveyPlanMade`: the surveillance team was chosen (thesis eq. 4.1).
- :class:`SurveyCoverage`: the share of the border region swept so far and the outline of what is left.
- :class:`ThreatFound`: a vehicle found a pop-up radar; the team plans with it from now on.
- :class:`EgressPlanned`: the egress paths of the vehicles sent home so far.
- :class:`StatusTick`: the fleet as the GCS sees it, once per control period.
- :class:`MissionEnded`: the run is over; the record is final.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping, Union

import numpy as np

from gcs.phases import Phase
from gcs.report import MissionRecord
from planner.rendezvous import RendezvousPlan
from planner.surveillance import SurveyVehicle, TeamSurvey

__all__ = ["EventLogged", "PlanMade", "SurveyPlanMade", "SurveyCoverage", "ThreatFound", "EgressPlanned", "VehicleStatus", "StatusTick", "MissionEnded",
           "News", "Listener"]


@dataclass(frozen=True)
class EventLogged:
    t_s: float | None  # mission time, or None before the mission clock starts
    text: str


@dataclass(frozen=True, eq=False)
class PlanMade:
    plan: RendezvousPlan
    plan_ms: float  # planning time (wall)
    region_legs_km: Mapping[int, np.ndarray] = field(default_factory=dict)  # dropped id -> (2, 2) from, to


@dataclass(frozen=True, eq=False)
class SurveyPlanMade:
    chosen: TeamSurvey
    other: TeamSurvey | None  # the alternative team of eq. 4.1 (None: no faulty vehicle)
    vehicles: tuple[SurveyVehicle, ...]  # every vehicle available, as planned for
    region_km: np.ndarray  # (N, 2) polygon
    split: str


@dataclass(frozen=True, eq=False)
class SurveyCoverage:
    t_s: float | None  # mission time
    fraction: float  # share (0..1) of the region swept
    remaining_km: tuple[np.ndarray, ...]  # (K, 2) closed rings (boundaries and holes) of what is left to sweep


@dataclass(frozen=True)
class ThreatFound:
    t_s: float | None  # mission time the vehicle found it
    vehicle_id: int
    position_km: tuple[float, float]
    range_km: float  # its exposure range
    radars_km: np.ndarray  # every radar the planner knows now, this one included
    graph: object = None  # the planner's new threat graph (planner.threat_graph.ThreatGraph)


@dataclass(frozen=True, eq=False)
class EgressPlanned:
    paths_km: Mapping[int, np.ndarray]  # vehicle id -> (P, 2) egress path, its position first, its base last


@dataclass(frozen=True)
class VehicleStatus:
    id: int
    phase: Phase
    x_km: float | None
    y_km: float | None
    altitude_rel_m: float  # above home (MAV_FRAME_GLOBAL_RELATIVE_ALT)
    heading_rad: float | None  # psi: counter-clockwise from east
    airspeed_mps: float | None
    cost: float | None  # the plan's cost of its assignment (None: not in the team)
    v_min_mps: float
    v_max_mps: float
    coverage: float | None = None  # fraction of its surveillance strip swept (None: not surveying)
    v_max_nominal_mps: float | None = None  # healthy v_max (k = v_max / this, unless v_max is at v_min)
    sensor_range_m: float | None = None
    sensor_nominal_m: float | None = None


@dataclass(frozen=True)
class StatusTick:
    mission_time_s: float
    speedup: float | None  # simulators' SIM_SPEEDUP as last set (None: unknown)
    paused: bool
    team: tuple[int, ...]
    arrival_t_s: float | None  # mission time the strike team flies to arrive at (None: no plan)
    vehicles: tuple[VehicleStatus, ...]


@dataclass(frozen=True, eq=False)
class MissionEnded:
    record: MissionRecord
    succeeded: bool


News = Union[EventLogged, PlanMade, SurveyPlanMade, SurveyCoverage, ThreatFound, EgressPlanned, StatusTick, MissionEnded]
Listener = Callable[[News], None]
