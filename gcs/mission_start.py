"""Beginning a vehicle's mission, and stamping the instant it began as the mission clock's zero.

The driver (:mod:`gcs.executive`) begins a mission at its item ``seq`` in one of the ways of
:class:`gcs.mission_actions.StartBy`. For the mission clock's zero, the vehicle's SYSTEM_TIME is
asked for (MAV_CMD_REQUEST_MESSAGE) right behind the command that begins it, once that command
has left, so the vehicle stamps it at the instant it began (:class:`gcs.fleet_snapshot.FleetClocks`
takes the answer); one that does not answer within START_ANSWER_WAIT_S gets the clock estimate
between the command's sending and its ACK.
"""

from __future__ import annotations

import asyncio
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs import mission_actions as act
from gcs.fleet_snapshot import FleetClocks
from gcs.vehicle_client import GcsClient

__all__ = ["START_ANSWER_WAIT_S", "START_SEND_YIELDS", "start_mission"]

START_ANSWER_WAIT_S = 0.5  # wall: the SYSTEM_TIME stamped at a mission start
START_SEND_YIELDS = 50  # loop turns to wait for the start command to leave


async def start_mission(client: GcsClient, clocks: FleetClocks, sysid: int, by: act.StartBy, *, mission_zero: bool,
                        seq: int, seq_now: Callable[[], int | None], clock: Callable[[], float]) -> float:
    """The mission begun at its item ``seq`` (plan seq; ``by``; ``seq_now``: where a re-send joins);
    with ``mission_zero``, its instant stamped. Returns that stamp's uncertainty (vehicle s)."""
    if by is act.StartBy.SET_CURRENT_AND_START:
        await client.set_current(sysid, seq, seq_now=seq_now)  # the item, then the start begins it
    begin = client.set_current(sysid, seq, seq_now=seq_now) if by is act.StartBy.SET_CURRENT else \
        client.start_mission(sysid)
    if not mission_zero:
        await begin
        return 0.0
    sent, out = clock(), client.link.stats.messages_out
    start = asyncio.ensure_future(begin)
    for _ in range(START_SEND_YIELDS):  # until the command is on the wire
        await asyncio.sleep(0)
        if client.link.stats.messages_out > out:
            break
    clocks.expect_start(sysid)
    client.send(mavlink.MAVLink_command_long_message(
        sysid, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0, mavlink.MAVLINK_MSG_ID_SYSTEM_TIME, 0, 0, 0, 0, 0, 0), sysid)
    await start
    acked = clock()
    while clocks.waiting_for_start(sysid) and clock() < acked + START_ANSWER_WAIT_S:
        await asyncio.sleep(0.005)
    if clocks.waiting_for_start(sysid):
        return clocks.estimate_start(sysid, sent, acked)
    return 0.0
