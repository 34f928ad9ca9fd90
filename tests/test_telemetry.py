"""gcs.telemetry: discovery, link health under fake time, positions, limits, event stamping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.telemetry import TelemetryStore, plane_km
from gcs.telemetry_events import (FlightData, LimitsChanged, LinkLost, LinkRegained, MissionItemReached, MissionProgress,
                                  ParamChanged, StatusText, VehicleDiscovered)
from gcs.vehicle_telemetry import VehicleLimits
from planner.geodesy import enu_km_to_geodetic
from planner.scenario import Origin

ORIGIN = Origin(45.0, -75.0, 0.0)


class Vehicle:
    def __init__(self, sysid=1, autopilot=mavlink.MAV_AUTOPILOT_GENERIC):
        self.enc = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.dec = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self.autopilot = autopilot

    def __call__(self, msg):
        buf = msg.pack(self.enc)
        self.enc.seq = (self.enc.seq + 1) % 256
        (m,) = self.dec.parse_buffer(buf)
        return m

    def hb(self):
        return self(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_FIXED_WING, self.autopilot, 0, 0, 4, 3))

    def gpi(self, t_ms, lat_deg, lon_deg, alt_m=1000.0, hdg_deg=90.0):
        return self(mavlink.MAVLink_global_position_int_message(
            t_ms, round(lat_deg * 1e7), round(lon_deg * 1e7), round(alt_m * 1000), round(alt_m * 1000), 0, 0, 0,
            round(hdg_deg * 100)))

    def time(self, t_ms):
        return self(mavlink.MAVLink_system_time_message(1_700_000_000_000_000 + t_ms * 1000, t_ms))

    def param(self, name, value, index=0, count=10):
        return self(mavlink.MAVLink_param_value_message(name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32,
                                                        count, index))


def test_discovery_and_link_lost_regained_with_fake_clock():
    store = TelemetryStore(origin=ORIGIN)
    v = Vehicle(3)
    assert store.update(v.hb(), 10.0) == [VehicleDiscovered(3, mavlink.MAV_AUTOPILOT_GENERIC,
                                                            mavlink.MAV_TYPE_FIXED_WING, 10.0)]
    assert store.sysids == [3] and store.state(3).link_ok
    assert store.update(v.hb(), 11.0) == []
    assert store.poll(11.0 + 3.5) == []  # exactly 3.5 s silent: not yet
    (lost,) = store.poll(11.0 + 3.51)
    assert isinstance(lost, LinkLost) and lost.sysid == 3 and lost.silent_s == pytest.approx(3.51)
    assert not store.state(3).link_ok and store.poll(20.0) == []  # reported once
    (back,) = store.update(v.hb(), 30.0)
    assert isinstance(back, LinkRegained) and back.outage_s == pytest.approx(30.0 - 14.51)
    assert store.state(3, now=31.0).silent_s == pytest.approx(1.0)
    # a GCS heartbeat (another ground station) is not a vehicle
    gcs = Vehicle(200)
    assert store.update(gcs(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                                              0, 0, 4, 3)), 30.0) == []
    assert 200 not in store


def test_link_lost_threshold_is_configurable():
    store = TelemetryStore(link_lost_s=1.0)
    store.update(Vehicle(1).hb(), 0.0)
    assert store.poll(0.99) == []
    assert isinstance(store.poll(1.01)[0], LinkLost)
    with pytest.raises(ValueError):
        TelemetryStore(link_lost_s=0)


def test_position_heading_speed_and_local_km():
    store = TelemetryStore(origin=ORIGIN)
    v = Vehicle(1)
    store.update(v.hb(), 0.0)
    store.update(v.gpi(5000, 45.01, -75.0, alt_m=1000.0, hdg_deg=271.5), 0.1)
    store.update(v(mavlink.MAVLink_vfr_hud_message(121.0, 118.0, 271, 50, 1000.0, 0.0)), 0.1)
    s = store.state(1)
    assert (s.position.lat_deg, s.position.lon_deg, s.position.relative_alt_m) == (45.01, -75.0, 1000.0)
    # 0.01 deg of latitude at 45 deg: meridian radius M = a(1-e^2)/(1-e^2 sin^2)^1.5
    a, e2 = 6378.137, 6.69437999014e-3
    m = a * (1 - e2) / (1 - e2 * 0.5) ** 1.5
    assert s.position.xy_km[0] == pytest.approx(0.0, abs=1e-6)
    assert s.position.xy_km[1] == pytest.approx(math.radians(0.01) * m, rel=1e-5)
    assert s.heading_deg == 271.5 and s.airspeed_mps == 121.0 and s.groundspeed_mps == 118.0
    assert s.time_boot_s == 5.0
    assert TelemetryStore().update(Vehicle(1).gpi(1, 45, -75), 0.0) == []  # no origin: fine, no km
    st2 = TelemetryStore()
    st2.update(Vehicle(1).gpi(1, 45, -75), 0.0)
    assert st2.state(1).position.xy_km is None and 1 not in st2  # not discovered without HEARTBEAT


def test_reached_event_carries_the_following_system_time_and_position():
    store = TelemetryStore(origin=ORIGIN)
    v = Vehicle(2)
    store.update(v.hb(), 0.0)
    store.update(v.gpi(100_000, 45.0, -75.0), 0.0)
    assert store.update(v(mavlink.MAVLink_mission_item_reached_message(4)), 1.0) == []  # held
    assert store.update(v.time(507_123), 1.0) == []
    (ev,) = store.update(v.gpi(507_123, 45.2, -74.3), 1.0)
    assert isinstance(ev, MissionItemReached)
    assert (ev.sysid, ev.seq, ev.raw_seq, ev.time_boot_s) == (2, 4, 4, 507.123)
    assert (ev.position.lat_deg, ev.position.lon_deg) == (45.2, -74.3)
    s = store.state(2)
    assert s.last_reached_seq == 4 and s.last_reached_time_boot_s == 507.123


def test_fault_params_and_statustext_are_stamped_together_and_give_limits():
    store = TelemetryStore(origin=ORIGIN)
    v = Vehicle(1)
    store.update(v.hb(), 0.0)
    # initial parameter list: first values are events too (previous None), stamped by the next message
    for i, (n, x) in enumerate([("AIRSPEED_MIN", 89.0), ("AIRSPEED_MAX", 220.0), ("SENSOR_RANGE", 100.0)]):
        store.update(v.param(n, x, i, 3), 0.1)
    first = store.update(v.hb(), 0.2)
    assert [type(e) for e in first] == [ParamChanged, LimitsChanged] * 3
    assert first[-1].limits == VehicleLimits(89.0, 220.0, 100.0)
    # the same values again (a re-read) change nothing
    assert store.update(v.param("AIRSPEED_MAX", 220.0, 1, 3), 0.3) == []
    store.update(v.gpi(90_000, 45.0, -75.0), 0.3)
    # the fault at simulated t = 100.0 s
    store.update(v.param("AIRSPEED_MAX", 120.0, 1, 3), 5.0)
    store.update(v(mavlink.MAVLink_statustext_message(mavlink.MAV_SEVERITY_WARNING, b"actuator fault k=0.545")), 5.0)
    store.update(v.time(100_000), 5.0)
    evs = store.update(v.gpi(100_000, 45.05, -74.9), 5.0)
    assert [type(e) for e in evs] == [ParamChanged, LimitsChanged, StatusText]
    pc, lc, txt = evs
    assert (pc.name, pc.value, pc.previous) == ("AIRSPEED_MAX", 120.0, 220.0)
    assert lc.limits == VehicleLimits(89.0, 120.0, 100.0) and lc.previous == VehicleLimits(89.0, 220.0, 100.0)
    assert txt.severity == mavlink.MAV_SEVERITY_WARNING and "k=0.545" in txt.text
    assert all(e.time_boot_s == 100.0 and e.position.lat_deg == 45.05 for e in evs)
    assert store.limits(1) == VehicleLimits(89.0, 120.0, 100.0) and store.param(1, "SENSOR_RANGE") == 100.0


def test_events_are_released_when_a_vehicle_does_not_follow_the_stamping_convention():
    store = TelemetryStore(event_hold_s=0.5)
    v = Vehicle(1)
    store.update(v.hb(), 0.0)
    store.update(v.time(42_000), 0.0)
    store.update(v(mavlink.MAVLink_mission_item_reached_message(1)), 1.0)
    ev, data = store.update(v(mavlink.MAVLink_vfr_hud_message(100.0, 100.0, 0, 50, 0.0, 0.0)), 1.0)
    assert isinstance(ev, MissionItemReached) and ev.time_boot_s == 42.0  # latest known time
    # the VFR_HUD itself is flight data for a fault detector, stamped with the latest time
    assert isinstance(data, FlightData) and (data.airspeed_mps, data.throttle_pct, data.time_boot_s) == (100.0, 50.0, 42.0)
    store.update(v(mavlink.MAVLink_mission_item_reached_message(2)), 2.0)
    assert store.poll(2.4) == []
    (ev2,) = store.poll(2.5)
    assert ev2.seq == 2 and ev2.time_boot_s == 42.0


def test_ardupilot_home_offset_in_seqs():
    store = TelemetryStore()
    v = Vehicle(1, autopilot=mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA)
    store.update(v.hb(), 0.0)
    assert store.is_ardupilot(1)
    (prog,) = store.update(v(mavlink.MAVLink_mission_current_message(3, 10, mavlink.MISSION_STATE_ACTIVE)), 0.1)
    # ArduPilot's total leaves its home out (ArduPlane SITL: six items with home, total 5)
    assert prog == MissionProgress(1, 2, 10, mavlink.MISSION_STATE_ACTIVE, 0.1)
    assert store.update(v(mavlink.MAVLink_mission_current_message(3, 10, mavlink.MISSION_STATE_ACTIVE)), 0.2) == []
    store.update(v(mavlink.MAVLink_mission_item_reached_message(5)), 0.3)
    store.update(v.time(7000), 0.3)
    (ev,) = store.update(v.gpi(7000, 1.0, 2.0), 0.3)
    assert (ev.seq, ev.raw_seq) == (4, 5)
    s = store.state(1)
    assert (s.mission_seq, s.mission_total, s.last_reached_seq) == (2, 10, 4)


def test_plane_km_inverts_the_mission_item_conversion_across_the_area():
    for xy in ([0.0, 0.0], [55.0, 25.0], [-30.0, 60.0], [2.0, 45.0]):
        lat, lon, _ = enu_km_to_geodetic(ORIGIN, xy)  # what a mission item holds (altitude dropped)
        back = plane_km(ORIGIN, float(lat), float(lon))
        assert math.hypot(back[0] - xy[0], back[1] - xy[1]) < 1e-6  # < 1 mm


def test_a_lossy_link_is_not_a_lost_link_but_silence_is():
    """30 % of the messages lost for ten minutes (1 Hz heartbeats, 10 Hz telemetry): heartbeats
    alone would go silent for 3.5 s now and then (P = 0.3^3 per window); any message is a sign
    of life, so the link is never declared lost. Four seconds of silence are."""
    rng = np.random.default_rng(7)
    store = TelemetryStore(link_lost_s=3.5)
    v = Vehicle(1)
    lost, longest_hb_gap, last_hb = [], 0.0, 0.0
    for k in range(6000):  # 10 Hz for 600 s
        t = 0.1 * k
        msgs = [v.gpi(int(t * 1000), 1.0, 2.0)] + ([v.hb()] if k % 10 == 0 else [])
        for m in msgs:
            if k == 0 or rng.random() >= 0.3:
                lost += [e for e in store.update(m, t) if isinstance(e, LinkLost)]
                if m.get_type() == "HEARTBEAT":
                    longest_hb_gap, last_hb = max(longest_hb_gap, t - last_hb), t
        lost += [e for e in store.poll(t) if isinstance(e, LinkLost)]
    assert longest_hb_gap > 3.5  # the heartbeats alone would have declared it lost
    assert lost == []
    assert [type(e) for e in store.poll(600.0 + 4.0)] == [LinkLost]
    assert [type(e) for e in store.update(v.gpi(604_100, 1.0, 2.0), 604.1)][:1] == [LinkRegained]


def _current(v, seq, state=mavlink.MISSION_STATE_ACTIVE, total=8):
    return v(mavlink.MAVLink_mission_current_message(seq, total, state))


def _reached_events(out):
    return [e for e in out if isinstance(e, MissionItemReached)]


def test_a_lost_item_reached_is_told_from_mission_current_moving_on_or_completing():
    """ArduPilot reports each item reached once; through a lossy link that report may be lost.
    MISSION_CURRENT moving on by one (or the mission completing at the item) tells it then,
    stamped by the next stamped message; a report that comes late is not told twice."""
    store = TelemetryStore(origin=ORIGIN)
    v = Vehicle(2)
    store.update(v.hb(), 0.0)
    store.update(v.gpi(100_000, 45.0, -75.0), 0.0)
    store.update(_current(v, 3), 0.1)
    store.update(_current(v, 4), 1.0)  # item 3's report lost
    store.update(v.time(200_500), 1.0)
    (ev,) = _reached_events(store.update(v.gpi(200_500, 45.1, -75.0), 1.0))
    assert (ev.seq, ev.raw_seq, ev.time_boot_s) == (3, 3, 200.5)
    # the late report of item 3: dropped
    assert _reached_events(store.update(v(mavlink.MAVLink_mission_item_reached_message(3)), 1.1)
                           + store.update(v.time(200_600), 1.1) + store.update(v.gpi(200_600, 45.1, -75.0), 1.1)) == []
    # the last item: the mission completes at it, its report lost
    store.update(_current(v, 7), 2.0)
    store.update(_current(v, 7, mavlink.MISSION_STATE_COMPLETE), 3.0)
    store.update(v.time(300_000), 3.0)
    (last,) = _reached_events(store.update(v.gpi(300_000, 45.2, -75.0), 3.0))
    assert last.seq == 7 and last.time_boot_s == 300.0


def test_mission_current_tells_nothing_the_reports_told_and_nothing_on_a_jump():
    store = TelemetryStore(origin=ORIGIN)
    v = Vehicle(2)
    store.update(v.hb(), 0.0)
    store.update(v.gpi(100_000, 45.0, -75.0), 0.0)
    store.update(_current(v, 3), 0.1)
    got = store.update(v(mavlink.MAVLink_mission_item_reached_message(3)), 1.0)
    got += store.update(v.time(200_000), 1.0) + store.update(v.gpi(200_000, 45.1, -75.0), 1.0)
    got += store.update(_current(v, 4), 1.05) + store.update(v.time(200_100), 1.1)
    got += store.update(v.gpi(200_100, 45.1, -75.0), 1.1)
    assert [e.seq for e in _reached_events(got)] == [3]  # once, from its own report
    # a set-current jump (4 -> 6, the GCS said so), a new mission (another total), a start
    # (not started -> active): nothing
    store.expect_jump(2, 6)
    got = store.update(_current(v, 6), 2.0) + store.update(_current(v, 7, total=12), 2.1)
    got += store.update(_current(v, 0, mavlink.MISSION_STATE_NOT_STARTED, total=12), 2.2)
    got += store.update(_current(v, 1, mavlink.MISSION_STATE_NOT_STARTED, total=12), 2.3)
    got += store.update(v.time(210_000), 2.4) + store.update(v.gpi(210_000, 45.1, -75.0), 2.4)
    assert _reached_events(got) == []


def test_items_flown_past_between_two_reports_are_all_reached():
    """A vehicle fast against its telemetry (a surveillance at 1000x: a few reports per lane)
    moves on by more than one item between two MISSION_CURRENT, its reports lost: every item it
    flew past is reached, the last lane's included (the surveillance would never end)."""
    store = TelemetryStore(origin=ORIGIN)
    v = Vehicle(2)
    store.update(v.hb(), 0.0)
    store.update(v.gpi(100_000, 45.0, -75.0), 0.0)
    store.update(_current(v, 596, total=598), 0.1)
    got = store.update(_current(v, 598, total=598), 1.0)  # 597 passed unseen; 598 the last item
    got += store.update(v.time(200_000), 1.0) + store.update(v.gpi(200_000, 45.1, -75.0), 1.0)
    assert [(e.raw_seq, e.inferred) for e in _reached_events(got)] == [(596, True), (597, True)]


def test_the_position_keeps_its_own_time_when_a_later_stamp_comes_without_one():
    """Through a lossy link the latest GLOBAL_POSITION_INT may be older than the latest stamped
    message: the position is paired with its own time (a speed command computed from a stale
    position at a newer time flies the vehicle too fast)."""
    store = TelemetryStore(origin=ORIGIN)
    v = Vehicle(2)
    store.update(v.hb(), 0.0)
    store.update(v.gpi(100_000, 45.0, -75.0), 0.0)
    store.update(v.time(103_000), 0.1)  # a SYSTEM_TIME 3 s later; the positions between were lost
    s = store.state(2)
    assert s.time_boot_s == 103.0 and s.position_time_boot_s == 100.0
