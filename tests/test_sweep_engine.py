"""Tests of gcs.sweep_engine, gcs.sweep_tasks and gcs.sweep_results: the same rows wherever the runs
ran (a 2-worker and a 1-worker LocalCluster, an existing cluster, this process), failures as rows, a sweep killed
half-way and resumed to the same result, and results of another study never mixed in.

Clusters bind 127.0.0.1 and are closed by the test that starts them; studies are small.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from sweep_fixtures import ROLLOUTS, cluster, rows_of, study

from gcs.sweep_engine import SweepSettings, batches, run_sweep
from gcs.sweep_results import META_FINGERPRINT, ResultsError, ResultsStore
from gcs.sweep_tasks import alarm, run_index

SURVEYS = '''name = "small-ch4"
kind = "surveil"
[changes]
fault = [{t_s = 0.0, vehicle = 1, kind = "actuator", value = 0.6}]
[[axis]]
key = "fault[0].value"
choice = [0.5, 0.7, 0.9]
[[axis]]
key = "alpha"
values = [0.2, 0.5, 0.8]
'''
MISSIONS = '''name = "small-missions"
kind = "mission"
run = {upload_s = 0.02, loss_rate = 0.05}
axis = [{key = "fault[1].t_s", values = [250.0, 300.0]}]
'''
FAILING = '''name = "some-fail"
kind = "rollout"
draws = 8
seed = 2
[[axis]]
key = "fault[0].value"
uniform = [0.5, 1.4]
'''


def in_process(s, path):
    out = run_sweep(s, path, SweepSettings(workers=0, progress=False))
    assert out.complete and out.where == "in process"
    return out


def test_a_2_worker_local_cluster_gives_the_rows_of_a_1_worker_one_and_of_an_in_process_run(tmp_path):
    s = study(ROLLOUTS)
    here = in_process(s, tmp_path / "here.parquet")
    one = run_sweep(s, tmp_path / "one.parquet", SweepSettings(workers=1, batch=3, progress=False))
    two = run_sweep(s, tmp_path / "two.parquet", SweepSettings(workers=2, batch=3, progress=False))
    for out, n in ((one, 1), (two, 2)):
        assert out.complete and out.where == "LocalCluster" and out.workers == n and out.ran == s.size
    assert rows_of(two.table) == rows_of(one.table) == rows_of(here.table)
    assert rows_of(pq.read_table(tmp_path / "two.parquet")) == rows_of(pq.read_table(tmp_path / "one.parquet"))
    assert not (tmp_path / "two.parquet.parts").exists() and not (tmp_path / "one.parquet.parts").exists()
    assert [r["index"] for r in here.table.to_pylist()] == list(range(s.size))
    assert len({r["decisions"] for r in here.table.to_pylist()}) >= 1 and not any(here.table["error"].to_pylist())


def test_an_existing_cluster_is_used_as_it_is(tmp_path):
    with cluster(n_workers=2, threads_per_worker=1) as c:
        for text in (SURVEYS, MISSIONS):
            s = study(text)
            there = run_sweep(s, tmp_path / f"{s.name}-there.parquet",
                              SweepSettings(scheduler=c.scheduler_address, progress=False))
            assert there.complete and there.where == c.scheduler_address and there.workers == 2
            assert rows_of(there.table) == rows_of(in_process(s, tmp_path / f"{s.name}.parquet").table)
        assert c.status.name == "running" and len(c.workers) == 2  # left as it was


def test_mission_rows_are_the_same_twice(tmp_path):
    s = study(MISSIONS)
    a, b = (in_process(s, tmp_path / f"{k}.parquet").table for k in "ab")
    assert rows_of(a) == rows_of(b)
    r = a.to_pylist()
    assert all(x["succeeded"] and x["arrival_spread_s"] < 1.0 for x in r)
    assert [x["plan_t_s"][1:] for x in r] == [[100.0, 250.0], [100.0, 300.0]]


def test_failed_runs_are_rows_and_the_sweep_goes_on(tmp_path):
    s = study(FAILING)
    out = in_process(s, tmp_path / "f.parquet")
    rows = out.table.to_pylist()
    bad = [r for r in rows if r["error"]]
    good = [r for r in rows if not r["error"]]
    assert bad and good and len(rows) == s.size
    assert all(r["in.fault[0].value"] > 1.0 and "fault[0].value" in r["error"] and r["decisions"] is None for r in bad)
    assert all(r["in.fault[0].value"] <= 1.0 and r["plans"] >= 1 for r in good)


def _parts(folder: Path) -> list[Path]:
    return sorted(folder.glob("part-*.parquet")) if folder.exists() else []


def test_a_sweep_killed_half_way_resumes_to_the_same_result(tmp_path):
    s_text = ROLLOUTS.replace("draws = 6", "draws = 40")
    (tmp_path / "s.toml").write_text(s_text)
    out = tmp_path / "r.parquet"
    parts = tmp_path / "r.parquet.parts"
    cmd = [sys.executable, "-m", "gcs", "sweep", str(tmp_path / "s.toml"), "--workers", "0", "--batch", "2",
           "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while len(_parts(parts)) < 4 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    saved = len(_parts(parts))
    assert proc.returncode == -signal.SIGKILL and not out.exists() and 4 <= saved < 40
    s = study(s_text)
    resumed = run_sweep(s, out, SweepSettings(workers=0, progress=False))
    assert resumed.complete and resumed.ran <= s.size - 2 * saved
    fresh = in_process(s, tmp_path / "fresh.parquet")
    assert rows_of(resumed.table) == rows_of(fresh.table)
    assert rows_of(pq.read_table(out)) == rows_of(fresh.table)


def test_rows_of_another_study_are_refused_unless_fresh(tmp_path):
    a, b = study(ROLLOUTS), study(ROLLOUTS.replace("seed = 11", "seed = 12"))
    store = ResultsStore(tmp_path / "x.parquet", a)
    store.add([run_index(a, 0)])
    assert store.done() == {0}
    with pytest.raises(ResultsError, match="another study"):
        ResultsStore(tmp_path / "x.parquet", b).done()
    fresh = ResultsStore(tmp_path / "x.parquet", b, fresh=True)
    assert fresh.done() == set()
    table = in_process(a, tmp_path / "y.parquet").table
    assert table.schema.metadata[META_FINGERPRINT] == a.fingerprint().encode()


class Outer(Exception):
    pass


class Inner(Exception):
    pass


def test_alarms_ring_in_their_blocks_and_nested_ones_keep_their_times_and_handlers():
    handler, (left_s, every_s) = signal.getsignal(signal.SIGALRM), signal.getitimer(signal.ITIMER_REAL)
    t0 = time.monotonic()
    with pytest.raises(Outer, match="outer"), alarm(1.0, Outer("outer")):
        with pytest.raises(Inner, match="inner"), alarm(0.6, Inner("inner")):
            time.sleep(10)
        inner_s = time.monotonic() - t0
        time.sleep(10)
    outer_s = time.monotonic() - t0  # restarted when the inner block ended, it would be 1.6 s
    assert 0.6 <= inner_s < 0.95 and 1.0 <= outer_s < 1.5
    t1 = time.monotonic()
    with pytest.raises(Outer, match="outer"), alarm(0.3, Outer("outer")), alarm(10, Inner("inner")):
        time.sleep(10)
    assert 0.3 <= time.monotonic() - t1 < 0.8  # the outer one rings first, in the inner block
    with pytest.raises(ValueError, match="above 0 s"), alarm(0, Inner("never")):
        pass
    after_s, after_every_s = signal.getitimer(signal.ITIMER_REAL)
    assert signal.getsignal(signal.SIGALRM) == handler and after_every_s == every_s
    if left_s == 0:  # no alarm was set (pytest-timeout sets one, by SIGALRM, unless it is off)
        assert after_s == 0
    else:  # still set, for what is left of it
        assert abs(after_s - (left_s - (time.monotonic() - t0))) < 0.1


def test_batches_cover_every_index_once():
    got = list(batches(list(range(10)), 3))
    assert got == [[0, 1, 2], [3, 4, 5], [6, 7, 8], [9]]
    with pytest.raises(ValueError, match="batch"):
        run_sweep(study(ROLLOUTS), "unused.parquet", SweepSettings(workers=0, batch=0, progress=False))
