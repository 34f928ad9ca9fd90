"""High-level async API to a team of MAVLink vehicles, for the flight executive (SPEC 7, 10).

:class:`GcsClient` joins one :class:`gcs.links.MavlinkLink`, one :class:`gcs.telemetry.TelemetryStore`
and the sans-I/O mission transfers of :mod:`gcs.mission_transfer`, and offers per-vehicle
coroutines addressed by system id:

- ``upload_mission(sysid, items, verify=True)``: upload with the protocol's retries, check the
  MISSION_ACK, read the mission back and compare; the whole upload is retried (``attempts``)
  on a timeout, a lost ACK or a mismatch, and a typed error is raised otherwise.
  ``upload_missions({sysid: items})`` runs them concurrently (``asyncio.gather``).
- ``download_mission``, ``clear_mission``; ``command_long`` -> COMMAND_ACK result (re-sent with
  an incremented ``confirmation`` on timeout); ``set_current`` (MAV_CMD_DO_SET_MISSION_CURRENT),
  ``start_mission`` (MAV_CMD_MISSION_START), ``change_speed`` (MAV_CMD_DO_CHANGE_SPEED, speed
  type 0 = airspeed), ``return_to_launch``; ``param_set`` / ``param_get`` / ``param_request_list``.
- Telemetry events (:mod:`gcs.telemetry`: discovery, link lost / regained, parameter and limits
  changes, mission item reached with the vehicle's time stamp, mission progress, status text)
  through ``subscribe()`` (an async iterator with its own queue) or ``add_listener(callback)``.

ArduPilot convention (HEARTBEAT.autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA): mission item 0 is
home.  The client inserts a home item at seq 0 on upload, strips it on download, and offsets
``set_current`` / ``start_mission``; callers always use plan seqs 0..N-1.

One mission transfer runs at a time per vehicle (a lock); transfers to different vehicles,
commands and parameter requests run concurrently.  Everything runs on the caller's event loop;
``close()`` cancels the background poller and closes the sockets.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Mapping, Sequence

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.links import GCS_COMPONENT_ID, GCS_SYSTEM_ID, MavlinkLink
from gcs.mission_items import MissionItem, missions_equal, renumber
from gcs.mission_transfer import (
    RETRIES,
    ClearTransfer,
    DownloadTransfer,
    MissionTransferError,
    TransferResult,
    UploadTransfer,
)
from gcs.telemetry import (
    LINK_LOST_S,
    SENSOR_RANGE_PARAMS,
    SPEED_MAX_PARAM,
    SPEED_MIN_PARAM,
    LinkRegained,
    TelemetryStore,
    VehicleDiscovered,
    VehicleLimits,
    VehicleState,
)
from gcs.tlog import TlogWriter
from planner.scenario import Origin

__all__ = [
    "GcsClient",
    "EventStream",
    "UploadReport",
    "VehicleNotFound",
    "CommandError",
    "CommandTimeout",
    "ParamError",
    "MissionVerifyError",
    "FleetUploadError",
    "COMMAND_TIMEOUT_S",
    "PARAM_TIMEOUT_S",
]

log = logging.getLogger(__name__)

COMMAND_TIMEOUT_S = 1.0
PARAM_TIMEOUT_S = 1.0
_TRANSFER_MSGS = frozenset({"MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK", "MISSION_COUNT",
                            "MISSION_ITEM", "MISSION_ITEM_INT"})
# vehicle errors that another attempt will not fix
_DEFINITIVE = frozenset({
    mavlink.MAV_MISSION_NO_SPACE, mavlink.MAV_MISSION_UNSUPPORTED, mavlink.MAV_MISSION_UNSUPPORTED_FRAME,
    mavlink.MAV_MISSION_DENIED, mavlink.MAV_MISSION_INVALID, mavlink.MAV_MISSION_INVALID_PARAM1,
    mavlink.MAV_MISSION_INVALID_PARAM2, mavlink.MAV_MISSION_INVALID_PARAM3, mavlink.MAV_MISSION_INVALID_PARAM4,
    mavlink.MAV_MISSION_INVALID_PARAM5_X, mavlink.MAV_MISSION_INVALID_PARAM6_Y, mavlink.MAV_MISSION_INVALID_PARAM7,
})


class VehicleNotFound(LookupError):
    """No HEARTBEAT has been seen from this system id."""


class CommandError(Exception):
    """COMMAND_ACK with a result other than MAV_RESULT_ACCEPTED; ``result`` is the MAV_RESULT."""

    def __init__(self, sysid: int, command: int, result: int | None, message: str | None = None):
        cmd = mavlink.enums["MAV_CMD"][command].name if command in mavlink.enums["MAV_CMD"] else str(command)
        res = (mavlink.enums["MAV_RESULT"][result].name if result in mavlink.enums["MAV_RESULT"] else str(result))
        super().__init__(message or f"system {sysid}: {cmd} -> {res}")
        self.sysid, self.command, self.result = sysid, command, result


class CommandTimeout(CommandError):
    """No COMMAND_ACK after all retries (``result`` is None)."""


class ParamError(Exception):
    """A parameter request timed out or the parameter does not exist."""

    def __init__(self, sysid: int, name: str, message: str):
        super().__init__(f"system {sysid}: parameter {name!r}: {message}")
        self.sysid, self.name = sysid, name


class MissionVerifyError(MissionTransferError):
    """The mission read back differs from the mission sent."""

    def __init__(self, sysid: int, sent: Sequence[MissionItem], got: Sequence[MissionItem]):
        super().__init__(TransferResult.PROTOCOL_ERROR,
                         f"system {sysid}: mission read back differs ({len(got)} items, {len(sent)} sent)")
        self.sysid, self.sent, self.got = sysid, tuple(sent), tuple(got)


class FleetUploadError(Exception):
    """Some of the concurrent uploads of ``upload_missions`` failed."""

    def __init__(self, reports: dict, errors: dict):
        super().__init__("mission upload failed for systems " + ", ".join(
            f"{s} ({e})" for s, e in sorted(errors.items())))
        self.reports, self.errors = reports, errors


@dataclass(frozen=True)
class UploadReport:
    sysid: int
    items: int  # plan items (ArduPilot's home not counted)
    attempts: int  # whole-upload attempts used
    verified: bool  # the read back matched
    retries: int  # protocol retries over all transfers of this upload
    duration_s: float


class EventStream:
    """Async iterator over telemetry events; ``close()`` (or leaving ``async with``) unsubscribes."""

    def __init__(self, client: "GcsClient", maxsize: int):
        self._client = client
        self._queue: asyncio.Queue = asyncio.Queue(maxsize)
        self.dropped = 0  # events dropped because the queue was full

    def _put(self, ev) -> None:
        try:
            self._queue.put_nowait(ev)
        except asyncio.QueueFull:
            self.dropped += 1

    async def get(self, timeout_s: float | None = None):
        """Next event; raises TimeoutError after ``timeout_s``."""
        if timeout_s is None:
            return await self._queue.get()
        return await asyncio.wait_for(self._queue.get(), timeout_s)

    def get_nowait(self):
        return self._queue.get_nowait()

    def empty(self) -> bool:
        return self._queue.empty()

    def close(self) -> None:
        self._client._streams.discard(self)

    def __aiter__(self):
        return self

    async def __anext__(self):
        return await self._queue.get()

    async def __aenter__(self):
        return self

    async def __aexit__(self, *exc):
        self.close()


class GcsClient:
    """The GCS's view of its vehicles. ``async with GcsClient(listen="udpin:127.0.0.1:14550") as gcs:``."""

    def __init__(self, *, listen: str | None = "udpin:0.0.0.0:14550", connect: Sequence[str] = (),
                 origin: Origin | None = None, tlog: str | Path | TlogWriter | None = None,
                 signing_key: bytes | None = None, link_lost_s: float = LINK_LOST_S,
                 mission_retries: int = RETRIES, system_id: int = GCS_SYSTEM_ID,
                 component_id: int = GCS_COMPONENT_ID, poll_period_s: float = 0.05,
                 fetch_limits: bool = True, clock: Callable[[], float] = time.monotonic):
        self.clock = clock
        self.fetch_limits = fetch_limits
        self._tasks: set[asyncio.Task] = set()
        self.link = MavlinkLink(listen=listen, connect=connect, tlog=tlog, signing_key=signing_key,
                                system_id=system_id, component_id=component_id, clock=clock)
        self.telemetry = TelemetryStore(origin=origin, link_lost_s=link_lost_s, own_system=system_id)
        self.mission_retries = mission_retries
        self.poll_period_s = poll_period_s
        self._streams: set[EventStream] = set()
        self._listeners: list[Callable] = []
        self._mission_queues: dict[int, asyncio.Queue] = {}
        self._mission_locks: dict[int, asyncio.Lock] = {}
        self._cmd_waiters: dict[tuple[int, int], asyncio.Future] = {}
        self._cmd_locks: dict[tuple[int, int], asyncio.Lock] = {}
        self._param_waiters: dict[tuple[int, str], list[asyncio.Future]] = {}
        self._param_collectors: dict[int, list[Callable]] = {}
        self._poll_task: asyncio.Task | None = None
        self._remove_handler: Callable | None = None
        self.recent_events: deque = deque(maxlen=1000)

    # ------------------------------------------------------------------ lifecycle

    async def open(self) -> "GcsClient":
        await self.link.open()
        self._remove_handler = self.link.add_handler(self._on_message)
        self._poll_task = asyncio.create_task(self._poll_loop(), name="gcs-telemetry-poll")
        return self

    async def close(self) -> None:
        for t in list(self._tasks):
            t.cancel()
        for t in list(self._tasks):
            try:
                await t
            except (asyncio.CancelledError, Exception):
                pass
        self._tasks.clear()
        if self._poll_task is not None:
            self._poll_task.cancel()
            try:
                await self._poll_task
            except asyncio.CancelledError:
                pass
            self._poll_task = None
        if self._remove_handler is not None:
            self._remove_handler()
            self._remove_handler = None
        await self.link.close()

    async def __aenter__(self) -> "GcsClient":
        return await self.open()

    async def __aexit__(self, *exc) -> None:
        await self.close()

    async def _poll_loop(self) -> None:
        while True:
            self._emit(self.telemetry.poll(self.clock()))
            await asyncio.sleep(self.poll_period_s)

    # ------------------------------------------------------------------ events

    def subscribe(self, *, maxsize: int = 0) -> EventStream:
        """A new event stream receiving every telemetry event from now on."""
        s = EventStream(self, maxsize)
        self._streams.add(s)
        return s

    def add_listener(self, callback: Callable[[object], None]) -> Callable[[], None]:
        """``callback(event)`` on the loop for every event (must not block); returns a remover."""
        self._listeners.append(callback)
        return lambda: self._listeners.remove(callback) if callback in self._listeners else None

    def _emit(self, events: Iterable) -> None:
        for ev in events:
            self.recent_events.append(ev)
            if self.fetch_limits and isinstance(ev, (VehicleDiscovered, LinkRegained)):
                task = asyncio.get_running_loop().create_task(self._fetch_limits(ev.sysid))
                self._tasks.add(task)
                task.add_done_callback(self._tasks.discard)
            for s in tuple(self._streams):
                s._put(ev)
            for cb in tuple(self._listeners):
                try:
                    cb(ev)
                except Exception:
                    log.exception("event listener failed on %r", ev)

    # ------------------------------------------------------------------ receive

    def _on_message(self, msg, now: float) -> None:
        sysid = msg.get_srcSystem()
        kind = msg.get_type()
        self._emit(self.telemetry.update(msg, now))
        if kind in _TRANSFER_MSGS:
            q = self._mission_queues.get(sysid)
            if q is not None:
                q.put_nowait(msg)
        elif kind == "COMMAND_ACK":
            fut = self._cmd_waiters.get((sysid, msg.command))
            if fut is not None and not fut.done() and msg.result != mavlink.MAV_RESULT_IN_PROGRESS:
                fut.set_result(int(msg.result))
        elif kind == "PARAM_VALUE":
            name = msg.param_id.decode("ascii", "replace") if isinstance(msg.param_id, bytes) else str(msg.param_id)
            name = name.rstrip("\x00")
            for fut in self._param_waiters.pop((sysid, name), ()):
                if not fut.done():
                    fut.set_result(msg)
            for collect in tuple(self._param_collectors.get(sysid, ())):
                collect(name, msg)

    # ------------------------------------------------------------------ vehicles

    @property
    def sysids(self) -> list[int]:
        return self.telemetry.sysids

    def state(self, sysid: int) -> VehicleState:
        if sysid not in self.telemetry:
            raise VehicleNotFound(f"no HEARTBEAT from system {sysid}")
        return self.telemetry.state(sysid, self.clock())

    async def wait_for_vehicles(self, sysids: Iterable[int] | int, *, timeout_s: float = 10.0) -> list[int]:
        """Wait until these system ids (or this many vehicles) have sent a HEARTBEAT; all seen so far."""
        if not isinstance(sysids, int):
            sysids = sorted(set(sysids))
        deadline = self.clock() + timeout_s
        while True:
            have = self.telemetry.sysids
            if (len(have) >= sysids) if isinstance(sysids, int) else set(sysids) <= set(have):
                return have
            if self.clock() >= deadline:
                raise TimeoutError(f"vehicles {sysids} not all seen within {timeout_s} s (have {have})")
            await asyncio.sleep(0.02)

    async def _fetch_limits(self, sysid: int) -> None:
        try:
            await self.refresh_limits(sysid)
        except (ParamError, VehicleNotFound):
            log.warning("system %s: could not read its limit parameters", sysid)

    async def refresh_limits(self, sysid: int, *, timeout_s: float = 0.5, retries: int = 3) -> VehicleLimits:
        """Read AIRSPEED_MIN, AIRSPEED_MAX and the sensor-range parameter; the vehicle's limits.

        Done automatically when a vehicle is discovered or comes back (``fetch_limits``).
        A sensor-range parameter the vehicle does not have is skipped.
        """
        await asyncio.gather(self.param_get(sysid, SPEED_MIN_PARAM, timeout_s=timeout_s, retries=retries),
                             self.param_get(sysid, SPEED_MAX_PARAM, timeout_s=timeout_s, retries=retries))
        for name in SENSOR_RANGE_PARAMS:
            try:
                await self.param_get(sysid, name, timeout_s=timeout_s, retries=retries)
                break
            except ParamError:
                continue
        return self.telemetry.limits(sysid)

    def _require(self, sysid: int) -> int:
        if sysid not in self.telemetry:
            raise VehicleNotFound(f"no HEARTBEAT from system {sysid}")
        return self.telemetry.state(sysid).component_id

    def send(self, msg, sysid: int | None = None) -> int:
        """Send any pymavlink message to ``sysid`` (None: everyone); datagrams sent."""
        return self.link.send(msg, sysid)

    # ------------------------------------------------------------------ mission

    async def _run_transfer(self, sysid: int, transfer) -> None:
        q: asyncio.Queue = asyncio.Queue()
        self._mission_queues[sysid] = q
        try:
            self.link.send_many(transfer.start(self.clock()), sysid)
            while not transfer.done:
                timeout = max(0.0, transfer.deadline - self.clock())
                try:
                    msg = await asyncio.wait_for(q.get(), timeout)
                except TimeoutError:
                    out = transfer.poll(self.clock())
                else:
                    out = transfer.handle(msg, self.clock())
                self.link.send_many(out, sysid)
        except asyncio.CancelledError:
            self.link.send_many(transfer.cancel(), sysid)
            raise
        finally:
            if self._mission_queues.get(sysid) is q:
                del self._mission_queues[sysid]
        if transfer.result is not TransferResult.SUCCESS:
            raise transfer.error

    def _lock(self, sysid: int) -> asyncio.Lock:
        return self._mission_locks.setdefault(sysid, asyncio.Lock())

    def _home_item(self, sysid: int) -> MissionItem:
        st = self.telemetry.state(sysid)
        p = st.home or st.position
        if p is None:
            return MissionItem(seq=0, frame=mavlink.MAV_FRAME_GLOBAL_INT, command=mavlink.MAV_CMD_NAV_WAYPOINT)
        return MissionItem(seq=0, frame=mavlink.MAV_FRAME_GLOBAL_INT, command=mavlink.MAV_CMD_NAV_WAYPOINT,
                           x_degE7=int(round(p.lat_deg * 1e7)), y_degE7=int(round(p.lon_deg * 1e7)), z_m=p.alt_msl_m)

    def _wire_items(self, sysid: int, items: Sequence[MissionItem]) -> tuple[MissionItem, ...]:
        items = tuple(items)
        for i, it in enumerate(items):
            if not isinstance(it, MissionItem):
                raise ValueError(f"item {i}: expected a MissionItem, got {type(it).__name__}")
            if it.seq != i:
                raise ValueError(f"item {i}: expected seq {i}, got {it.seq}")
        if self.telemetry.is_ardupilot(sysid):
            return (self._home_item(sysid),) + renumber(items, 1)
        return items

    def _plan_items(self, sysid: int, wire: Sequence[MissionItem]) -> tuple[MissionItem, ...]:
        if self.telemetry.is_ardupilot(sysid):
            return renumber(wire[1:], 0)
        return tuple(wire)

    def _transfer_kw(self, comp: int) -> dict:
        return dict(target_component=comp, own_system=self.link.system_id, own_component=self.link.component_id,
                    retries=self.mission_retries)

    async def _download_wire(self, sysid: int, comp: int) -> tuple[tuple[MissionItem, ...], int]:
        t = DownloadTransfer(sysid, **self._transfer_kw(comp))
        try:
            await self._run_transfer(sysid, t)
        finally:
            retries = t.total_retries
        return t.items, retries

    async def upload_mission(self, sysid: int, items: Sequence[MissionItem], *, verify: bool = True,
                             attempts: int = 3) -> UploadReport:
        """Upload ``items`` (seq 0..N-1); with ``verify`` read back and compare.

        Raises VehicleNotFound, ValueError (bad items), MissionTransferError (result TIMEOUT /
        VEHICLE_ERROR with mav_result / PROTOCOL_ERROR after ``attempts``; a definitive vehicle
        error such as MAV_MISSION_NO_SPACE at once) or MissionVerifyError.
        """
        if attempts < 1:
            raise ValueError(f"attempts: expected >= 1, got {attempts}")
        comp = self._require(sysid)
        wire = self._wire_items(sysid, items)
        plan = self._plan_items(sysid, wire)
        t0 = self.clock()
        retries = 0
        last: Exception | None = None
        async with self._lock(sysid):
            for attempt in range(1, attempts + 1):
                up = UploadTransfer(sysid, wire, ack_retries=1 if verify else None, **self._transfer_kw(comp))
                acked = False
                try:
                    await self._run_transfer(sysid, up)
                    acked = True
                except MissionTransferError as exc:
                    last = exc
                    if exc.result is TransferResult.VEHICLE_ERROR and exc.mav_result in _DEFINITIVE:
                        raise
                finally:
                    retries += up.total_retries
                if not verify:
                    if acked:
                        return UploadReport(sysid, len(plan), attempt, False, retries, self.clock() - t0)
                    continue
                if not acked and not up.all_items_sent:
                    continue  # it never got all items: no point reading back
                got = None
                for _ in range(attempts):  # the ACK may just have been lost: the read back decides
                    try:
                        got, r = await self._download_wire(sysid, comp)
                        retries += r
                        break
                    except MissionTransferError as exc:
                        last = exc
                if got is None:
                    continue
                if missions_equal(self._plan_items(sysid, got), plan):
                    return UploadReport(sysid, len(plan), attempt, True, retries, self.clock() - t0)
                last = MissionVerifyError(sysid, plan, self._plan_items(sysid, got))
        assert last is not None
        raise last

    async def upload_missions(self, missions: Mapping[int, Sequence[MissionItem]], *, verify: bool = True,
                              attempts: int = 3) -> dict[int, UploadReport]:
        """Concurrent ``upload_mission`` to several vehicles; FleetUploadError if any fails (after all finish)."""
        sysids = list(missions)
        results = await asyncio.gather(*(self.upload_mission(s, missions[s], verify=verify, attempts=attempts)
                                         for s in sysids), return_exceptions=True)
        reports, errors = {}, {}
        for s, r in zip(sysids, results):
            if isinstance(r, BaseException):
                if isinstance(r, asyncio.CancelledError):
                    raise r
                errors[s] = r
            else:
                reports[s] = r
        if errors:
            raise FleetUploadError(reports, errors)
        return reports

    async def download_mission(self, sysid: int, *, attempts: int = 3) -> tuple[MissionItem, ...]:
        """The vehicle's mission as plan items (ArduPilot's home stripped)."""
        comp = self._require(sysid)
        last: Exception | None = None
        async with self._lock(sysid):
            for _ in range(max(1, attempts)):
                try:
                    wire, _r = await self._download_wire(sysid, comp)
                    return self._plan_items(sysid, wire)
                except MissionTransferError as exc:
                    last = exc
                    if exc.result is TransferResult.VEHICLE_ERROR and exc.mav_result in _DEFINITIVE:
                        raise
        raise last

    async def clear_mission(self, sysid: int, *, attempts: int = 3) -> None:
        comp = self._require(sysid)
        last: Exception | None = None
        async with self._lock(sysid):
            for _ in range(max(1, attempts)):
                try:
                    await self._run_transfer(sysid, ClearTransfer(sysid, **self._transfer_kw(comp)))
                    return
                except MissionTransferError as exc:
                    last = exc
                    if exc.result is TransferResult.VEHICLE_ERROR:
                        raise
        raise last

    # ------------------------------------------------------------------ commands

    async def command_long(self, sysid: int, command: int, *params: float, timeout_s: float = COMMAND_TIMEOUT_S,
                           retries: int = RETRIES, check: bool = True) -> int:
        """COMMAND_LONG with up to 7 params; returns the COMMAND_ACK's MAV_RESULT.

        Re-sent (``confirmation`` + 1) after each ``timeout_s`` without an ACK; CommandTimeout after
        ``retries`` re-sends; with ``check`` a result other than ACCEPTED raises CommandError.
        """
        if len(params) > 7:
            raise ValueError(f"expected at most 7 params, got {len(params)}")
        comp = self._require(sysid)
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        key = (sysid, command)
        lock = self._cmd_locks.setdefault(key, asyncio.Lock())
        async with lock:
            fut = asyncio.get_running_loop().create_future()
            self._cmd_waiters[key] = fut
            try:
                for confirmation in range(retries + 1):
                    self.link.send(mavlink.MAVLink_command_long_message(sysid, comp, command, min(confirmation, 255), *p),
                                   sysid)
                    try:
                        result = await asyncio.wait_for(asyncio.shield(fut), timeout_s)
                    except TimeoutError:
                        continue
                    if check and result != mavlink.MAV_RESULT_ACCEPTED:
                        raise CommandError(sysid, command, result)
                    return result
            finally:
                if self._cmd_waiters.get(key) is fut:
                    del self._cmd_waiters[key]
                if not fut.done():
                    fut.cancel()
        raise CommandTimeout(sysid, command, None, f"system {sysid}: no COMMAND_ACK for command {command} "
                                                   f"after {retries + 1} sends")

    def _seq_offset(self, sysid: int) -> int:
        return 1 if self.telemetry.is_ardupilot(sysid) else 0

    async def set_current(self, sysid: int, seq: int, **kw) -> int:
        """MAV_CMD_DO_SET_MISSION_CURRENT to plan item ``seq``."""
        if seq < 0:
            raise ValueError(f"seq: expected >= 0, got {seq}")
        self._require(sysid)
        return await self.command_long(sysid, mavlink.MAV_CMD_DO_SET_MISSION_CURRENT,
                                       seq + self._seq_offset(sysid), **kw)

    async def start_mission(self, sysid: int, first_seq: int = 0, last_seq: int | None = None, **kw) -> int:
        """MAV_CMD_MISSION_START (param1 first item, param2 last item; default the whole mission)."""
        self._require(sysid)
        off = self._seq_offset(sysid)
        first = first_seq + off if (first_seq or off) else 0
        last = 0 if last_seq is None else last_seq + off
        return await self.command_long(sysid, mavlink.MAV_CMD_MISSION_START, first, last, **kw)

    async def change_speed(self, sysid: int, airspeed_mps: float, *, throttle_pct: float = -1.0, **kw) -> int:
        """MAV_CMD_DO_CHANGE_SPEED, speed type 0 (airspeed), m/s; throttle -1 = unchanged."""
        if not (math.isfinite(airspeed_mps) and airspeed_mps > 0):
            raise ValueError(f"airspeed_mps: expected a positive speed, got {airspeed_mps!r}")
        return await self.command_long(sysid, mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, airspeed_mps, throttle_pct, **kw)

    async def return_to_launch(self, sysid: int, **kw) -> int:
        return await self.command_long(sysid, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, **kw)

    # ------------------------------------------------------------------ parameters

    async def _param_exchange(self, sysid: int, name: str, make_msg: Callable, timeout_s: float, retries: int):
        if len(name.encode("ascii")) > 16:
            raise ValueError(f"parameter name {name!r}: expected at most 16 ASCII characters")
        loop = asyncio.get_running_loop()
        for _ in range(retries + 1):
            fut = loop.create_future()
            self._param_waiters.setdefault((sysid, name), []).append(fut)
            self.link.send(make_msg(), sysid)
            try:
                return await asyncio.wait_for(fut, timeout_s)
            except TimeoutError:
                continue
            finally:
                waiters = self._param_waiters.get((sysid, name))
                if waiters and fut in waiters:
                    waiters.remove(fut)
        raise ParamError(sysid, name, f"no PARAM_VALUE after {retries + 1} requests")

    async def param_get(self, sysid: int, name: str, *, timeout_s: float = PARAM_TIMEOUT_S,
                        retries: int = RETRIES) -> float:
        """PARAM_REQUEST_READ by name -> value."""
        comp = self._require(sysid)
        msg = await self._param_exchange(
            sysid, name, lambda: mavlink.MAVLink_param_request_read_message(sysid, comp, name.encode("ascii"), -1),
            timeout_s, retries)
        return float(msg.param_value)

    async def param_set(self, sysid: int, name: str, value: float, *,
                        param_type: int = mavlink.MAV_PARAM_TYPE_REAL32, timeout_s: float = PARAM_TIMEOUT_S,
                        retries: int = RETRIES) -> float:
        """PARAM_SET -> the value the vehicle reports back (it may clamp or refuse: compare if it matters)."""
        comp = self._require(sysid)
        msg = await self._param_exchange(
            sysid, name,
            lambda: mavlink.MAVLink_param_set_message(sysid, comp, name.encode("ascii"), float(value), param_type),
            timeout_s, retries)
        return float(msg.param_value)

    async def param_request_list(self, sysid: int, *, timeout_s: float = 10.0, idle_s: float = 0.5) -> dict[str, float]:
        """All parameters: PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for any missing."""
        comp = self._require(sysid)
        got: dict[int, tuple[str, float]] = {}
        count: list[int | None] = [None]
        changed = asyncio.Event()

        def collect(name: str, msg) -> None:
            if msg.param_index == 65535 or msg.param_count == 0:
                return
            count[0] = msg.param_count
            got[msg.param_index] = (name, float(msg.param_value))
            changed.set()

        self._param_collectors.setdefault(sysid, []).append(collect)
        deadline = self.clock() + timeout_s
        try:
            self.link.send(mavlink.MAVLink_param_request_list_message(sysid, comp), sysid)
            while count[0] is None or len(got) < count[0]:
                if self.clock() >= deadline:
                    raise ParamError(sysid, "*", f"got {len(got)} of {count[0]} parameters in {timeout_s} s")
                changed.clear()
                try:
                    await asyncio.wait_for(changed.wait(), min(idle_s, max(0.01, deadline - self.clock())))
                except TimeoutError:
                    if count[0] is None:
                        self.link.send(mavlink.MAVLink_param_request_list_message(sysid, comp), sysid)
                    else:
                        for idx in [i for i in range(count[0]) if i not in got][:20]:
                            self.link.send(mavlink.MAVLink_param_request_read_message(sysid, comp, b"", idx), sysid)
        finally:
            self._param_collectors[sysid].remove(collect)
        return {name: value for name, value in got.values()}
