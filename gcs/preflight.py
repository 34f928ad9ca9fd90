"""Pre-flight: bring every vehicle from wherever it is to circling its base at the scenario's altitude.

A vehicle already airborne there (the project's simulated vehicles start so) is ready at once. A
fixed wing on the ground is taken through the sequence its autopilot documents (its profile,
:mod:`gcs.autopilot`), to a take-off mission (NAV_TAKEOFF to the altitude, then NAV_LOITER_UNLIM
over the base; on PX4 with the landing every PX4 fixed-wing mission carries) started with
MAV_CMD_MISSION_START; ready when it circles at the altitude:

- ArduPlane boots disarmed, on the ground, in MANUAL: a position fix, its pre-arm checks passed
  (the arm command is retried until they are: ArduPilot answers FAILED while its EKF settles),
  armed, then the take-off mission uploaded and started (which puts ArduPlane in AUTO);
- PX4 boots disarmed in AUTO.LOITER: a position fix, the take-off mission uploaded, then
  MAV_CMD_MISSION_START, which switches to AUTO.MISSION and arms ("Armed by mission start",
  commander) -- refused while its pre-arm checks fail ("Preflight Fail: ..."), so it is retried
  until it is taken, as the arm command is on ArduPilot.

:func:`next_step` is the decision, pure; :func:`prepare` performs it on a
:class:`gcs.vehicle_client.GcsClient`, saying each step, and raises :class:`PreflightError` with
one line when a vehicle refuses a step (or does not answer it) or does not get there in time.

An autopilot may disarm again on the ground after it took the start (PX4 disarms a vehicle that
has not taken off within ``COM_DISARM_PRFLT`` s of arming; an operator may disarm it): a
vehicle seen disarmed on the ground :data:`DISARMED_GRACE_S` after its start was taken is taken
through the sequence again from the step it needs. What a vehicle says meanwhile (STATUSTEXT) is
heard: a warning or worse is said once per text ("Preflight Fail: ..."), and the line of a
vehicle that does not get ready ends with the last of its texts.
"""

from __future__ import annotations

import asyncio
import enum
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs import mission_items as mi
from gcs.telemetry_events import StatusText
from gcs.vehicle_telemetry import VehicleTelemetry

__all__ = ["Step", "PreflightError", "Target", "next_step", "prepare"]

AIRBORNE_FRACTION = 0.8  # of the target altitude: high enough to start the strike from
ARM_RETRY_S = 1.0  # wall, between arm (or arming start) attempts while the pre-arm checks fail
#: wall s after a taken arming or start within which a vehicle may still show disarmed (its
#: HEARTBEAT has not told the arming yet); later, disarmed on the ground is a vehicle that disarmed again
DISARMED_GRACE_S = 3.0
TEXTS_KEPT = 3  # of a vehicle's latest STATUSTEXTs, for the line of one that does not get ready
TAKEOFF_LOITER_SEQ = 1  # plan seq of the loiter item of the take-off mission
POLL_S = 0.1


class Step(enum.Enum):
    READY = "ready"
    WAIT_FIX = "wait for a position fix"
    ARM = "arm"
    TAKE_OFF = "take off"
    CLIMB = "climb"


class PreflightError(Exception):
    """A vehicle refused a pre-flight step or did not get airborne in time."""


@dataclass(frozen=True)
class Target:
    vehicle_id: int
    sysid: int
    base_km: tuple[float, float]
    altitude_rel_m: float


def next_step(tel: VehicleTelemetry, altitude_rel_m: float, *, takeoff_started: bool,
              arm_taken: bool = False) -> Step:
    """What a vehicle needs next to circle its base at ``altitude_rel_m``. An autopilot whose
    mission start arms it (its profile's ``start_arms``) is not armed first; ``arm_taken``: an
    arming it took that its HEARTBEAT may not have told yet (it counts as armed)."""
    pos = tel.position
    if pos is None or (pos.lat_deg == 0.0 and pos.lon_deg == 0.0):
        return Step.WAIT_FIX
    if pos.relative_alt_m >= AIRBORNE_FRACTION * altitude_rel_m and (
            not takeoff_started or tel.mission_seq == TAKEOFF_LOITER_SEQ):
        return Step.READY
    if takeoff_started:
        return Step.CLIMB
    return Step.TAKE_OFF if tel.armed or arm_taken or tel.profile.start_arms else Step.ARM


@dataclass
class _Progress:
    uploaded: bool = False
    took_off_at_s: float | None = None  # clock of the taken start (None: not started, or to start again)
    armed_at_s: float | None = None  # clock of the last taken arming
    said: set = field(default_factory=set)  # steps (and warning texts) already said
    last_refusal: int | None = None  # the MAV_RESULT of the last arming attempt not taken
    texts: deque = field(default_factory=lambda: deque(maxlen=TEXTS_KEPT))  # the vehicle's latest STATUSTEXTs

    def heard(self, ev, target: Target, say) -> None:
        """A telemetry event: the target's STATUSTEXT kept, a warning (or worse) said once."""
        text = ev.text.strip() if isinstance(ev, StatusText) and ev.sysid == target.sysid else ""
        if not text:
            return
        self.texts.append(text)
        if ev.severity <= mavlink.MAV_SEVERITY_WARNING and ("text", text) not in self.said:
            self.said.add(("text", text))
            say(f"UAV{target.vehicle_id} says: {text}")

    @property
    def took_off(self) -> bool:
        return self.took_off_at_s is not None

    def disarmed_again(self, tel: VehicleTelemetry, now: float) -> bool:
        """Its start was taken, yet it is disarmed on the ground past the grace."""
        return self.took_off and now - self.took_off_at_s > DISARMED_GRACE_S and tel.armed is False

    def arm_taken(self, now: float) -> bool:
        """An arming was taken within the grace (its HEARTBEAT may not say so yet)."""
        return self.armed_at_s is not None and now - self.armed_at_s <= DISARMED_GRACE_S


async def prepare(client, target: Target, *, origin, loiter_radius_m: float, timeout_s: float,
                  say: Callable[[str], None], clock: Callable[[], float] = time.monotonic) -> bool:
    """Take one vehicle through the pre-flight; True if it had to take off."""
    p = _Progress()
    remove = client.add_listener(lambda ev: p.heard(ev, target, say))
    try:
        return await _prepare(client, target, p, origin=origin, loiter_radius_m=loiter_radius_m,
                              timeout_s=timeout_s, say=say, clock=clock)
    finally:
        remove()


async def _prepare(client, target: Target, p: _Progress, *, origin, loiter_radius_m: float, timeout_s: float,
                   say: Callable[[str], None], clock: Callable[[], float]) -> bool:
    deadline = clock() + timeout_s
    while True:
        tel = client.state(target.sysid)
        if p.disarmed_again(tel, clock()) and next_step(tel, target.altitude_rel_m, takeoff_started=True) == Step.CLIMB:
            p.took_off_at_s = None
            say(f"UAV{target.vehicle_id} disarmed on the ground after its take-off start: taking it off again")
        step = next_step(tel, target.altitude_rel_m, takeoff_started=p.took_off, arm_taken=p.arm_taken(clock()))
        if step == Step.READY:
            if p.took_off:
                say(f"UAV{target.vehicle_id} airborne: circling its base at {tel.position.relative_alt_m:.0f} m")
            return p.took_off
        if clock() > deadline:
            refused = "" if p.last_refusal is None else f", last answer {_result_name(p.last_refusal)}"
            texts = "" if not p.texts else "; it said: " + " / ".join(repr(t) for t in p.texts)
            raise PreflightError(f"UAV{target.vehicle_id}: not ready after {timeout_s:.0f} s "
                                 f"(step: {step.value}{refused}; {_seen(tel)}{texts})")
        if step not in p.said and step in (Step.WAIT_FIX, Step.CLIMB):
            p.said.add(step)
            say(f"UAV{target.vehicle_id}: {step.value}")
        if step == Step.ARM:
            if not await _taken(await _answered(client.arm(target.sysid, check=False), target, "arm"), target, p, say):
                continue
            p.armed_at_s = clock()
            say(f"UAV{target.vehicle_id} armed")
        elif step == Step.TAKE_OFF:
            if not p.uploaded:
                await _upload_takeoff(client, target, origin=origin, loiter_radius_m=loiter_radius_m)
                p.uploaded = True
            result = await _start(client, target)
            if client.state(target.sysid).profile.start_arms:
                if not await _taken(result, target, p, say):
                    continue
            elif result != mavlink.MAV_RESULT_ACCEPTED:
                raise PreflightError(f"UAV{target.vehicle_id}: MAV_CMD_MISSION_START refused ({_result_name(result)})")
            p.took_off_at_s = clock()
            say(f"UAV{target.vehicle_id} taking off to {target.altitude_rel_m:.0f} m")
        await asyncio.sleep(POLL_S)


async def _taken(result: int, target: Target, p: _Progress, say) -> bool:
    """An arming command's answer: True if taken; otherwise said once, and a pause before the next try."""
    if result == mavlink.MAV_RESULT_ACCEPTED:
        return True
    p.last_refusal = result
    if Step.ARM not in p.said:
        p.said.add(Step.ARM)
        say(f"UAV{target.vehicle_id}: waiting for its pre-arm checks to pass")
    await asyncio.sleep(ARM_RETRY_S)
    return False


def _seen(tel: VehicleTelemetry) -> str:
    """Where a vehicle is and what it does, as its telemetry says (for the line of one not ready)."""
    pos = tel.position
    where = "no position" if pos is None else f"at {pos.relative_alt_m:.0f} m"
    armed = {True: "armed", False: "disarmed", None: "arming unknown"}[tel.armed]
    mode = "mode unknown" if tel.mode is None else tel.mode.value
    item = "no mission item" if tel.mission_seq is None or tel.mission_seq < 0 else f"item {tel.mission_seq}"
    return f"seen {where}, {armed}, {mode}, {item}"


def _result_name(result: int | None) -> str:
    entry = mavlink.enums["MAV_RESULT"].get(result)
    return entry.name if entry is not None else f"result {result}"


async def _answered(command, target: Target, what: str) -> int:
    """The MAV_RESULT of an awaited command; PreflightError (one line) if it is not answered."""
    try:
        return await command
    except Exception as exc:
        raise PreflightError(f"UAV{target.vehicle_id}: {what} not answered ({exc})") from None


async def _start(client, target: Target) -> int:
    return await _answered(client.start_mission(target.sysid, check=False), target, "MAV_CMD_MISSION_START")


async def _upload_takeoff(client, target: Target, *, origin, loiter_radius_m: float) -> None:
    items = mi.takeoff_mission(target.base_km, origin=origin, altitude_m=target.altitude_rel_m,
                               loiter_radius_m=loiter_radius_m)
    try:
        await client.upload_mission(target.sysid, items, verify=True)
    except Exception as exc:
        raise PreflightError(f"UAV{target.vehicle_id}: take-off mission not taken ({exc})") from None
