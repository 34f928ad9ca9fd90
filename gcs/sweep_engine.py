"""Running a sweep: the study's runs as Dask tasks, rows saved as they come, a progress bar.

Where the tasks run (:class:`SweepSettings`; the cluster is :func:`dask_client`'s, which
tools/search_layout.py uses as well):

- by default on a ``dask.distributed.LocalCluster`` started for the sweep, one single-threaded
  worker process per core, listening on 127.0.0.1 only and closed at the end;
- ``scheduler="tcp://HOST:8786"``: on an existing Dask cluster, which is used as it is (its
  workers need this package installed; nothing else is sent to them but the study);
  ``tls://HOST:8786`` with the client's certificates in Dask's configuration (its environment
  variables ``DASK_DISTRIBUTED__COMM__TLS__...``);
- ``workers=0``: in this process, one run after another, without Dask.

Each task is :func:`gcs.sweep_tasks.run_batch` of the study (sent with each task: a few kB)
and a batch of indices; the rows are the same whichever way they ran. A run whose worker
process died, or that ran longer than ``timeout_s``, is a failure row (:mod:`gcs.sweep_dask`);
in this process, ``timeout_s`` ends a run with a ``RunTimeout`` row as well (an interval timer:
the main thread, POSIX), and a crash is the sweep's (run it again: it resumes). The runs that already
have rows (:class:`gcs.sweep_results.ResultsStore`) are skipped, so a sweep that was interrupted
continues where it stopped; each finished batch is written before the bar moves.
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import pyarrow as pa
from rich.console import Console
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                           TimeRemainingColumn)

from gcs.errors import UsageError
from gcs.sweep_dask import run_on_client
from gcs.sweep_results import ResultsStore
from gcs.sweep_tasks import run_index

__all__ = ["SweepSettings", "SweepOutcome", "run_sweep", "batches", "dask_client", "LOCAL_HOST", "DEFAULT_TIMEOUT_S"]

LOCAL_HOST = "127.0.0.1"
CONNECT_TIMEOUT_S = 10  # to an existing scheduler
_TASKS_PER_WORKER = 16  # batches per worker when the size is left to the sweep: even load, little overhead
_MAX_BATCH = 256
DEFAULT_TIMEOUT_S = 600.0  # per run: a lock-step mission with its survey takes about 10 s


@dataclass(frozen=True)
class SweepSettings:
    scheduler: str | None = None  # tcp://HOST:PORT of an existing cluster; None: a LocalCluster
    workers: int | None = None  # LocalCluster worker processes (None: one per core); 0: in this process
    batch: int | None = None  # runs per task (None: chosen from the runs left and the workers)
    fresh: bool = False  # discard earlier results of the same file
    progress: bool = True
    timeout_s: float | None = DEFAULT_TIMEOUT_S  # a run still running after this long is a failure row; None: never


@dataclass(frozen=True, eq=False)
class SweepOutcome:
    table: pa.Table  # every row so far, sorted by index
    runs: int  # the study's runs
    ran: int  # runs made by this call
    complete: bool  # every run has its row (the Parquet file is written)
    wall_s: float  # this call's wall time, cluster start included
    run_s: float  # from the first task submitted to the last row saved
    workers: int  # 0: in this process
    where: str  # "in process", "LocalCluster", or the scheduler's address


def batches(indices: list[int], size: int) -> Iterator[list[int]]:
    for k in range(0, len(indices), size):
        yield indices[k:k + size]


def _batch_size(settings: SweepSettings, todo: int, workers: int) -> int:
    if settings.batch is not None:
        if settings.batch < 1:
            raise ValueError(f"batch: expected at least 1 run per task, got {settings.batch}")
        return settings.batch
    return max(1, min(_MAX_BATCH, math.ceil(todo / (max(workers, 1) * _TASKS_PER_WORKER))))


def _progress(console: Console, enabled: bool) -> Progress:
    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TextColumn("ETA"),
                    TimeRemainingColumn(), console=console, disable=not enabled, transient=False)


class _Saver:
    """Saves each batch's rows as they come, moves the bar, counts the runs and times them."""

    def __init__(self, store: ResultsStore, bar: Progress, task, name: str):
        self.store, self.bar, self.task, self.name = store, bar, task, name
        self.ran = 0
        self.first_s: float | None = None  # when the first task was submitted

    def started(self, workers: int, where: str) -> None:
        self.first_s = time.perf_counter()
        self.bar.update(self.task, description=f"{self.name} ({workers} workers, {where})")

    def __call__(self, rows: list[dict]) -> None:
        self.store.add(rows)
        self.ran += len(rows)
        rate = self.ran / max(time.perf_counter() - self.first_s, 1e-9)
        self.bar.update(self.task, advance=len(rows), rate=f"{rate:.1f} runs/s")


def _in_process(study, parts, save: _Saver, timeout_s: float | None) -> tuple[int, str]:
    can_alarm = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    alarm_s = timeout_s if can_alarm else None
    save.started(0, "in process")
    for batch in parts:
        save([run_index(study, i, alarm_s=alarm_s) for i in batch])
    return 0, "in process"


def _warm_up() -> None:
    import gcs.sweep_kinds  # noqa: F401  (the planner; a mission's modules come with its first run)


def _check_scheduler(address: str | None, who: str = "sweep") -> None:
    """A TLS scheduler without the client's certificates: a usage error before anything starts."""
    if address is not None and address.startswith("tls://"):
        import dask

        if not dask.config.get("distributed.comm.tls.ca-file", None):
            raise UsageError(f"{who}: --scheduler {address}: a TLS scheduler needs certificates: set "
                             f"DASK_DISTRIBUTED__COMM__TLS__CA_FILE, DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT and "
                             f"DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY (docs/sweeps.md)")


@contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None, *, who: str = "sweep"):
    """A ``dask.distributed.Client`` where the sweep runs its tasks, closed (with its cluster) at the end.

    ``scheduler`` (``tcp://HOST:PORT``, ``tls://HOST:PORT``): that cluster, as it is; otherwise a
    LocalCluster of ``workers`` single-threaded worker processes (None: one per core), listening on
    127.0.0.1 only; ``workers=0`` without a scheduler yields None (run in this process). A scheduler
    that cannot be reached, or a TLS one without certificates, is a :class:`UsageError` naming ``who``.
    """
    if scheduler is None and workers == 0:
        yield None
        return
    import dask
    from dask.distributed import Client, LocalCluster

    _check_scheduler(scheduler, who)
    cluster = None
    if scheduler is None:
        n = workers or os.cpu_count() or 1
        # every task sent to a worker at once (no scheduler-side queue): no round trip between tasks
        with dask.config.set({"distributed.scheduler.worker-saturation": math.inf}):
            # no dashboard; the scheduler's HTTP server (health routes) on a free port, not 8787
            # (which another sweep's cluster may hold: a warning, and a port moved under the user)
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host=LOCAL_HOST,
                                   dashboard_address=None,
                                   scheduler_kwargs={"dashboard": False, "dashboard_address": f"{LOCAL_HOST}:0"})
        try:
            client = Client(cluster)
        except BaseException:
            cluster.close()
            raise
    else:
        try:
            with dask.config.set({"distributed.comm.timeouts.connect": f"{CONNECT_TIMEOUT_S}s"}):
                client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
        except (OSError, TimeoutError, ValueError, TypeError) as exc:  # TypeError: TLS configured wrong
            raise UsageError(f"{who}: --scheduler {scheduler}: cannot connect: {exc}".splitlines()[0]) from None
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _on_dask(study, parts, save: _Saver, settings: SweepSettings) -> tuple[int, str]:
    with dask_client(settings.scheduler, settings.workers) as client:
        where = "LocalCluster" if settings.scheduler is None else settings.scheduler
        workers = len(client.scheduler_info()["workers"])
        client.run(_warm_up)  # imports before the clock starts: the rate is the runs'
        save.started(workers, where)
        run_on_client(client, study, parts, save, timeout_s=settings.timeout_s)
        return workers, where


def run_sweep(study, out: str | Path, settings: SweepSettings = SweepSettings(), *,
              console: Console | None = None) -> SweepOutcome:
    """Run every run of ``study`` that ``out`` has no row for; returns the rows so far."""
    t0 = time.perf_counter()
    console = console or Console(stderr=True)
    store = ResultsStore(out, study, fresh=settings.fresh)
    done = store.done()
    todo = [i for i in range(study.size) if i not in done]
    if settings.timeout_s is not None and not settings.timeout_s > 0:
        raise ValueError(f"timeout: expected a time above 0 s, got {settings.timeout_s}")
    _check_scheduler(settings.scheduler)
    inline = settings.workers == 0 and settings.scheduler is None
    guess = 1 if inline else (settings.workers or os.cpu_count() or 1)
    parts = list(batches(todo, _batch_size(settings, len(todo), guess)))
    with _progress(console, settings.progress) as bar:
        save = _Saver(store, bar, bar.add_task(study.name, total=study.size, completed=len(done), rate=""), study.name)
        if not parts:
            workers, where = 0, "nothing left to run"
        elif inline:
            workers, where = _in_process(study, parts, save, settings.timeout_s)
        else:
            workers, where = _on_dask(study, parts, save, settings)
    t_end = time.perf_counter()
    table = store.finish()
    return SweepOutcome(table, study.size, save.ran, table.num_rows == study.size, t_end - t0,
                        t_end - (save.first_s or t_end), workers, where)
