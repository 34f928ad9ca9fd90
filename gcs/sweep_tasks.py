"""The sweep's tasks: (study, index) -> result row, pure, wherever it runs.

:func:`run_index` makes run ``index`` of a study (:meth:`gcs.sweep_study.Study.inputs`), runs
its kind (:mod:`gcs.sweep_kinds`) and returns its row (:mod:`gcs.sweep_columns`). A failure of
the run -- a scenario the axes made invalid, a planner error, anything a run raises -- is the
row's ``error``, never the sweep's end. :func:`run_batch` runs several indices in one task, so
that a millisecond run does not pay a scheduler's overhead each (Dask's is about 1 ms a task);
the rows are those of :func:`run_index` all the same.

Failures no run can report itself -- its worker process died, or it never returned -- are made
into rows by whoever watches the tasks (:mod:`gcs.sweep_dask`) with :func:`failed_row`. For
that, each thread that runs a run says which (:func:`running`: the task's tag, the index, how
long it has run), and :func:`run_index` with ``alarm_s`` (the main thread of this process only:
``--workers 0``) ends a run that takes longer with :class:`RunTimeout`, by :func:`alarm` (a
SIGALRM time limit on a block, which nests; the tests limit a whole sweep with it too).
"""

from __future__ import annotations

import signal
import threading
import time
from contextlib import contextmanager, nullcontext
from typing import Iterable, Iterator

from gcs.sweep_columns import COLUMNS, coerce, schema
from gcs.sweep_kinds import ROWS

__all__ = ["run_index", "run_batch", "failed_row", "running", "RunTimeout", "alarm"]

_RUNNING: dict[int, tuple[str, int, float]] = {}  # thread id -> (task tag, index, time.monotonic() at its start)
_RUNNING_LOCK = threading.Lock()


class RunTimeout(Exception):
    """A run took longer than the sweep's per-run timeout."""


def running() -> list[tuple[str, int, float]]:
    """(task tag, index, seconds so far) of each run this process is making now."""
    now = time.monotonic()
    with _RUNNING_LOCK:
        return [(tag, index, now - t0) for tag, index, t0 in _RUNNING.values()]


@contextmanager
def _announced(tag: str, index: int) -> Iterator[None]:
    me = threading.get_ident()
    with _RUNNING_LOCK:
        _RUNNING[me] = (tag, int(index), time.monotonic())
    try:
        yield
    finally:
        with _RUNNING_LOCK:
            _RUNNING.pop(me, None)


@contextmanager
def alarm(seconds: float, error: BaseException) -> Iterator[None]:
    """Raise ``error`` in the block if it is still running after ``seconds`` (> 0).

    The main thread only (a POSIX real-time interval timer, SIGALRM). Alarms nest: one already set
    when the block starts still rings at its own time, with its own handler (called from ours),
    and when the block ends its handler is back and its timer set for what is left of it."""
    if not seconds > 0:
        raise ValueError(f"alarm: expected a time above 0 s, got {seconds}")
    start = time.monotonic()
    outer_left_s, outer_every_s = signal.getitimer(signal.ITIMER_REAL)  # (0, 0): no alarm set
    outer_first = 0.0 < outer_left_s < seconds
    outer_rang = False

    def ring(signum, frame):
        nonlocal outer_first, outer_rang
        if not outer_first:
            raise error
        outer_first, outer_rang = False, True  # the outer alarm's time: its handler, then ours
        if callable(previous):
            previous(signum, frame)
        signal.setitimer(signal.ITIMER_REAL, max(seconds - (time.monotonic() - start), 1e-6))

    previous = signal.signal(signal.SIGALRM, ring)
    signal.setitimer(signal.ITIMER_REAL, outer_left_s if outer_first else seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        if outer_left_s > 0 and not outer_rang:
            left_s = outer_left_s - (time.monotonic() - start)
            signal.setitimer(signal.ITIMER_REAL, max(left_s, 1e-6), outer_every_s)
        elif outer_rang and outer_every_s > 0:
            signal.setitimer(signal.ITIMER_REAL, outer_every_s, outer_every_s)


def _alarm(seconds: float | None):
    """RunTimeout after ``seconds`` (None: never): :func:`alarm`."""
    return nullcontext() if seconds is None else alarm(seconds, RunTimeout(f"still running after {seconds:g} s"))


def _inputs_columns(study, values) -> dict:
    types = {f.name: f.type for f in schema(study)}
    return {a.column: coerce(values.get(a.key), types[a.column]) for a in study.axes}


def _row(study, index: int, values: dict, out: dict, error: str | None, elapsed_s: float | None) -> dict:
    row = {"index": int(index), "draw": int(index) % study.draws, "kind": str(study.kind), "error": error,
           "elapsed_s": elapsed_s}
    row.update(_inputs_columns(study, values))
    row.update({c.name: out.get(c.name) for c in COLUMNS[study.kind]})
    return row


def run_index(study, index: int, *, tag: str = "", alarm_s: float | None = None) -> dict:
    """Row of run ``index`` (every column of the study's schema). ``tag`` names the task in
    :func:`running`; ``alarm_s``: a RunTimeout row after that long (main thread only)."""
    t0 = time.perf_counter()
    values: dict = {}
    out: dict = {}
    error = None
    try:
        with _announced(tag, index):
            values = study.values(index)
            with _alarm(alarm_s):
                out = ROWS[study.kind](study.inputs(index, values))
    except Exception as exc:  # a failed run is a row, not the sweep's end
        error = f"{type(exc).__name__}: {exc}".splitlines()[0]
        out = {}
    return _row(study, index, values, out, error, time.perf_counter() - t0)


def run_batch(study, indices: Iterable[int], tag: str = "") -> list[dict]:
    """Rows of ``indices``, in that order."""
    return [run_index(study, i, tag=tag) for i in indices]


def failed_row(study, index: int, error: str, elapsed_s: float | None = None) -> dict:
    """The row of run ``index`` that ended without a row of its own (its inputs, ``error``)."""
    try:
        values = study.values(index)
    except Exception:  # noqa: BLE001  (its inputs are then unknown, as in run_index)
        values = {}
    return _row(study, index, values, {}, error, elapsed_s)
