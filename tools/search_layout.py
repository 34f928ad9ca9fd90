"""Search for the built-in `thesis` / `thesis-multi` layouts: a seed scan and a hill-climb on Dask.

Seeded random layouts (33 well-spaced radars of equal power in a 60 x 50 km area, three
separate bases, one target) are flown with :func:`planner.rollout.rollout` and scored by
the margins of the thesis's decision sequence (Section 3.4.2):

  1. healthy plan of all three, some vehicle with >= 2 bands of different paths,
     UAV1 faster than 120 m/s (so k = 0.545 binds);
  2. after the t = 100 s fault the whole team re-plans and still has a common window,
     UAV1's speed in (110, 119.9] m/s (so k = 0.5 binds);
  3. at t = 300 s no window for all three; pair (2, 3) engages, UAV1 is dropped;
  4. thesis-multi (UAV2 also at 110 m/s at t = 300 s): exactly the pairs (1, 2) and (2, 3)
     are candidates, one has the lower team cost and the other the earlier ETA, and the
     mission cost (3.20) picks one.

Margins are in seconds (windows, gaps) and relative cost differences. The three stages all
run on one Dask cluster (:func:`gcs.sweep_engine.dask_client`: a LocalCluster of ``--workers``
single-threaded processes on 127.0.0.1, or ``--scheduler tcp://HOST:PORT``; ``--workers 0``:
in this process, one evaluation after another), and none of their results depends on where
or on how many workers they ran:

- the seed scan (:func:`scan`): each seed's nominal score, a pure function of the seed, as
  Dask tasks of a few seeds each; the best seed starts the climb;
- the hill-climb (:func:`climb`), whose objective averages the margins over the nominal
  rollout and a few fixed perturbed ones (start positions +-1 km, re-plan positions +-1 km,
  fault times +-5 s, re-plan delay 0-3 s): each step draws ``--batch`` mutations of the current
  layout from one seeded generator, scores the valid ones as Dask tasks and moves to the best
  if it scores at least as well as the current layout (a tie: the first drawn). The result
  depends on the batch and the seeds only (the default batch, twice the workers, does follow
  the cluster: give ``--batch`` to repeat a climb elsewhere); ``--batch 1`` is the serial climb
  of one mutation at a time;
- the final check (:func:`sweep_check`), on fresh perturbations with methods exact and thesis,
  as ``uavcoord sweep`` rollout studies: the share of perturbed rollouts whose decision
  sequence is the nominal one.

The result is written as the two TOML files.

    python tools/search_layout.py --variant 2 --seeds 0:800 --climb 1500 --workers 2 --out-dir /tmp
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

from gcs.errors import UsageError
from planner.errors import ScenarioError
from planner.paths import PathMethod
from planner.rendezvous import RendezvousPlanner
from planner.rollout import rollout
from planner.scenario import FaultKind, parse_scenario

AREA = [[0, 0], [60, 0], [60, 50], [0, 50]]
SURVEILLANCE = [[0, 60], [60, 60], [60, 70], [0, 70]]
FAULTS = [(100.0, 1, 0.545), (300.0, 1, 0.5)]
FAULTS_MULTI = FAULTS + [(300.0, 2, 0.5)]


def layout_dict(name, radars, bases, target, faults) -> dict:
    return {
        "name": name,
        "origin": {"lat": 45.0, "lon": -75.0, "alt_m": 0.0},
        "area": {"polygon": AREA},
        "weights": {"kappa": 0.5, "rho": 0.5, "lambda": 0.5},
        "target": {"position": [float(target[0]), float(target[1])]},
        "radar": [{"position": [round(float(x), 3), round(float(y), 3)]} for x, y in radars],
        "vehicle": [
            {"id": i + 1, "base": [float(b[0]), float(b[1])], "altitude_m": 1000.0 + 100.0 * i, "v_min": 89.0,
             "v_max": 220.0, "sensor_range_m": 100.0}
            for i, b in enumerate(bases)
        ],
        "surveillance": {"polygon": SURVEILLANCE, "alpha": 0.5},
        "fault": [{"t_s": t, "vehicle": v, "kind": FaultKind.ACTUATOR.value, "value": k} for t, v, k in faults],
    }


def to_toml(d: dict, comment: str = "") -> str:
    def val(x):
        if isinstance(x, str):
            return f'"{x}"'
        if isinstance(x, list):
            return "[" + ", ".join(val(y) for y in x) + "]"
        if isinstance(x, float):
            return repr(round(x, 3))
        return repr(x)

    out = [f'name = "{d["name"]}"']
    out += [f"# {line}" for line in comment.splitlines()]
    for table in ("origin", "area", "weights", "target"):
        out.append(f"[{table}]")
        out += [f"{k} = {val(v)}" for k, v in d[table].items()]
    for arr in ("radar", "vehicle"):
        for row in d[arr]:
            out.append(f"[[{arr}]]")
            out += [f"{k} = {val(v)}" for k, v in row.items()]
    out.append("[surveillance]")
    out += [f"{k} = {val(v)}" for k, v in d["surveillance"].items()]
    for row in d["fault"]:
        out.append("[[fault]]")
        out += [f"{k} = {val(v)}" for k, v in row.items()]
    return "\n".join(out) + "\n"


def random_layout(seed: int, structured: bool = True):
    """A seeded layout.  ``structured``: UAV1 in the north-west with a sparse northern
    corridor, UAV2 in the west, UAV3 in the south-west behind a denser southern field, the
    target on the east side (the decisions need UAV3's last leg more exposed than UAV1's)."""
    if structured:
        return _structured_layout(seed, int(structured))
    rng = np.random.default_rng(seed)
    target = np.array([rng.uniform(50, 57), rng.uniform(12, 38)])
    while True:
        bases = np.array([
            [rng.uniform(2, 10), rng.uniform(3, 47)],
            [rng.uniform(2, 16), rng.uniform(3, 47)],
            [rng.uniform(8, 28), rng.uniform(3, 47)],
        ])
        d = np.hypot(*(bases[:, None] - bases[None]).T)
        if d[np.triu_indices(3, 1)].min() >= 12:
            break
    spacing = rng.uniform(3.6, 4.6)
    # radar density: uniform plus 1-3 random Gaussian blobs (clustered fields thread paths
    # through dense and sparse regions)
    blobs = [(rng.uniform([5, 5], [58, 48]), rng.uniform(4, 12), rng.uniform(1, 6)) for _ in range(rng.integers(1, 4))]

    def density(p):
        return 1.0 + sum(w * np.exp(-np.sum((p - c) ** 2) / (2 * r * r)) for c, r, w in blobs)

    dmax = 1.0 + sum(w for _, _, w in blobs)
    return _sample_radars(rng, density, dmax, bases, target, spacing, max_tries=20000)


def _sample_radars(rng, density, dmax, bases, target, spacing, *, max_tries: int):
    """33 radars by rejection sampling of ``density`` (bounded by dmax), away from the bases
    (4.5 km) and the target (4 km) and ``spacing`` km apart; None if they do not fit."""
    radars: list[np.ndarray] = []
    tries = 0
    while len(radars) < 33 and tries < max_tries:
        tries += 1
        p = np.array([rng.uniform(1, 59), rng.uniform(1, 49)])
        if rng.uniform(0, dmax) > density(p):
            continue
        if np.hypot(*(bases - p).T).min() < 4.5 or np.hypot(*(target - p)) < 4.0:
            continue
        if radars and np.hypot(*(np.asarray(radars) - p).T).min() < spacing:
            continue
        radars.append(p)
    if len(radars) < 33:
        return None
    return np.round(np.asarray(radars), 3), bases.round(2), target.round(2)


def _structured_layout(seed: int, variant: int = 1):
    rng = np.random.default_rng(seed)
    if variant == 1:
        target = np.array([rng.uniform(50, 57), rng.uniform(18, 32)])
        lo = [[2, 36], [2, 12], [8, 2]]
        hi = [[10, 48], [10, 30], [26, 12]]
    else:  # longer mission: target in the south-east, bases on the west side
        target = np.array([rng.uniform(50, 57), rng.uniform(6, 20)])
        lo = [[2, 40], [2, 24], [2, 4]]
        hi = [[8, 48], [10, 34], [16, 14]]
    for _ in range(1000):
        bases = rng.uniform(lo, hi)
        d = np.hypot(*(bases[:, None] - bases[None]).T)
        if d[np.triu_indices(3, 1)].min() >= 12:
            break
    spacing = rng.uniform(3.6, 4.4)
    y_dense = rng.uniform(6, 22)
    w_dense = rng.uniform(1.5, 6)
    north = rng.uniform(0.05, 0.5)
    y_north = rng.uniform(34, 42)

    def density(p):
        dd = 1.0 + w_dense * np.exp(-((p[1] - y_dense) ** 2) / (2 * 7.0**2))
        return dd * (north if p[1] > y_north else 1.0)

    dmax = 1.0 + w_dense
    return _sample_radars(rng, density, dmax, bases, target, spacing, max_tries=40000)


class Fail(Exception):
    pass


N_CONDITIONS = {False: 7, True: 10}


def margins(plans, multi: bool) -> list[tuple[str, float]]:
    """Ordered (name, margin) of the decision sequence; margin >= 1 means 'robustly met',
    > 0 met, <= 0 failed.  Evaluation stops at the first failed condition."""
    from planner.coordination import team_window

    out: list[tuple[str, float]] = []

    def add(name, value):
        out.append((name, float(value)))
        if value <= 0:
            raise Fail(name)

    try:
        if len(plans) < 2:
            add("plans", -1.0)
        p0, p1 = plans[0], plans[1]
        add("healthy team", 1.0 if p0.team == (1, 2, 3) else -1.0)
        v = {a.id: a.v_mps for a in p0.assignments}
        add("v1 healthy > 120", (v[1] - 120.0) / 4.0)
        nb = max(len({tuple(np.round(b.waypoints_km, 6).ravel()) for b in bs}) for bs in p0.bands.values())
        add("2 bands", 1.0 if nb >= 2 else -1.0)
        f = p1.coordination
        if p1.team != (1, 2, 3):
            worst = max(_gap(f[i].arrival_set, f[j].arrival_set) for i, j in ((1, 2), (1, 3), (2, 3)))
            add("t=100 window", -max(worst, 0.0) / 25.0 - 0.01)
        w = [b - a for a, b in p1.team_windows_s if a <= p1.eta_s <= b][0]
        add("t=100 window", w / 35.0)
        v = {a.id: a.v_mps for a in p1.assignments}
        add("v1 t=100 > 110", (v[1] - 110.0) / 4.0)
        if len(plans) < 3:
            add("plans", -1.0)
        p2 = plans[2]
        f = p2.coordination
        add("gap 1-3", _gap(f[1].arrival_set, f[3].arrival_set) / 40.0)
        cands = {c.members: c for c in p2.candidates}
        if not multi:
            if (2, 3) not in cands:
                add("pair 2-3 chosen", -1.0)
            c23 = cands[(2, 3)]
            others = [c for k, c in cands.items() if k != (2, 3)]
            dom = min([(c.team_cost - c23.team_cost) / c23.team_cost / 0.005 for c in others] + [2.0])
            dom = min(dom, min([(c.eta_team_s - c23.eta_team_s) / 25.0 for c in others] + [2.0]))
            mis = min([c.mission_cost - c23.mission_cost for c in others] + [0.01 * c23.mission_cost]) \
                / c23.mission_cost / 0.005
            add("pair 2-3 chosen", max(dom, mis))
        else:
            add("overlap 1-2", -_gap(f[1].arrival_set, f[2].arrival_set) / 25.0)
            add("overlap 2-3", -_gap(f[2].arrival_set, f[3].arrival_set) / 25.0)
            a, b = cands[(1, 2)], cands[(2, 3)]
            dc = (b.team_cost - a.team_cost) / min(a.team_cost, b.team_cost) / 0.06
            de = (a.eta_team_s - b.eta_team_s) / 25.0
            # trade-off: signs of dc and de agree (the cheaper pair is the later one)
            sgn = 1.0 if de >= 0 else -1.0
            add("trade-off", min(dc * sgn, abs(de)))
            add("3.20 choice", abs(a.mission_cost - b.mission_cost) / min(a.mission_cost, b.mission_cost) / 0.01)
    except Fail:
        pass
    return out


def score_of(ms: list[tuple[str, float]], multi: bool) -> float:
    """Passed conditions count up to 1 each; the first failed one in (-1, 0) (smooth, so a
    local search can climb it); each condition not reached counts -1."""
    s = 0.0
    for _, m in ms:
        s += min(m, 1.0) if m > 0 else m / (1.0 + abs(m)) - 0.0
    return s - (N_CONDITIONS[multi] - len(ms))


def decisions(plans, multi: bool):
    ms = margins(plans, multi)
    if len(ms) < N_CONDITIONS[multi] or ms[-1][1] <= 0:
        raise Fail(ms[-1][0] if ms else "?")
    return dict(ms)


def _gap(x, y) -> float:
    """Signed distance between two unions of intervals (negative = overlap)."""
    best = math.inf
    for a, b in x:
        for c, d in y:
            best = min(best, max(c - b, a - d))
    return best


def signature(plans):
    return tuple((p.team, p.dropped) for p in plans)


def sweep_check(lay, trials: int, seed: int = 7, *, workers: int | None = None, scheduler: str | None = None,
                folder: str | None = None) -> dict[tuple[str, str], float]:
    """The final check, as ``uavcoord sweep`` studies on Dask (a LocalCluster, or ``scheduler``):
    for each scenario (thesis, thesis-multi) and path method (exact, thesis), ``trials``
    rollouts with the start and re-plan positions +-1 km, the fault times +-5 s and each re-plan
    0-3 s late; the share of them whose decision sequence is the nominal rollout's."""
    import tempfile
    from pathlib import Path

    from gcs.sweep_engine import SweepSettings, run_sweep
    from gcs.sweep_study import parse_study

    radars, bases, target = lay
    shares: dict[tuple[str, str], float] = {}
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        for multi in (False, True):
            name = "thesis-multi" if multi else "thesis"
            path = Path(tmp) / f"{name}.toml"
            path.write_text(to_toml(layout_dict(name, radars, bases, target, FAULTS_MULTI if multi else FAULTS)))
            methods = {"key": "run.method", "values": [PathMethod.EXACT.value, PathMethod.THESIS.value]}
            nominal = run_sweep(parse_study({"name": f"{name}-nominal", "kind": "rollout", "scenario": str(path),
                                             "axis": [methods]}, source="search_layout", default_name="nominal"),
                                Path(tmp) / f"{name}-nominal.parquet", SweepSettings(workers=0, progress=False))
            expect = dict(zip(nominal.table.column("in.run.method").to_pylist(),
                              nominal.table.column("decisions").to_pylist()))
            study = parse_study({"name": name, "kind": "rollout", "scenario": str(path), "seed": seed, "draws": trials,
                                 "run": {"start_jitter_km": 1.0, "replan_jitter_km": 1.0, "fault_jitter_s": 5.0},
                                 "axis": [methods, {"key": "run.replan_delay_s", "uniform": [0.0, 3.0]}]},
                                source="search_layout", default_name=name)
            out = run_sweep(study, Path(tmp) / f"{name}.parquet",
                            SweepSettings(workers=workers, scheduler=scheduler, progress=False))
            for method, nominal_seq in expect.items():
                rows = [r for r in out.table.to_pylist() if r["in.run.method"] == method]
                shares[(name, method)] = sum(r["decisions"] == nominal_seq for r in rows) / len(rows)
                print(f"  {name} {method}: nominal {nominal_seq!r}; held in {shares[(name, method)]:.1%} "
                      f"of {len(rows)} perturbed rollouts", flush=True)
    return shares


def valid(lay, spacing: float = 3.5) -> bool:
    radars, bases, target = lay
    if not ((radars[:, 0] >= 1) & (radars[:, 0] <= 59) & (radars[:, 1] >= 1) & (radars[:, 1] <= 49)).all():
        return False
    if not ((bases >= 1.5).all() and (bases[:, 0] <= 58.5).all() and (bases[:, 1] <= 48.5).all()):
        return False
    if not (45 <= target[0] <= 58 and 3 <= target[1] <= 47):
        return False
    d = np.hypot(*(radars[:, None] - radars[None]).T)
    np.fill_diagonal(d, np.inf)
    if d.min() < spacing:
        return False
    if np.hypot(*(radars[:, None] - bases[None]).T).min() < 4.5 or np.hypot(*(radars - target).T).min() < 4.0:
        return False
    db = np.hypot(*(bases[:, None] - bases[None]).T)
    return db[np.triu_indices(3, 1)].min() >= 12


def perturbed_rollouts(s, planner: RendezvousPlanner, n: int, seed0: int):
    """(k, plans) for the nominal rollout (k = 0) and ``n`` fixed perturbed ones (seed ``seed0 + k``):
    start and re-plan positions +-1 km, fault times +-5 s, re-plan delay 0-3 s."""
    yield 0, rollout(s, planner=planner)
    for k in range(1, n + 1):
        rng = np.random.default_rng(seed0 + k)
        yield k, rollout(s, planner=planner, rng=rng, start_jitter_km=1.0, replan_jitter_km=1.0,
                         fault_jitter_s=5.0, replan_delay_s=float(rng.uniform(0, 3)))


def evaluate(lay, methods=(PathMethod.EXACT,)) -> tuple[float, dict]:
    radars, bases, target = lay
    total = 0.0
    detail = {}
    for multi in (False, True):
        d = layout_dict("x", radars, bases, target, FAULTS_MULTI if multi else FAULTS)
        s = parse_scenario(d)
        for method in methods:
            try:
                ms = margins(rollout(s, method=method), multi)
            except ValueError as exc:  # degenerate geometry
                return -100.0, {"error": str(exc)}
            total += score_of(ms, multi)
            detail[("M" if multi else "S") + method[0]] = [(k, round(v, 2)) for k, v in ms]
    return total, detail


def evaluate_robust(lay, n: int = 4, methods=(PathMethod.EXACT,), n_multi: int | None = None) -> tuple[float, dict]:
    """Mean score over the nominal rollout and ``n`` (``n_multi`` for thesis-multi) fixed
    perturbed ones (deterministic)."""
    radars, bases, target = lay
    total = 0.0
    worst: dict[str, float] = {}
    count = 0
    for multi in (False, True):
        d = layout_dict("x", radars, bases, target, FAULTS_MULTI if multi else FAULTS)
        s = parse_scenario(d)
        for method in methods:
            try:
                planner = RendezvousPlanner(s, method=method)
            except ValueError as exc:
                return -100.0, {"error": str(exc)}
            for _, plans in perturbed_rollouts(s, planner, n if not multi or n_multi is None else n_multi, 1000):
                ms = margins(plans, multi)
                total += score_of(ms, multi) / (N_CONDITIONS[multi])
                count += 1
                for name, v in ms:
                    key = ("M" if multi else "S") + ":" + name
                    worst[key] = min(worst.get(key, np.inf), round(v, 2))
    return total / count * 17.0, worst


def evaluate_pass(lay, n: int = 12, methods=(PathMethod.EXACT,)) -> tuple[float, dict]:
    """Robustness objective: number of perturbed rollouts (n fixed ones per scenario and
    method) whose whole decision sequence holds, plus a small margin term as tie-breaker;
    the nominal rollout must hold (else a large penalty)."""
    radars, bases, target = lay
    passed = 0
    soft = 0.0
    worst: dict[str, float] = {}
    for multi in (False, True):
        s = parse_scenario(layout_dict("x", radars, bases, target, FAULTS_MULTI if multi else FAULTS))
        for method in methods:
            try:
                planner = RendezvousPlanner(s, method=method)
            except ValueError as exc:
                return -100.0, {"error": str(exc)}
            for k, plans in perturbed_rollouts(s, planner, n, 5000):
                ms = margins(plans, multi)
                ok = len(ms) == N_CONDITIONS[multi] and ms[-1][1] > 0
                if k == 0 and not ok:
                    return -50.0 + score_of(ms, multi), {"nominal": ms[-1][0]}
                passed += ok
                soft += score_of(ms, multi) / N_CONDITIONS[multi]
                for name, v in ms:
                    key = ("M" if multi else "S") + ":" + name
                    worst[key] = min(worst.get(key, np.inf), round(v, 2))
    worst["passed"] = passed
    return passed + 0.2 * soft / (2 * len(methods) * (n + 1)), worst


def mutate(lay, rng):
    radars, bases, target = (a.copy() for a in lay)
    r = rng.random()
    if r < 0.6:
        idx = rng.choice(len(radars), size=rng.integers(1, 4), replace=False)
        radars[idx] += rng.normal(0, 1.5, size=(len(idx), 2))
    elif r < 0.75:
        i = rng.integers(len(radars))
        radars[i] = [rng.uniform(1, 59), rng.uniform(1, 49)]
    elif r < 0.92:
        i = rng.integers(3)
        bases[i] += rng.normal(0, 1.5, size=2)
    else:
        target += rng.normal(0, 1.0, size=2)
    return radars.round(3), bases.round(2), target.round(2)


def objective(lay, robust_n: int = 0, methods=(PathMethod.EXACT,),
              robust_multi: int | None = None) -> tuple[float, dict]:
    """The climb's (score, detail) of ``lay``: :func:`evaluate_pass` (``robust_multi == -1``),
    :func:`evaluate_robust` (``robust_n`` > 0) or the nominal :func:`evaluate`. Pure."""
    if robust_multi == -1:
        return evaluate_pass(lay, robust_n, methods)
    return evaluate_robust(lay, robust_n, methods, robust_multi) if robust_n else evaluate(lay, methods)


def _objectives(client, lays: list, robust_n: int, methods, robust_multi) -> list[tuple[float, dict]]:
    """:func:`objective` of each layout, in their order: as Dask tasks on ``client``, or here (None)."""
    if client is None:
        return [objective(x, robust_n, methods, robust_multi) for x in lays]
    futures = [client.submit(objective, x, robust_n, methods, robust_multi, pure=False) for x in lays]
    return client.gather(futures)


def seed_scores(seeds, variant: int) -> list[tuple[float, int]]:
    """(nominal :func:`evaluate` score, seed) of each of ``seeds`` whose :func:`random_layout`
    (generator ``variant``) fits and is :func:`valid`; the others are left out. Pure."""
    out = []
    for seed in seeds:
        lay = random_layout(seed, structured=variant)
        if lay is not None and valid(lay):
            out.append((evaluate(lay)[0], seed))
    return out


def scan(seeds, variant: int, client=None, *, per_task: int | None = None) -> list[tuple[float, int]]:
    """:func:`seed_scores` of ``seeds``, best first: as Dask tasks of ``per_task`` seeds each on
    ``client`` (None: about four tasks per worker), or in this process (``client`` None). The
    same list either way: each score is a function of its seed alone."""
    seeds = [int(x) for x in seeds]
    if client is None:
        scored = seed_scores(seeds, variant)
    else:
        n = max(1, len(client.scheduler_info()["workers"]))
        size = per_task or max(1, math.ceil(len(seeds) / (4 * n)))
        parts = [seeds[k:k + size] for k in range(0, len(seeds), size)]
        futures = client.map(seed_scores, parts, variant=variant, pure=False)
        scored = [x for part in client.gather(futures) for x in part]
    scored.sort(reverse=True)
    return scored


def climb(lay, iters: int, seed: int, methods=(PathMethod.EXACT,), log=print, robust_n: int = 0,
          robust_multi: int | None = None, *, batch: int = 1, client=None):
    """Hill-climb ``iters`` mutations from ``lay``; returns (layout, score, detail).

    Each step draws ``batch`` mutations (:func:`mutate`) of the current layout, in order, from
    one generator seeded ``seed``, scores the valid ones with :func:`objective` (as Dask tasks on
    ``client``; in this process when it is None) and moves to the best of them if it scores at
    least the current layout's (a tie: the first drawn); the last step draws what is left of
    ``iters``. The result depends on ``batch`` and ``seed`` only, not on ``client`` or its
    workers; ``batch=1`` is the serial climb of one mutation at a time."""
    if batch < 1:
        raise ValueError(f"batch: expected at least 1 mutation per step, got {batch}")
    rng = np.random.default_rng(seed)
    (best, detail), = _objectives(client, [lay], robust_n, methods, robust_multi)
    it = 0
    while it < iters:
        k = min(batch, iters - it)
        cands = [c for c in (mutate(lay, rng) for _ in range(k)) if valid(c)]
        scores = _objectives(client, cands, robust_n, methods, robust_multi)
        if scores:
            j = max(range(len(scores)), key=lambda i: scores[i][0])  # the first of the best
            sc, det = scores[j]
            if sc >= best:
                if sc > best:
                    log(f"  iter {it + k - 1}: score {sc:.3f}")
                lay, best, detail = cands[j], sc, det
        it += k
    return lay, best, detail


def _share(client) -> None:
    """Make this tool's functions importable on ``client``'s workers (their path need not have
    tools/ on it): as a script it is ``__main__``, whose functions Dask sends by value anyway;
    imported (``search_layout``), the file is uploaded to every worker."""
    if client is not None and __name__ != "__main__":
        client.upload_file(__file__)


def _seed_range(text: str) -> range:
    try:
        lo, hi = (int(x) for x in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LO:HI (two integers), got {text!r}") from None
    if not lo < hi:
        raise argparse.ArgumentTypeError(f"expected LO < HI, got {text!r}")
    return range(lo, hi)


def _at_least(low: int):
    def parse(text: str) -> int:
        try:
            x = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if x < low:
            raise argparse.ArgumentTypeError(f"expected at least {low}, got {x}")
        return x

    return parse


def parser() -> argparse.ArgumentParser:
    from gcs.cli import UsageParser  # the CLI's: errors as one line, exit 2

    ap = UsageParser(prog="search_layout", description=__doc__.splitlines()[0],
                 epilog="The scan, the climb and the final check run on one Dask cluster: a LocalCluster "
                        "of --workers single-threaded processes on 127.0.0.1, or --scheduler; --workers 0 "
                        "runs them in this process, one after another. Results do not depend on where they "
                        "ran (the climb's on --batch and the seeds only).")
    ap.add_argument("--variant", type=int, default=2, help="structured generator variant (0 = unstructured)")
    ap.add_argument("--seeds", type=_seed_range, default="0:800", metavar="LO:HI",
                    help="seed range to scan (on Dask, a few seeds per task)")
    ap.add_argument("--start", type=int, default=None, help="skip the scan: start from this seed")
    ap.add_argument("--climb", type=_at_least(0), default=1500,
                    help="hill-climb mutations (robust objective), in rounds of 50 (0: no climb)")
    ap.add_argument("--climb-seed", type=int, default=41)
    ap.add_argument("--batch", type=_at_least(1), default=None,
                    help="climb: mutations drawn and scored (as Dask tasks) per step; the best is kept if it "
                         "is no worse (default: twice the workers, 1 with --workers 0; 1 is the serial climb)")
    ap.add_argument("--robust-n", type=_at_least(0), default=4, help="perturbed rollouts in the climb objective")
    ap.add_argument("--objective", choices=("margins", "pass"), default="margins",
                    help="climb on mean capped margins, or on the count of perturbed rollouts that pass")
    ap.add_argument("--from-toml", default=None, help="start the climb from an existing thesis.toml layout")
    ap.add_argument("--trials", type=_at_least(1), default=15, help="perturbed rollouts of the final check")
    ap.add_argument("--workers", type=_at_least(0), default=None,
                    help="LocalCluster worker processes for the scan, the climb and the final check "
                         "(default one per core; 0: all in this process, serially)")
    ap.add_argument("--scheduler", default=None, metavar="tcp://HOST:8786",
                    help="an existing Dask scheduler to run them on instead (its workers need this "
                         "package installed)")
    ap.add_argument("--out-dir", default=None, help="write thesis.toml and thesis-multi.toml here")
    return ap


def main(argv=None) -> int:
    try:
        return _main(argv)
    except UsageError as exc:
        print(f"error: {exc}".splitlines()[0], file=sys.stderr)
        return 2


def _main(argv) -> int:
    from gcs.sweep_engine import dask_client

    args = parser().parse_args(argv)
    if args.out_dir is not None and not os.path.isdir(args.out_dir):
        raise UsageError(f"search_layout: --out-dir {args.out_dir}: no such folder")
    t0 = time.perf_counter()
    if args.from_toml:
        from planner.scenario import load_scenario

        try:
            sc = load_scenario(args.from_toml)
        except ScenarioError as exc:
            raise UsageError(f"search_layout: --from-toml {exc}") from None
        if len(sc.vehicles) != 3:
            raise UsageError(f"search_layout: --from-toml {args.from_toml}: expected 3 vehicles, "
                             f"got {len(sc.vehicles)}")
    with dask_client(args.scheduler, args.workers, who="search_layout") as client:
        _share(client)
        workers = 0 if client is None else len(client.scheduler_info()["workers"])
        where = "in this process" if client is None else \
            f"on {workers} Dask workers ({args.scheduler or 'LocalCluster'})"
        if args.from_toml:
            lay = (sc.radars_km.copy(), np.array([v.base_km for v in sc.vehicles]), sc.target_km.copy())
            start = args.from_toml
        elif args.start is None:
            scored = scan(args.seeds, args.variant, client)
            if not scored:
                raise UsageError(f"search_layout: --seeds {args.seeds.start}:{args.seeds.stop}: "
                                 f"no seed gives a valid layout")
            print(f"scanned {len(args.seeds)} seeds {where} in {time.perf_counter() - t0:.0f} s; "
                  f"best {scored[:5]}", flush=True)
            start = scored[0][1]
        else:
            start = args.start
        if not args.from_toml:
            lay = random_layout(start, structured=args.variant)
            if lay is None:
                raise UsageError(f"search_layout: --start {start}: the seed gives no layout (variant {args.variant})")
        batch = args.batch or max(1, 2 * workers)
        print(f"climb: {args.climb} mutations from {start}, {batch} per step, {where}", flush=True)
        mode = -1 if args.objective == "pass" else None
        for rnd in range(math.ceil(args.climb / 50)):  # rounds of 50, each with its seed
            lay, score, det = climb(lay, min(50, args.climb - 50 * rnd), args.climb_seed * 1000 + rnd,
                                    log=lambda m: None, robust_n=args.robust_n, robust_multi=mode, batch=batch,
                                    client=client)
            print(f"round {rnd}: score {score:.3f}, weak margins {({k: v for k, v in det.items() if v < 1})}",
                  flush=True)
        print(f"final check: {args.trials} perturbed rollouts x 2 scenarios x 2 methods, "
              f"{'in this process' if client is None else 'on Dask'}", flush=True)
        if client is None:
            shares = sweep_check(lay, args.trials, seed=7, workers=0)
        else:  # the same cluster
            shares = sweep_check(lay, args.trials, seed=7, scheduler=args.scheduler or client.scheduler.address)
    print(f"final: the nominal decisions held in {min(shares.values()):.1%} of the rollouts at worst")
    if args.out_dir:
        radars, bases, target = lay
        for multi in (False, True):
            name = "thesis-multi" if multi else "thesis"
            d = layout_dict(name, radars, bases, target, FAULTS_MULTI if multi else FAULTS)
            note = (f"layout from tools/search_layout.py --variant {args.variant} --start {start} "
                    f"--climb {args.climb} --climb-seed {args.climb_seed} --batch {batch} --robust-n {args.robust_n}"
                    f" --objective {args.objective}")
            with open(f"{args.out_dir}/{name}.toml", "w") as fh:
                fh.write(to_toml(d, note))
            print("wrote", f"{args.out_dir}/{name}.toml")
    return 0


if __name__ == "__main__":
    sys.exit(main())
