"""SYSID_MYGCS / SYSID_ENFORCE on the simulated vehicles, with ArduPilot's meaning and defaults.

ArduPilot's ``GCS_MAVLINK::accept_packet``: a packet from the vehicle's own system, from
SYSID_MYGCS, or a RADIO / RADIO_STATUS is always handled; anything else only while SYSID_ENFORCE
is 0 (the default). The simulator adds: a write never broadcast, never from system 0. Pure
checks of the rule on a vehicle's own parameter table, then one over TCP, where one connection
carries every vehicle and only a vehicle whose rule admits a message may handle it.
"""

from __future__ import annotations

import time

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as M

from gcs.endpoints import free_tcp_port
from mavlink_sim.config import VehicleConfig
from mavlink_sim.params import ParamTable
from mavlink_sim.sender_policy import Refusal, SenderPolicy
from mavlink_sim.simulator import Simulator

pytestmark = pytest.mark.timeout(60)


def frame(msg, sysid: int, compid: int = 190):
    """``msg`` as vehicle ``1`` decodes it from ``sysid``."""
    (m,) = M.MAVLink(None).parse_buffer(bytes(msg.pack(M.MAVLink(None, srcSystem=sysid, srcComponent=compid))))
    return m


def table(**values) -> ParamTable:
    base = {"AIRSPEED_MIN": 89.0, "AIRSPEED_MAX": 220.0, "AIRSPEED_CRUISE": 120.0, "SENSOR_RANGE": 100.0,
            "SIM_ENGINE_MUL": 1.0, "SIM_SENSOR_MUL": 1.0, "SIM_SPEEDUP": 1.0, "SIM_RATE_HZ": 10.0,
            "SIM_VMAX_NOM": 220.0, "SIM_SENSOR_NOM": 100.0, "SIM_TURN_RATE": 10.0, "SIM_ACCEL_MAX": 5.0,
            "WP_RADIUS": 50.0, "WP_LOITER_RAD": 500.0, "SYSID_THISMAV": 1.0}
    return ParamTable({**base, **values})


WRITE = M.MAVLink_param_set_message(1, 1, b"SIM_SPEEDUP", 0.0, M.MAV_PARAM_TYPE_REAL32)
READ = M.MAVLink_param_request_read_message(1, 1, b"SYSID_THISMAV", -1)
RADIO = M.MAVLink_radio_status_message(200, 190, 80, 20, 5, 0, 0)


def test_arduplanes_defaults_any_system_may_write_but_never_broadcast_nor_as_system_0():
    params = table()
    assert (params["SYSID_MYGCS"], params["SYSID_ENFORCE"]) == (255.0, 0.0)  # ArduPlane's defaults
    policy = SenderPolicy(1, params)
    assert policy.refusal(frame(WRITE, 245)) is None  # MAVSDK's default system id
    assert policy.refusal(frame(READ, 245)) is None
    assert policy.refusal(frame(M.MAVLink_mission_clear_all_message(0, 0, 0), 255)) is Refusal.NOT_ADDRESSED
    assert policy.refusal(frame(WRITE, 0)) is Refusal.NOT_GCS
    assert policy.refusal(frame(READ, 0)) is None  # not a write


def test_sysid_enforce_handles_only_sysid_mygcs_and_the_vehicle_itself_reads_included():
    params = table()
    policy = SenderPolicy(1, params)
    params.store("SYSID_ENFORCE", 1.0)
    for msg in (WRITE, READ):
        assert policy.refusal(frame(msg, 245)) is Refusal.NOT_GCS
        assert policy.refusal(frame(msg, 255)) is None
        assert policy.refusal(frame(msg, 1, compid=191)) is None  # its own companion computer
    assert policy.refusal(frame(RADIO, 245)) is None  # a radio's report, from anyone
    params.store("SYSID_MYGCS", 245.0)  # read at every message
    assert policy.refusal(frame(WRITE, 245)) is None and policy.refusal(frame(WRITE, 255)) is Refusal.NOT_GCS


def test_sysid_parameters_are_integers_as_on_arduplane():
    params = table()
    assert params.accepts("SYSID_ENFORCE", 1.0) and not params.accepts("SYSID_ENFORCE", 2.0)
    assert params.accepts("SYSID_MYGCS", 245.0) and not params.accepts("SYSID_MYGCS", 0.0)
    params.store("SYSID_MYGCS", 244.6)  # AP_Param::set_float: + 0.01, truncated
    params.store("SYSID_ENFORCE", 0.5)
    assert (params["SYSID_MYGCS"], params["SYSID_ENFORCE"]) == (244.0, 0.0)


def test_over_tcp_a_write_goes_only_to_vehicles_whose_rule_admits_it():
    port = free_tcp_port()
    cfgs = [VehicleConfig(sysid=s, home_lat_deg=45.0, home_lon_deg=-75.0 + 0.02 * s, altitude_m=1000.0,
                          v_min_mps=89.0, v_max_mps=220.0, sensor_range_m=100.0) for s in (1, 2)]
    with Simulator(cfgs, gcs_address=None, tcp_listen=("127.0.0.1", port), speedup=1.0) as sim:
        gcs = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=255, source_component=190)
        other = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=245, source_component=190)
        try:
            gcs.mav.param_set_send(1, 1, b"SYSID_ENFORCE", 1.0, M.MAV_PARAM_TYPE_INT8)
            pv = gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=3.0)
            assert pv is not None and pv.get_srcSystem() == 1 and pv.param_value == 1.0
            # system 245 sets WP_RADIUS on both: vehicle 2 (SYSID_ENFORCE 0) takes it, vehicle 1 does not
            for s in (1, 2):
                other.mav.param_set_send(s, 1, b"WP_RADIUS", 77.0, M.MAV_PARAM_TYPE_REAL32)
            end = time.monotonic() + 3.0
            while sim.vehicles[1].params["WP_RADIUS"] != 77.0 and time.monotonic() < end:
                time.sleep(0.02)
            time.sleep(0.3)
            assert sim.vehicles[1].params["WP_RADIUS"] == 77.0
            assert sim.vehicles[0].params["WP_RADIUS"] == 50.0
        finally:
            gcs.close()
            other.close()
