"""What every GCS mission transfer shares (:mod:`gcs.mission_transfer`): its steps and results, its
typed error, which messages are its, and when it sends again or gives up.

A message that expects an answer is sent again when none came within the link's retransmission
timeout: ``srtt + 4 rttvar`` of the round trips measured (:class:`gcs.round_trip.RoundTrip`; RFC
6298, Karn's rule: no sample from a re-sent message; given one, shared by the transfers of one
vehicle, as TCP shares a host's, RFC 2140, so that a transfer's first messages are re-sent after
the link's round trip too), at least :data:`gcs.round_trip.MIN_RESEND_S`, doubled on the second
consecutive re-send (:data:`MAX_BACKOFF`), and at most the step's timeout (``timeout_s`` for
COUNT, items, REQUEST_LIST and CLEAR_ALL, ``item_timeout_s`` for item requests); before the
first measurement, ``item_timeout_s``. On a lossy link a lost item then costs tens of
milliseconds instead of a vehicle's 1 s re-request. A transfer gives up with ``TIMEOUT`` after
RETRIES + 1 step timeouts without progress (the protocol's budget, however many re-sends that
took). Messages of another mission type, from another system, or addressed to someone else are
ignored. A failed transfer carries a :class:`MissionTransferError` with the result and, for a
vehicle's error ACK, its MAV_MISSION_RESULT.

:class:`Transfer` is the base class: a transfer names its :attr:`Transfer.first_step` and
first message, and answers ``handle`` / ``poll`` with :meth:`Transfer._progress` (the peer
answered), :meth:`Transfer._sent` (a message that expects an answer went) and
:meth:`Transfer._resend_due` (the deadline came: send again, or it gave up).
"""

from __future__ import annotations

import enum

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.round_trip import RoundTrip

__all__ = ["TIMEOUT_S", "ITEM_TIMEOUT_S", "RETRIES", "MAX_BACKOFF", "Step", "TransferResult",
           "MissionTransferError", "Transfer"]

TIMEOUT_S = 1.5  # MAVLink mission protocol: operation timeout
ITEM_TIMEOUT_S = 0.25  # item re-request timeout
RETRIES = 5  # retries of one step before giving up
#: consecutive re-sends wait at most this many times the round-trip timeout: a lossy link is not
#: a congested one, and one message per timeout is no load on it (see the module's doc)
MAX_BACKOFF = 2.0


class Step(enum.Enum):
    IDLE = "idle"
    SEND_COUNT = "send_count"  # upload: COUNT sent, waiting for the first request
    SEND_ITEMS = "send_items"  # upload: answering requests
    WAIT_ACK = "wait_ack"  # upload: last item sent, waiting for MISSION_ACK
    REQUEST_LIST = "request_list"  # download: REQUEST_LIST sent, waiting for COUNT
    REQUEST_ITEMS = "request_items"  # download: requesting items
    CLEAR = "clear"  # clear: CLEAR_ALL sent, waiting for MISSION_ACK
    DONE = "done"


class TransferResult(enum.Enum):
    SUCCESS = "success"
    TIMEOUT = "timeout"  # RETRIES + 1 step timeouts without progress
    VEHICLE_ERROR = "vehicle_error"  # the vehicle's MISSION_ACK carried an error (mav_result)
    PROTOCOL_ERROR = "protocol_error"  # the vehicle broke the protocol (e.g. requested seq >= count)
    CANCELLED = "cancelled"


class MissionTransferError(Exception):
    """A mission transfer failed: ``result`` (TransferResult), ``mav_result`` (MAV_MISSION_RESULT or None)."""

    def __init__(self, result: TransferResult, message: str, *, mav_result: int | None = None,
                 step: Step | None = None):
        name = mavlink.enums["MAV_MISSION_RESULT"][mav_result].name if mav_result in mavlink.enums["MAV_MISSION_RESULT"] else None
        super().__init__(message + (f" ({name})" if name else ""))
        self.result = result
        self.mav_result = mav_result
        self.step = step


class Transfer:
    """Shared bookkeeping: target, retries, deadline, result, the re-send timer."""

    kind = "transfer"

    def __init__(self, target_system: int, target_component: int = mavlink.MAV_COMP_ID_AUTOPILOT1, *,
                 own_system: int = 255, own_component: int = mavlink.MAV_COMP_ID_MISSIONPLANNER,
                 mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION, retries: int = RETRIES,
                 timeout_s: float = TIMEOUT_S, item_timeout_s: float = ITEM_TIMEOUT_S,
                 round_trip: RoundTrip | None = None):
        if not 1 <= target_system <= 255:
            raise ValueError(f"target_system: expected 1..255, got {target_system}")
        if retries < 0 or timeout_s <= 0 or item_timeout_s <= 0:
            raise ValueError("retries >= 0 and positive timeouts expected")
        self.target_system = target_system
        self.target_component = target_component
        self.own_system = own_system
        self.own_component = own_component
        self.mission_type = mission_type
        self.retries = retries
        self.timeout_s = timeout_s
        self.item_timeout_s = item_timeout_s
        self.step = Step.IDLE
        self.result: TransferResult | None = None
        self.error: MissionTransferError | None = None
        self.deadline: float = float("inf")
        self.retries_done = 0
        self.total_retries = 0
        self.ignored = 0  # messages ignored (duplicates, foreign, other mission type)
        self.round_trip = RoundTrip() if round_trip is None else round_trip  # shared: the link's, across transfers
        self._sent_at: float | None = None  # when the message awaiting an answer went (None: a re-send)
        self._backoff = 1.0
        self._give_up_at = float("inf")

    @property
    def done(self) -> bool:
        return self.step is Step.DONE

    # --- helpers
    def _finish(self, result: TransferResult, message: str = "", mav_result: int | None = None) -> None:
        step = self.step
        self.step = Step.DONE
        self.result = result
        self.deadline = float("inf")
        if result is not TransferResult.SUCCESS:
            self.error = MissionTransferError(result, f"mission {self.kind} to system {self.target_system}: {message}",
                                              mav_result=mav_result, step=step)

    def _ack(self, result: int) -> mavlink.MAVLink_mission_ack_message:
        return mavlink.MAVLink_mission_ack_message(self.target_system, self.target_component, result, self.mission_type)

    def _mine(self, msg) -> bool:
        """Is ``msg`` from our target, for us, about our mission type?"""
        if self.done or msg.get_srcSystem() != self.target_system:
            return False
        ts = getattr(msg, "target_system", 0)
        if ts not in (0, self.own_system):
            return False
        if getattr(msg, "mission_type", self.mission_type) != self.mission_type:
            return False
        return True

    first_step: Step = Step.IDLE

    def _first_message(self):
        raise NotImplementedError

    def start(self, now: float) -> list:
        """Begin the transfer: the first message to send (then ``handle`` / ``poll``)."""
        if self.step is not Step.IDLE:
            raise RuntimeError("transfer already started")
        self.step = self.first_step
        self._progress(now, self.timeout_s)
        first = self._first_message()
        self._sent(now, self.timeout_s)
        return [first]

    def _progress(self, now: float, timeout: float) -> None:
        """The peer answered: retries reset, the give-up time moves, the round trip is measured."""
        self.retries_done = 0
        if self._sent_at is not None:
            self.round_trip.sample(now - self._sent_at)
            self._sent_at = None
        self._give_up_at = now + (self.retries + 1) * timeout
        self.deadline = now + timeout

    def _sent(self, now: float, cap: float, *, resend: bool = False) -> None:
        """A message that expects an answer went out: when to send it again (at most ``cap``)."""
        self._sent_at = None if resend else now
        self._backoff = min(self._backoff * 2, MAX_BACKOFF) if resend else 1.0
        wait = min(self.round_trip.rto(self.item_timeout_s) * self._backoff, cap)
        self.deadline = min(now + wait, self._give_up_at)

    def _resend_due(self, now: float, limit: int | None = None) -> bool:
        """At the deadline: True to re-send; False when done (or gave up: TIMEOUT)."""
        if self.done or self.step is Step.IDLE or now < self.deadline:
            return False
        limit = None if limit is None else int(limit)
        if now >= self._give_up_at - 1e-12 or (limit is not None and self.retries_done >= limit):
            self._finish(TransferResult.TIMEOUT, f"no answer in step {self.step.value} after "
                                                 f"{self.retries_done} re-sends")
            return False
        self.retries_done += 1
        self.total_retries += 1
        return True

    def cancel(self) -> list:
        """Abort; tells the vehicle with MISSION_ACK(OPERATION_CANCELLED) if a transfer is under way."""
        if self.done:
            return []
        active = self.step is not Step.IDLE
        self._finish(TransferResult.CANCELLED, "cancelled")
        return [self._ack(mavlink.MAV_MISSION_OPERATION_CANCELLED)] if active else []

    def handle(self, msg, now: float) -> list:  # pragma: no cover - overridden
        raise NotImplementedError

    def poll(self, now: float) -> list:  # pragma: no cover - overridden
        raise NotImplementedError
