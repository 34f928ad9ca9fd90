"""GCS side of the MAVLink parameter protocol as sans-I/O exchanges (SPEC 7; STYLE 7).

Each exchange has the shape of the mission transfers of :mod:`gcs.mission_transfer`:
``start(now)``, ``handle(msg, now)`` and ``poll(now)`` return the messages to send, ``poll`` is
due at :attr:`deadline`, and a finished exchange has ``done`` set and ``error`` (None on
success); :class:`gcs.exchanges.ExchangeRunner` drives them over the link.

- :class:`ParamExchange`: PARAM_REQUEST_READ (by name) or PARAM_SET -> the PARAM_VALUE of
  that name; the request is re-sent after each ``timeout_s`` without it, ``retries`` times.
- :class:`ParamListExchange`: PARAM_REQUEST_LIST -> every PARAM_VALUE; after ``idle_s``
  without a new value the list request is repeated (count still unknown) or the missing
  indices are requested by PARAM_REQUEST_READ, 20 at a time; ParamError after ``timeout_s``.

Parameter names are at most 16 ASCII characters, NUL-terminated when shorter on the wire:
:mod:`mavwire.param_id` (:func:`encode_param_id` / :func:`decode_param_id`, imported here) is
the one place that knows it, shared with the simulated vehicles.

Parameter values travel in PARAM_VALUE / PARAM_SET's float ``param_value`` in one of the two
encodings the MAVLink parameter protocol names (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_*):
C-cast (ArduPilot: an integer's value, converted to float) or byte-wise (PX4: the integer's
bytes, little-endian, in the float's four bytes; ``mavlink_parameters.cpp`` copies the
param's ``union param_value_u``). :func:`param_value_of` and :func:`encode_param_value` are the
one place that knows it; an exchange is told which encoding its vehicle uses (``bytewise``).
A received value is read from the frame's own bytes (a float conversion could change an
integer whose bytes are a NaN); a sent one goes through the float the message carries, so an
integer whose bytes are a signalling NaN (-8388607..-4194305, 2139095041..2143289343) cannot be
written byte-wise.
"""

from __future__ import annotations

import struct
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.exchanges import RetriedRequest
from gcs.mission_transfer import RETRIES
from mavwire.param_id import decode_param_id, encode_param_id

__all__ = [
    "PARAM_TIMEOUT_S",
    "PARAM_MESSAGES",
    "ParamError",
    "decode_param_id",
    "encode_param_id",
    "param_value_of",
    "encode_param_value",
    "ParamExchange",
    "ParamListExchange",
]

PARAM_TIMEOUT_S = 1.0
PARAM_MESSAGES = frozenset({"PARAM_VALUE"})  # what a parameter exchange listens to
_READ_BATCH = 20  # missing indices requested per idle window of a list
_NO_INDEX = 65535  # param_index of a PARAM_VALUE that answers a request by name
#: MAV_PARAM_TYPE of the integers that fit the float's four bytes -> their struct format
_INT_FORMATS = {mavlink.MAV_PARAM_TYPE_UINT8: "<B", mavlink.MAV_PARAM_TYPE_INT8: "<b",
                mavlink.MAV_PARAM_TYPE_UINT16: "<H", mavlink.MAV_PARAM_TYPE_INT16: "<h",
                mavlink.MAV_PARAM_TYPE_UINT32: "<I", mavlink.MAV_PARAM_TYPE_INT32: "<i"}
_HEADER_BYTES = {0xFD: 10, 0xFE: 6}  # MAVLink 2 / MAVLink 1 frame header, by magic byte


class ParamError(Exception):
    """A parameter request timed out or the parameter does not exist."""

    def __init__(self, sysid: int, name: str, message: str):
        super().__init__(f"system {sysid}: parameter {name!r}: {message}")
        self.sysid, self.name = sysid, name


def _value_bytes(msg) -> bytes:
    """The four bytes of a PARAM_VALUE's ``param_value`` as they came on the wire (its first
    payload field), or as the float packs when the message has no frame of its own."""
    buf = msg.get_msgbuf() if hasattr(msg, "get_msgbuf") else None
    if buf and buf[0] in _HEADER_BYTES and len(buf) >= _HEADER_BYTES[buf[0]] + 4:
        start = _HEADER_BYTES[buf[0]]
        return bytes(buf[start:start + 4])
    return struct.pack("<f", float(msg.param_value))


def param_value_of(msg, *, bytewise: bool) -> float:
    """The value a PARAM_VALUE reports, in the vehicle's encoding (``bytewise``: PX4's)."""
    fmt = _INT_FORMATS.get(getattr(msg, "param_type", None))
    if not bytewise or fmt is None:
        return float(msg.param_value)
    return float(struct.unpack_from(fmt, _value_bytes(msg).ljust(4, b"\0"))[0])


def encode_param_value(value: float, param_type: int, *, bytewise: bool) -> float:
    """The float to send in PARAM_SET for ``value`` of type ``param_type``: the value itself
    (C-cast), or, byte-wise, the float whose bytes are the integer's. ValueError for an integer
    out of its type's range."""
    fmt = _INT_FORMATS.get(param_type)
    if not bytewise or fmt is None:
        return float(value)
    if float(value) != int(value):
        raise ValueError(f"{value!r}: expected an integer for parameter type {param_type}")
    try:
        raw = struct.pack(fmt, int(value)).ljust(4, b"\0")
    except struct.error:
        raise ValueError(f"{value!r}: out of range for parameter type {param_type}") from None
    return struct.unpack("<f", raw)[0]


class ParamExchange:
    """One parameter request answered by the PARAM_VALUE of its name; ``value`` when done."""

    def __init__(self, target_system: int, name: str, request: Callable[[], mavlink.MAVLink_message], *,
                 timeout_s: float = PARAM_TIMEOUT_S, retries: int = RETRIES, bytewise: bool = False):
        encode_param_id(name)
        self.target_system, self.name, self.bytewise = target_system, name, bytewise
        self._request = RetriedRequest(lambda _n: request(), timeout_s=timeout_s, retries=retries)
        self.value: float | None = None
        self.error: ParamError | None = None

    @classmethod
    def read(cls, target_system: int, target_component: int, name: str, **kw) -> "ParamExchange":
        """PARAM_REQUEST_READ by name."""
        raw = encode_param_id(name)
        return cls(target_system, name,
                   lambda: mavlink.MAVLink_param_request_read_message(target_system, target_component, raw, -1), **kw)

    @classmethod
    def write(cls, target_system: int, target_component: int, name: str, value: float, *,
              param_type: int = mavlink.MAV_PARAM_TYPE_REAL32, **kw) -> "ParamExchange":
        """PARAM_SET; the PARAM_VALUE reports what the vehicle kept (it may clamp or refuse)."""
        raw = encode_param_id(name)
        sent = encode_param_value(value, param_type, bytewise=kw.get("bytewise", False))
        return cls(target_system, name, lambda: mavlink.MAVLink_param_set_message(
            target_system, target_component, raw, sent, param_type), **kw)

    @property
    def done(self) -> bool:
        return self.value is not None or self.error is not None

    @property
    def deadline(self) -> float:
        return self._request.deadline

    def start(self, now: float) -> list:
        return self._request.start(now)

    def handle(self, msg, now: float) -> list:
        if not self.done and msg.get_type() == "PARAM_VALUE" and decode_param_id(msg.param_id) == self.name:
            self.value = param_value_of(msg, bytewise=self.bytewise)
            self._request.answered()
        return []

    def poll(self, now: float) -> list:
        out = [] if self.done else self._request.poll(now)
        if out is None:
            self.error = ParamError(self.target_system, self.name,
                                    f"no PARAM_VALUE after {self._request.sends} requests")
            return []
        return out

    def cancel(self) -> list:
        return []


class ParamListExchange:
    """PARAM_REQUEST_LIST with re-requests of what is missing; ``values`` (name -> value) when done."""

    def __init__(self, target_system: int, target_component: int, *, timeout_s: float = 10.0, idle_s: float = 0.5,
                 bytewise: bool = False):
        self.target_system, self.target_component, self.bytewise = target_system, target_component, bytewise
        self.timeout_s, self.idle_s = timeout_s, idle_s
        self.count: int | None = None
        self._got: dict[int, tuple[str, float]] = {}
        self._give_up_at = float("inf")
        self.deadline = float("inf")
        self.done = False
        self.error: ParamError | None = None

    @property
    def values(self) -> dict[str, float]:
        return {name: value for name, value in self._got.values()}

    def _list(self) -> mavlink.MAVLink_param_request_list_message:
        return mavlink.MAVLink_param_request_list_message(self.target_system, self.target_component)

    def _wait(self, now: float) -> None:
        """Check completion and the overall time limit, then wait for the next value up to ``idle_s``."""
        if self.count is not None and len(self._got) >= self.count:
            self.done, self.deadline = True, float("inf")
        elif now >= self._give_up_at:
            self.done, self.deadline = True, float("inf")
            self.error = ParamError(self.target_system, "*", f"got {len(self._got)} of {self.count} parameters "
                                                             f"in {self.timeout_s} s")
        else:
            self.deadline = now + min(self.idle_s, max(0.01, self._give_up_at - now))

    def start(self, now: float) -> list:
        self._give_up_at = now + self.timeout_s
        self._wait(now)
        return [self._list()]

    def handle(self, msg, now: float) -> list:
        if self.done or msg.get_type() != "PARAM_VALUE" or msg.param_index == _NO_INDEX or msg.param_count == 0:
            return []
        self.count = msg.param_count
        self._got[msg.param_index] = (decode_param_id(msg.param_id), param_value_of(msg, bytewise=self.bytewise))
        self._wait(now)
        return []

    def poll(self, now: float) -> list:
        if self.done or now < self.deadline:
            return []
        if self.count is None:
            out = [self._list()]
        else:
            missing = [i for i in range(self.count) if i not in self._got][:_READ_BATCH]
            out = [mavlink.MAVLink_param_request_read_message(self.target_system, self.target_component, b"", i)
                   for i in missing]
        self._wait(now)
        return out

    def cancel(self) -> list:
        return []
