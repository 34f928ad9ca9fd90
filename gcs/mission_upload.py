"""Mission upload with read-back verification, download and clear, vehicle by vehicle (SPEC 7, 10).

The policy on top of the sans-I/O transfers of :mod:`gcs.mission_transfer`, which an injected
``run`` coroutine (:meth:`gcs.exchanges.ExchangeRunner.run`) drives over the link:

- :meth:`VehicleMissions.upload`: upload with the protocol's retries, check the MISSION_ACK,
  read the mission back and compare.  The whole upload is attempted again (``attempts``) after
  a timeout, a lost ACK or a mismatch; a lost ACK alone does not fail it, the read back decides.
  A vehicle error that another attempt cannot fix (:data:`DEFINITIVE_ERRORS`, e.g.
  MAV_MISSION_NO_SPACE) is raised at once: the vehicle keeps the mission in force.
- :meth:`VehicleMissions.upload_all`: concurrent uploads; :class:`FleetUploadError` after all
  have finished if any failed.
- :meth:`VehicleMissions.download`, :meth:`VehicleMissions.clear`, with ``attempts``.

Callers speak plan seqs 0..N-1; ArduPilot's home at item 0 is added and stripped here through
:mod:`gcs.plan_seq`.  One transfer runs at a time per vehicle (a lock per vehicle).
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field
from typing import Awaitable, Callable, Mapping, Sequence

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.mission_items import missions_equal
from gcs.mission_transfer import (
    RETRIES,
    ClearTransfer,
    DownloadTransfer,
    MissionTransferError,
    TransferResult,
    UploadTransfer,
)
from gcs.plan_seq import home_offset, to_plan, to_wire
from gcs.round_trip import RoundTrip
from gcs.vehicle_telemetry import VehicleTelemetry
from mavwire import MissionItem

__all__ = ["TRANSFER_MESSAGES", "DEFINITIVE_ERRORS", "UploadReport", "MissionVerifyError", "FleetUploadError",
           "VehicleMissions"]

TRANSFER_MESSAGES = frozenset({"MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK", "MISSION_COUNT",
                               "MISSION_ITEM", "MISSION_ITEM_INT"})
#: vehicle errors that another attempt will not fix
DEFINITIVE_ERRORS = frozenset({
    mavlink.MAV_MISSION_NO_SPACE, mavlink.MAV_MISSION_UNSUPPORTED, mavlink.MAV_MISSION_UNSUPPORTED_FRAME,
    mavlink.MAV_MISSION_DENIED, mavlink.MAV_MISSION_INVALID, mavlink.MAV_MISSION_INVALID_PARAM1,
    mavlink.MAV_MISSION_INVALID_PARAM2, mavlink.MAV_MISSION_INVALID_PARAM3, mavlink.MAV_MISSION_INVALID_PARAM4,
    mavlink.MAV_MISSION_INVALID_PARAM5_X, mavlink.MAV_MISSION_INVALID_PARAM6_Y, mavlink.MAV_MISSION_INVALID_PARAM7,
})

RunTransfer = Callable[[int, object, frozenset], Awaitable[None]]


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


@dataclass
class _Tally:
    """What the attempts of one upload have cost and met so far."""

    retries: int = 0
    errors: list[Exception] = field(default_factory=list)


def _definitive(exc: MissionTransferError) -> bool:
    return exc.result is TransferResult.VEHICLE_ERROR and exc.mav_result in DEFINITIVE_ERRORS


def _vehicle_error(exc: MissionTransferError) -> bool:
    return exc.result is TransferResult.VEHICLE_ERROR


class VehicleMissions:
    """The missions of every vehicle; ``vehicle(sysid)`` gives its telemetry (or raises VehicleNotFound)."""

    def __init__(self, run: RunTransfer, vehicle: Callable[[int], VehicleTelemetry], *, own_system: int,
                 own_component: int, retries: int = RETRIES, clock: Callable[[], float]):
        self._run, self._vehicle, self._clock = run, vehicle, clock
        self.own_system, self.own_component, self.retries = own_system, own_component, retries
        self._locks: dict[int, asyncio.Lock] = {}
        self._round_trips: dict[int, RoundTrip] = {}  # per vehicle, shared by its transfers

    def _lock(self, sysid: int) -> asyncio.Lock:
        return self._locks.setdefault(sysid, asyncio.Lock())

    def _kw(self, v: VehicleTelemetry) -> dict:
        return dict(target_component=v.component_id, own_system=self.own_system, own_component=self.own_component,
                    retries=self.retries, round_trip=self._round_trips.setdefault(v.sysid, RoundTrip()))

    async def _read_wire(self, v: VehicleTelemetry) -> tuple[tuple[MissionItem, ...], int]:
        """One download: (the items as the vehicle holds them, protocol retries)."""
        t = DownloadTransfer(v.sysid, window=v.profile.download_window, **self._kw(v))
        await self._run(v.sysid, t, TRANSFER_MESSAGES)
        return t.items, t.total_retries

    async def _read(self, v: VehicleTelemetry) -> tuple[tuple[MissionItem, ...], int]:
        """One download: (plan items, protocol retries)."""
        items, retries = await self._read_wire(v)
        return to_plan(items, home_offset(v.autopilot)), retries

    async def _read_back(self, v: VehicleTelemetry, reads: int, tally: _Tally) -> tuple[MissionItem, ...] | None:
        """Up to ``reads`` downloads until one succeeds (the items as the vehicle holds them); None if none did."""
        for _ in range(reads):
            try:
                got, retries = await self._read_wire(v)
            except MissionTransferError as exc:
                tally.errors.append(exc)
                continue
            tally.retries += retries
            return got
        return None

    async def _attempt(self, v: VehicleTelemetry, wire, offset: int, *, verify: bool, reads: int,
                       tally: _Tally, on_accepted: Callable[[], None] | None = None) -> bool | None:
        """One whole upload: True verified, False acknowledged (not verified), None to try again."""
        up = UploadTransfer(v.sysid, wire, ack_retries=1 if verify else None, **self._kw(v))
        acked = False
        try:
            await self._run(v.sysid, up, TRANSFER_MESSAGES)
            acked = True
            if on_accepted is not None:
                on_accepted()
        except MissionTransferError as exc:
            tally.errors.append(exc)
            if _definitive(exc):
                raise
        finally:
            tally.retries += up.total_retries
        if not verify:
            return False if acked else None
        if not acked and not up.all_items_sent:
            return None  # it never got all items: no point reading back
        got = await self._read_back(v, reads, tally)  # the ACK may just have been lost: the read back decides
        if got is None:
            return None
        # the plan's items as sent and as read back, in wire seqs (the home ArduPilot keeps at item 0 left out)
        if len(got) == len(wire) and missions_equal(wire[offset:], got[offset:], v.profile.same_frame):
            return True
        tally.errors.append(MissionVerifyError(v.sysid, to_plan(wire, offset), to_plan(got, offset)))
        return None

    async def upload(self, sysid: int, items: Sequence[MissionItem], *, verify: bool = True,
                     attempts: int = 3, on_accepted: Callable[[], None] | None = None) -> UploadReport:
        """Upload ``items`` (seq 0..N-1); with ``verify`` read back and compare (see the module's doc).
        ``on_accepted``: called when the vehicle's MISSION_ACK accepts an attempt, before its read
        back (a caller may begin the mission then: on a lossy link the read back takes a while)."""
        if attempts < 1:
            raise ValueError(f"attempts: expected >= 1, got {attempts}")
        v = self._vehicle(sysid)
        offset = home_offset(v.autopilot)
        wire = to_wire(items, offset, v.home or v.position)
        t0 = self._clock()
        tally = _Tally()
        async with self._lock(sysid):
            for attempt in range(1, attempts + 1):
                verified = await self._attempt(v, wire, offset, verify=verify, reads=attempts, tally=tally,
                                               on_accepted=on_accepted)
                if verified is not None:
                    return UploadReport(sysid, len(wire) - offset, attempt, verified, tally.retries,
                                        self._clock() - t0)
        raise tally.errors[-1]

    async def upload_all(self, missions: Mapping[int, Sequence[MissionItem]], *, verify: bool = True,
                         attempts: int = 3) -> dict[int, UploadReport]:
        """Concurrent :meth:`upload` to several vehicles; FleetUploadError if any fails (after all finish)."""
        sysids = list(missions)
        results = await asyncio.gather(*(self.upload(s, missions[s], verify=verify, attempts=attempts)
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

    async def _attempts(self, sysid: int, attempts: int, once: Callable[[], Awaitable],
                        final: Callable[[MissionTransferError], bool]):
        """``once()`` under the vehicle's lock until it succeeds, ``attempts`` times, or an error is ``final``."""
        last: MissionTransferError | None = None
        async with self._lock(sysid):
            for _ in range(max(1, attempts)):
                try:
                    return await once()
                except MissionTransferError as exc:
                    last = exc
                    if final(exc):
                        raise
        raise last

    async def download(self, sysid: int, *, attempts: int = 3) -> tuple[MissionItem, ...]:
        """The vehicle's mission as plan items (ArduPilot's home stripped)."""
        v = self._vehicle(sysid)

        async def once():
            return (await self._read(v))[0]
        return await self._attempts(sysid, attempts, once, _definitive)

    async def clear(self, sysid: int, *, attempts: int = 3) -> None:
        """MISSION_CLEAR_ALL; any vehicle error is final."""
        v = self._vehicle(sysid)
        await self._attempts(sysid, attempts, lambda: self._run(sysid, ClearTransfer(sysid, **self._kw(v)),
                                                                TRANSFER_MESSAGES), _vehicle_error)
