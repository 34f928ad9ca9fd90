"""Unsigned spoofing over real UDP on 127.0.0.1: what a third socket can no longer do.

GCS side: a system is believed only from the address it was discovered at (gcs.address_pins),
so a third socket's PARAM_VALUE AIRSPEED_MAX "from UAV1" is not a fault, and it is reported
once.  Vehicle side (mavlink_sim.sender_policy): with SYSID_ENFORCE = 1, set by the GCS as on
ArduPlane (whose default, 0, the simulator shares), nothing from another system id is handled;
broadcast writes never are.  Every wait is bounded.
"""

from __future__ import annotations

import asyncio
import logging
import socket
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.address_pins import Claimant
from gcs.links import free_udp_port as free_port
from gcs.telemetry_events import LimitsChanged
from gcs.vehicle_client import GcsClient
from mavlink_sim.config import VehicleConfig
from mavlink_sim.simulator import Simulator
from mavwire import MissionItem
from planner.scenario import Origin
from async_wait import until
from sim_client import Client, waypoint

pytestmark = pytest.mark.timeout(120)

ORIGIN = Origin(45.0, -75.0, 0.0)


def cfg(sysid: int) -> VehicleConfig:
    return VehicleConfig(sysid=sysid, home_lat_deg=45.0, home_lon_deg=-75.0 + 0.02 * sysid, altitude_m=1000.0,
                         v_min_mps=89.0, v_max_mps=220.0, sensor_range_m=100.0)


def fault_report_as(sysid: int, v_max_mps: float) -> bytes:
    """A fault report as mavlink_sim sends one -- PARAM_VALUE AIRSPEED_MAX + its stamp -- claiming ``sysid``."""
    enc = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
    msgs = [mavlink.MAVLink_param_value_message(b"AIRSPEED_MAX", v_max_mps, mavlink.MAV_PARAM_TYPE_REAL32, 15, 1),
            mavlink.MAVLink_system_time_message(int(time.time() * 1e6), 50_000),
            mavlink.MAVLink_global_position_int_message(50_000, 450000000, -749800000, 1_000_000, 1_000_000,
                                                        0, 0, 0, 9000)]
    out = b""
    for m in msgs:
        out += bytes(m.pack(enc))
        enc.seq += 1
    return out


def zero_length_frame(msg_class, *, sysid: int, compid: int) -> bytes:
    """A MAVLink 2 frame of ``msg_class`` with an empty payload (every field decodes as 0)."""
    header = bytes([0xFD, 0, 0, 0, 0, sysid, compid]) + msg_class.id.to_bytes(3, "little")
    crc = mavlink.x25crc(header[1:] + bytes([msg_class.crc_extra])).crc
    return header + crc.to_bytes(2, "little")


def test_a_third_sockets_airspeed_max_is_not_taken_as_a_fault_and_is_reported_once(caplog):
    async def main():
        port = free_port()
        spoofer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        spoofer.bind(("127.0.0.1", 0))
        with Simulator([cfg(1), cfg(2)], gcs_address=("127.0.0.1", port), speedup=5.0) as sim, spoofer:
            async with GcsClient(listen=f"udpin:127.0.0.1:{port}", origin=ORIGIN) as gcs:
                events = []
                gcs.add_listener(events.append)
                await gcs.wait_for_vehicles([1, 2], timeout_s=5.0)
                await until(lambda: gcs.telemetry.limits(1).v_max_mps == 220.0)  # read at discovery
                await asyncio.sleep(0.2)
                route, n_events = gcs.link.route(1), len(events)
                assert route == ("127.0.0.1", sim.port(1))
                heartbeat = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_FIXED_WING,
                                                              mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4, 3)
                with caplog.at_level(logging.WARNING, logger="gcs.links"):
                    for _ in range(5):
                        spoofer.sendto(fault_report_as(1, 100.0), gcs.link.local_address)
                        spoofer.sendto(bytes(heartbeat.pack(mavlink.MAVLink(None, 1, 1))), gcs.link.local_address)
                    await until(lambda: gcs.link.stats.impostor_messages == 20)
                    await asyncio.sleep(0.7)  # longer than a held event waits for its stamp
                assert not [e for e in events[n_events:] if isinstance(e, LimitsChanged)]
                assert gcs.telemetry.limits(1).v_max_mps == 220.0 and gcs.link.route(1) == route
                spoof = spoofer.getsockname()
                (claimant,) = gcs.link.stats.impostors
                assert claimant == Claimant(1, f"127.0.0.1:{spoof[1]} via udpin:127.0.0.1:{port}",
                                            f"127.0.0.1:{sim.port(1)} via udpin:127.0.0.1:{port}",
                                            claimant.first_heard_s)
                warnings = [r for r in caplog.records if r.levelno == logging.WARNING and str(spoof[1]) in r.message]
                assert len(warnings) == 1 and "system 1" in warnings[0].message
                # the vehicle's own fault report is still one
                sim.inject_fault(1, "actuator", 0.5)
                await until(lambda: any(isinstance(e, LimitsChanged) and e.sysid == 1 for e in events[n_events:]))
                assert gcs.telemetry.limits(1).v_max_mps == pytest.approx(110.0)
                assert gcs.link.stats.impostor_messages == 20
    asyncio.run(main())


def test_a_vehicle_back_at_another_address_is_believed_there_once_its_link_was_lost():
    async def main():
        port = free_port()
        async with GcsClient(listen=f"udpin:127.0.0.1:{port}", origin=ORIGIN, link_lost_s=1.0,
                             fetch_limits=False) as gcs:
            first = Simulator([cfg(1)], gcs_address=("127.0.0.1", port), speedup=1.0)
            second = Simulator([cfg(1)], gcs_address=("127.0.0.1", port), speedup=1.0)
            try:
                first.start()
                await gcs.wait_for_vehicles([1], timeout_s=5.0)
                second.start()  # the same system id at another address, while the first still speaks
                await until(lambda: gcs.link.stats.impostor_messages > 5)
                assert gcs.link.route(1) == ("127.0.0.1", first.port(1))
                first.stop()  # the first goes silent: once its link is lost, the other one is believed
                await until(lambda: gcs.link.route(1) == ("127.0.0.1", second.port(1)), timeout_s=5.0)
                await until(lambda: gcs.state(1).link_ok, timeout_s=5.0)
                assert await gcs.param_get(1, "SYSID_THISMAV") == 1.0  # answered from the new address
                assert len(gcs.link.stats.impostors) == 1
            finally:
                first.stop()
                second.stop()
    asyncio.run(main())


def enforce_sysid(gcs: Client, sim: Simulator, sysids) -> None:
    """The GCS (system 255, SYSID_MYGCS) sets SYSID_ENFORCE = 1, as an operator does on ArduPlane."""
    for s in sysids:
        gcs.send(mavlink.MAVLink_param_set_message(s, 1, b"SYSID_ENFORCE", 1.0, mavlink.MAV_PARAM_TYPE_INT8),
                 ("127.0.0.1", sim.port(s)))
        assert gcs.wait_type("PARAM_VALUE", s, param_id="SYSID_ENFORCE").param_value == 1.0


def test_writes_from_a_third_party_or_to_every_vehicle_are_refused_and_reads_still_served():
    gcs, third, spoof_gcs = Client(), Client(sysid=254, compid=190), Client()
    mission = [MissionItem.from_message(waypoint(0, 45.01, -74.98)), MissionItem.from_message(waypoint(1, 45.02, -74.97))]
    try:
        with Simulator([cfg(1), cfg(2)], gcs_address=gcs.address, speedup=3.0) as sim:
            for s in (1, 2):
                sim.load_mission(s, mission)
            loaded = {s: sim.mission_items(s) for s in (1, 2)}
            assert all(len(items) >= len(mission) for items in loaded.values())
            # anyone may read (SYSID_ENFORCE = 0, ArduPlane's default)
            third.send(mavlink.MAVLink_param_request_read_message(1, 1, b"SYSID_THISMAV", -1), ("127.0.0.1", sim.port(1)))
            assert third.wait_type("PARAM_VALUE", 1).param_value == 1.0
            enforce_sysid(gcs, sim, (1, 2))
            for s in (1, 2):
                addr = ("127.0.0.1", sim.port(s))
                third.send(mavlink.MAVLink_mission_clear_all_message(0, 0, 0), addr)  # broadcast, not the GCS
                third.send_raw(zero_length_frame(mavlink.MAVLink_mission_count_message, sysid=0, compid=0), addr)
                third.send(mavlink.MAVLink_param_set_message(s, 1, b"SIM_SPEEDUP", 0.0,
                                                             mavlink.MAV_PARAM_TYPE_REAL32), addr)
                spoof_gcs.send(mavlink.MAVLink_mission_clear_all_message(0, 0, 0), addr)  # as the GCS, broadcast
                spoof_gcs.send_raw(zero_length_frame(mavlink.MAVLink_mission_count_message, sysid=255, compid=190),
                                   addr)
            end = time.monotonic() + 5.0
            while not all(sim.counters(s).refused_broadcast == 2 for s in (1, 2)) and time.monotonic() < end:
                time.sleep(0.02)
            for s in (1, 2):
                c = sim.counters(s)
                assert (c.refused_not_gcs, c.refused_broadcast) == (3, 2)
                assert sim.mission_items(s) == loaded[s]
            assert sim.speedup() == 3.0
            # with SYSID_ENFORCE = 1 the third party is not answered either (ArduPilot's accept_packet)
            third.drain()
            third.send(mavlink.MAVLink_param_request_read_message(1, 1, b"SYSID_THISMAV", -1), ("127.0.0.1", sim.port(1)))
            third.pump(0.5)
            assert not [m for m, _, _ in third.inbox if m.get_type() == "PARAM_VALUE"]
            assert sim.counters(1).refused_not_gcs == 4
            # and the GCS, naming the vehicle, is obeyed
            gcs.send(mavlink.MAVLink_param_set_message(1, 1, b"SIM_SPEEDUP", 2.0, mavlink.MAV_PARAM_TYPE_REAL32),
                     ("127.0.0.1", sim.port(1)))
            gcs.send(mavlink.MAVLink_mission_clear_all_message(2, 1, 0), ("127.0.0.1", sim.port(2)))
            gcs.wait_type("MISSION_ACK", 2)
            assert sim.speedup() == 2.0 and len(sim.mission_items(2)) < len(mission) and sim.mission_items(1) == loaded[1]
    finally:
        for c in (gcs, third, spoof_gcs):
            c.close()
