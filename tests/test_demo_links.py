"""`uavcoord demo --link` (issue 10): the demo's GCS and vehicles over each connection string.

The thesis strike (no surveillance, no viewer, 20x) flown in process by :func:`gcs.cli_demo.run_demo`
over ``tcpin:`` (the GCS's TCP server, the simulator connects), ``tcp:`` with ``--signing`` (the
simulator's TCP server, the GCS connects) and ``udpout:`` with ``--signing`` (vehicle i listens on
UDP PORT+i). Each time the simulator's and the GCS's own counters say the traffic went the way
asked, and the report's decisions are those of test_demo (three plans: initial, fault, fault; the
second fault drops UAV1) and equal what the planner computes alone for the same situations. With
signing, an unsigned message injected on the same TCP port is refused by the vehicles. Wrong
combinations are one line on stderr and exit code 2.
"""

from __future__ import annotations

import asyncio
import json
import socket
import subprocess
import sys
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.cli import build_parser
from gcs.cli_demo import run_demo
from gcs.endpoints import EndpointMode, free_tcp_port, free_udp_port
from planner.rendezvous import RendezvousPlanner, VehicleState
from planner.scenario import load_scenario

pytestmark = pytest.mark.timeout(240)


def fly(tmp_path, *extra: str, probe=None):
    """The thesis strike over ``extra``'s link; (report, simulator, GCS client,
    (the vehicles' UDP ports, the simulator's TCP server address) while it flew)."""
    report = tmp_path / "report.json"
    args = build_parser().parse_args(["demo", "--no-viewer", "--quiet", "--no-survey", "--exit-when-done",
                                      "--speedup", "20", "--timeout", "200", "--report", str(report), *extra])
    box = {}

    def ready(client, sim):
        box["client"], box["sim"], box["opened"] = client, sim, (  # (the sockets close with the sim)
            sim.ports, None if sim.tcp is None else sim.tcp.address)
        if probe is not None:
            box["probe"] = asyncio.get_running_loop().run_in_executor(None, probe, sim)

    async def main():
        await run_demo(load_scenario("thesis"), args, on_ready=ready)
        if "probe" in box:
            await box["probe"]

    asyncio.run(main())
    return json.loads(report.read_text()), box["sim"], box["client"], box["opened"]


def assert_thesis_decisions(report) -> None:
    """test_demo's decisions, and each plan equal to the planner's for the reported situation."""
    scenario = load_scenario("thesis")
    plans = [p for p in report["plans"] if p["reason"] != "behind-schedule"]
    assert [p["reason"] for p in plans] == ["initial", "fault", "fault"]
    assert plans[0]["team"] == [1, 2, 3] and plans[1]["team"] == [1, 2, 3]
    assert [(f["vehicle"], f["kind"]) for f in report["faults"]] == [(1, "actuator"), (1, "actuator")]
    assert [f["t_s"] for f in report["faults"]] == pytest.approx([100.0, 300.0], abs=0.2)
    assert plans[2]["t_s"] == pytest.approx(300.0, abs=1.5)
    assert plans[2]["team"] == [2, 3] and report["dropped"] == [1]
    for p in plans:
        states = [VehicleState(s["id"], tuple(s["position_km"]), s["v_min_mps"], s["v_max_mps"])
                  for s in p["situation"]]
        again = RendezvousPlanner(scenario, method="exact").plan(states, t_s=p["t_s"], reason=p["reason"])
        assert list(again.team) == p["team"]
        assert again.eta_s == pytest.approx(p["eta_s"], abs=0.01)
    arrivals = {int(k): v for k, v in report["arrivals"].items()}
    assert sorted(arrivals) == [2, 3]
    assert max(arrivals.values()) - min(arrivals.values()) < 1.0


def test_demo_over_tcpin_flies_the_thesis_strike(tmp_path):
    port = free_tcp_port()
    report, sim, client, (ports, tcp_address) = fly(tmp_path, "--link", f"tcpin:127.0.0.1:{port}")
    assert_thesis_decisions(report)
    assert client.link.listen_endpoint.mode is EndpointMode.TCPIN and client.link.listen_endpoint.port == port
    assert client.link.connect_endpoints == ()
    c = sim.tcp.counters  # the simulator connected to the GCS and everything the GCS sent came that way
    assert c.connections >= 1 and c.messages_in > 100 and c.messages_out > 1000
    assert c.bad_frames == 0 and c.rejected_signature == 0
    assert client.link.stats.messages_in > 1000


def _unsigned_heartbeat() -> bytes:
    m = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    return m.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(m)


def test_demo_over_tcp_signed(tmp_path):
    port = free_tcp_port()

    def probe(sim):  # an unsigned peer on the vehicles' TCP port, while the strike flies
        with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
            s.sendall(_unsigned_heartbeat())
            time.sleep(1.0)

    report, sim, client, (ports, tcp_address) = fly(tmp_path, "--link", f"tcp:127.0.0.1:{port}", "--signing", probe=probe)
    assert_thesis_decisions(report)
    assert client.link.listen_endpoint is None
    assert [str(e) for e in client.link.connect_endpoints] == [f"tcp:127.0.0.1:{port}"]
    assert client.link.signing
    assert tcp_address == ("127.0.0.1", port)
    c = sim.tcp.counters
    assert c.connections >= 2 and c.messages_in > 100
    assert c.rejected_signature == 1  # the probe's heartbeat; every GCS message was signed with the key
    stats = client.link.stats
    assert stats.messages_in > 1000 and stats.unsigned_rejected == 0 and stats.bad_signature_rejected == 0


def test_demo_over_udpout_signed(tmp_path):
    port = free_udp_port()
    report, sim, client, (ports, tcp_address) = fly(tmp_path, "--link", f"udpout:127.0.0.1:{port}", "--signing")
    assert_thesis_decisions(report)
    assert sim.tcp is None and ports == [port, port + 1, port + 2]  # vehicle i on PORT + i
    assert [str(e) for e in client.link.connect_endpoints] == [f"udpout:127.0.0.1:{port + i}" for i in range(3)]
    stats = client.link.stats
    assert client.link.signing and stats.messages_in > 1000 and stats.unsigned_rejected == 0


@pytest.mark.parametrize("extra, message", [
    (["--link", "tcpin:127.0.0.1:5760", "--gcs-port", "14550"], "error: --gcs-port: not with --link"),
    (["--link", "udpin:127.0.0.1:14550", "--gcs-port", "0"], "error: --gcs-port: not with --link"),
    (["--link", "tcpin:127.0.0.1:5760", "--lockstep"], "error: --link: there is no MAVLink link with --lockstep"),
    (["--link", "tcp:127.0.0.1:5760", "--architecture", "distributed"], "error: --link: not with --architecture"),
    (["--link", "serial:/dev/ttyUSB0:57600"], "error: --link: expected udpin:HOST:PORT"),
    (["--link", "tcp:127.0.0.1:0"], "error: --link: port out of range"),
    (["--link", "udpout:127.0.0.1:65534"], "error: --link udpout:127.0.0.1:65534: 3 vehicles need UDP ports"),
])
@pytest.mark.parametrize("check", [True, False])
def test_bad_link_options_are_one_line_and_exit_2(extra, message, check):
    r = subprocess.run([sys.executable, "-m", "gcs", "demo", "--no-viewer", "--quiet", *extra,
                        *(["--check"] if check else [])], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stdout + r.stderr
    assert r.stderr.startswith(message) and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert r.stdout == ""


def test_link_check_accepts_the_four_forms():
    for link in (f"udpin:127.0.0.1:{free_udp_port()}", f"tcpin:127.0.0.1:{free_tcp_port()}",
                 f"udpout:127.0.0.1:{free_udp_port()}", f"tcp:127.0.0.1:{free_tcp_port()}", "tcpin:localhost:0"):
        r = subprocess.run([sys.executable, "-m", "gcs", "demo", "--link", link, "--check"],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 0 and "valid" in r.stdout, (link, r.stdout + r.stderr)
