"""The demo's numbers do not move: ``demo --lockstep`` (simulated time only) gives the same
report twice, byte for byte, with the thesis's decisions (the strike alone, and with the
surveillance after it: its plan, coverage and every mission uploaded), and its initial plan is the plan
``uavcoord plan`` makes from the scenario (an independent command, from the bases). The live
demo's initial plan is checked against ``plan`` in tests/test_demo.py (its vehicles wait at their
starting state until their missions start).
"""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

pytestmark = pytest.mark.timeout(300)


def plan_json(name: str) -> dict:
    r = subprocess.run([sys.executable, "-m", "gcs", "plan", name, "--json"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def same_initial_plan(report: dict, planned: dict, rel: float = 1e-9) -> None:
    p0 = report["plans"][0]
    assert p0["reason"] == "initial" and p0["team"] == planned["team"]
    assert p0["eta_s"] == pytest.approx(planned["eta_s"], rel=rel)
    assert {v["id"]: v["v_mps"] for v in p0["vehicles"]} == \
        pytest.approx({a["id"]: a["v_mps"] for a in planned["assignments"]}, rel=rel)


def test_lockstep_demo_gives_the_same_report_twice(tmp_path):
    reports = []
    for i in range(2):
        path = tmp_path / f"r{i}.json"
        r = subprocess.run([sys.executable, "-m", "gcs", "demo", "--lockstep", "--no-survey", "--quiet",
                            "--report", str(path)], capture_output=True, text=True, timeout=240)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
        reports.append(path.read_bytes())
    assert reports[0] == reports[1]
    rep = json.loads(reports[0])
    same_initial_plan(rep, plan_json("thesis"))
    # the thesis's decisions: all three after the first fault, UAV1 dropped after the second
    assert [(p["reason"], p["team"]) for p in rep["plans"]] == [("initial", [1, 2, 3]), ("fault", [1, 2, 3]),
                                                                ("fault", [2, 3])]
    assert rep["arrival_spread_s"] < 1.0
    # every move of the arrival time is logged, each from where the last one (or the plan) left it
    # and, once the log says a move, to within a second of the time the team flies to in the end
    said = None
    for e in rep["events"]:
        if (m := re.match(r"plan \(.*arrive at t=([\d.]+) s", e["text"])) is not None:
            said = float(m.group(1))
        elif (m := re.match(r"arrival moved from t=([\d.]+) s to t=([\d.]+) s", e["text"])) is not None:
            assert float(m.group(1)) == pytest.approx(said, abs=0.006) and float(m.group(2)) > said
            said = float(m.group(2))
    last = rep["plans"][-1]
    assert said > last["eta_s"] + last["t_s"] and last["flown_arrival_t_s"] - said < 1.0


def test_lockstep_demo_with_surveillance_gives_the_same_report_twice(tmp_path):
    reports = []
    for i in range(2):
        path = tmp_path / f"r{i}.json"
        r = subprocess.run([sys.executable, "-m", "gcs", "demo", "--lockstep", "--quiet", "--report", str(path)],
                           capture_output=True, text=True, timeout=240)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
        reports.append(path.read_bytes())
    assert reports[0] == reports[1]
    rep = json.loads(reports[0])
    sur = rep["surveillance"]
    assert sur is not None and sur["members"] and sur["coverage"] and sur["coverage"][-1][1] > 0.9
    assert set(sur["finished_t_s"]) == {str(v) for v in sur["members"]}
    # its missions as flown, from the report: every vehicle's initial mission first, the lanes last
    out = tmp_path / "missions"
    r = subprocess.run([sys.executable, "-m", "gcs", "export", "--from-report", str(tmp_path / "r0.json"),
                        "--format", "plan", "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in out.iterdir())
    for vid in sur["members"]:
        mine = [n for n in names if n.startswith(f"thesis-uav{vid}-")]
        assert "-01-initial-t0s" in mine[0] and "-survey-" in mine[-1], mine


@pytest.mark.parametrize("flag", [["--tlog", "x.tlog"], ["--signing"], ["--gcs-port", "14550"], ["--silent-faults"]])
def test_lockstep_refuses_what_needs_a_link(flag, tmp_path):
    r = subprocess.run([sys.executable, "-m", "gcs", "demo", "--lockstep", *flag], capture_output=True, text=True,
                       timeout=60, cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--lockstep" in r.stderr, r.stderr
