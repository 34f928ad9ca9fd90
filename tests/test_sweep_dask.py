"""Tests of gcs.sweep_dask and the cluster side of gcs.sweep_engine: a crashed worker and a hung run
are failure rows and the sweep goes on (on a LocalCluster, with the deliberately faulty kind of
tests/sweep_faulty_kind.py), a hung run in this process too; workers with several threads give
the rows of one thread; a TLS scheduler reached with the certificates in Dask's environment
variables, as docs/sweeps.md says.

Clusters bind 127.0.0.1 and are closed by the test that starts them; studies are small.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import pytest
from sweep_faulty_kind import CRASH, HANG, FaultyRollouts, faulty_rollout_row
from sweep_fixtures import ROLLOUTS, cluster, rows_of, study

from gcs.sweep_engine import SweepSettings, run_sweep
from gcs.sweep_kinds import ROWS, _planner, rollout_row
from gcs.sweep_options import RunKind
from gcs.sweep_tasks import alarm

INPUTS = ("index", "draw", "kind", "in.weights.kappa", "in.vehicle[1].base[0]")


class SweepHung(Exception):
    pass


def deadline(seconds: float):
    """SweepHung in this (the main) thread if the block takes longer: a sweep that hangs fails."""
    return alarm(seconds, SweepHung(f"the sweep took longer than {seconds:g} s"))


@pytest.fixture(scope="module")
def expected(tmp_path_factory):
    out = run_sweep(study(), tmp_path_factory.mktemp("here") / "here.parquet",
                    SweepSettings(workers=0, progress=False))
    assert out.complete and not any(out.table["error"].to_pylist())
    return rows_of(out.table)


def test_a_crashed_worker_and_a_hung_run_are_failure_rows_and_the_sweep_goes_on(tmp_path, expected):
    import dask
    from dask.distributed import Client

    s = study()
    assert s.size == 12 and CRASH // 4 != HANG // 4  # batches of 4: the crash and the hang in different ones
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}), \
            cluster(n_workers=2, threads_per_worker=1) as c, Client(c) as client:
        client.register_plugin(FaultyRollouts())
        t0 = time.monotonic()
        with deadline(240):
            out = run_sweep(s, tmp_path / "r.parquet", SweepSettings(scheduler=c.scheduler_address, batch=4,
                                                                     timeout_s=3.0, progress=False))
        took = time.monotonic() - t0
        client.wait_for_workers(2, timeout=120)  # the crashed and the hung one are replaced by their nannies
    assert out.complete and out.ran == s.size and took < 240
    rows = out.table.to_pylist()
    crash, hang = rows[CRASH], rows[HANG]
    assert crash["error"].startswith("WorkerCrashed: the worker process running it died (KilledWorker")
    assert hang["error"] == "RunTimeout: still running after 3 s (its worker was restarted)"
    assert hang["elapsed_s"] >= 3.0
    for bad in (crash, hang):
        assert {k: bad[k] for k in INPUTS} == {k: expected[bad["index"]][k] for k in INPUTS}
        assert bad["plans"] is None and bad["decisions"] is None
    others = [i for i in range(s.size) if i not in (CRASH, HANG)]
    assert [rows_of(out.table)[i] for i in others] == [expected[i] for i in others]


def test_a_hung_run_in_this_process_is_a_failure_row(tmp_path, expected, monkeypatch):
    def hangs_but_never_crashes(inputs):
        return faulty_rollout_row(inputs) if inputs.index == HANG else rollout_row(inputs)

    monkeypatch.setitem(ROWS, RunKind.ROLLOUT, hangs_but_never_crashes)
    out = run_sweep(study(), tmp_path / "r.parquet", SweepSettings(workers=0, timeout_s=1.0, progress=False))
    rows = rows_of(out.table)
    assert out.complete and rows[HANG]["error"] == "RunTimeout: still running after 1 s"
    assert 1.0 <= out.table.to_pylist()[HANG]["elapsed_s"] < 10
    assert [r for r in rows if r["index"] != HANG] == [r for r in expected if r["index"] != HANG]


def test_workers_with_several_threads_give_the_rows_of_one(tmp_path, expected):
    with cluster(n_workers=1, threads_per_worker=3) as c, deadline(120):
        out = run_sweep(study(), tmp_path / "r.parquet",
                        SweepSettings(scheduler=c.scheduler_address, batch=1, progress=False))
    assert out.complete and rows_of(out.table) == expected


def test_each_thread_has_its_own_planner():
    import threading

    sc = study().inputs(0, study().values(0)).scenario
    together = threading.Barrier(3, timeout=30)

    def twice(_):
        together.wait()  # three threads at once, not one thread three times
        return _planner(sc, "exact"), _planner(sc, "exact")

    with ThreadPoolExecutor(3) as pool:
        planners = list(pool.map(twice, range(3)))
    assert all(a is b for a, b in planners)  # kept for the thread's next run
    assert len({id(a) for a, _ in planners} | {id(_planner(sc, "exact"))}) == 4


def _certificate(folder) -> tuple[str, str]:
    cert, key = folder / "cert.pem", folder / "key.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
                    "-keyout", str(key), "-out", str(cert), "-days", "1", "-subj", "/CN=127.0.0.1"],
                   check=True, capture_output=True, timeout=30)
    return str(cert), str(key)


def test_a_tls_scheduler_with_the_certificates_in_the_environment(tmp_path, expected):
    from distributed.security import Security

    cert, key = _certificate(tmp_path)
    sec = Security(tls_ca_file=cert, tls_scheduler_cert=cert, tls_scheduler_key=key, tls_worker_cert=cert,
                   tls_worker_key=key, tls_client_cert=cert, tls_client_key=key, require_encryption=True)
    (tmp_path / "s.toml").write_text(ROLLOUTS)
    cmd = [sys.executable, "-m", "gcs", "sweep", str(tmp_path / "s.toml"), "--no-progress"]
    base = {k: v for k, v in os.environ.items() if not k.startswith("DASK_")}
    tls_env = {**base, "DASK_DISTRIBUTED__COMM__TLS__CA_FILE": cert, "DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT": cert,
               "DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY": key, "DASK_DISTRIBUTED__COMM__REQUIRE_ENCRYPTION": "True"}
    with cluster(n_workers=1, threads_per_worker=1, protocol="tls://", security=sec) as c:
        address = c.scheduler_address
        assert address.startswith("tls://127.0.0.1:")
        ok = subprocess.run(cmd + ["--scheduler", address, "--out", str(tmp_path / "r.parquet")], env=tls_env,
                            capture_output=True, text=True, timeout=120)
        refused = subprocess.run(cmd + ["--scheduler", address, "--out", str(tmp_path / "no.parquet")], env=base,
                                 capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    import pyarrow.parquet as pq

    assert rows_of(pq.read_table(tmp_path / "r.parquet")) == expected
    assert refused.returncode == 2 and refused.stderr.startswith("error: sweep: --scheduler tls://"), refused.stderr
    assert "a TLS scheduler needs certificates" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1 and not (tmp_path / "no.parquet").exists()
