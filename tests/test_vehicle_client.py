"""gcs.vehicle_client against the real simulated vehicles of mavlink_sim over UDP on 127.0.0.1.

The simulator is the outside peer: what it holds (``sim.mission_items``), flies
(``sim.reached``) and reports (its parameters) is compared with what the client sent and saw.
"""

from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.commands import CommandError, CommandTimeout
from gcs.links import free_udp_port as free_port
from gcs.mavlink_codec import signing_key_from_passphrase
from gcs.autopilot import ARDUPILOT_PLANE, FlightMode
from gcs.mission_items import missions_equal, renumber, strike_mission, surveillance_mission
from gcs.mission_transfer import MissionTransferError, TransferResult
from gcs.params import ParamError
from gcs.telemetry_events import LimitsChanged, LinkLost, LinkRegained, MissionItemReached, VehicleDiscovered
from gcs.vehicle_client import GcsClient, VehicleNotFound
from mavlink_sim.config import VehicleConfig
from mavlink_sim.mission_protocol import VehicleMissionProtocol
from mavlink_sim.mission_store import home_item
from mavlink_sim.simulator import Simulator
from mavwire import MissionItem
from planner.scenario import Origin
from udp_relay import LossyRelay

ORIGIN = Origin(45.0, -75.0, 0.0)
pytestmark = pytest.mark.timeout(120)




def configs(n=3):
    return [VehicleConfig(sysid=i, home_lat_deg=45.0, home_lon_deg=-75.0 + 0.02 * i, altitude_m=900.0 + 100 * i,
                          v_min_mps=89.0, v_max_mps=220.0, sensor_range_m=100.0) for i in range(1, n + 1)]


def item_fields(it: MissionItem):
    """What the wire carries of an item (the simulator holds the same mavwire.MissionItem)."""
    return (it.seq, it.frame, it.command, it.autocontinue, it.param1, it.param2, it.param3, it.param4,
            it.x_degE7, it.y_degE7, it.z_m)


def holds(sim, sysid: int, plan) -> bool:
    """The simulated vehicle (it presents as ArduPlane) holds ``plan``: its home at item 0, then
    the plan's items as ArduPilot stores them (frames as their float twins, :mod:`gcs.autopilot`)."""
    held = sim.mission_items(sysid)
    return len(held) == len(plan) + 1 and missions_equal(plan, renumber(held[1:]), ARDUPILOT_PLANE.same_frame)


def missions(sysids, n_wp=5):
    out = {}
    for s in sysids:
        wps = np.column_stack([np.linspace(0.0, 6.0, n_wp + 1), 0.5 * s + np.sin(np.arange(n_wp + 1))])
        out[s] = strike_mission(wps, origin=ORIGIN, altitude_m=900.0 + 100 * s, airspeed_mps=120.0 + 10 * s)
    return out


def test_concurrent_upload_verify_start_and_exactly_stamped_arrivals():
    async def main():
        port = free_port()
        with Simulator(configs(3), gcs_address=("127.0.0.1", port), speedup=20.0) as sim:
            async with GcsClient(listen=f"udpin:127.0.0.1:{port}", origin=ORIGIN) as gcs:
                events = gcs.subscribe()
                assert await gcs.wait_for_vehicles([1, 2, 3], timeout_s=5.0) == [1, 2, 3]
                plans = missions([1, 2, 3])
                reports = await gcs.upload_missions(plans)
                assert set(reports) == {1, 2, 3}
                for s in (1, 2, 3):
                    assert reports[s].verified and reports[s].items == len(plans[s])
                    assert holds(sim, s, plans[s])
                    assert missions_equal(plans[s], await gcs.download_mission(s), ARDUPILOT_PLANE.same_frame)
                for s in (1, 2, 3):
                    assert await gcs.set_current(s, 0) == mavlink.MAV_RESULT_ACCEPTED
                    assert await gcs.start_mission(s) == mavlink.MAV_RESULT_ACCEPTED
                reached: dict[int, list] = {1: [], 2: [], 3: []}
                for _ in range(4000):
                    if all(len(v) >= 2 for v in reached.values()):
                        break
                    ev = await events.get(timeout_s=10.0)
                    if isinstance(ev, MissionItemReached):
                        reached[ev.sysid].append(ev)
                for s in (1, 2, 3):
                    truth = dict(sim.reached(s))  # by the vehicle's own seq (its home is item 0)
                    for ev in reached[s][:2]:
                        assert ev.raw_seq == ev.seq + 1 and ev.raw_seq in truth
                        assert ev.time_boot_s == pytest.approx(truth[ev.raw_seq], abs=0.002)  # ms resolution
                        # the position stamped at the instant is the waypoint (acceptance radius 50 m)
                        wp = plans[s][ev.seq]
                        d_m = math.hypot((ev.position.lat_deg - wp.lat_deg) * 111_132.0,
                                         (ev.position.lon_deg - wp.lon_deg) * 111_132.0 * math.cos(math.radians(45)))
                        assert d_m < 80.0
                st = gcs.state(2)
                assert st.link_ok and st.mission_seq >= 2 and st.limits.v_max_mps == 220.0
                assert st.airspeed_mps == pytest.approx(140.0, abs=1.0)  # the mission's DO_CHANGE_SPEED
                assert gcs.link.stats.bad_datagrams == 0 and gcs.link.stats.handler_errors == 0

    asyncio.run(main())


def test_commands_params_and_fault_limits_event():
    async def main():
        port = free_port()
        with Simulator(configs(1), gcs_address=("127.0.0.1", port), speedup=10.0) as sim:
            async with GcsClient(listen=f"udpin:127.0.0.1:{port}", origin=ORIGIN) as gcs:
                await gcs.wait_for_vehicles(1, timeout_s=5.0)
                events = gcs.subscribe()
                params = await gcs.param_request_list(1)
                assert params["AIRSPEED_MIN"] == 89.0 and params["AIRSPEED_MAX"] == 220.0
                assert params["SENSOR_RANGE"] == 100.0
                assert await gcs.param_get(1, "AIRSPEED_MAX") == 220.0
                with pytest.raises(ParamError):
                    await gcs.param_get(1, "NO_SUCH_PARAM", timeout_s=0.1, retries=1)
                # as on ArduPlane, a speed command is taken in AUTO or GUIDED only
                assert await gcs.change_speed(1, 101.0, check=False) == mavlink.MAV_RESULT_FAILED
                assert await gcs.set_mode(1, FlightMode.GUIDED) == mavlink.MAV_RESULT_ACCEPTED
                assert await gcs.change_speed(1, 101.0) == mavlink.MAV_RESULT_ACCEPTED
                for _ in range(200):
                    if abs(sim.speeds_mps()[0] - 101.0) < 0.5:
                        break
                    await asyncio.sleep(0.02)
                assert sim.speeds_mps()[0] == pytest.approx(101.0, abs=0.5)
                with pytest.raises(CommandError) as err:
                    await gcs.command_long(1, mavlink.MAV_CMD_DO_SET_HOME, 1)
                assert err.value.result == mavlink.MAV_RESULT_UNSUPPORTED
                assert not isinstance(err.value, CommandTimeout)
                assert await gcs.command_long(1, mavlink.MAV_CMD_DO_SET_HOME, 1, check=False) == \
                    mavlink.MAV_RESULT_UNSUPPORTED
                with pytest.raises(VehicleNotFound):
                    await gcs.start_mission(42)
                # a fault over MAVLink (ArduPilot SITL's SIM_ENGINE_MUL): the limits change arrives as an event
                assert await gcs.param_set(1, "SIM_ENGINE_MUL", 0.545) == pytest.approx(0.545, abs=1e-6)
                limits = None
                for _ in range(500):
                    ev = await events.get(timeout_s=5.0)
                    if isinstance(ev, LimitsChanged) and ev.previous.v_max_mps == 220.0 != ev.limits.v_max_mps:
                        limits = ev
                        break
                assert limits.limits.v_max_mps == pytest.approx(0.545 * 220.0, abs=1e-4)
                assert limits.time_boot_s is not None and limits.time_boot_s <= sim.time_s() + 1e-9
                assert gcs.state(1).limits.v_max_mps == pytest.approx(119.9, abs=1e-4)

    asyncio.run(main())


def test_no_space_is_definitive_and_the_mission_in_force_stays():
    async def main():
        port = free_port()
        with Simulator(configs(1), gcs_address=("127.0.0.1", port), speedup=1.0) as sim:
            async with GcsClient(listen=f"udpin:127.0.0.1:{port}", origin=ORIGIN) as gcs:
                await gcs.wait_for_vehicles(1, timeout_s=5.0)
                plan = missions([1])[1]
                await gcs.upload_mission(1, plan)
                capacity = sim.vehicle(1).mission.capacity
                big = [MissionItem(seq=i, frame=6, command=16, x_degE7=450_000_000 + i, y_degE7=-750_000_000,
                                   z_m=100.0) for i in range(capacity + 1)]
                with pytest.raises(MissionTransferError) as err:
                    await gcs.upload_mission(1, big, attempts=3)
                assert err.value.result is TransferResult.VEHICLE_ERROR
                assert err.value.mav_result == mavlink.MAV_MISSION_NO_SPACE
                assert holds(sim, 1, plan)
                assert sim.vehicle(1).mission.uploads_failed == 1  # not retried
                with pytest.raises(ValueError, match="seq"):
                    await gcs.upload_mission(1, plan[1:])
                await gcs.clear_mission(1)
                assert len(sim.mission_items(1)) <= 1 and await gcs.download_mission(1) == ()  # home at most

    asyncio.run(main())


def test_signing_end_to_end_and_unsigned_gcs_rejected():
    key = signing_key_from_passphrase("team key")

    async def main():
        port = free_port()
        with Simulator(configs(1), gcs_address=("127.0.0.1", port), speedup=1.0, signing_key=key) as sim:
            async with GcsClient(listen=f"udpin:127.0.0.1:{port}", origin=ORIGIN, signing_key=key) as gcs:
                await gcs.wait_for_vehicles(1, timeout_s=5.0)
                plan = missions([1])[1]
                assert (await gcs.upload_mission(1, plan)).verified
                assert gcs.link.stats.unsigned_rejected == 0 and gcs.link.stats.bad_signature_rejected == 0
            # a GCS without the key: its commands are rejected and counted by the vehicle
            port2 = free_port()
            async with GcsClient(listen=f"udpin:127.0.0.1:{port2}", connect=[f"udpout:127.0.0.1:{sim.port(1)}"]) as rogue:
                for _ in range(100):
                    if sim.counters(1).rejected_unsigned >= 2:
                        break
                    await asyncio.sleep(0.02)
                rogue.link.send(mavlink.MAVLink_mission_clear_all_message(1, 1, 0), 1)
                rogue.link.send(mavlink.MAVLink_mission_clear_all_message(1, 1, 0), 1)
                await asyncio.sleep(0.2)
                assert sim.counters(1).rejected_unsigned >= 2
                assert holds(sim, 1, plan)

    asyncio.run(main())


def test_link_lost_and_regained_through_a_relay_outage():
    async def main():
        port = free_port()
        async with GcsClient(listen=f"udpin:127.0.0.1:{port}", origin=ORIGIN, link_lost_s=0.8) as gcs:
            with LossyRelay(("127.0.0.1", port), drop=0.0) as relay:
                with Simulator(configs(1), gcs_address=relay.address, speedup=1.0):
                    events = gcs.subscribe()
                    await gcs.wait_for_vehicles(1, timeout_s=5.0)
                    relay.paused = True
                    seen = []
                    while not any(isinstance(e, LinkLost) for e in seen):
                        seen.append(await events.get(timeout_s=5.0))
                    lost = next(e for e in seen if isinstance(e, LinkLost))
                    assert 0.8 < lost.silent_s < 1.5 and not gcs.state(1).link_ok
                    relay.paused = False
                    while not any(isinstance(e, LinkRegained) for e in seen):
                        seen.append(await events.get(timeout_s=5.0))
                    assert gcs.state(1).link_ok
                    assert sum(isinstance(e, VehicleDiscovered) for e in seen) == 1  # once, not again on regain

    asyncio.run(main())


class FakeArduPilot(asyncio.DatagramProtocol):
    """A vehicle that says it is ArduPilot (item 0 = home), using mavlink_sim's mission state machine."""

    def __init__(self, gcs_addr):
        self.gcs_addr = gcs_addr
        self.mav = mavlink.MAVLink(None, srcSystem=9, srcComponent=1)
        self.rx = mavlink.MAVLink(None, srcSystem=9, srcComponent=1)
        self.mission = VehicleMissionProtocol(sysid=9, home=home_item(45.1, -75.1, 12.0))
        self.commands = []

    def connection_made(self, transport):
        self.transport = transport

    def send(self, msg, addr):
        self.transport.sendto(msg.pack(self.mav), addr)
        self.mav.seq = (self.mav.seq + 1) % 256

    def heartbeat(self):
        self.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                    0, 0, 4, 3), self.gcs_addr)
        self.send(mavlink.MAVLink_home_position_message(451000000, -751000000, 12000, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0),
                  self.gcs_addr)

    def datagram_received(self, data, addr):
        loop = asyncio.get_running_loop()
        for m in self.rx.parse_buffer(data) or []:
            if m.get_type() == "COMMAND_LONG":
                self.commands.append((m.command, m.param1, m.param2))
                self.send(mavlink.MAVLink_command_ack_message(m.command, 0, 0, 0, 255, 190), addr)
            for out in self.mission.handle(m, loop.time()):
                self.send(out, addr)


def test_ardupilot_home_item_inserted_on_upload_and_stripped_on_download():
    async def main():
        port = free_port()
        loop = asyncio.get_running_loop()
        async with GcsClient(listen=f"udpin:127.0.0.1:{port}", origin=ORIGIN) as gcs:
            transport, ap = await loop.create_datagram_endpoint(lambda: FakeArduPilot(("127.0.0.1", port)),
                                                                local_addr=("127.0.0.1", 0))
            try:
                ap.heartbeat()
                await gcs.wait_for_vehicles([9], timeout_s=2.0)
                assert gcs.state(9).is_ardupilot
                plan = surveillance_mission([[0.0, 10.0], [5.0, 10.0], [5.0, 10.1]], origin=ORIGIN, altitude_m=800.0,
                                            airspeed_mps=95.0)
                rep = await gcs.upload_mission(9, plan)
                assert rep.verified and rep.items == len(plan)
                wire = ap.mission.items
                assert len(wire) == len(plan) + 1
                home = wire[0]
                assert (home.seq, home.command, home.x_degE7, home.y_degE7) == (0, mavlink.MAV_CMD_NAV_WAYPOINT, 451000000,
                                                                             -751000000)
                assert home.z_m == pytest.approx(12.0)
                assert missions_equal(plan, renumber(wire[1:]), ARDUPILOT_PLANE.same_frame)
                assert [w.seq for w in wire] == list(range(len(plan) + 1))
                assert missions_equal(plan, await gcs.download_mission(9), ARDUPILOT_PLANE.same_frame)
                await gcs.set_current(9, 2)
                await gcs.start_mission(9)
                assert ap.commands == [(mavlink.MAV_CMD_REQUEST_MESSAGE, 148.0, 0.0),  # AUTOPILOT_VERSION, at discovery
                                       (mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, 3.0, 0.0),
                                       (mavlink.MAV_CMD_MISSION_START, 0.0, 0.0)]  # 0/0: all ArduPilot takes
            finally:
                transport.close()

    asyncio.run(main())
