"""The mission record: what the flight executive decided and measured (`uavcoord demo --report`, `uavcoord run --report`).

JSON keys: ``outcome`` ({succeeded, why}), ``plans`` (each: t_s, reason, team, eta_s, team_cost, vehicles
[{id, v_mps, cost, path_km, offset_s, arrival_t_s, constraint}], timing {mode, order, intervals_s,
windows_s}, plus arrival_t_s (T_S when sequenced), mission_cost, dropped, the situation it was
planned from and the planning time), ``faults`` ([{t_s, vehicle, kind, value, source, value_std,
detected_at_s}]: kind "actuator" (value k) or "sensor" (value m), source "reported" (the
vehicle's parameters) or "detected" (its telemetry; value_std, detected_at_s)), ``repairs``
([{t_s, vehicle, kind, value}]: a limit back at its nominal value, value the k or m it has
again, ~1; never in ``faults``), ``arrivals`` ({vehicle id: t_s}), ``planned_arrivals``
({vehicle id: the time it flew to: the team's, or T_S + its offset with tight / loose
sequencing}), ``arrival_errors_s`` ({vehicle id: arrival - planned}), ``arrival_spread_s``,
``dropped`` ([ids] dropped from the strike team and not planned back into it after a repair),
``surveillance`` ({members, split, alpha, team_cost, completion_h,
vehicles [...], alternative} of the first surveillance plan, with ``t_s`` its mission time,
``coverage`` [[t_s, fraction of the region swept], ...] over time and ``replans`` [{t_s,
reasons [{reason, vehicle}], coverage, remaining_km2, plan_ms, chosen, alternative}], each team
as the first plan's), ``uploads`` (every mission a vehicle took, in order: {t_s, vehicle, purpose, reason,
home, items}: :meth:`MissionRecord.uploaded`), ``events``, ``upload_latency_ms`` and ``tracks``.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mavwire.faults import FaultKind, FaultSource

from mavwire import MissionItem

__all__ = ["MissionRecord", "upload_row", "item_of_upload_row"]


def _f(x) -> float | None:
    return None if x is None else float(x)


def _num(x: float) -> str:
    """``x`` (a float32 value, as an item holds it) in the fewest digits that give it back as float32."""
    if x.is_integer():
        return str(int(x))
    short = str(np.float32(x))
    return short if float(np.float32(float(short))) == x else repr(x)


def upload_row(it) -> str:
    """A mission item of an upload, compact: "command frame param1 param2 param3 param4 x_degE7 y_degE7 z_m"
    (the float32 values exactly, in the fewest digits; ``autocontinue`` after them unless 1)."""
    row = [str(it.command), str(it.frame), *(_num(float(v)) for v in (it.param1, it.param2, it.param3, it.param4)),
           str(it.x_degE7), str(it.y_degE7), _num(float(it.z_m))]
    return " ".join(row + ([] if it.autocontinue == 1 else [str(it.autocontinue)]))


def item_of_upload_row(seq: int, row: str) -> MissionItem:
    """The :class:`mavwire.MissionItem` of :func:`upload_row` ``row`` at plan seq ``seq``."""
    f = row.split()
    if len(f) not in (9, 10):
        raise ValueError(f"upload item {row!r}: expected 9 or 10 fields")
    return MissionItem(seq=seq, command=int(f[0]), frame=int(f[1]), param1=float(f[2]), param2=float(f[3]),
                       param3=float(f[4]), param4=float(f[5]), x_degE7=int(f[6]), y_degE7=int(f[7]), z_m=float(f[8]),
                       autocontinue=int(f[9]) if len(f) == 10 else 1)


def _survey_team(t) -> dict:
    """A :class:`planner.surveillance.TeamSurvey` as the report holds it."""
    return {"members": list(t.members), "split": t.split, "alpha": t.alpha, "team_cost": t.team_cost,
            "completion_h": t.completion_h,
            "vehicles": [{"id": v.id, "v_mps": v.v_mps, "cost": v.cost, "fuel": v.fuel,
                          "time_h": v.time_h, "strip_length_km": v.strip_length_km,
                          "distance_km": v.distance_km, "lane_km": v.lane_km,
                          "sensor_range_m": v.sensor_range_m,
                          "strip_km": np.nan_to_num(np.asarray(v.strip_km), nan=-1e9).tolist(),
                          "waypoints_km": np.asarray(v.waypoints_km).tolist()} for v in t.vehicles]}


@dataclass
class MissionRecord:
    scenario: str
    method: str
    plans: list[dict] = field(default_factory=list)
    faults: list[dict] = field(default_factory=list)
    repairs: list[dict] = field(default_factory=list)  # limits back at nominal (not faults)
    arrivals: dict[int, float] = field(default_factory=dict)
    planned_arrivals: dict[int, float] = field(default_factory=dict)  # each vehicle's time as flown to
    dropped: list[int] = field(default_factory=list)
    surveillance: dict | None = None
    survey_finished: dict[int, float] = field(default_factory=dict)
    events: list[dict] = field(default_factory=list)
    links: list[dict] = field(default_factory=list)
    upload_latency_ms: list[dict] = field(default_factory=list)
    fault_latency_ms: list[float] = field(default_factory=list)  # fault PARAM_VALUE -> new missions ACKed
    speed_corrections: int = 0
    start_uncertainty_s: float = 0.0  # half the mission-start round trip, vehicle clock
    tracks: dict[int, list] = field(default_factory=dict)
    link_stats: dict = field(default_factory=dict)
    mission_zero_boot_s: dict[int, float] = field(default_factory=dict)  # each vehicle's clock at its start
    missions: dict[int, list] = field(default_factory=dict)  # the mission in force per vehicle, as item rows
    threats: list[dict] = field(default_factory=list)  # pop-up radars found in flight
    probes: list[dict] = field(default_factory=list)  # strike members flown at v_max to measure it
    egress: dict[int, list] = field(default_factory=dict)  # per vehicle, every egress path it was sent (last flown)
    uploads: list[dict] = field(default_factory=list)  # every mission a vehicle took, in order (uploaded())
    succeeded: bool | None = None  # None: the run did not end (yet)
    outcome: str = ""  # why it ended: "mission complete", or what failed

    @classmethod
    def from_json(cls, d: dict) -> "MissionRecord":
        """A record as a report holds it (to go on with it: ``uavcoord run --resume``)."""
        ints = lambda m: {int(k): v for k, v in (m or {}).items()}  # noqa: E731
        sur = dict(d["surveillance"]) if d.get("surveillance") else None
        finished = ints(sur.pop("finished_t_s", {})) if sur else {}
        out = d.get("outcome") or {}
        return cls(scenario=d["scenario"], method=d["method"], plans=list(d["plans"]), faults=list(d["faults"]),
                   repairs=list(d.get("repairs") or []),
                   arrivals=ints(d["arrivals"]), planned_arrivals=ints(d.get("planned_arrivals")),
                   dropped=list(d["dropped"]), surveillance=sur,
                   survey_finished=finished, events=list(d["events"]), links=list(d["links"]),
                   upload_latency_ms=list(d["upload_latency_ms"]), fault_latency_ms=list(d["fault_latency_ms"]),
                   speed_corrections=int(d["speed_corrections"]), start_uncertainty_s=float(d["start_uncertainty_s"]),
                   tracks={int(k): [tuple(p) for p in v] for k, v in d["tracks"].items()},
                   link_stats=dict(d["link_stats"]), mission_zero_boot_s=ints(d.get("mission_zero_boot_s")),
                   missions=ints(d.get("missions")), succeeded=out.get("succeeded"), outcome=out.get("why", ""),
                   threats=list(d.get("threats") or []), egress=ints(d.get("egress")),
                   probes=list(d.get("probes") or []), uploads=list(d.get("uploads") or []))

    def finish(self, succeeded: bool, why: str) -> None:
        self.succeeded, self.outcome = bool(succeeded), why

    def event(self, t_s, text: str) -> None:
        self.events.append({"t_s": _f(t_s), "text": text})

    def add_plan(self, plan, *, plan_ms: float) -> None:
        self.plans.append({
            "t_s": plan.t_s, "reason": str(plan.reason), "method": str(plan.method), "team": list(plan.team),
            "eta_s": plan.eta_s, "arrival_t_s": plan.arrival_t_s, "team_cost": plan.team_cost,
            "mission_cost": plan.mission_cost, "dropped": list(plan.dropped),
            "team_windows_s": [list(w) for w in plan.team_windows_s],
            "vehicles": [{"id": a.id, "v_mps": a.v_mps, "cost": a.cost, "path_km": a.path_km,
                          "offset_s": a.offset_s, "arrival_t_s": plan.arrival_t_s + a.offset_s,
                          "constraint": plan.timing.constraint(a.id),
                          "waypoints_km": np.asarray(a.waypoints_km).tolist()} for a in plan.assignments],
            "timing": {"mode": str(plan.timing.mode), "order": list(plan.timing.order),
                       "intervals_s": list(plan.timing.intervals_s), "windows_s": list(plan.timing.windows_s)},
            "candidates": [{"members": list(c.members), "windows_s": [list(w) for w in c.windows_s],
                            "eta_team_s": c.eta_team_s, "team_cost": c.team_cost,
                            "eta_mission_s": c.eta_mission_s, "mission_cost": c.mission_cost}
                           for c in plan.candidates],
            "situation": [{"id": s.id, "position_km": list(s.position_km), "v_min_mps": s.v_min_mps,
                           "v_max_mps": s.v_max_mps} for s in plan.situation],
            "plan_ms": plan_ms, "flown_arrival_t_s": plan.arrival_t_s,
        })

    def flown_arrival(self, t_s: float) -> None:
        """The executive aims at a later arrival than the last plan's (turn losses)."""
        if self.plans:
            self.plans[-1]["flown_arrival_t_s"] = float(t_s)

    def drop(self, vid: int) -> None:
        if vid not in self.dropped:
            self.dropped.append(vid)

    def rejoin(self, vid: int) -> None:
        """A dropped vehicle planned back into the strike team (after a repair)."""
        if vid in self.dropped:
            self.dropped.remove(vid)

    def fault(self, t_s, vid: int, kind: FaultKind, value: float, *, source: FaultSource = FaultSource.REPORTED,
              value_std: float | None = None, detected_at_s: float | None = None) -> None:
        """A fault: ``source`` reported (the vehicle's parameters) or detected (its telemetry)."""
        self.faults.append({"t_s": _f(t_s), "vehicle": vid, "kind": FaultKind(kind).value, "value": float(value),
                            "source": FaultSource(source).value, "value_std": _f(value_std),
                            "detected_at_s": _f(detected_at_s)})

    def repair(self, t_s, vid: int, kind: FaultKind, value: float) -> None:
        """A repair: vehicle ``vid``'s ``kind`` limit back at nominal (``value``: its k or m now)."""
        self.repairs.append({"t_s": _f(t_s), "vehicle": vid, "kind": FaultKind(kind).value, "value": float(value)})

    def probe(self, vid: int, t_s: float, end_t_s: float, v_mps: float, outcome: str) -> None:
        """Vehicle ``vid`` flown at ``v_mps`` (its v_max) from ``t_s`` to ``end_t_s`` to measure its limit."""
        self.probes.append({"vehicle": vid, "t_s": _f(t_s), "end_t_s": _f(end_t_s), "v_mps": float(v_mps),
                            "outcome": outcome})

    def threat(self, t_s, vid: int, position_km, range_km: float) -> None:
        """A pop-up radar vehicle ``vid`` found at mission time ``t_s``."""
        self.threats.append({"t_s": _f(t_s), "vehicle": vid, "position_km": [float(v) for v in position_km],
                             "range_km": float(range_km)})

    def egress_path(self, vid: int, t_s, why: str, path) -> None:
        """A vehicle sent home by a :class:`planner.egress.EgressPath`."""
        self.egress.setdefault(vid, []).append({
            "t_s": _f(t_s), "why": why, "v_mps": path.v_mps, "path_km": path.length_km, "exposure": path.exposure,
            "home_km": list(path.home_km), "waypoints_km": np.asarray(path.waypoints_km).tolist()})

    def arrival(self, vid: int, t_s, *, planned_t_s=None) -> None:
        self.arrivals[vid] = float(t_s)
        if planned_t_s is not None:
            self.planned_arrivals[vid] = float(planned_t_s)

    def link_event(self, vid: int, what: str, t_s) -> None:
        self.links.append({"vehicle": vid, "event": what, "t_s": _f(t_s)})

    def uploaded(self, vid: int, t_s, purpose: str, reason, items, *, home=None) -> None:
        """Vehicle ``vid`` took ``items`` (plan items, as sent) asked for at mission time ``t_s``:
        ``purpose`` strike / survey / region / egress, ``reason`` the strike plan's (initial, fault,
        ...; None for the others), ``home`` (lat_degE7, lon_degE7, alt_m) the home it flies from
        (its base). Each item is one line of text, :func:`upload_row`."""
        self.uploads.append({"t_s": _f(t_s), "vehicle": int(vid), "purpose": str(purpose),
                             "reason": None if reason is None else str(reason),
                             "home": None if home is None else [int(home[0]), int(home[1]), float(home[2])],
                             "items": [upload_row(it) for it in items]})

    def upload_latency(self, reason: str, ms: float) -> None:
        self.upload_latency_ms.append({"reason": reason, "ms": ms})

    def survey_done(self, vid: int, t_s) -> None:
        self.survey_finished[vid] = float(t_s)

    def surveillance_plan(self, chosen, other, *, plan_ms: float) -> None:
        self.surveillance = _survey_team(chosen)
        self.surveillance["alternative"] = None if other is None else _survey_team(other)
        self.surveillance["plan_ms"] = plan_ms
        self.surveillance["coverage"], self.surveillance["replans"] = [], []

    def survey_coverage(self, t_s, fraction: float) -> None:
        """The share of the surveillance region swept at mission time ``t_s``."""
        if self.surveillance is not None:
            self.surveillance.setdefault("coverage", []).append([_f(t_s), float(fraction)])

    def survey_replan(self, t_s, reasons, chosen, other, *, coverage: float, remaining_km2: float,
                      plan_ms: float) -> None:
        """A re-plan of what was left of the region (``chosen`` None: nothing was)."""
        if self.surveillance is None:
            return
        self.surveillance.setdefault("replans", []).append({
            "t_s": _f(t_s), "reasons": [{"reason": str(r), "vehicle": v} for r, v in reasons],
            "coverage": float(coverage), "remaining_km2": float(remaining_km2), "plan_ms": float(plan_ms),
            "chosen": None if chosen is None else _survey_team(chosen),
            "alternative": None if other is None else _survey_team(other)})

    @property
    def arrival_spread_s(self) -> float | None:
        if not self.arrivals:
            return None
        return max(self.arrivals.values()) - min(self.arrivals.values())

    def to_json(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario, "method": self.method,
            "outcome": {"succeeded": self.succeeded, "why": self.outcome}, "plans": self.plans, "faults": self.faults,
            "repairs": self.repairs,
            "arrivals": {str(k): v for k, v in sorted(self.arrivals.items())},
            "arrival_spread_s": self.arrival_spread_s, "dropped": self.dropped,
            "planned_arrivals": {str(k): v for k, v in sorted(self.planned_arrivals.items())},
            "arrival_errors_s": {str(k): self.arrivals[k] - v for k, v in sorted(self.planned_arrivals.items())
                                 if k in self.arrivals},
            "surveillance": None if self.surveillance is None else
            {**self.surveillance, "finished_t_s": {str(k): v for k, v in self.survey_finished.items()}},
            "events": self.events, "links": self.links, "upload_latency_ms": self.upload_latency_ms,
            "fault_latency_ms": self.fault_latency_ms,
            "speed_corrections": self.speed_corrections,
            "start_uncertainty_s": self.start_uncertainty_s, "link_stats": self.link_stats,
            "mission_zero_boot_s": {str(k): v for k, v in sorted(self.mission_zero_boot_s.items())},
            "missions": {str(k): v for k, v in sorted(self.missions.items())},
            "uploads": self.uploads,
            "threats": self.threats, "probes": self.probes, "egress": {str(k): v for k, v in sorted(self.egress.items())},
            "tracks": {str(k): [list(p) for p in v] for k, v in self.tracks.items()},
        }

    def write(self, path: str | Path) -> Path:
        """Atomically: a temporary file beside ``path``, then renamed over it."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
        try:
            tmp.write_text(json.dumps(self.to_json(), indent=1))
            os.replace(tmp, p)
        finally:
            tmp.unlink(missing_ok=True)
        return p

    def print_summary(self, console) -> None:
        """The summary tables on a rich console (:mod:`gcs.report_print`)."""
        from gcs.report_print import print_record

        print_record(self, console)
