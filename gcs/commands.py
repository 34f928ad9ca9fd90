"""GCS side of the MAVLink command protocol (COMMAND_LONG -> COMMAND_ACK) as a sans-I/O exchange.

:class:`CommandExchange` has the shape of the mission transfers of :mod:`gcs.mission_transfer`
(``start`` / ``handle`` / ``poll`` return the messages to send, ``poll`` is due at
:attr:`deadline`, ``done`` and ``error`` when finished) and is driven over the link by
:class:`gcs.exchanges.ExchangeRunner`.  The command is sent with ``confirmation`` 0 and re-sent
with ``confirmation`` + 1 while no COMMAND_ACK comes for it (an ACK with MAV_RESULT_IN_PROGRESS
does not end it): first after :data:`COMMAND_FIRST_RESEND_S`, then after twice the last wait, at
most ``timeout_s``, ``retries`` times; then :class:`CommandTimeout`.  With
``check`` a result other than MAV_RESULT_ACCEPTED ends it with :class:`CommandError`.

An ACK names the command, not the request: only one exchange per (vehicle, command) may run
at a time (the caller's lock).  Given an ``effect`` test, a message that shows the command took
effect (MISSION_CURRENT at the item a set-current named) answers it as an ACCEPTED ACK would:
on a lossy link the ACK may be lost, and re-sending such a command after the vehicle has flown on
would undo its progress. Given ``params_of``, each re-send asks for its params anew (the item a
vehicle should be set to moves on while it flies and the command is lost).
"""

from __future__ import annotations

from typing import Callable, Sequence

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.exchanges import RetriedRequest
from gcs.mission_transfer import RETRIES

__all__ = ["COMMAND_TIMEOUT_S", "COMMAND_MESSAGES", "CommandError", "CommandTimeout", "CommandExchange",
           "command_params"]

COMMAND_TIMEOUT_S = 1.0
#: the first re-send of a command without its COMMAND_ACK (then twice that, up to COMMAND_TIMEOUT_S):
#: on a lossy link a lost command or ACK costs a quarter second, not a second
COMMAND_FIRST_RESEND_S = 0.25
COMMAND_MESSAGES = frozenset({"COMMAND_ACK"})  # what a command exchange listens to
_N_PARAMS = 7  # COMMAND_LONG param1..param7


def _enum_name(enum: str, value: int | None) -> str:
    entries = mavlink.enums[enum]
    return entries[value].name if value in entries else str(value)


class CommandError(Exception):
    """COMMAND_ACK with a result other than MAV_RESULT_ACCEPTED; ``result`` is the MAV_RESULT."""

    def __init__(self, sysid: int, command: int, result: int | None, message: str | None = None):
        super().__init__(message or f"system {sysid}: {_enum_name('MAV_CMD', command)} -> "
                                    f"{_enum_name('MAV_RESULT', result)}")
        self.sysid, self.command, self.result = sysid, command, result


class CommandTimeout(CommandError):
    """No COMMAND_ACK after all retries (``result`` is None)."""


def command_params(params: Sequence[float]) -> tuple[float, ...]:
    """param1..param7 of a COMMAND_LONG from up to 7 values (the rest 0); ValueError beyond 7."""
    if len(params) > _N_PARAMS:
        raise ValueError(f"expected at most {_N_PARAMS} params, got {len(params)}")
    return tuple(float(x) for x in params) + (0.0,) * (_N_PARAMS - len(params))


class CommandExchange:
    """One COMMAND_LONG until its COMMAND_ACK; ``result`` (MAV_RESULT) when done."""

    def __init__(self, target_system: int, target_component: int, command: int, params: Sequence[float] = (), *,
                 timeout_s: float = COMMAND_TIMEOUT_S, retries: int = RETRIES, check: bool = True,
                 effect: Callable[[object], bool] | None = None,
                 params_of: Callable[[int], Sequence[float]] | None = None):
        self.target_system, self.target_component = target_system, target_component
        self.effect = effect  # a message other than the ACK that shows the command took effect
        self.command = command
        self.params = command_params(params)
        self.params_of = params_of  # the n-th re-send's params (a situation that moved on), else the same
        self.check = check
        self._request = RetriedRequest(self._message, timeout_s=timeout_s, retries=retries,
                                       first_s=min(COMMAND_FIRST_RESEND_S, timeout_s))
        self.result: int | None = None
        self.error: CommandError | None = None

    @property
    def done(self) -> bool:
        return self.result is not None or self.error is not None

    @property
    def deadline(self) -> float:
        return self._request.deadline

    def _message(self, n: int) -> mavlink.MAVLink_command_long_message:
        if n and self.params_of is not None:
            self.params = command_params(self.params_of(n))
        return mavlink.MAVLink_command_long_message(self.target_system, self.target_component, self.command,
                                                    min(n, 255), *self.params)

    def start(self, now: float) -> list:
        return self._request.start(now)

    def handle(self, msg, now: float) -> list:
        if not self.done and self.effect is not None and msg.get_type() != "COMMAND_ACK" and self.effect(msg):
            # done, whatever became of the ACK: a re-send of a command that is not idempotent (set
            # the current item of a vehicle that has flown on since) would undo what it did
            self.result = mavlink.MAV_RESULT_ACCEPTED
            self._request.answered()
            return []
        if (self.done or msg.get_type() != "COMMAND_ACK" or msg.command != self.command
                or msg.result == mavlink.MAV_RESULT_IN_PROGRESS):
            return []
        self.result = int(msg.result)
        self._request.answered()
        if self.check and self.result != mavlink.MAV_RESULT_ACCEPTED:
            self.error = CommandError(self.target_system, self.command, self.result)
        return []

    def poll(self, now: float) -> list:
        out = [] if self.done else self._request.poll(now)
        if out is None:
            self.error = CommandTimeout(self.target_system, self.command, None,
                                        f"system {self.target_system}: no COMMAND_ACK for command {self.command} "
                                        f"after {self._request.sends} sends")
            return []
        return out

    def cancel(self) -> list:
        return []
