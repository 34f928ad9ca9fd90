"""tools/search_layout.py runs its seed scan, its hill-climb and its final check on Dask, with results
that do not depend on where they ran:

- the scan on a 2-worker LocalCluster gives the (score, seed) list of :func:`evaluate` called on
  each seed's layout here;
- a short climb from the built-in thesis layout gives the same layout and score in this process
  and on 2 workers, no worse than the start's (scored here); batch 1 is the serial climb of one
  mutation at a time (written out here);
- the tool end to end writes the same layout with ``--workers 0`` and ``--workers 2``, and leaves
  no worker process behind; bad arguments are one line and exit 2;
- the final check, as ``uavcoord sweep`` rollout studies: on the built-in thesis layout (which the
  tool designed) the nominal decision sequences are the thesis's (Section 3.4.2: all three, all
  three after the first fault, UAV1 dropped after the second; thesis-multi: one pair after the
  second fault) and they hold under the perturbations; a 2-worker LocalCluster gives the same
  shares as a run in this process (the same rows anywhere).

Clusters bind 127.0.0.1 and are closed by the fixture or the call that starts them.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from gcs.sweep_engine import dask_client
from planner.scenario import load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from search_layout import (climb, evaluate, evaluate_robust, main, mutate, random_layout, scan,  # noqa: E402
                           sweep_check, valid)

pytestmark = pytest.mark.timeout(240)


def test_the_final_check_on_dask_finds_the_thesis_decisions_robust(tmp_path, capsys):
    sc = load_scenario("thesis")
    lay = (sc.radars_km.copy(), np.array([v.base_km for v in sc.vehicles]), sc.target_km.copy())
    here = sweep_check(lay, 12, seed=3, workers=0, folder=str(tmp_path))
    printed = capsys.readouterr().out
    assert "thesis exact: nominal 'initial:1,2,3 > fault:1,2,3 > fault:2,3-1'" in printed
    assert "thesis-multi exact: nominal 'initial:1,2,3 > fault:1,2,3 > fault:" in printed
    assert set(here) == {(s, m) for s in ("thesis", "thesis-multi") for m in ("exact", "thesis")}
    assert min(here.values()) >= 0.8, here
    assert sweep_check(lay, 12, seed=3, workers=2, folder=str(tmp_path)) == here


SEEDS = range(0, 8)


def thesis_layout():
    sc = load_scenario("thesis")
    return sc.radars_km.copy(), np.array([v.base_km for v in sc.vehicles]), sc.target_km.copy()


def children() -> set[int]:
    return {p.pid for p in psutil.Process().children(recursive=True)}


def no_new_children(before: set[int], within_s: float = 20.0) -> set[int]:
    """The processes started since ``before`` that are still alive after up to ``within_s``."""
    end = time.monotonic() + within_s
    while (left := children() - before) and time.monotonic() < end:
        time.sleep(0.2)
    return left


@pytest.fixture(scope="module")
def client():
    before = children()
    with dask_client(None, 2, who="test") as c:
        assert len(c.scheduler_info()["workers"]) == 2
        assert c.scheduler.address.startswith("tcp://127.0.0.1:")
        yield c
    assert not no_new_children(before), "the LocalCluster's processes outlived it"


@pytest.mark.timeout(90)
def test_the_seed_scan_on_two_workers_is_the_serial_scan(client):
    here = []
    for seed in SEEDS:
        lay = random_layout(seed, structured=2)
        if lay is not None and valid(lay):
            here.append((evaluate(lay)[0], seed))
    here.sort(reverse=True)
    assert len(here) >= 6 and len({s for s, _ in here}) == len(here)  # a ranking to get right
    assert scan(SEEDS, 2, client, per_task=3) == here  # 3 tasks, gathered out of order or not
    assert scan(SEEDS, 2) == here


def old_serial_climb(lay, iters, seed, robust_n):
    """The climb as it was: one mutation at a time, kept if no worse."""
    rng = np.random.default_rng(seed)
    best, detail = evaluate_robust(lay, robust_n)
    for _ in range(iters):
        cand = mutate(lay, rng)
        if not valid(cand):
            continue
        sc, det = evaluate_robust(cand, robust_n)
        if sc >= best:
            lay, best, detail = cand, sc, det
    return lay, best, detail


def same_layout(a, b) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


@pytest.mark.timeout(90)
def test_a_batched_climb_is_the_same_on_two_workers_and_no_worse_than_its_start(client):
    start = thesis_layout()
    start_score = evaluate_robust(start, 1)[0]
    moves: list[str] = []
    here = climb(start, 9, 1, robust_n=1, batch=3, log=moves.append)
    there = climb(start, 9, 1, robust_n=1, batch=3, log=lambda m: None, client=client)
    assert moves and not same_layout(here[0], start)  # it moved: the comparison is not of the start
    assert same_layout(here[0], there[0]) and here[1] == there[1] and here[2] == there[2]
    assert here[1] >= start_score
    assert evaluate_robust(here[0], 1)[0] == here[1]  # the score is the layout's


@pytest.mark.timeout(90)
def test_batch_one_is_the_serial_climb(client):
    start = thesis_layout()
    old = old_serial_climb(start, 6, 1, 1)
    new = climb(start, 6, 1, robust_n=1, batch=1, log=lambda m: None, client=client)
    assert same_layout(old[0], new[0]) and old[1] == new[1] and old[2] == new[2]
    assert not same_layout(old[0], start)


@pytest.mark.timeout(120)
def test_the_tool_writes_the_same_layout_on_two_workers_as_in_process(tmp_path, capsys):
    before = children()
    args = ["--seeds", "0:8", "--climb", "50", "--batch", "4", "--robust-n", "1", "--trials", "2"]
    for workers in ("0", "2"):
        (tmp_path / workers).mkdir()
        assert main(args + ["--workers", workers, "--out-dir", str(tmp_path / workers)]) == 0
    printed = capsys.readouterr().out
    assert "on 2 Dask workers (LocalCluster)" in printed and "in this process" in printed
    best = max((evaluate(lay)[0], seed) for seed in range(8)
               if (lay := random_layout(seed, structured=2)) is not None and valid(lay))
    assert f"climb: 50 mutations from {best[1]}, 4 per step" in printed
    for name in ("thesis.toml", "thesis-multi.toml"):
        text = (tmp_path / "0" / name).read_text()
        assert text == (tmp_path / "2" / name).read_text() and "--batch 4" in text
        assert load_scenario(tmp_path / "0" / name).name == name.removesuffix(".toml")
    assert not no_new_children(before), "the tool's LocalCluster outlived it"


@pytest.mark.timeout(30)
@pytest.mark.parametrize("args, says", [
    (["--batch", "0"], "argument --batch: expected at least 1, got 0"),
    (["--seeds", "8"], "argument --seeds: expected LO:HI (two integers), got '8'"),
    (["--seeds", "8:3"], "argument --seeds: expected LO < HI, got '8:3'"),
    (["--workers", "-2"], "argument --workers: expected at least 0, got -2"),
    (["--out-dir", "/nonexistent/folder"], "--out-dir /nonexistent/folder: no such folder"),
    (["--from-toml", "no-such-layout"], "--from-toml no-such-layout: no such file or built-in scenario"),
])
def test_bad_arguments_are_one_line_and_exit_2(args, says, capsys):
    assert main(args + ["--workers", "0"] if "--workers" not in args else args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: search_layout: ") and says in err and len(err.strip().splitlines()) == 1
