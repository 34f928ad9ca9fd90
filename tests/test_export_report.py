"""`uavcoord export --from-report` of a lock-step run (no MAVLink link, so no .tlog): every mission
the simulated vehicles were given, item for item, and the report's bad inputs.

The lock-step mission of the thesis scenario (faults, a dropped vehicle, surveillance) is flown
here as `demo --lockstep` flies it (gcs.lockstep.LockstepMission), with each mission the
simulator installs on a vehicle noted as it is installed (home at item 0, as ArduPilot keeps it):
the vehicles' side, independent of the GCS's record. The files written from the run's report
must be those missions, in order, item for item; their kinds and times must follow the report's
decisions (tests/test_export_flight.py::follows_the_report), exactly at the plans' times.
"""

from __future__ import annotations

import json
import math

import pytest

from gcs.cli import main
from gcs.lockstep import LockstepMission, LockstepOptions
from gcs.mission_config import MissionConfig
from gcs.mission_items import read_plan, read_wpl
from planner.scenario import load_scenario
from test_export_flight import _files, _same_rows, follows_the_report

pytestmark = pytest.mark.timeout(300)


@pytest.fixture(scope="module")
def lockstep_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("lockstep")
    mission = LockstepMission(load_scenario("thesis"), MissionConfig(survey=True, survey_speedup=1000.0),
                              LockstepOptions(speedup=20.0))
    installed: dict[int, list[tuple]] = {}
    load = mission.sim.load_mission

    def noted(sysid, items):  # what the vehicle is given, as wire rows (seq, frame, command, params, x, y, z)
        load(sysid, items)
        installed.setdefault(sysid, []).append([(it.seq, it.frame, it.command, it.param1, it.param2, it.param3,
                                                 it.param4, it.x_degE7, it.y_degE7, it.z_m) for it in items])

    mission.sim.load_mission = noted
    result = mission.run()
    assert result.finished and result.record.succeeded, result.record.outcome
    path = result.record.write(tmp / "report.json")
    # a mission given again unchanged right after is one mission (as in a log)
    given = {s: [m for k, m in enumerate(ms) if k == 0 or not _same_rows(m, ms[k - 1])] for s, ms in installed.items()}
    return path, json.loads(path.read_text()), given, tmp


def test_a_lockstep_report_gives_every_mission_the_vehicles_took(lockstep_run, capsys):
    path, report, given, tmp = lockstep_run
    out = tmp / "missions"
    assert main(["export", "--from-report", str(path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out.strip().splitlines()
    assert len(printed) == sum(len(v) for v in given.values()) >= 3 * 3  # initial, a re-plan, lanes at least
    files = _files(out)
    assert {vid for vid, _ in files} == set(given) == {1, 2, 3}
    for sysid, missions in given.items():
        for fmt, reader in (("plan", read_plan), ("waypoints", read_wpl)):
            mine = sorted(files[(sysid, fmt)])
            assert [n for n, *_ in mine] == list(range(1, len(missions) + 1))
            for (_, kind, _, p), wire in zip(mine, missions):
                mf = reader(p)
                home, *rows = wire
                assert (round(mf.home_lat_deg * 1e7), round(mf.home_lon_deg * 1e7)) == (home[7], home[8])
                assert _same_rows([(it.seq + 1, it.frame, it.command, it.param1, it.param2, it.param3, it.param4,
                                    it.x_degE7, it.y_degE7, it.z_m) for it in mf.items], rows), (p, kind)
    # what the GCS decided, and when: within a second of the plans' own mission times (the fault
    # debounce; no link delays in lock-step)
    plan_files = {k: v for k, v in files.items() if k[1] == "plan"}
    follows_the_report(plan_files, report)
    replanned = [p["t_s"] for p in report["plans"] if p["reason"] != "initial"]
    for got in plan_files.values():
        assert all(any(0 <= t - math.floor(p) <= 1 for p in replanned) for _, k, t, _ in got if k == "replan")
    survey_t = report["surveillance"]["t_s"]
    assert all(t == round(survey_t) for got in plan_files.values() for _, k, t, _ in got if k == "survey"), survey_t


def test_the_upload_record_is_compact(lockstep_run):
    """One line of text per item: the lanes (hundreds of items a vehicle) cost a few tens of kB."""
    path, report, given, _ = lockstep_run
    items = sum(len(u["items"]) for u in report["uploads"])
    assert items == sum(len(m) - 1 for ms in given.values() for m in ms)  # home not recorded as an item
    size = len(json.dumps(report["uploads"], indent=1))
    assert size < 60 * items, (size, items)
    assert all(isinstance(r, str) and len(r.split()) == 9 for u in report["uploads"] for r in u["items"])


def test_bad_report_inputs_are_one_line_errors(lockstep_run, tmp_path, capsys):
    path, report, _, _ = lockstep_run
    out = str(tmp_path / "o")
    old = tmp_path / "old.json"
    old.write_text(json.dumps({k: v for k, v in report.items() if k != "uploads"}))
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps({**report, "uploads": [{"vehicle": 1, "t_s": 0.0, "items": ["16 6 0"]}]}))
    empty = tmp_path / "empty.json"
    empty.write_text(json.dumps({**report, "uploads": []}))
    junk = tmp_path / "junk.json"
    junk.write_text("{not json")
    for argv in (["--from-report", str(tmp_path / "nope.json")], ["--from-report", str(junk)],
                 ["--from-report", str(old)], ["--from-report", str(broken)], ["--from-report", str(empty)],
                 ["--from-report", str(path), "--from-tlog", str(path)],
                 ["--from-report", str(path), "--report", str(path)], ["thesis", "--from-report", str(path)]):
        assert main(["export", *argv, "--out", out]) == 2, argv
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 8 and all(line.startswith("error: ") for line in err), err


def test_a_way_home_is_named_egress_at_the_time_it_was_sent(tmp_path, capsys):
    """thesis-popup: a pop-up radar re-plans the strike at once, and every vehicle is sent home from
    the target. From the report, each vehicle's last mission is its egress, dated just after its
    arrival (the instant the GCS asked for it), not at the last re-plan's time."""
    result = LockstepMission(load_scenario("thesis-popup"), MissionConfig(survey=True, survey_speedup=1000.0),
                             LockstepOptions(speedup=20.0)).run()
    assert result.finished and result.record.succeeded, result.record.outcome
    path = result.record.write(tmp_path / "report.json")
    report = json.loads(path.read_text())
    assert main(["export", "--from-report", str(path), "--format", "plan", "--out", str(tmp_path / "o")]) == 0
    capsys.readouterr()
    files = _files(tmp_path / "o")
    assert {vid for vid, _ in files} == {1, 2, 3}
    assert set(report["egress"]) == {"1", "2", "3"}
    for (vid, _), got in files.items():
        kinds = [k for _, k, _, _ in sorted(got)]
        t_home = sorted(got)[-1][2]
        assert kinds[-1] == "egress" and kinds.count("egress") == 1 and "replan" in kinds, kinds
        arrived = report["arrivals"][str(vid)]
        assert math.floor(arrived) <= t_home <= arrived + 5, (t_home, arrived)
