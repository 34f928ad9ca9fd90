"""MAVSDK (the native binding, ``pip install mavsdk`` 4.x) flies mavlink_sim vehicles as ArduPlanes.

One MAVSDK instance listens on one UDP port on 127.0.0.1; three simulated vehicles send to it.
MAVSDK must discover the three as ArduPilot fixed wings, upload a mission to each and download
it identical, read AIRSPEED_MAX, start the mission with ``MissionRaw.start_mission()`` (which
MAVSDK turns into ArduPilot's DO_SET_MODE AUTO), see the vehicle fly it (position changes,
mission progress advances) and see a fault as a changed AIRSPEED_MAX. The mission is uploaded
in the form ArduPlane reports back (home at item 0, GLOBAL_RELATIVE_ALT waypoints, the speed
item in frame 0), as a GCS that reads back from ArduPilot would. And MAVSDK with its default
ground-station system id (245, not ArduPilot's SYSID_MYGCS 255) uploads and starts a mission,
as it does on an ArduPlane with SYSID_ENFORCE = 0, ArduPlane's default and the simulator's.
"""

from __future__ import annotations

import asyncio
import math

import pytest

mavsdk = pytest.importorskip("mavsdk", minversion="4.0", reason="MAVSDK is a test extra (pip install -e '.[test]')")

from mavsdk import Autopilot, ComponentType, Configuration, Vehicle  # noqa: E402
from mavsdk.asyncio import Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync  # noqa: E402
from mavsdk.asyncio.plugins.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.mission_raw import MissionItem  # noqa: E402

from gcs.links import free_udp_port  # noqa: E402
from mavlink_sim import Simulator, VehicleConfig  # noqa: E402
from mavlink_sim.sender_policy import GCS_SYSID  # noqa: E402

pytestmark = pytest.mark.timeout(180)
SYSIDS = (1, 2, 3)


def configs():
    return [VehicleConfig(sysid=s, home_lat_deg=45.0 + 0.02 * s, home_lon_deg=-75.0, altitude_m=800.0 + 100 * s,
                          v_min_mps=89.0, v_max_mps=220.0, sensor_range_m=100.0) for s in SYSIDS]


def mission(cfg: VehicleConfig) -> list[MissionItem]:
    """Home, DO_CHANGE_SPEED 150 m/s, three waypoints 3 km apart to the north-east (MAVSDK wants
    exactly one item marked current: item 0, as QGroundControl sends)."""
    def item(seq, frame, command, p2=0.0, p3=0.0, lat=0.0, lon=0.0, z=0.0):
        return MissionItem(seq=seq, frame=frame, command=command, current=int(seq == 0), autocontinue=1,
                           param1=0.0, param2=p2,
                           param3=p3, param4=0.0, x=int(round(lat * 1e7)), y=int(round(lon * 1e7)), z=z,
                           mission_type=0)
    items = [item(0, 0, 16, lat=cfg.home_lat_deg, lon=cfg.home_lon_deg, z=cfg.home_alt_m),
             item(1, 0, 178, p2=150.0, p3=-1.0)]
    for k in range(3):
        items.append(item(2 + k, 3, 16, lat=cfg.home_lat_deg + 0.027 * (k + 1), lon=cfg.home_lon_deg + 0.01 * k,
                          z=cfg.altitude_m))
    return items


def fields(it: MissionItem):
    return (it.seq, it.frame, it.command, it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z,
            it.mission_type)


async def discover(sdk: Mavsdk, want: int, timeout_s: float):
    """{sysid: System} once MAVSDK has ``want`` autopilots and has told what each is (it first
    calls a system GENERIC, until its autopilot component is discovered)."""
    end = asyncio.get_running_loop().time() + timeout_s
    systems = []
    while asyncio.get_running_loop().time() < end:
        systems = [s for s in await sdk.get_systems() if await s.has_autopilot()]
        if len(systems) >= want and all([await s.autopilot_type() == Autopilot.ARDUPILOT for s in systems]):
            return {await s.get_system_id(): s for s in systems}
        await asyncio.sleep(0.2)
    raise AssertionError(f"MAVSDK discovered {len(systems)} of {want} vehicles as ArduPilot")


async def first(agen, pred, timeout_s: float):
    """The first value of an async generator for which ``pred`` holds."""
    async def scan():
        async for v in agen:
            if pred(v):
                return v
    return await asyncio.wait_for(scan(), timeout_s)


def test_mavsdk_discovers_uploads_downloads_starts_and_sees_a_fault():
    async def main():
        port = free_udp_port()
        cfgs = configs()
        with Simulator(cfgs, gcs_address=("127.0.0.1", port), speedup=10.0) as sim:
            # MAVSDK as system 255, ArduPilot's SYSID_MYGCS (its default, 245, is the next test's)
            async with Mavsdk(Configuration.create_manual(GCS_SYSID, 190, True)) as sdk:
                await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
                systems = await discover(sdk, len(SYSIDS), 15.0)
                assert sorted(systems) == list(SYSIDS)
                for s in systems.values():
                    assert await s.autopilot_type() == Autopilot.ARDUPILOT
                    assert await s.vehicle_type() == Vehicle.FIXED_WING
                raws = {}
                for cfg in cfgs:
                    raw = raws[cfg.sysid] = MissionRawAsync(systems[cfg.sysid])
                    sent = mission(cfg)
                    await raw.upload_mission(sent)
                    got = await raw.download_mission()
                    assert [fields(it) for it in got] == [fields(it) for it in sent]
                    assert len(sim.mission_items(cfg.sysid)) == len(sent)
                await fly_and_fault(systems[2], raws[2], sim, cfgs[1])

    asyncio.run(main())


async def fly_and_fault(system, raw: MissionRawAsync, sim: Simulator, cfg: VehicleConfig) -> None:
    param, tel = ParamAsync(system), TelemetryAsync(system)
    assert await param.get_param_float("AIRSPEED_MAX") == pytest.approx(220.0)
    p0 = await first(tel.subscribe_position(), lambda p: math.isfinite(p.latitude_deg), 10.0)
    await raw.start_mission()
    assert sim.nav_mode(cfg.sysid) == 10  # AUTO, from MAVSDK's DO_SET_MODE
    progress = await first(raw.subscribe_mission_progress(), lambda p: p.current >= 3, 60.0)
    assert progress.total == 5  # MAVSDK counts what it uploaded, home included
    p1 = await first(tel.subscribe_position(), lambda p: math.isfinite(p.latitude_deg), 10.0)
    moved_m = math.hypot((p1.latitude_deg - p0.latitude_deg) * 111_000.0,
                         (p1.longitude_deg - p0.longitude_deg) * 78_000.0)
    assert moved_m > 2000.0  # it flew towards its waypoints
    sim.inject_fault(cfg.sysid, "actuator", 0.5)
    await asyncio.sleep(0.5)
    assert await param.get_param_float("AIRSPEED_MAX") == pytest.approx(110.0)


def test_mavsdk_with_its_default_system_id_uploads_and_starts_a_mission():
    async def main():
        port = free_udp_port()
        cfg = configs()[0]
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        assert config.system_id == 245  # MAVSDK's default: not the simulator's SYSID_MYGCS (255)
        with Simulator([cfg], gcs_address=("127.0.0.1", port), speedup=10.0) as sim:
            async with Mavsdk(config) as sdk:
                await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
                system = (await discover(sdk, 1, 15.0))[cfg.sysid]
                raw = MissionRawAsync(system)
                sent = mission(cfg)
                await raw.upload_mission(sent)
                assert len(sim.mission_items(cfg.sysid)) == len(sent)
                await raw.start_mission()
                assert sim.nav_mode(cfg.sysid) == 10  # AUTO
                progress = await first(raw.subscribe_mission_progress(), lambda p: p.current >= 3, 60.0)
                assert progress.total == len(sent)
                assert sim.counters(cfg.sysid).refused_not_gcs == 0

    asyncio.run(main())
