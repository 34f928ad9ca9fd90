"""A vehicle that disarms on the ground after its take-off start was taken is taken off again;
what a vehicle says during the pre-flight is heard.

PX4 disarms a vehicle that has not taken off within COM_DISARM_PRFLT s of the arming its
MISSION_START did; an operator may disarm one. The vehicle is a real mavlink_sim vehicle on the
ground over loopback UDP; the GCS client's first MISSION_START is answered ACCEPTED as such an
autopilot answers, and the vehicle is really disarmed (a COMPONENT_ARM_DISARM 0 it takes), so it
sits disarmed on the ground. The pre-flight must see that, arm it again, start it again, and get
it circling its base.
"""

from __future__ import annotations

import asyncio

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from gcs.links import free_udp_port
from gcs.preflight import Target, _Progress, prepare
from gcs.telemetry_events import StatusText
from gcs.vehicle_client import GcsClient
from mavlink_sim.config import StartState, VehicleConfig
from mavlink_sim.simulator import Simulator
from planner.scenario import Origin

pytestmark = pytest.mark.timeout(90)

ORIGIN = Origin(45.0, -75.0, 0.0)
TARGET = Target(vehicle_id=1, sysid=1, base_km=(0.0, 0.0), altitude_rel_m=300.0)


class DisarmedAfterStart(GcsClient):
    """The first MISSION_START: the vehicle disarmed instead, the answer ACCEPTED."""

    starts = 0

    async def start_mission(self, sysid, first_seq=None, last_seq=None, **kw):
        self.starts += 1
        if self.starts == 1:
            assert await self.command_long(sysid, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, check=False) == M.MAV_RESULT_ACCEPTED
            return M.MAV_RESULT_ACCEPTED
        return await super().start_mission(sysid, first_seq, last_seq, **kw)


async def fly_preflight() -> tuple[bool, list, int, bool]:
    port = free_udp_port()
    vehicle = VehicleConfig(sysid=1, home_lat_deg=45.0, home_lon_deg=-75.0, altitude_m=300.0, v_min_mps=89.0,
                            v_max_mps=220.0, sensor_range_m=100.0, start=StartState.GROUND)
    with Simulator([vehicle], gcs_address=("127.0.0.1", port), speedup=5.0) as sim:
        async with DisarmedAfterStart(listen=f"udpin:127.0.0.1:{port}", origin=ORIGIN) as gcs:
            await gcs.wait_for_vehicles([1], timeout_s=5.0)
            said = []
            took_off = await prepare(gcs, TARGET, origin=ORIGIN, loiter_radius_m=600.0, timeout_s=60.0,
                                     say=said.append)
            return took_off, said, gcs.starts, sim.vehicles[0].nav.airborne


def test_a_vehicle_disarmed_after_its_start_is_armed_and_started_again():
    took_off, said, starts, airborne = asyncio.run(fly_preflight())
    assert took_off and airborne
    assert starts == 2  # once taken-but-disarmed, once for real
    again = "UAV1 disarmed on the ground after its take-off start: taking it off again"
    assert said.count(again) == 1
    i = said.index(again)
    assert said.count("UAV1 armed") == 2 and said.index("UAV1 armed", i) > i  # armed again after it
    assert said[-1].startswith("UAV1 airborne: circling its base at")


def text(severity: int, words: str, sysid: int = 1) -> StatusText:
    return StatusText(sysid=sysid, severity=severity, text=words, time_boot_s=None, position=None, at_s=0.0)


def test_warnings_are_said_once_and_the_latest_texts_kept():
    p, said = _Progress(), []
    for ev in (text(M.MAV_SEVERITY_CRITICAL, "Preflight Fail: Yaw estimate error"),
               text(M.MAV_SEVERITY_INFO, "  "),
               text(M.MAV_SEVERITY_INFO, "Armed by mission start"),
               text(M.MAV_SEVERITY_CRITICAL, "Preflight Fail: Yaw estimate error"),
               text(M.MAV_SEVERITY_WARNING, "Disarmed by auto preflight disarming\t"),  # PX4 ends texts with a tab
               text(M.MAV_SEVERITY_CRITICAL, "another vehicle's", sysid=2),
               "not a text"):
        p.heard(ev, TARGET, said.append)
    assert said == ["UAV1 says: Preflight Fail: Yaw estimate error", "UAV1 says: Disarmed by auto preflight disarming"]
    assert list(p.texts) == ["Armed by mission start", "Preflight Fail: Yaw estimate error",
                             "Disarmed by auto preflight disarming"]
