"""`uavcoord sim` (gcs/cli_sim.py): bad arguments exit 2 with one line; a real run serves
the scenario's vehicles (plus added ones) to a GCS port and applies a --fault in mission time."""

import os
import signal
import subprocess
import sys
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.cli import main
from sim_client import Client, waypoint


@pytest.mark.parametrize("argv,needle", [
    (["--out", "tcp:1.2.3.4"], "--out"),
    (["--out", "udpout:127.0.0.1:70000"], "port"),
    (["--speedup", "-2"], "--speedup"),
    (["--count", "0"], "--count"),
    (["--fault", "1@100:q=3"], "--fault"),
    (["--fault", "1@100:k=1.5"], "k in"),
    (["--fault", "7@100:k=0.5"], "no vehicle 7"),
    (["--scenario", "no-such-scenario"], "no-such-scenario"),
    (["--dt", "0"], "--dt"),
    (["--bind", "not-an-ip"], "--bind"),
    (["--signing-key-file", "/nonexistent/key"], "signing"),
])
def test_bad_arguments_exit_2_with_one_line(argv, needle, capsys):
    assert main(["sim", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err


def test_sim_command_serves_vehicles_and_applies_cli_fault():
    client = Client()
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs", "sim", "--count", "4", "--out", f"udpout:127.0.0.1:{client.port}",
         "--speedup", "20", "--no-scenario-faults", "--fault", "2@5:k=0.5"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONFAULTHANDLER": "1"},  # SIGABRT dumps its threads if it hangs
        # Ctrl-C as at a terminal: a test run started in the background (nohup, `&` in a script)
        # ignores SIGINT, and a child inherits that
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        ports = {}
        end = time.monotonic() + 20.0
        while len(ports) < 4 and time.monotonic() < end:
            client._receive(0.1)
            for m, addr, _ in client.inbox:
                if m.get_type() == "HEARTBEAT":
                    ports[m.get_srcSystem()] = addr
        assert sorted(ports) == [1, 2, 3, 4]
        addr = ports[2]
        assert client.upload(addr, 2, [waypoint(0, 45.5, -74.9)]) == mavlink.MAV_MISSION_ACCEPTED
        client.inbox.clear()
        assert client.command(addr, 2, mavlink.MAV_CMD_MISSION_START) == mavlink.MAV_RESULT_ACCEPTED
        # 5 s of mission time at 20x: the fault's PARAM_VALUE, then its STATUSTEXT
        pv = client.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "AIRSPEED_MAX", 10.0)
        assert pv.get_srcSystem() == 2 and pv.param_value == pytest.approx(110.0)
        st = client.wait(lambda m: m.get_type() == "STATUSTEXT", timeout_s=2.0)
        assert st.get_srcSystem() == 2 and "k=0.500" in st.text
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            out, err = proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:  # a hang on Ctrl-C: fail with where each of its threads was
            proc.send_signal(signal.SIGABRT)
            out, err = proc.communicate(timeout=15)
            pytest.fail("uavcoord sim did not stop within 30 s of SIGINT; its threads:\n" + err[-6000:])
        finally:
            client.close()
    assert proc.returncode == 0, err
    assert "stopped at simulated t" in out
