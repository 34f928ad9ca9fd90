"""mavlink_sim.vehicle: the sans-I/O vehicle -- messages and fake time in, an outbox out.

No socket and no simulator: a one-row Fleet, an Airframe on it, explicit Instants; a Stepper
moves simulated time where a test flies. The vehicle answers as ArduPlane SITL does (heartbeat,
modes, command results, home at item 0, RTL after the last item).
"""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from mavlink_sim.airframe import Airframe
from mavlink_sim.clock import Instant
from mavlink_sim.commands import COMMANDS
from mavlink_sim.config import ScheduledFault, StartState, VehicleConfig
from mavlink_sim.kinematics import Fleet
from mavlink_sim.plane_modes import PlaneMode
from mavlink_sim.outbox import BROADCAST, Destination
from mavlink_sim.stepping import Stepper
from mavlink_sim.telemetry import CAPABILITIES
from mavlink_sim.vehicle import SimVehicle
from mavwire import MissionItem

GCS = ("127.0.0.1", 14550)
OTHER = ("127.0.0.1", 14551)
EPOCH_US = 1_700_000_000_000_000


def vehicle(start=StartState.AIRBORNE, **kw):
    cfg = VehicleConfig(1, 45.0, -75.0, 1000.0, 89.0, 220.0, 100.0, start=start)
    fleet = Fleet(x_m=[0.0], y_m=[0.0], psi_rad=[0.0], v_mps=[cfg.cruise], v_min_mps=[89.0], v_max_nom_mps=[220.0],
                  turn_rate_max_rps=[0.3], accel_max_mps2=[5.0])
    return SimVehicle(cfg, Airframe(fleet, 0), epoch_us=EPOCH_US, **kw), fleet


def msg(m, src=(255, 190)):
    m._header = M.MAVLink_header(m.id, 0, 0, 0, 0, src[0], src[1])
    return m


def command(cmd, *p):
    p = list(p) + [0.0] * (7 - len(p))
    return msg(M.MAVLink_command_long_message(1, 1, cmd, 0, *p))


def sent(out):
    return [(o.message.get_type(), o.destination) for o in out.sends]


def wp(seq, lat_deg, lon_deg=-75.0):
    return MissionItem(seq=seq, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, command=M.MAV_CMD_NAV_WAYPOINT,
                       x_degE7=int(round(lat_deg * 1e7)), y_degE7=int(round(lon_deg * 1e7)), z_m=100.0)


HOME = MissionItem(seq=0, frame=M.MAV_FRAME_GLOBAL, command=M.MAV_CMD_NAV_WAYPOINT)  # ArduPilot's item 0
MISSION = [HOME, MissionItem(seq=1, frame=M.MAV_FRAME_MISSION, command=M.MAV_CMD_DO_CHANGE_SPEED, param2=150.0),
           wp(2, 45.01)]
TAKEOFF_MISSION = [HOME, MissionItem(seq=1, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT, command=M.MAV_CMD_NAV_TAKEOFF,
                                     param1=15.0, z_m=1000.0), wp(2, 45.02), wp(3, 45.03, -75.02)]


def fly(v, fleet, until_s, stepper=None):
    """Step the one-vehicle fleet to simulated until_s; every message the vehicle sends on the way."""
    st = stepper or Stepper(fleet, 0.1)
    sent_msgs = []
    while st.t_s < until_s - 1e-9:
        for e in st.step_to(st.t_s + st.dt_s):
            sent_msgs += v.on_leg_complete(e.t_s, e.state).messages()
    return sent_msgs, st


def result(v, m, t=1.0):
    return next(x for x in v.on_message(m, GCS, Instant(t, t)).messages() if x.get_type() == "COMMAND_ACK").result


def test_replies_go_to_the_sender_and_unknown_commands_are_unsupported():
    v, _ = vehicle()
    out = v.on_message(msg(M.MAVLink_param_request_read_message(1, 1, b"WP_RADIUS", -1)), GCS, Instant(1.0, 10.0))
    assert sent(out) == [("PARAM_VALUE", Destination(broadcast=False, address=GCS))]
    assert M.MAV_CMD_DO_JUMP not in COMMANDS
    (ack,) = v.on_message(command(M.MAV_CMD_DO_JUMP, 1), GCS, Instant(1.0, 10.0)).messages()
    assert ack.command == M.MAV_CMD_DO_JUMP and ack.result == M.MAV_RESULT_UNSUPPORTED
    assert ack.target_system == 255 and ack.target_component == 190


def test_mission_start_broadcasts_progress_then_acks_with_the_accept_instant():
    v, fleet = vehicle()
    assert [m.get_type() for m in v.load_mission(MISSION).messages()] == ["MISSION_CURRENT"]
    out = v.on_message(command(M.MAV_CMD_MISSION_START), GCS, Instant(42.5, 10.0))
    assert [t for t, _ in sent(out)] == ["MISSION_CURRENT", "COMMAND_ACK", "SYSTEM_TIME"]
    assert out.sends[0].destination == BROADCAST and out.sends[2].destination.address == GCS
    assert out.messages()[2].time_boot_ms == 42500 and out.messages()[2].time_unix_usec == EPOCH_US + 42_500_000
    assert v.nav_mode is PlaneMode.AUTO and v.mission_time_s(50.0) == 7.5
    assert fleet.v_cmd[0] == 150.0  # the DO_CHANGE_SPEED item ran at once


def test_shared_settings_are_asked_of_the_driver_and_answered_with_the_new_value():
    v, _ = vehicle(speedup=1.0, dt_s=0.1)
    out = v.on_message(msg(M.MAVLink_param_set_message(1, 1, b"SIM_RATE_HZ", 4.0, 9)), GCS, Instant(0.0, 0.0))
    assert out.dt_s == 0.25 and out.speedup is None
    assert out.messages()[0].param_value == 4.0
    out = v.on_message(msg(M.MAVLink_param_set_message(1, 1, b"SIM_SPEEDUP", 50.0, 9)), GCS, Instant(0.0, 0.0))
    assert out.speedup == 50.0 and v.params["SIM_SPEEDUP"] == 50.0


def test_a_fault_set_by_a_peer_is_broadcast_and_also_sent_to_it():
    v, fleet = vehicle()
    out = v.on_message(msg(M.MAVLink_param_set_message(1, 1, b"SIM_ENGINE_MUL", 0.5, 9)), OTHER, Instant(3.0, 0.0))
    assert [t for t, _ in sent(out)] == ["PARAM_VALUE", "PARAM_VALUE", "STATUSTEXT", "SYS_STATUS",
                                         "SYSTEM_TIME", "GLOBAL_POSITION_INT"]
    assert {o.destination for o in out.sends} == {Destination(broadcast=True, address=OTHER)}
    assert fleet.k[0] == 0.5 and v.limits()["v_max_mps"] == 110.0


def test_scheduled_faults_wait_for_the_mission_and_fire_at_their_mission_time():
    v, _ = vehicle(faults=[ScheduledFault(1, 10.0, "sensor", 0.5)])
    assert v.pending_fault_time_s() is None and v.fire_due_faults(Instant(100.0, 0.0)).sends == []
    v.load_mission(MISSION)
    ok, _ = v.start_mission(0, Instant(20.0, 0.0))
    assert ok and v.pending_fault_time_s() == 30.0
    assert v.fire_due_faults(Instant(29.0, 0.0)).sends == []
    out = v.fire_due_faults(Instant(30.0, 0.0))
    assert out.messages()[2].text.startswith("Sensor fault: m=0.500") and v.limits()["sensor_mul"] == 0.5
    assert v.pending_fault_time_s() is None
    with pytest.raises(ValueError):
        v.inject_fault("engine", 0.5, Instant(31.0, 0.0))


def test_messages_for_another_system_are_ignored_and_counted():
    v, _ = vehicle()
    out = v.on_message(msg(M.MAVLink_param_request_list_message(2, 1)), GCS, Instant(0.0, 0.0))
    assert out.sends == [] and v.ignored_messages == 1 and v.handler_errors == 0


def test_heartbeat_is_arduplanes_in_the_air_and_on_the_ground():
    v, _ = vehicle()
    hb = v.build(M.MAVLINK_MSG_ID_HEARTBEAT, 0.0)
    assert (hb.type, hb.autopilot, hb.custom_mode) == (M.MAV_TYPE_FIXED_WING, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 12)
    assert hb.base_mode == 0xD9 and hb.system_status == M.MAV_STATE_ACTIVE  # as ArduPlane SITL: armed, LOITER
    g, _ = vehicle(StartState.GROUND)
    hb = g.build(M.MAVLINK_MSG_ID_HEARTBEAT, 0.0)
    assert hb.custom_mode == 0 and hb.base_mode == 0x51 and hb.system_status == M.MAV_STATE_STANDBY
    assert result(g, command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 10)) == M.MAV_RESULT_ACCEPTED
    hb = g.build(M.MAVLINK_MSG_ID_HEARTBEAT, 0.0)
    assert hb.custom_mode == 10 and hb.base_mode == 0x59  # AUTO, disarmed: no AUTO_ENABLED flag (ArduPlane sets none)


def test_do_set_mode_and_mission_start_answer_as_arduplane():
    v, _ = vehicle()
    custom = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert result(v, command(M.MAV_CMD_DO_SET_MODE, 0, 10)) == M.MAV_RESULT_DENIED  # no custom-mode flag
    assert result(v, command(M.MAV_CMD_DO_SET_MODE, custom, 99)) == M.MAV_RESULT_FAILED  # no such mode
    assert result(v, command(M.MAV_CMD_DO_SET_MODE, custom, 5)) == M.MAV_RESULT_FAILED  # FBWA: not flown here
    assert v.nav_mode is PlaneMode.LOITER
    assert result(v, command(M.MAV_CMD_DO_SET_MODE, custom, 11)) == M.MAV_RESULT_ACCEPTED
    assert v.nav_mode is PlaneMode.RTL
    v.load_mission(MISSION)
    assert result(v, command(M.MAV_CMD_MISSION_START, 1, 0)) == M.MAV_RESULT_DENIED  # first/last not supported
    assert v.nav_mode is PlaneMode.RTL
    assert result(v, command(M.MAV_CMD_MISSION_START, 0, 0)) == M.MAV_RESULT_ACCEPTED
    assert v.nav_mode is PlaneMode.AUTO and v.nav.current_seq == 2  # home skipped, speed item run
    assert result(v, command(M.MAV_CMD_NAV_LOITER_UNLIM)) == M.MAV_RESULT_ACCEPTED and v.nav_mode is PlaneMode.LOITER
    assert result(v, command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH)) == M.MAV_RESULT_ACCEPTED and v.nav_mode is PlaneMode.RTL
    out = v.on_message(msg(M.MAVLink_set_mode_message(1, custom, 10)), GCS, Instant(2.0, 2.0))
    assert v.nav_mode is PlaneMode.AUTO and "COMMAND_ACK" not in [m.get_type() for m in out.messages()]


def test_speed_commands_only_in_auto_or_guided_and_capabilities_on_request():
    v, fleet = vehicle()
    assert result(v, command(M.MAV_CMD_DO_CHANGE_SPEED, 0, 150.0, -1)) == M.MAV_RESULT_FAILED  # LOITER
    v.load_mission(MISSION)
    v.start_mission(0, Instant(1.0, 1.0))
    assert result(v, command(M.MAV_CMD_DO_CHANGE_SPEED, 0, 120.0, -1)) == M.MAV_RESULT_ACCEPTED
    assert fleet.v_cmd[0] == 120.0
    assert result(v, command(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 0)) == M.MAV_RESULT_FAILED
    out = v.on_message(command(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1), GCS, Instant(1.0, 1.0)).messages()
    ack, av = out
    assert ack.result == M.MAV_RESULT_ACCEPTED and av.capabilities == CAPABILITIES
    assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_INT and not av.capabilities & M.MAV_PROTOCOL_CAPABILITY_FTP
    assert av.flight_sw_version >> 24 == 4
    assert result(v, command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 50)) == M.MAV_RESULT_FAILED  # not a QuadPlane


def test_from_the_ground_arm_take_off_fly_the_mission_then_rtl():
    v, fleet = vehicle(StartState.GROUND)
    v.load_mission(TAKEOFF_MISSION)
    assert result(v, command(M.MAV_CMD_MISSION_START)) == M.MAV_RESULT_ACCEPTED
    assert v.nav_mode is PlaneMode.AUTO and fleet.grounded[0] and v.nav.current_seq == 1
    _, st = fly(v, fleet, 5.0)
    assert fleet.grounded[0] and fleet.x[0] == 0.0 and fleet.y[0] == 0.0  # disarmed: it waits
    assert result(v, command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1), 5.0) == M.MAV_RESULT_ACCEPTED
    assert not fleet.grounded[0] and fleet.v[0] == 89.0  # launched at v_min
    _, st = fly(v, fleet, 10.0, st)
    alt = v.build(M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, st.t_s).relative_alt
    assert 0 < alt < 1_000_000  # climbing (mm)
    assert result(v, command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0), 10.0) == M.MAV_RESULT_FAILED  # not in flight
    msgs, st = fly(v, fleet, 400.0, st)
    reached = [m.seq for m in msgs if m.get_type() == "MISSION_ITEM_REACHED"]
    assert reached == [1, 2, 3]
    assert any(m.get_type() == "STATUSTEXT" and m.text.startswith("Mission complete") for m in msgs)
    assert v.nav_mode is PlaneMode.RTL
    mc = v.build(M.MAVLINK_MSG_ID_MISSION_CURRENT, st.t_s)
    assert (mc.seq, mc.total, mc.mission_state, mc.mission_mode) == (3, 3, M.MISSION_STATE_COMPLETE, 0)
    assert v.build(M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, st.t_s).relative_alt == 1_000_000


def test_takeoff_mode_from_the_ground_climbs_then_circles():
    v, fleet = vehicle(StartState.GROUND)
    custom = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert result(v, command(M.MAV_CMD_DO_SET_MODE, custom, 13)) == M.MAV_RESULT_ACCEPTED
    assert fleet.grounded[0]
    assert result(v, command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)) == M.MAV_RESULT_ACCEPTED
    fly(v, fleet, 200.0)
    assert v.nav_mode is PlaneMode.TAKEOFF and v.nav.airborne and v.nav.altitude_rel_m() == 1000.0
    assert fleet.mode[0] == 1  # MODE_LOITER: circling where the climb ended


def test_upload_in_auto_keeps_the_current_index():
    v, fleet = vehicle()
    v.load_mission([HOME, wp(1, 45.02), wp(2, 45.04), wp(3, 45.06)])
    v.start_mission(0, Instant(0.0, 0.0))
    msgs, st = fly(v, fleet, 22.0)
    assert [m.seq for m in msgs if m.get_type() == "MISSION_ITEM_REACHED"] == [1] and v.nav.current_seq == 2
    v.load_mission([HOME, wp(1, 45.0), wp(2, 45.03, -75.02), wp(3, 45.05, -75.02)], st.t_s)
    assert v.nav_mode is PlaneMode.AUTO and v.nav.current_seq == 2  # not back to 1
    assert fleet.bx[0] != 0.0  # now flying to the new item 2
    assert result(v, command(M.MAV_CMD_DO_SET_MISSION_CURRENT, 1)) == M.MAV_RESULT_ACCEPTED and v.nav.current_seq == 1
    assert result(v, command(M.MAV_CMD_DO_SET_MISSION_CURRENT, 9)) == M.MAV_RESULT_DENIED


def test_upload_in_auto_past_the_new_missions_end_completes_it_until_set_and_started():
    """A shorter mission taken in AUTO at an index it does not have: the mission completes and
    the vehicle flies RTL, as ArduPlane does; DO_SET_MISSION_CURRENT leaves it there (the mission
    stopped at that item); MISSION_START resumes AUTO at the item set."""
    v, fleet = vehicle()
    v.load_mission([HOME, wp(1, 45.02), wp(2, 45.04), wp(3, 45.06), wp(4, 45.08)])
    v.start_mission(0, Instant(0.0, 0.0))
    msgs, st = fly(v, fleet, 60.0)
    assert v.nav.current_seq == 4 and v.nav_mode is PlaneMode.AUTO
    v.load_mission([HOME, wp(1, 45.07), wp(2, 45.09)], st.t_s)
    assert v.nav_mode is PlaneMode.RTL
    assert result(v, command(M.MAV_CMD_DO_SET_MISSION_CURRENT, 1), st.t_s) == M.MAV_RESULT_ACCEPTED
    assert v.nav_mode is PlaneMode.RTL and v.nav.current_seq == 1
    assert result(v, command(M.MAV_CMD_MISSION_START), st.t_s) == M.MAV_RESULT_ACCEPTED
    assert v.nav_mode is PlaneMode.AUTO and v.nav.current_seq == 1


def test_reposition_needs_command_int_and_flies_guided():
    v, fleet = vehicle()
    assert result(v, command(M.MAV_CMD_DO_REPOSITION, -1, M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, 0, 45.1, -75.0,
                             1000)) == M.MAV_RESULT_COMMAND_INT_ONLY
    cmd = msg(M.MAVLink_command_int_message(1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_DO_REPOSITION, 0, 0,
                                            -1, M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, 0, 451000000, -750000000,
                                            1000.0))
    assert result(v, cmd) == M.MAV_RESULT_ACCEPTED and v.nav_mode is PlaneMode.GUIDED
    assert abs(fleet.by[0] - 11_120) < 20  # 0.1 deg north
