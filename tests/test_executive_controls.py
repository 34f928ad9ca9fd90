"""The driver's user controls and task bookkeeping (gcs.flight_controls, gcs.task_set; issue 9).

The real executive, a real simulator on loopback UDP (no mission flown): a fault asked for
through ``inject_fault`` is the vehicle's SIM_ENGINE_MUL when read back, ``repair`` sets it back
to 1; ``pause`` / ``resume`` go to the run's speed-up control and back to the speed-up in force;
a task that fails is reported in the mission's event log, and every task is cancelled at the end;
with no vehicle on the link the run stops at discovery (gcs.fleet_discovery) with an ExecutiveError.
"""

from __future__ import annotations

import asyncio

import pytest

from gcs.executive import ExecutiveConfig, ExecutiveError, FlightExecutive, MissionFailed
from gcs.fleet import sim_configs
from gcs.links import free_udp_port
from gcs.vehicle_client import GcsClient
from mavlink_sim.simulator import Simulator
from planner.scenario import load_scenario


def _with_executive(body, *, speedup_control=None):
    scenario = load_scenario("thesis").with_faults(())
    port = free_udp_port()
    sim = Simulator(sim_configs(scenario), gcs_address=("127.0.0.1", port), speedup=1.0)

    async def main():
        async with GcsClient(listen=f"udpin:127.0.0.1:{port}", origin=scenario.origin) as client:
            ex = FlightExecutive(client, scenario, speedup_control=speedup_control)
            await client.wait_for_vehicles([v.sysid for v in scenario.vehicles], timeout_s=20.0)
            try:
                return await asyncio.wait_for(body(ex, client, scenario), timeout=60.0)
            finally:
                await ex._tasks.stop()

    sim.start()
    try:
        return asyncio.run(main())
    finally:
        sim.stop()


async def _settle(ex) -> None:
    for _ in range(400):  # until the tasks the controls started are done (bounded: 20 s)
        if not len(ex._tasks):
            return
        await asyncio.sleep(0.05)
    raise AssertionError("control tasks still running after 20 s")


def test_inject_fault_and_repair_set_the_simulated_vehicles_engine_multiplier():
    async def body(ex, client, scenario):
        v = scenario.vehicles[1]
        ex.inject_fault(v.id, 0.5)
        ex.inject_sensor_fault(v.id, 0.25)
        await _settle(ex)
        faulty = (await client.param_get(v.sysid, "SIM_ENGINE_MUL"), await client.param_get(v.sysid, "SIM_SENSOR_MUL"))
        other = await client.param_get(scenario.vehicles[0].sysid, "SIM_ENGINE_MUL")
        ex.repair(v.id)
        await _settle(ex)
        repaired = (await client.param_get(v.sysid, "SIM_ENGINE_MUL"), await client.param_get(v.sysid, "SIM_SENSOR_MUL"))
        ex.inject_fault(99, 0.5)  # not a vehicle of the scenario: nothing is sent
        return faulty, other, repaired, len(ex._tasks)

    faulty, other, repaired, started = _with_executive(body)
    assert faulty == (0.5, 0.25)
    assert other == 1.0
    assert repaired == (1.0, 1.0)
    assert started == 0


def test_pause_and_resume_go_to_the_speedup_control_and_a_failed_task_is_logged():
    asked: list[float] = []

    async def body(ex, client, scenario):
        await ex.set_speedup(20.0)
        ex.pause()
        ex.pause()  # paused already: nothing more
        await _settle(ex)
        paused = ex.paused
        ex.resume()
        await _settle(ex)

        async def boom():
            raise RuntimeError("no such thing")

        ex.spawn(boom(), "boom")
        await _settle(ex)
        ex.spawn(asyncio.sleep(3600.0), "long wait")
        task = next(iter(ex._tasks.tasks))
        await ex._tasks.stop()
        return paused, ex.paused, [e["text"] for e in ex.record.events], task.cancelled()

    paused, after, events, cancelled = _with_executive(body, speedup_control=asked.append)
    assert asked == [20.0, 0.0, 20.0]
    assert paused is True and after is False
    assert "boom failed: no such thing" in events
    assert cancelled


def test_no_vehicle_on_the_link_is_an_executive_error_naming_the_wait():
    scenario = load_scenario("thesis").with_faults(())
    port = free_udp_port()
    said = []

    async def main():
        async with GcsClient(listen=f"udpin:127.0.0.1:{port}", origin=scenario.origin) as client:
            ex = FlightExecutive(client, scenario, ExecutiveConfig(discover_timeout_s=1.0),
                                 listeners=[lambda news: said.append(getattr(news, "text", None))])
            with pytest.raises(ExecutiveError, match="vehicles not found") as err:
                await asyncio.wait_for(ex.run(), timeout=30.0)
            return err.value

    err = asyncio.run(main())
    assert not isinstance(err, MissionFailed)
    sysids = [v.sysid for v in scenario.vehicles]
    assert f"waiting for {len(sysids)} vehicles (system ids {sysids})" in said
