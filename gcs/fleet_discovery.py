"""Finding a scenario's vehicles on the link before a mission, and setting up their telemetry.

What the driver (:mod:`gcs.executive`) does before it flies: it waits for every vehicle's
HEARTBEAT, reads each one's speed limits (AIRSPEED_MIN / AIRSPEED_MAX: the PARAM_VALUE reaches
the telemetry store, whose limits the mission adopts, :mod:`gcs.limits`), waits up to
POSITION_WAIT_S for its first position, and asks for position, attitude, air data, clock and
mission progress at TELEMETRY_HZ of the vehicle's time (SET_MESSAGE_INTERVAL), so that event
times are known to 1/TELEMETRY_HZ. It says what each vehicle is (:func:`identify`: "UAV1:
ArduPlane 4.7.0-dev", from its profile and its AUTOPILOT_VERSION, :mod:`gcs.autopilot_version`).
A limit, a rate or a version a vehicle does not answer for is logged or said, not fatal; a
vehicle not found, or without a position, is :class:`VehiclesNotFound`.
"""

from __future__ import annotations

import asyncio
import logging
from typing import Callable, Iterable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.autopilot_version import REQUEST_WAIT_S, capability_notes, describe
from gcs.vehicle_client import GcsClient

__all__ = ["POSITION_WAIT_S", "TELEMETRY_HZ", "TELEMETRY_MESSAGES", "VehiclesNotFound", "discover", "ask_rates",
           "identify"]

log = logging.getLogger(__name__)

POSITION_WAIT_S = 5.0  # wall: the first position of a discovered vehicle
TELEMETRY_HZ = 10.0  # vehicle time: position, attitude, air data, clock, mission progress
TELEMETRY_MESSAGES = (mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mavlink.MAVLINK_MSG_ID_ATTITUDE,
                      mavlink.MAVLINK_MSG_ID_VFR_HUD, mavlink.MAVLINK_MSG_ID_SYSTEM_TIME,
                      mavlink.MAVLINK_MSG_ID_MISSION_CURRENT)


class VehiclesNotFound(Exception):
    """A vehicle sent no HEARTBEAT in time, or no position."""


async def discover(client: GcsClient, vehicles: Iterable[tuple[int, int]], *,
                   position_km: Callable[[int], tuple[float, float] | None], clock: Callable[[], float],
                   say: Callable[[str], None], timeout_s: float) -> None:
    """``vehicles``: (vehicle id, system id) pairs; ``position_km(vehicle id)``: its position as
    the telemetry has it now (None: none yet)."""
    vehicles = list(vehicles)
    sysids = [sysid for _, sysid in vehicles]
    say(f"waiting for {len(sysids)} vehicles (system ids {sysids})")
    try:
        await client.wait_for_vehicles(sysids, timeout_s=timeout_s)
    except Exception as exc:
        raise VehiclesNotFound(f"vehicles not found: {exc}") from None
    for vid, sysid in vehicles:  # read limits (PARAM_VALUE) and wait for a position
        for name in ("AIRSPEED_MIN", "AIRSPEED_MAX"):
            try:
                await client.param_get(sysid, name)
            except Exception as exc:
                log.info("%s of system %d not read: %s", name, sysid, exc)
        deadline = clock() + POSITION_WAIT_S
        while position_km(vid) is None and clock() < deadline:
            await asyncio.sleep(0.05)
        if position_km(vid) is None:
            raise VehiclesNotFound(f"vehicle {vid}: no position from system {sysid}")
    await asyncio.gather(*(identify(client, vid, sysid, say) for vid, sysid in vehicles))
    await asyncio.gather(*(ask_rates(client, sysid) for sysid in sysids))


async def identify(client: GcsClient, vehicle_id: int, sysid: int, say: Callable[[str], None], *,
                   timeout_s: float = REQUEST_WAIT_S) -> None:
    """Say what the vehicle is ("UAV1: ArduPlane 4.7.0-dev") and what of the GCS's needs it does
    not announce; waits for its AUTOPILOT_VERSION (asked at discovery) up to ``timeout_s``
    (wall), never fails: a vehicle that does not answer is flown on its HEARTBEAT."""
    version = await client.autopilot_version(sysid, timeout_s=timeout_s)
    profile = client.state(sysid).profile
    notes = [] if version is None else capability_notes(profile, version, signing=client.link.signing)
    say(f"UAV{vehicle_id}: {describe(profile, version)}" + "".join(f"; {n}" for n in notes))


async def ask_rates(client: GcsClient, sysid: int) -> None:
    """TELEMETRY_MESSAGES at TELEMETRY_HZ of the vehicle's time (SET_MESSAGE_INTERVAL)."""
    for msg_id in TELEMETRY_MESSAGES:
        try:
            await client.set_message_interval(sysid, msg_id, 1.0 / TELEMETRY_HZ)
        except Exception as exc:
            log.info("message %d interval on %d not set: %s", msg_id, sysid, exc)
