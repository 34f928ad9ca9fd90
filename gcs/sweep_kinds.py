"""One run of each kind, as the columns of its result row (:mod:`gcs.sweep_columns`).

- :func:`rollout_row`: :func:`planner.rollout.rollout` with the run's perturbations, its random
  generator the run's own; the planner (and its threat graph) is kept for the next run of the
  same radar field, weights and vehicles in the same thread (each thread its own: a Dask worker
  with several threads runs several rollouts at once, and a planner is not shared between them).
- :func:`surveil_row`: eq. 4.1's choice (:func:`planner.surveillance.choose_team`) between the
  whole team and the healthy-only team, each vehicle as the scenario's faults leave it: v_max =
  k x nominal with k the value of its latest actuator fault, sensor range = m x nominal with m
  that of its latest sensor fault (a fault's time does not matter here: the surveillance comes
  after the strike). The region and alpha are the scenario's ``[surveillance]``.
- :func:`mission_row`: :class:`gcs.lockstep.LockstepMission` (the link's losses seeded from the
  run's generator), its :class:`gcs.report.MissionRecord` in columns.

Each is a pure function of its :class:`gcs.sweep_study.RunInputs`.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from gcs.sweep_options import RunKind
from planner.rendezvous import RendezvousPlanner
from planner.rollout import rollout
from planner.scenario import FaultKind, Scenario
from planner.surveillance import SurveyVehicle, choose_team

__all__ = ["team_text", "fault_state", "rollout_row", "surveil_row", "mission_row", "ROWS"]


def team_text(ids) -> str:
    return ",".join(str(int(i)) for i in ids)


@dataclass(frozen=True)
class _Plan:
    """The columns' view of one plan (a planner plan or a mission record's)."""

    t_s: float
    eta_s: float
    arrival_t_s: float
    team_cost: float
    mission_cost: float | None
    reason: str
    team: tuple[int, ...]
    dropped: tuple[int, ...]


def _plan_columns(plans: list[_Plan]) -> dict:
    last = plans[-1]
    dropped: list[int] = []
    for p in plans:
        dropped += [i for i in p.dropped if i not in dropped]
    seq = " > ".join(f"{p.reason}:{team_text(p.team)}" + (f"-{team_text(p.dropped)}" if p.dropped else "")
                     for p in plans)
    return {"plans": len(plans), "decisions": seq, "final_team": team_text(last.team), "dropped": team_text(dropped),
            "final_eta_s": last.eta_s, "final_arrival_t_s": last.arrival_t_s, "final_team_cost": last.team_cost,
            "final_mission_cost": last.mission_cost, "plan_t_s": [p.t_s for p in plans],
            "plan_reason": [p.reason for p in plans], "plan_team": [team_text(p.team) for p in plans],
            "plan_eta_s": [p.eta_s for p in plans], "plan_team_cost": [p.team_cost for p in plans],
            "plan_mission_cost": [p.mission_cost for p in plans]}


_PLANNERS = threading.local()  # per thread: the last few planners, by everything a plan depends on
_PLANNERS_KEPT = 8


def _planner(scenario: Scenario, method) -> RendezvousPlanner:
    """The rendezvous planner of ``scenario`` (its threat graph built once per radar field,
    weights, vehicles and method in this thread; a planner's caches hold pure results only)."""
    kept: dict[tuple, RendezvousPlanner] = _PLANNERS.__dict__.setdefault("by_key", {})
    key = (str(method), scenario.radars_km.tobytes(), scenario.radar_power.tobytes(), scenario.area_km.tobytes(),
           scenario.target_km.tobytes(), scenario.weights, scenario.planner, scenario.vehicles)
    if key not in kept:
        if len(kept) >= _PLANNERS_KEPT:
            kept.pop(next(iter(kept)))
        kept[key] = RendezvousPlanner(scenario, method=method)
    return kept[key]


def rollout_row(inputs) -> dict:
    o = inputs.options
    plans = rollout(inputs.scenario, planner=_planner(inputs.scenario, o.method), rng=inputs.rng,
                    start_jitter_km=o.start_jitter_km,
                    replan_jitter_km=o.replan_jitter_km, fault_jitter_s=o.fault_jitter_s,
                    replan_delay_s=o.replan_delay_s)
    return _plan_columns([_Plan(p.t_s, p.eta_s, p.arrival_t_s, p.team_cost, p.mission_cost, str(p.reason),
                                tuple(p.team), tuple(p.dropped)) for p in plans])


def fault_state(scenario: Scenario) -> dict[int, tuple[float, float]]:
    """Vehicle id -> (k, m) after every fault of the schedule (1.0 where it has none)."""
    state = {v.id: [1.0, 1.0] for v in scenario.vehicles}
    for f in sorted(scenario.faults, key=lambda f: f.t_s):
        state[f.vehicle][0 if f.kind is FaultKind.ACTUATOR else 1] = f.value
    return {vid: (k, m) for vid, (k, m) in state.items()}


def surveil_row(inputs) -> dict:
    sc, o = inputs.scenario, inputs.options
    if sc.surveillance is None:
        raise ValueError("the scenario has no [surveillance] region")
    state = fault_state(sc)
    vehicles = [SurveyVehicle.from_spec(v, k=state[v.id][0], sensor_multiplier=state[v.id][1]) for v in sc.vehicles]
    chosen, other = choose_team(sc.surveillance.polygon_km, vehicles, alpha=sc.surveillance.alpha, split=o.split,
                                speed_rule=o.speed_rule, lanes=False)
    everyone = tuple(v.id for v in vehicles)
    whole, healthy = (chosen, other) if chosen.members == everyone else (other, chosen)
    return {"chosen_team": team_text(chosen.members), "faulty": team_text(v.id for v in vehicles if v.faulty),
            "whole_team_cost": whole.team_cost, "healthy_team_cost": None if healthy is None else healthy.team_cost,
            "chosen_team_cost": chosen.team_cost, "completion_h": chosen.completion_h,
            "survey_ids": [v.id for v in whole.vehicles], "survey_v_mps": [v.v_mps for v in whole.vehicles],
            "survey_cost": [v.cost for v in whole.vehicles], "survey_fuel": [v.fuel for v in whole.vehicles],
            "survey_time_h": [v.time_h for v in whole.vehicles],
            "healthy_survey_cost": None if healthy is None else [v.cost for v in healthy.vehicles]}


def _arrival_columns(record) -> dict:
    arrivals = record.arrivals
    flown = record.plans[-1]["flown_arrival_t_s"] if record.plans else None
    if not arrivals:
        return {"arrived": "", "arrival_spread_s": None, "arrival_first_t_s": None, "arrival_error_s": None,
                "flown_arrival_t_s": flown}
    mean = sum(arrivals.values()) / len(arrivals)
    return {"arrived": team_text(sorted(arrivals)), "arrival_spread_s": record.arrival_spread_s,
            "arrival_first_t_s": min(arrivals.values()), "flown_arrival_t_s": flown,
            "arrival_error_s": None if flown is None else mean - flown}


def mission_row(inputs) -> dict:
    from gcs.lockstep import LockstepMission, LockstepOptions  # the simulator and the core: only for missions
    from gcs.mission_config import MissionConfig

    o = inputs.options
    config = MissionConfig(method=str(o.method), split=str(o.split), survey=o.survey, survey_speedup=o.survey_speedup)
    lock = LockstepOptions(dt_s=o.dt_s, speedup=o.speedup, t_max_s=o.t_max_s, upload_s=o.upload_s,
                           loss_rate=o.loss_rate, seed=int(inputs.rng.integers(2 ** 31)))
    res = LockstepMission(inputs.scenario, config, lock).run()
    rec = res.record
    plans = [_Plan(p["t_s"], p["eta_s"], p["arrival_t_s"], p["team_cost"], p["mission_cost"], p["reason"],
                   tuple(p["team"]), tuple(p["dropped"])) for p in rec.plans]
    row = _plan_columns(plans) if plans else {"plans": 0}
    survey = rec.surveillance
    row.update(_arrival_columns(rec))
    row.update({"succeeded": rec.succeeded, "outcome": rec.outcome, "finished": res.finished,
                "speed_corrections": rec.speed_corrections,
                "max_fault_latency_ms": max(rec.fault_latency_ms, default=None), "messages_lost": res.messages_lost,
                "survey_team": None if survey is None else team_text(survey["members"]),
                "survey_team_cost": None if survey is None else survey["team_cost"],
                "survey_done_t_s": max(rec.survey_finished.values(), default=None),
                "t_end_s": res.t_end_s, "sim_steps": res.steps})
    return row


ROWS = {RunKind.ROLLOUT: rollout_row, RunKind.SURVEIL: surveil_row, RunKind.MISSION: mission_row}
