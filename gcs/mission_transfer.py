"""GCS side of the MAVLink mission protocol as sans-I/O state machines (SPEC 7, 10; STYLE 7).

Modelled on MAVSDK's ``mavlink_mission_transfer_client``: one object per transfer with an
explicit :class:`Step` and :class:`TransferResult`, the protocol's documented defaults
(:data:`TIMEOUT_S` 1500 ms operation timeout, :data:`ITEM_TIMEOUT_S` 250 ms item re-request,
:data:`RETRIES` 5) and an injected clock: the caller passes ``now`` (seconds, any monotonic
origin) to ``start(now)``, ``handle(msg, now)`` and ``poll(now)``, each returning the pymavlink
messages to send, and calls ``poll`` no later than :attr:`deadline`.

- :class:`UploadTransfer`: MISSION_COUNT -> answers each MISSION_REQUEST_INT *and* legacy
  MISSION_REQUEST (which ArduPilot still sends) with MISSION_ITEM_INT -> MISSION_ACK.
  No request after COUNT: COUNT is re-sent; no request / ACK after an item: that item is
  re-sent (a vehicle that already has it re-requests the one it expects or re-acknowledges).
  A request for seq >= count ends the transfer with an error ACK (MAV_MISSION_INVALID_SEQUENCE).
  MISSION_ACK(INVALID_SEQUENCE) while items remain is tolerated (the vehicle keeps requesting).
- :class:`DownloadTransfer`: MISSION_REQUEST_LIST -> MISSION_COUNT -> MISSION_REQUEST_INT per
  item (re-requested after 250 ms) -> MISSION_ACK(ACCEPTED).  Duplicates are ignored; legacy
  MISSION_ITEM is accepted and converted.  With ``window`` > 1 up to that many requests are
  out at once (for vehicles that answer each request on its own, as ArduPilot).
- :class:`ClearTransfer`: MISSION_CLEAR_ALL -> MISSION_ACK (CLEAR_ALL re-sent as COUNT is).

A message that expects an answer is sent again after the link's measured retransmission timeout
(RFC 6298), and a transfer gives up with ``TIMEOUT`` after RETRIES + 1 step timeouts without
progress (:mod:`gcs.transfer_base`: the timer, the results, the typed error); waiting for an
upload's final ACK, after ``ack_retries`` re-sends of the last item. An upload's re-sent item
that the vehicle already has is answered MISSION_ACK(INVALID_SEQUENCE) (ArduPilot): the vehicle
expects the next one, which is sent at once.
"""

from __future__ import annotations

from typing import Sequence

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.round_trip import MIN_RESEND_S
from gcs.transfer_base import (
    ITEM_TIMEOUT_S,
    MAX_BACKOFF,
    RETRIES,
    TIMEOUT_S,
    MissionTransferError,
    Step,
    Transfer,
    TransferResult,
)
from mavwire import MissionItem

__all__ = [
    "TIMEOUT_S",
    "ITEM_TIMEOUT_S",
    "RETRIES",
    "MIN_RESEND_S",
    "MAX_BACKOFF",
    "Step",
    "TransferResult",
    "MissionTransferError",
    "UploadTransfer",
    "DownloadTransfer",
    "ClearTransfer",
]

MAX_ITEMS = 65535


class UploadTransfer(Transfer):
    """Upload ``items`` (seq 0..N-1, same mission type) to ``target_system``.

    ``ack_retries`` (default ``retries``) bounds the re-sends of the last item while waiting for
    the final MISSION_ACK; a caller that verifies by reading back can set it low, since a vehicle
    that already completed the upload may silently drop the repeated item.
    """

    kind = "upload"
    first_step = Step.SEND_COUNT

    def __init__(self, target_system: int, items: Sequence[MissionItem], target_component: int = 1, *,
                 ack_retries: int | None = None, **kw):
        super().__init__(target_system, target_component, **kw)
        self.ack_retries = self.retries if ack_retries is None else int(ack_retries)
        if self.ack_retries < 0:
            raise ValueError(f"ack_retries: expected >= 0, got {ack_retries}")
        items = tuple(items)
        if len(items) > MAX_ITEMS:
            raise ValueError(f"expected at most {MAX_ITEMS} items, got {len(items)}")
        for i, it in enumerate(items):
            if not isinstance(it, MissionItem):
                raise ValueError(f"item {i}: expected a MissionItem, got {type(it).__name__}")
            if it.seq != i:
                raise ValueError(f"item {i}: expected seq {i}, got {it.seq}")
            if it.mission_type != self.mission_type:
                raise ValueError(f"item {i}: mission_type {it.mission_type} differs from the transfer's {self.mission_type}")
        self.items = items
        self._messages = tuple(it.to_message(self.target_system, self.target_component) for it in items)  # built once
        self._last_sent: int | None = None
        self._highest_sent = -1
        self._resent = False  # the last item sent was a re-send of _last_sent, unanswered so far

    @property
    def all_items_sent(self) -> bool:
        """Every item has been sent at least once (the vehicle may hold the whole mission)."""
        return self._highest_sent == len(self.items) - 1

    def _first_message(self):
        return self._count()

    def _count(self):
        return mavlink.MAVLink_mission_count_message(self.target_system, self.target_component,
                                                     len(self.items), self.mission_type)

    def _item(self, seq: int):
        self._last_sent = seq
        self._highest_sent = max(self._highest_sent, seq)
        return self._messages[seq]

    def handle(self, msg, now: float) -> list:
        if not self._mine(msg) or self.step is Step.IDLE:
            self.ignored += 1
            return []
        kind = msg.get_type()
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            seq = msg.seq
            if seq >= len(self.items):
                self._finish(TransferResult.PROTOCOL_ERROR, f"vehicle requested item {seq} of {len(self.items)}")
                return [self._ack(mavlink.MAV_MISSION_INVALID_SEQUENCE)]
            advanced = seq > self._highest_sent
            if advanced or self.step is Step.SEND_COUNT:
                self._progress(now, self.timeout_s)
            out = [self._item(seq)]
            self._resent = False
            self._sent(now, self.timeout_s)  # a vehicle's re-request is an answer too: no back-off
            if not (advanced or self.step is Step.SEND_COUNT):
                self._sent_at = None  # Karn: which of our sends it answers is unknown
            self.step = Step.WAIT_ACK if seq == len(self.items) - 1 else Step.SEND_ITEMS
            return out
        if kind == "MISSION_ACK":
            if msg.type == mavlink.MAV_MISSION_ACCEPTED:
                if self._highest_sent == len(self.items) - 1:
                    self._finish(TransferResult.SUCCESS)
                else:
                    self._finish(TransferResult.PROTOCOL_ERROR,
                                 f"vehicle accepted after {self._highest_sent + 1} of {len(self.items)} items")
                return []
            if msg.type == mavlink.MAV_MISSION_INVALID_SEQUENCE and self.step is not Step.WAIT_ACK:
                nxt = self._highest_sent + 1
                if self._resent and self._last_sent == self._highest_sent and nxt < len(self.items):
                    # our re-sent item is one the vehicle has: it expects the next (its request was lost)
                    self._progress(now, self.timeout_s)
                    out = [self._item(nxt)]
                    self._resent = False
                    self._sent(now, self.timeout_s)
                    self._sent_at = None  # the vehicle's request for it was never seen: no sample
                    self.step = Step.WAIT_ACK if nxt == len(self.items) - 1 else Step.SEND_ITEMS
                    return out
                self.ignored += 1  # the vehicle dropped an out-of-order item and keeps requesting
                return []
            self._finish(TransferResult.VEHICLE_ERROR, "vehicle rejected the upload", mav_result=msg.type)
            return []
        self.ignored += 1
        return []

    def poll(self, now: float) -> list:
        if not self._resend_due(now, self.ack_retries if self.step is Step.WAIT_ACK else None):
            return []
        self._sent(now, self.timeout_s, resend=True)
        if self.step is Step.SEND_COUNT:
            return [self._count()]
        self._resent = True
        return [self._item(self._last_sent)]


class DownloadTransfer(Transfer):
    """Download the mission of ``target_system``; ``items`` holds it after SUCCESS.

    ``window``: how many items may be requested before the first missing one has arrived (1,
    the default: one request at a time, as the protocol's sequence diagram).  A vehicle that
    answers every MISSION_REQUEST_INT on its own, as ArduPilot does, can be read ``window``
    items at a time, so that its answers do not wait for the GCS's next request; an item that
    does not come is asked again after ``item_timeout_s``, with every missing one requested.
    """

    kind = "download"
    first_step = Step.REQUEST_LIST

    def __init__(self, target_system: int, target_component: int = 1, *, window: int = 1, **kw):
        super().__init__(target_system, target_component, **kw)
        if window < 1:
            raise ValueError(f"window: expected >= 1, got {window}")
        self.window = int(window)
        self.count: int | None = None
        self._items: list[MissionItem] = []
        self._ahead: dict[int, MissionItem] = {}  # items received past the first missing one (window > 1)
        self._requested = 0  # every seq below this has been requested

    @property
    def items(self) -> tuple[MissionItem, ...]:
        if self.result is not TransferResult.SUCCESS:
            raise RuntimeError("download not complete")
        return tuple(self._items)

    def _first_message(self):
        return self._request_list()

    def _request_list(self):
        return mavlink.MAVLink_mission_request_list_message(self.target_system, self.target_component, self.mission_type)

    def _request(self, seq: int):
        return mavlink.MAVLink_mission_request_int_message(self.target_system, self.target_component, seq, self.mission_type)


    def handle(self, msg, now: float) -> list:
        if not self._mine(msg) or self.step is Step.IDLE:
            self.ignored += 1
            return []
        kind = msg.get_type()
        if kind == "MISSION_COUNT":
            if self.step is not Step.REQUEST_LIST:
                self.ignored += 1  # a duplicate answer to a re-sent REQUEST_LIST
                return []
            self.count = int(msg.count)
            if self.count == 0:
                self._finish(TransferResult.SUCCESS)
                return [self._ack(mavlink.MAV_MISSION_ACCEPTED)]
            self.step = Step.REQUEST_ITEMS
            self._progress(now, self.item_timeout_s)
            out = self._request_more()
            self._sent(now, self.item_timeout_s)
            return out
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            seq = msg.seq
            if (self.step is not Step.REQUEST_ITEMS or not len(self._items) <= seq < self._requested
                    or seq in self._ahead):
                self.ignored += 1  # a duplicate, or not asked for
                return []
            try:
                item = MissionItem.from_message(msg)
            except ValueError:
                self.ignored += 1
                return []
            self._ahead[seq] = item
            while len(self._items) in self._ahead:
                self._items.append(self._ahead.pop(len(self._items)))
            if len(self._items) == self.count:
                self._finish(TransferResult.SUCCESS)
                return [self._ack(mavlink.MAV_MISSION_ACCEPTED)]
            self._progress(now, self.item_timeout_s)
            out = self._request_more()
            self._sent(now, self.item_timeout_s)
            return out
        if kind == "MISSION_ACK" and msg.type != mavlink.MAV_MISSION_ACCEPTED:
            self._finish(TransferResult.VEHICLE_ERROR, "vehicle refused the download", mav_result=msg.type)
            return []
        self.ignored += 1
        return []

    def poll(self, now: float) -> list:
        if not self._resend_due(now):
            return []
        if self.step is Step.REQUEST_LIST:
            self._sent(now, self.timeout_s, resend=True)
            return [self._request_list()]
        self._sent(now, self.item_timeout_s, resend=True)
        return [self._request(q) for q in range(len(self._items), self._requested) if q not in self._ahead]

    def _request_more(self) -> list:
        """Requests for the seqs not asked for yet within ``window`` of the first missing item."""
        out = []
        while self._requested < min(self.count, len(self._items) + self.window):
            out.append(self._request(self._requested))
            self._requested += 1
        return out


class ClearTransfer(Transfer):
    """MISSION_CLEAR_ALL -> MISSION_ACK."""

    kind = "clear"
    first_step = Step.CLEAR

    def _first_message(self):
        return self._clear()

    def _clear(self):
        return mavlink.MAVLink_mission_clear_all_message(self.target_system, self.target_component, self.mission_type)


    def handle(self, msg, now: float) -> list:
        if not self._mine(msg) or self.step is Step.IDLE or msg.get_type() != "MISSION_ACK":
            self.ignored += 1
            return []
        self._progress(now, self.timeout_s)  # the round trip, if CLEAR_ALL went once (Karn)
        if msg.type == mavlink.MAV_MISSION_ACCEPTED:
            self._finish(TransferResult.SUCCESS)
        else:
            self._finish(TransferResult.VEHICLE_ERROR, "vehicle refused to clear", mav_result=msg.type)
        return []

    def poll(self, now: float) -> list:
        if not self._resend_due(now):
            return []
        self._sent(now, self.timeout_s, resend=True)
        return [self._clear()]
