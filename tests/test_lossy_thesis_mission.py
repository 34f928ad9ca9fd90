"""The whole thesis mission through a relay that loses 30 % of the datagrams each way (seeded).

Real UDP on loopback: simulated vehicles <-> a lossy relay <-> `uavcoord run`'s flight executive,
the strike at 20x and the surveillance at the demo's speed-up. The vehicles wait at their bases
until their missions start (the run owns the simulator, as the demo does), so the slow initial
uploads do not move where the plan starts from. What must hold, as without loss:

- the thesis's decisions (all three after the first fault, UAV1 dropped after the second), each
  the planner's own on the situation it was made from;
- no vehicle declared lost; every upload verified by read-back (strike and surveillance lanes);
- the strike team arriving together (within 1 s), from what the vehicles report;
- the surveillance flown to its end.

What makes this work (each tested on its own elsewhere): transfers that re-send after the
measured round trip (gcs/mission_transfer.py), commands re-sent after 0.25 s and a set-current
confirmed by MISSION_CURRENT (gcs/commands.py, gcs/vehicle_client.py), a re-plan's speeds sent at
once and each vehicle begun as soon as it accepts its mission, past the waypoints it flew by
meanwhile (gcs/mission_core.py, gcs/strike_phase.py), a lost MISSION_ITEM_REACHED told from
MISSION_CURRENT (several items at once) and an arrival told so dated by the track, positions kept
with their own time (gcs/telemetry.py, gcs/mission_core.py), a lost set-current re-sent at the
item the vehicle joins by then, one round-trip estimate per vehicle for all its transfers, the
team's time back from a v_max member's over-estimated turns, overlays that floating point cannot
break (planner/overlay.py), a lost fault report found by the fault detector and planned for
from where the vehicles are, a vehicle that completes the shorter mission it takes (ArduPilot keeps
its index) set and started again (gcs/mission_actions.py, gcs/mission_handover.py), and an arrival
seen before any position past the target, or whose stamp was lost, dated by the track flown on
(gcs/arrival.py).
"""

from __future__ import annotations

import asyncio
import dataclasses

import pytest

from gcs.cli import build_parser
from gcs.cli_common import run_options
from gcs.cli_demo import DT_FAST_S, DT_S, FAST_SPEEDUP
from gcs.fleet import sim_configs, sim_faults
from gcs.links import free_udp_port
from gcs.runner import fly
from mavlink_sim.simulator import Simulator
from planner.rendezvous import RendezvousPlanner, VehicleState
from planner.scenario import load_scenario
from udp_relay import LossyRelay

SURVEY_SPEEDUP = 1000.0  # the demo's
#: measured 0.001-0.05 s over 12 runs with other loss seeds (before: 1.03-2.15 s in 3 of 9, from arrivals
#: dated by a last track sample or a lost stamp; earlier up to 5.4 s, from a lost arrival report dated late,
#: a late set-current, a v_max member early alone); see docs/reliability.md
SPREAD_MAX_S = 1.0


@pytest.mark.timeout(400)
def test_the_whole_thesis_mission_through_30_percent_loss_each_way(tmp_path):
    scenario = load_scenario("thesis")
    port = free_udp_port()
    relay = LossyRelay(("127.0.0.1", port), drop=0.3, seed=11).start()
    sim = Simulator(sim_configs(scenario), gcs_address=relay.address, speedup=0.0, faults=sim_faults(scenario))
    args = build_parser().parse_args(["run", "--no-viewer", "--quiet", "--report", str(tmp_path / "r.json"),
                                      "--timeout", "300"])
    options = dataclasses.replace(run_options(args, listen=f"udpin:127.0.0.1:{port}", survey_speedup=SURVEY_SPEEDUP),
                                  start_speedup=20.0)

    def speedup_control(speedup: float) -> None:  # the run owns this simulator: speed-up and step, as the demo
        if speedup > 0:
            sim.set_dt(DT_S if speedup <= FAST_SPEEDUP else DT_FAST_S)
        sim.set_speedup(speedup)

    sim.start()
    try:
        record = asyncio.run(fly(scenario, options, speedup_control=speedup_control))
    finally:
        sim.stop()
        relay.stop()
    for way in ("up", "down"):  # the relay did lose about 30 % each way
        total = relay.forwarded[way] + relay.dropped[way]
        assert 0.25 < relay.dropped[way] / total < 0.35
    assert record.succeeded, record.outcome
    assert record.links == []  # nobody declared lost
    # the thesis's decisions, as without loss: all three after the first fault, UAV1 dropped after the second
    story = "\n".join(f"{e['t_s'] or 0:.1f} {e['text']}" for e in record.events if "reached item" not in e["text"])
    assert [(p["reason"], p["team"]) for p in record.plans] == [("initial", [1, 2, 3]), ("fault", [1, 2, 3]),
                                                                ("fault", [2, 3])], story
    planner = RendezvousPlanner(scenario, method="exact")
    for p in record.plans:  # each decision is the planner's on the situation it was made from
        states = [VehicleState(s["id"], tuple(s["position_km"]), s["v_min_mps"], s["v_max_mps"])
                  for s in p["situation"]]
        assert list(planner.plan(states, t_s=p["t_s"], reason=p["reason"]).team) == p["team"]
    texts = [e["text"] for e in record.events]
    assert not any("upload to system" in t and ("failed" in t or "keeps its mission" in t) for t in texts), texts
    assert sorted(int(v) for v in record.arrivals) == [2, 3]
    assert record.arrival_spread_s < SPREAD_MAX_S, record.arrival_spread_s
    # the surveillance: lanes uploaded and verified through the loss, and flown to their end
    assert record.surveillance is not None and record.survey_finished, record.surveillance
    assert set(record.survey_finished) == set(record.surveillance["members"])
