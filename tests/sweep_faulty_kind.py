"""A rollout kind that misbehaves on purpose, for the sweep's crash and timeout tests: run
``CRASH`` ends its worker process (``os._exit``, as a segfault would), run ``HANG`` never returns;
every other run is :func:`gcs.sweep_kinds.rollout_row` as usual.

:class:`FaultyRollouts` is a Dask worker plugin: it installs the kind in each worker, and again
in every worker that replaces one (a restarted worker gets the plugins of the cluster). The
module is imported by the workers (tests/ is on their path as on the test process's).
"""

from __future__ import annotations

import os
import threading

from distributed.diagnostics.plugin import WorkerPlugin

from gcs.sweep_kinds import ROWS, rollout_row
from gcs.sweep_options import RunKind

CRASH, HANG = 4, 9


def faulty_rollout_row(inputs) -> dict:
    if inputs.index == CRASH:
        os._exit(17)
    if inputs.index == HANG:
        threading.Event().wait()  # forever: until its worker is restarted
    return rollout_row(inputs)


class FaultyRollouts(WorkerPlugin):
    name = "uavcoord-faulty-rollouts"

    def setup(self, worker) -> None:
        ROWS[RunKind.ROLLOUT] = faulty_rollout_row
