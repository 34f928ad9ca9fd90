"""A repair asked for from the panel reaches the vehicle, and the GCS takes it as a repair.

The panel's buttons call the runner's controls (``gcs.runner._Controls``: ``on_fault`` and
``on_repair`` of the viewer; that a click calls them is tests/test_viewer_faults.py), from the
viewer's own thread. Here they are called so, during a real flight: the project simulator on
loopback UDP, the real executive. The simulated vehicle's k goes to 0.5 and back to 1; the
report holds the fault in ``faults``, the repair in ``repairs`` and a ``repair`` re-plan.
"""

from __future__ import annotations

import asyncio

import pytest

from gcs.executive import ExecutiveConfig, FlightExecutive
from gcs.fleet import sim_configs
from gcs.links import free_udp_port
from gcs.mission_config import MissionConfig
from gcs.runner import _Controls
from gcs.vehicle_client import GcsClient
from mavlink_sim.simulator import Simulator
from planner.scenario import load_scenario


async def _until(cond, timeout_s: float) -> None:
    for _ in range(int(timeout_s / 0.05)):
        if cond():
            return
        await asyncio.sleep(0.05)
    raise AssertionError("timed out")


def test_a_repair_from_the_panel_reaches_the_vehicle_and_is_recorded_as_one():
    scenario = load_scenario("thesis").with_faults(())
    port = free_udp_port()
    sim = Simulator(sim_configs(scenario), gcs_address=("127.0.0.1", port), speedup=25.0)
    sysid = scenario.vehicle(1).sysid
    seen = {}

    async def main():
        async with GcsClient(listen=f"udpin:127.0.0.1:{port}", origin=scenario.origin, link_lost_s=3.0) as client:
            ex = FlightExecutive(client, scenario, ExecutiveConfig(MissionConfig(survey=False),
                                                                   mission_timeout_s=200.0))
            controls = _Controls(asyncio.get_running_loop())
            controls.execu = ex

            async def panel():
                await _until(lambda: ex.team_time() > 60.0 and ex.record.plans, 60.0)
                await asyncio.to_thread(controls.fault, 1, 0.5)  # the viewer's thread, as a click
                await _until(lambda: ex.record.faults, 20.0)
                seen["k_fault"] = sim.limits(sysid)["k"]
                await asyncio.to_thread(controls.repair, 1)
                await _until(lambda: ex.record.repairs, 20.0)
                seen["k_repaired"] = sim.limits(sysid)["k"]

            clicks = asyncio.create_task(panel())
            try:
                record = await ex.run()
            finally:
                clicks.cancel()
            await asyncio.gather(clicks, return_exceptions=True)
            return record

    sim.start()
    try:
        record = asyncio.run(main())
    finally:
        sim.stop()
    assert seen["k_fault"] == pytest.approx(0.5) and seen["k_repaired"] == pytest.approx(1.0)
    assert [(f["vehicle"], f["kind"], round(f["value"], 3)) for f in record.faults] == [(1, "actuator", 0.5)]
    assert [(r["vehicle"], r["kind"], round(r["value"], 3)) for r in record.repairs] == [(1, "actuator", 1.0)]
    texts = [e["text"] for e in record.events]
    assert any(t.startswith("REPAIR UAV1: v_max back to 220.0 m/s") for t in texts)
    assert not any(t.startswith("FAULT UAV1: loss of effectiveness k=1.000") for t in texts)
    reasons = [p["reason"] for p in record.plans]
    assert reasons[:2] == ["initial", "fault"] and "repair" in reasons
    rep = next(p for p in record.plans if p["reason"] == "repair")
    assert {s["id"]: s["v_max_mps"] for s in rep["situation"]}[1] == pytest.approx(220.0)
    assert record.succeeded
