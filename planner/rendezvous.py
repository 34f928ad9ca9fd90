"""Rendezvous planner: coordinated strike plan from the vehicles' situation states
(thesis Section 3.3, eqs. 3.12-3.20; SPEC 4.4-4.6).

Per vehicle i with situation state x_i = (current position, target, radar set H) (3.12):
best paths over its current velocity range by the chosen method (:mod:`planner.paths`),
its coordination function (3.16) and arrival set (:mod:`planner.coordination`).  If the
whole team has a common window (3.17) the team ETA minimises the team cost (3.19);
otherwise resource allocation (:mod:`planner.allocation`) picks the largest team with a
window - the one both cheapest and earliest if there is one (flown at its 3.19 optimum),
else the lowest mission cost (3.20, flown at its argmin).
Each engaging vehicle gets the piece active at the ETA: its path and v_i = L_i / ETA (3.15).
A vehicle with a range (``VehicleState.strike_range_km``, :mod:`planner.egress`) keeps only the
pieces whose path fits it; with none left it is dropped (``fuel_short``), as ref. [9]'s
rendezvous manager drops a vehicle that could not get home.
Tight and loose sequencing (scenario ``[timing]``, Section 3.1) choose the sequence start T_S
and each vehicle's own arrival T_i by :mod:`planner.sequencing` (and allocate by
:func:`planner.sequencing.allocate_sequence`); then v_i = L_i / T_i and ``eta_s`` is T_S.

``eta_s`` is the coordination variable: time to go from ``t_s``; ``arrival_t_s`` is the
mission time of the rendezvous.  The threat graph is built once per planner (radar set);
a re-plan only joins the new start positions (:meth:`ThreatGraph.join`).  Each plan records
why it was made (:class:`PlanReason`); ``uavcoord plan --json`` is built from it by
:func:`gcs.plan_json.plan_to_json`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from planner.allocation import AllocationRule, DecidedBy, TeamSearch, allocate, evaluate_team
from planner.choices import Choice
from planner.coordination import CoordinationFunction, active_pieces, team_window
from planner.errors import NoTeamError, StartAtTargetError
from planner.paths import (PathInfo, PathMethod, ShortestPathSolver, TreeSolver, envelope_candidates, exact_bands_many,
                           path_cost, thesis_bands, thesis_bands_floyd_warshall)
from planner.scenario import Scenario
from planner.sequencing import Sequence, allocate_sequence, evaluate_sequence_team
from planner.timing import TimingSpec
from planner.threat_graph import ThreatGraph, build_threat_graph

__all__ = ["PlanReason", "VehicleState", "Band", "Assignment", "TeamCandidate", "RendezvousPlan",
           "RendezvousPlanner"]


class PlanReason(Choice):
    """Why a plan was made: the first plan, or the event that made the team re-plan."""

    INITIAL = "initial"  # healthy team at the bases (Section 3.4.1)
    FAULT = "fault"  # actuator loss of effectiveness changed a member's v_max (Section 3.4.2)
    LINK_LOSS = "link-loss"  # a member's telemetry went silent: planned without it
    LINK_REGAINED = "link-regained"  # it came back: planned with it again
    BEHIND_SCHEDULE = "behind-schedule"  # a member cannot make the planned arrival any more
    RESUMED = "resumed"  # a restarted GCS found the missions in force no longer those of its plan
    POPUP_THREAT = "popup-threat"  # a vehicle found a radar not known at the start (thesis Ch. 3.1)
    REPAIR = "repair"  # a member's limit came back to nominal: planned with it (a dropped one may rejoin)


@dataclass(frozen=True)
class VehicleState:
    """Situation state x_i of eq. 3.12 at (re-)plan time."""

    id: int
    position_km: tuple[float, float]
    v_min_mps: float
    v_max_mps: float  # current limit (k * nominal)
    strike_range_km: float = math.inf  # the longest strike path it can fly and still get home (planner.egress)


@dataclass(frozen=True, eq=False)
class Band:
    """One best path over a velocity range (per method)."""

    v_lo_mps: float
    v_hi_mps: float
    window_s: tuple[float, float]
    path_km: float
    exposure: float  # c = rho * sum T (so J = (1-kappa) c / v + kappa v^2 L, v in km/s)
    cost: tuple[float, float]  # at v_lo, at v_hi
    waypoints_km: np.ndarray  # (P, 2), first = start position, last = target


@dataclass(frozen=True, eq=False)
class Assignment:
    id: int
    v_mps: float
    cost: float
    path_km: float
    waypoints_km: np.ndarray
    offset_s: float = 0.0  # its arrival after the plan's arrival_t_s (T_i - T_S; 0 when simultaneous)


@dataclass(frozen=True)
class TeamCandidate:
    members: tuple[int, ...]
    windows_s: tuple[tuple[float, float], ...]
    eta_team_s: float  # 3.19 optimum
    team_cost: float
    eta_mission_s: float  # 3.20 optimum
    mission_cost: float


@dataclass(frozen=True, eq=False)
class RendezvousPlan:
    t_s: float  # mission time at which the plan was made
    reason: PlanReason
    method: PathMethod
    team: tuple[int, ...]  # engaging vehicles
    eta_s: float  # coordination variable: time-to-go from t_s (the thesis's team ETA)
    arrival_t_s: float  # t_s + eta_s
    team_cost: float
    mission_cost: float | None  # eq. 3.20 when allocation ran
    assignments: tuple[Assignment, ...]
    dropped: tuple[int, ...]  # vehicles left out -> surveillance region
    bands: dict[int, tuple[Band, ...]]
    team_windows_s: tuple[tuple[float, float], ...]
    candidates: tuple[TeamCandidate, ...]
    situation: tuple[VehicleState, ...]
    coordination: dict[int, CoordinationFunction] = field(default_factory=dict, repr=False)
    decided_by: DecidedBy | None = None  # allocation only: which optimum (3.19 or 3.20) is flown
    fuel_short: tuple[int, ...] = ()  # dropped (and in ``dropped``): no strike path within its range
    timing: TimingSpec = field(default_factory=TimingSpec)  # the constraint the arrivals satisfy

    def assignment(self, vid: int) -> Assignment:
        for a in self.assignments:
            if a.id == vid:
                return a
        raise KeyError(f"vehicle {vid} is not in the team {self.team}")

    def vehicle_arrival_t_s(self, vid: int) -> float:
        """Mission time of the vehicle's planned arrival (T_S + its offset)."""
        return self.arrival_t_s + self.assignment(vid).offset_s


class RendezvousPlanner:
    """Plans coordinated strikes on one scenario's radar field (graph built once)."""

    def __init__(self, scenario: Scenario, *, method: PathMethod | str = PathMethod.EXACT,
                 allocation: TeamSearch | str = TeamSearch.AUTO,
                 allocation_rule: AllocationRule | str = AllocationRule.THESIS):
        self.method = PathMethod.parse(method, name="method")
        self.scenario = scenario
        self.allocation = TeamSearch.parse(allocation, name="allocation")
        self.allocation_rule = AllocationRule.parse(allocation_rule, name="allocation_rule")
        self.kappa = float(scenario.weights.kappa)
        self.rho = float(scenario.weights.rho)
        self.lam = float(scenario.weights.lambda_)
        self.graph: ThreatGraph = build_threat_graph(
            scenario.radars_km, scenario.area_km, scenario.target_km,
            radar_power=scenario.radar_power, connect_k=scenario.planner.connect_k)
        self.solver = TreeSolver(self.graph)

    def healthy_states(self) -> list[VehicleState]:
        return [VehicleState(v.id, (float(v.base_km[0]), float(v.base_km[1])), float(v.v_min_mps),
                             float(v.v_max_mps)) for v in self.scenario.vehicles]

    # ------------------------------------------------------------------ per vehicle

    def _pieces(self, states, *, solver: ShortestPathSolver):
        """Per vehicle: list of (v_lo, v_hi, PathInfo) pieces of its coordination function."""
        kw = dict(kappa=self.kappa, rho=self.rho)
        joins = self.graph.join_many([s.position_km for s in states])
        out: dict[int, list[tuple[float, float, PathInfo]]] = {}
        if self.method is PathMethod.THESIS and solver is ShortestPathSolver.FLOYD_WARSHALL:
            bands = thesis_bands_floyd_warshall(self.solver, joins, [(s.v_min_mps, s.v_max_mps) for s in states], **kw)
            for s, bs in zip(states, bands):
                out[s.id] = [(b.v_lo_mps, b.v_hi_mps, b.path) for b in bs]
            return out
        if self.method is PathMethod.THESIS:
            for s, j in zip(states, joins):
                bs = thesis_bands(self.solver, j, s.v_min_mps, s.v_max_mps, **kw)
                out[s.id] = [(b.v_lo_mps, b.v_hi_mps, b.path) for b in bs]
            return out
        exact = exact_bands_many(self.solver, joins, [(s.v_min_mps, s.v_max_mps) for s in states], **kw)
        for s, j, bs in zip(states, joins, exact):
            if self.method is PathMethod.EXACT:
                out[s.id] = [(b.v_lo_mps, b.v_hi_mps, b.path) for b in bs]
            else:
                cands = envelope_candidates(self.solver, j, s.v_min_mps, s.v_max_mps, k=self.scenario.planner.yen_k,
                                            exact=bs, **kw)
                out[s.id] = [(s.v_min_mps, s.v_max_mps, p) for p in cands]
        return out

    def _function(self, pieces) -> CoordinationFunction:
        return CoordinationFunction.from_paths(
            [p.length_km for _, _, p in pieces], [self.rho * p.exposure for _, _, p in pieces],
            [lo for lo, _, _ in pieces], [hi for _, hi, _ in pieces], kappa=self.kappa)

    def _band_list(self, triples) -> list[Band]:
        """Bands of (v_lo, v_hi, path) triples, with eq. 3.12's costs at both ends in one call."""
        if not triples:
            return []
        length = np.array([p.length_km for _, _, p in triples])[:, None]
        exposure = np.array([p.exposure for _, _, p in triples])[:, None]
        v = np.array([[lo, hi] for lo, hi, _ in triples], dtype=float)
        cost = path_cost(length, exposure, v, kappa=self.kappa, rho=self.rho).tolist()
        return [Band(v_lo_mps=float(lo), v_hi_mps=float(hi), window_s=(1000.0 * p.length_km / hi, 1000.0 * p.length_km / lo),
                     path_km=p.length_km, exposure=self.rho * p.exposure, cost=(c[0], c[1]), waypoints_km=p.waypoints_km)
                for (lo, hi, p), c in zip(triples, cost)]

    def _bands(self, pieces, f: CoordinationFunction) -> tuple[Band, ...]:
        if self.method is not PathMethod.ENVELOPE:
            return tuple(self._band_list(pieces))
        # envelope: the segments of the lower envelope over the arrival set
        cuts = np.unique(np.concatenate([f.theta_lo_s, f.theta_hi_s, f.crossings()]))
        segs: list[list] = []
        for lo, hi, k in zip(cuts[:-1], cuts[1:], f.active(0.5 * (cuts[:-1] + cuts[1:])).tolist()):
            if k < 0:
                continue
            if segs and segs[-1][2] == k and segs[-1][1] == lo:
                segs[-1][1] = hi
            else:
                segs.append([lo, hi, k])
        triples = [(1000.0 * pieces[k][2].length_km / hi, 1000.0 * pieces[k][2].length_km / lo, pieces[k][2])
                   for lo, hi, k in segs]
        return tuple(sorted(self._band_list(triples), key=lambda b: b.v_lo_mps))

    # ------------------------------------------------------------------ plan

    def functions(self, states, *, solver: ShortestPathSolver | str = ShortestPathSolver.DIJKSTRA):
        """Coordination functions and raw pieces per vehicle id (for tests and tools)."""
        pieces = self._pieces(states, solver=ShortestPathSolver.parse(solver, name="solver"))
        for s in states:  # range (ref. [9]): only the strike paths it can fly and still get home
            if s.strike_range_km < math.inf:
                pieces[s.id] = [t for t in pieces[s.id] if t[2].length_km <= s.strike_range_km]
        return {i: self._function(p) for i, p in pieces.items() if p}, pieces

    def plan(self, states, *, t_s: float = 0.0, reason: PlanReason | str = PlanReason.INITIAL, candidates_k: int = 0,
             solver: ShortestPathSolver | str = ShortestPathSolver.DIJKSTRA,
             start_t_s: float | None = None) -> RendezvousPlan:
        """Plan the strike for ``states`` at mission time ``t_s`` (``reason`` is recorded in the plan).

        candidates_k: how many team candidates to keep in the plan (best mission cost first);
        0 keeps all that were evaluated.  ``solver="floyd-warshall"`` runs the thesis method
        as printed (baseline; same result as Dijkstra).  ``start_t_s`` (tight / loose sequencing):
        the sequence start T_S is already fixed at this mission time (a member has arrived); the
        vehicles that can still meet their slots from it are the team, the others are dropped
        (when none can, T_S is chosen again).
        """
        reason = PlanReason.parse(reason, name="reason")
        states = list(states)
        if not states:
            raise ValueError("expected at least one vehicle state")
        ids = [s.id for s in states]
        if len(set(ids)) != len(ids):
            raise ValueError(f"duplicate vehicle ids in {ids}")
        for s in states:
            if not (0 < s.v_min_mps <= s.v_max_mps):
                raise ValueError(f"vehicle {s.id}: expected 0 < v_min <= v_max, got {s.v_min_mps}, {s.v_max_mps}")
            if all(abs(float(a) - float(b)) <= 1e-9 for a, b in zip(s.position_km, self.scenario.target_km)):
                raise StartAtTargetError(f"vehicle {s.id} is already at the target")
        funcs, pieces = self.functions(states, solver=solver)
        short = tuple(s.id for s in states if s.id not in funcs)
        if short:  # dropped by the rendezvous manager of ref. [9]: the others plan without them
            rest = [s for s in states if s.id in funcs]
            if not rest:
                raise NoTeamError(f"no vehicle has the range for a strike path and its way home (vehicles {ids})")
            plan = self.plan(rest, t_s=t_s, reason=reason, candidates_k=candidates_k, solver=solver)
            return replace(plan, dropped=plan.dropped + short, situation=tuple(states), fuel_short=short)
        timing = self.scenario.timing
        window = () if timing.sequenced else team_window(funcs.values())
        if timing.sequenced:
            anchor = None if start_t_s is None else float(start_t_s) - float(t_s)
            team, eta, team_cost, mission_cost, evals, window, decided_by, arrivals, flown = self._sequence(
                funcs, ids, anchor)
        elif window:
            ev = evaluate_team(funcs, ids, lam=self.lam, window=window)
            team, eta, team_cost, mission_cost = ev.members, ev.eta_team_s, ev.team_cost, None
            evals = (ev,)
            decided_by = None
        else:
            alloc = allocate(funcs, lam=self.lam, tau=self.scenario.planner.tau, method=self.allocation,
                             rule=self.allocation_rule)
            ev = alloc.chosen
            team, eta, team_cost, mission_cost = ev.members, alloc.eta_s, alloc.team_cost, ev.mission_cost
            evals = alloc.candidates
            window = ev.windows_s
            decided_by = alloc.decided_by
        if candidates_k > 0:
            evals = evals[:candidates_k]
        assignments = []
        if not timing.sequenced:
            flown = ev.pieces_at(decided_by) or active_pieces([funcs[i] for i in team], eta)
            arrivals = [eta] * len(team)
        for i, k, t in zip(team, flown, arrivals):
            v_lo, v_hi, p = pieces[i][k]
            v = min(max(1000.0 * p.length_km / t, v_lo), v_hi)  # clip float round-off at band edges
            cost = float(path_cost(p.length_km, p.exposure, v, kappa=self.kappa, rho=self.rho))
            assignments.append(Assignment(id=i, v_mps=float(v), cost=cost, path_km=p.length_km,
                                          waypoints_km=p.waypoints_km, offset_s=float(t - eta)))
        return RendezvousPlan(
            t_s=float(t_s), reason=reason, method=self.method, team=tuple(team), eta_s=float(eta),
            arrival_t_s=float(t_s) + float(eta), team_cost=float(team_cost),
            mission_cost=None if mission_cost is None else float(mission_cost),
            assignments=tuple(assignments), dropped=tuple(i for i in ids if i not in team),
            bands={i: self._bands(pieces[i], funcs[i]) for i in ids},
            team_windows_s=tuple(window),
            candidates=tuple(TeamCandidate(e.members, e.windows_s, e.eta_team_s, e.team_cost, e.eta_mission_s,
                                           e.mission_cost) for e in evals),
            situation=tuple(states), coordination=funcs, decided_by=decided_by, timing=timing)

    def _sequence(self, funcs, ids, anchor_s: float | None):
        """Tight / loose sequencing: the whole team if it can meet the sequence (least team cost),
        else the allocation's team; each member's arrival and piece at the flown start T_S.
        ``anchor_s``: T_S fixed (time to go): the members that can meet their slots from it."""
        slots = {i: self.scenario.timing.slot(i) for i in ids}
        whole = Sequence([funcs[i] for i in ids], [slots[i] for i in ids])
        able = [] if anchor_s is None else [
            i for i in ids if Sequence([funcs[i]], [slots[i]]).optimum(((anchor_s, anchor_s),)) is not None]
        if able:
            o = Sequence([funcs[i] for i in able], [slots[i] for i in able]).optimum(((anchor_s, anchor_s),))
            return (tuple(able), anchor_s, o.team_cost, None, (), ((anchor_s, anchor_s),), None, list(o.arrivals_s),
                    list(o.pieces))
        if whole.window():
            ev = evaluate_sequence_team(funcs, slots, ids, lam=self.lam)
            evals, decided_by, start, cost, mission = (ev,), None, ev.eta_team_s, ev.team_cost, None
        else:
            alloc = allocate_sequence(funcs, slots, lam=self.lam, tau=self.scenario.planner.tau,
                                      rule=self.allocation_rule)
            ev, evals, decided_by = alloc.chosen, alloc.candidates, alloc.decided_by
            start, cost, mission = alloc.eta_s, alloc.team_cost, ev.mission_cost
        team = [i for i in ids if i in ev.members]  # in the situation's order
        _, arrivals, flown = Sequence([funcs[i] for i in team], [slots[i] for i in team]).at(start)
        return (tuple(team), start, cost, mission, evals, ev.windows_s, decided_by, arrivals[:, 0].tolist(),
                [int(k) for k in flown[:, 0]])
