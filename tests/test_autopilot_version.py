"""The GCS learns what it flies from AUTOPILOT_VERSION as well as HEARTBEAT, over loopback UDP.

A mavlink_sim vehicle answers MAV_CMD_REQUEST_MESSAGE(148) as ArduPlane: the GCS asks at
discovery, keeps flight_sw_version and the capability bits, and discovery says
"UAV1: ArduPlane 4.7.0-dev" (docs/sim.md: the simulator reports 4.7.0, a development build).
A vehicle that never answers (a real one set to listen to another GCS: SYSID_MYGCS 254,
SYSID_ENFORCE 1) is flown on its HEARTBEAT: the wait is bounded and nothing fails. The version
numbers and capability checks are also compared with hand-decoded values.
"""

from __future__ import annotations

import asyncio
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from gcs.autopilot import ARDUPILOT_PLANE, GENERIC, PX4_PLANE
from gcs.autopilot_version import AutopilotVersion, capability_notes, describe
from gcs.links import free_udp_port
from gcs.fleet_discovery import identify
from gcs.vehicle_client import GcsClient
from mavlink_sim.config import VehicleConfig
from mavlink_sim.simulator import Simulator
from planner.scenario import Origin
from async_wait import until
from sim_client import Client

pytestmark = pytest.mark.timeout(60)

ORIGIN = Origin(45.0, -75.0, 0.0)
C = M


def cfg(sysid: int = 1) -> VehicleConfig:
    return VehicleConfig(sysid=sysid, home_lat_deg=45.0, home_lon_deg=-75.0 + 0.02 * sysid, altitude_m=1000.0,
                         v_min_mps=89.0, v_max_mps=220.0, sensor_range_m=100.0)


def test_version_numbers_decode_as_ardupilot_and_px4_write_them():
    assert AutopilotVersion(0x04050700 | 255, 0).version_text == "4.5.7"  # ArduPlane 4.5.7, official
    assert AutopilotVersion(0x010F0400 | 255, 0).version_text == "1.15.4"  # PX4 v1.15.4
    assert AutopilotVersion(0x04070000, 0).version_text == "4.7.0-dev"
    assert AutopilotVersion(0x04060000 | 130, 0).version_text == "4.6.0-beta"  # beta 2: the type below
    assert AutopilotVersion(0x04060000 | 192, 0).release_type == "rc"
    assert describe(ARDUPILOT_PLANE, AutopilotVersion(0x04050700 | 255, 0)) == "ArduPlane 4.5.7"
    assert describe(PX4_PLANE, None) == "PX4 (no AUTOPILOT_VERSION)"
    assert describe(GENERIC, AutopilotVersion(0, 0)) == "generic MAVLink"


def test_capabilities_the_gcs_needs_and_does_not_get_are_said():
    ardupilot = C.MAV_PROTOCOL_CAPABILITY_MISSION_INT | C.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert capability_notes(ARDUPILOT_PLANE, AutopilotVersion(1, ardupilot), signing=True) == []
    px4 = ardupilot | C.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert capability_notes(PX4_PLANE, AutopilotVersion(1, px4)) == []
    (note,) = capability_notes(ARDUPILOT_PLANE, AutopilotVersion(1, px4))  # an ArduPilot that says byte-wise
    assert "byte-wise" in note and "C-cast" in note
    notes = capability_notes(GENERIC, AutopilotVersion(1, C.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT), signing=True)
    assert len(notes) == 2 and "MISSION_INT" in notes[0] and "MAVLink 2" in notes[1]


def test_the_gcs_asks_at_discovery_keeps_the_version_and_the_preflight_says_it():
    async def main():
        port = free_udp_port()
        with Simulator([cfg(1)], gcs_address=("127.0.0.1", port), speedup=1.0):
            async with GcsClient(listen=f"udpin:127.0.0.1:{port}", origin=ORIGIN) as gcs:
                await gcs.wait_for_vehicles([1], timeout_s=5.0)
                await until(lambda: 1 in gcs.versions)  # asked at discovery, nobody waited for it
                v = gcs.versions[1]
                assert v.version == (4, 7, 0) and v.release_type == "dev"
                assert v.supports(C.MAV_PROTOCOL_CAPABILITY_MISSION_INT)
                assert v.supports(C.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
                assert not v.supports(C.MAV_PROTOCOL_CAPABILITY_FTP)  # the simulator has no FTP
                said = []
                await identify(gcs, 1, 1, said.append)
                assert said == ["UAV1: ArduPlane 4.7.0-dev"]
    asyncio.run(main())


def test_a_vehicle_that_never_answers_is_flown_on_its_heartbeat_after_a_bounded_wait():
    async def main():
        port = free_udp_port()
        with Simulator([cfg(1)], gcs_address=("127.0.0.1", port), speedup=1.0) as sim:
            other_gcs = Client()  # system 255: sets the vehicle to listen to system 254 only
            try:
                addr = ("127.0.0.1", sim.port(1))
                for name, value in ((b"SYSID_ENFORCE", 1.0), (b"SYSID_MYGCS", 254.0)):
                    other_gcs.send(M.MAVLink_param_set_message(1, 1, name, value, M.MAV_PARAM_TYPE_INT8), addr)
                    assert other_gcs.wait_type("PARAM_VALUE", 1, param_id=name.decode()).param_value == value
            finally:
                other_gcs.close()
            async with GcsClient(listen=f"udpin:127.0.0.1:{port}", origin=ORIGIN) as gcs:
                await gcs.wait_for_vehicles([1], timeout_s=5.0)  # its telemetry still comes
                t0 = time.monotonic()
                said = []
                await identify(gcs, 1, 1, said.append, timeout_s=1.0)
                assert time.monotonic() - t0 < 2.0
                assert said == ["UAV1: ArduPlane (no AUTOPILOT_VERSION)"] and 1 not in gcs.versions
                assert sim.counters(1).refused_not_gcs > 0  # it was asked, and did not listen
    asyncio.run(main())
