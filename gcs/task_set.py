"""The tasks a driver starts: every one kept, each failure reported, all cancelled at the end.

A fire-and-forget ``asyncio.ensure_future`` keeps no reference (the loop may collect the task)
and swallows its exception; a :class:`TaskSet` holds each task until it is done, hands a
failure to ``on_failure(name, exc)`` (the driver logs it in the mission's event log) and
cancels and awaits whatever is still running on :meth:`stop`.
"""

from __future__ import annotations

import asyncio
import logging
from typing import Callable

__all__ = ["TaskSet"]

log = logging.getLogger(__name__)


class TaskSet:
    """Tasks started by :meth:`spawn` (from the running loop's thread)."""

    def __init__(self, on_failure: Callable[[str, BaseException], None]):
        self.on_failure = on_failure
        self.tasks: set[asyncio.Task] = set()

    def __len__(self) -> int:
        return len(self.tasks)

    def spawn(self, coro, name: str) -> asyncio.Task:
        """Run ``coro`` as a task kept until it is done, reported if it fails and cancelled by :meth:`stop`."""
        task = asyncio.get_running_loop().create_task(coro, name=name)
        self.tasks.add(task)
        task.add_done_callback(self._done)
        return task

    def _done(self, task: asyncio.Task) -> None:
        self.tasks.discard(task)
        if not task.cancelled() and task.exception() is not None:
            exc = task.exception()
            log.error("%s failed", task.get_name(), exc_info=exc)
            self.on_failure(task.get_name(), exc)

    async def stop(self) -> None:
        for t in list(self.tasks):
            t.cancel()
        if self.tasks:
            await asyncio.gather(*self.tasks, return_exceptions=True)
