"""A vehicle that refuses a pre-flight step ends the pre-flight with one line, not a traceback.

Each vehicle is a real mavlink_sim vehicle on the ground (disarmed, as ArduPlane boots) over
loopback UDP. The simulator answers every arming and MISSION_START as ArduPlane does when all
is well, so two of the refusals come from a GCS client whose one command answers as a refusing
autopilot would (DENIED; FAILED while pre-arm checks fail, as ArduPilot and PX4 answer); the
third vehicle refuses for real: it listens to another GCS (SYSID_MYGCS 254, SYSID_ENFORCE 1)
and answers nothing.
"""

from __future__ import annotations

import asyncio

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from gcs.links import free_udp_port
from gcs.preflight import PreflightError, Target, prepare
from gcs.vehicle_client import GcsClient
from mavlink_sim.config import StartState, VehicleConfig
from mavlink_sim.simulator import Simulator
from planner.scenario import Origin
from sim_client import Client

pytestmark = pytest.mark.timeout(90)

ORIGIN = Origin(45.0, -75.0, 0.0)
TARGET = Target(vehicle_id=1, sysid=1, base_km=(0.0, 0.0), altitude_rel_m=300.0)


def ground_vehicle() -> VehicleConfig:
    return VehicleConfig(sysid=1, home_lat_deg=45.0, home_lon_deg=-75.0, altitude_m=300.0, v_min_mps=89.0,
                         v_max_mps=220.0, sensor_range_m=100.0, start=StartState.GROUND)


class StartDenied(GcsClient):
    """MAV_CMD_MISSION_START answered DENIED (e.g. ArduPlane given first/last items)."""

    async def start_mission(self, sysid, first_seq=None, last_seq=None, **kw):
        return M.MAV_RESULT_DENIED


class ArmFailed(GcsClient):
    """Arming answered FAILED every time (pre-arm checks that never pass)."""

    async def arm(self, sysid, **kw):
        return M.MAV_RESULT_FAILED


async def preflight(client_class, *, timeout_s: float, listens_to_us: bool = True) -> tuple[PreflightError, list]:
    port = free_udp_port()
    with Simulator([ground_vehicle()], gcs_address=("127.0.0.1", port), speedup=5.0) as sim:
        if not listens_to_us:
            other = Client()
            try:
                for name, value in ((b"SYSID_ENFORCE", 1.0), (b"SYSID_MYGCS", 254.0)):
                    other.send(M.MAVLink_param_set_message(1, 1, name, value, M.MAV_PARAM_TYPE_INT8),
                               ("127.0.0.1", sim.port(1)))
                    assert other.wait_type("PARAM_VALUE", 1, param_id=name.decode()).param_value == value
            finally:
                other.close()
        async with client_class(listen=f"udpin:127.0.0.1:{port}", origin=ORIGIN) as gcs:
            await gcs.wait_for_vehicles([1], timeout_s=5.0)
            said = []
            with pytest.raises(PreflightError) as err:
                await prepare(gcs, TARGET, origin=ORIGIN, loiter_radius_m=600.0, timeout_s=timeout_s,
                              say=said.append)
            assert not sim.vehicles[0].nav.airborne
            return err.value, said


def one_line(exc: PreflightError) -> str:
    text = str(exc)
    assert "\n" not in text and "Traceback" not in text and exc.__cause__ is None
    return text


def test_mission_start_denied_is_one_line():
    exc, said = asyncio.run(preflight(StartDenied, timeout_s=30.0))
    assert one_line(exc) == "UAV1: MAV_CMD_MISSION_START refused (MAV_RESULT_DENIED)"
    assert "UAV1 armed" in said  # the steps before it were taken


def test_arming_refused_until_the_timeout_says_the_last_answer():
    exc, said = asyncio.run(preflight(ArmFailed, timeout_s=2.5))
    assert one_line(exc) == ("UAV1: not ready after 2 s (step: arm, last answer MAV_RESULT_FAILED; "
                             "seen at 0 m, disarmed, manual, no mission item)")
    assert "UAV1: waiting for its pre-arm checks to pass" in said


def test_a_vehicle_that_answers_nothing_is_one_line():
    exc, said = asyncio.run(preflight(GcsClient, timeout_s=30.0, listens_to_us=False))
    assert one_line(exc).startswith("UAV1: arm not answered (")
