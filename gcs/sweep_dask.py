"""A study's batches on a Dask client, where a crashed worker or a hung run is a failure row.

:func:`run_on_client` submits each batch as a task (:func:`gcs.sweep_tasks.run_batch`, the
study sent with it: a few kB, so a worker that was restarted needs nothing else) and hands each
finished task's rows to ``save``. Two failures a run cannot report itself become rows too:

- **a worker crash** (the process died: a segfault, ``os._exit``, the OOM killer): Dask tries
  the task on other workers and, when it has killed ``allowed-failures + 1`` of them (Dask's
  ``distributed.scheduler.allowed-failures``, 3 by default), gives it up with ``KilledWorker``.
  Every batch given up so is run again one run at a time, alone on the cluster, after all the
  other tasks: the run whose task is given up then is the one that crashes, and its row says
  ``WorkerCrashed: ...``; the others' rows are as any.
- **a hung run** (``timeout_s``): while tasks run, the workers are asked every second or so
  which run each thread is making and for how long (:func:`gcs.sweep_tasks.running`). A run
  past ``timeout_s`` gets the row ``RunTimeout: still running after ... s``, its task is
  cancelled, its worker restarted (by its nanny: ``dask worker`` and LocalCluster have one), and
  the other runs of its batch are submitted again as a new task.
"""

from __future__ import annotations

import secrets
import time
from typing import Callable

from gcs.sweep_tasks import failed_row, run_batch, running

__all__ = ["run_on_client", "POLL_S"]

POLL_S = 1.0  # how often the workers are asked for their runs' times when there is a timeout


class _Watch:
    """The tasks submitted and not yet done, and what to do with each as it ends."""

    def __init__(self, client, study, save: Callable[[list[dict]], None], timeout_s: float | None):
        self.client, self.study, self.save, self.timeout_s = client, study, save, timeout_s
        self.prefix = f"uavcoord-sweep-{study.fingerprint()[:16]}-{secrets.token_hex(3)}"
        self.count = 0
        self.pending: dict[str, tuple[object, list[int]]] = {}  # task key -> (future, its indices)
        self.crashed: list[int] = []  # indices of the batches Dask gave up (KilledWorker)

    def submit(self, batch: list[int]) -> None:
        self.count += 1
        key = f"{self.prefix}-{batch[0]}-{len(batch)}-{self.count}"
        fut = self.client.submit(run_batch, self.study, batch, key, key=key, pure=False)
        self.pending[key] = (fut, batch)

    def drain(self, *, alone: bool) -> None:
        """Until every task submitted has ended: rows saved, hung runs ended, crashes put
        aside (``alone``: a crash is the task's one run's row)."""
        from distributed import KilledWorker, wait

        poll = None if self.timeout_s is None else min(POLL_S, self.timeout_s / 2)
        asked = time.monotonic()
        while self.pending:
            futures = [f for f, _ in self.pending.values()]
            try:
                done = wait(futures, timeout=poll, return_when="FIRST_COMPLETED").done
            except TimeoutError:
                done = set()
            for key in [k for k, (f, _) in self.pending.items() if f in done]:
                fut, batch = self.pending.pop(key)
                try:
                    rows = fut.result()
                except KilledWorker as exc:
                    if alone:
                        self.save([failed_row(self.study, batch[0], _crash_text(exc))])
                    else:
                        self.crashed += batch
                    continue
                self.save(rows)
            if poll is not None and self.pending and time.monotonic() - asked >= poll:
                self._end_hung_runs()
                asked = time.monotonic()

    def _end_hung_runs(self) -> None:
        hung: dict[str, tuple[int, float]] = {}
        restart: set[str] = set()
        for worker, runs in self.client.run(running, on_error="return").items():
            if isinstance(runs, BaseException):
                continue  # a worker going away: its tasks come back by Dask
            for tag, index, seconds in runs:
                if tag in self.pending and seconds > self.timeout_s:
                    hung[tag] = (index, seconds)
                    restart.add(worker)
        for tag, (index, seconds) in hung.items():
            fut, batch = self.pending.pop(tag)
            fut.cancel()
            self.save([failed_row(self.study, index, f"RunTimeout: still running after {self.timeout_s:g} s "
                                                     f"(its worker was restarted)", seconds)])
            rest = [i for i in batch if i != index]
            if rest:
                self.submit(rest)
        if restart:
            self.client.restart_workers(sorted(restart), raise_for_error=False)


def _crash_text(exc: BaseException) -> str:
    return f"WorkerCrashed: the worker process running it died ({type(exc).__name__}: {exc})".splitlines()[0]


def run_on_client(client, study, parts: list[list[int]], save: Callable[[list[dict]], None], *,
                  timeout_s: float | None) -> None:
    """Every batch of ``parts`` run on ``client``'s cluster, each run's row given to ``save``."""
    watch = _Watch(client, study, save, timeout_s)
    try:
        for batch in parts:
            watch.submit(batch)
        watch.drain(alone=False)
        crashed, watch.crashed = watch.crashed, []
        for index in crashed:  # one at a time: a crash now is this run's
            watch.submit([index])
            watch.drain(alone=True)
    finally:
        for fut, _ in watch.pending.values():
            fut.cancel()
