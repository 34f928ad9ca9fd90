"""`uavcoord export --from-tlog` and `--from-report` (gcs.flight_export, gcs.cli_export_flight): every
mission a flight uploaded, as .plan and WPL files, compared item for item with the .tlog of the same run.

One real `uavcoord demo` of the thesis scenario (faults, a dropped vehicle, surveillance) writes a
.tlog and a report. The log is read here independently (every MISSION_COUNT and MISSION_ITEM_INT
the GCS sent, by pymavlink), and each vehicle's files, in their order, must hold exactly those
missions (ArduPilot's home item becoming the file's home), whether written from the log or from the
report's record of its uploads; their kinds and times must follow the report (initial, the
re-plans at the faults, the dropped vehicle's transit, the lanes), and each vehicle's last file
must be the mission the report says is in force. A lock-step run (no link, no log) is in
tests/test_export_report.py."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys

import pytest
from pymavlink import mavutil

from gcs.cli import main
from gcs.mission_items import read_plan, read_wpl
from gcs.resume import item_of_row
from mavwire import MissionItem

NAME = re.compile(r"thesis(?:-popup)?-uav(\d+)-(\d\d)-(initial|replan|transit|survey|takeoff|egress|other)"
                  r"-t(\d+)s\.(plan|waypoints)$")


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("flight")
    tlog, report = tmp / "flight.tlog", tmp / "report.json"
    done = subprocess.run([sys.executable, "-m", "gcs", "demo", "--no-viewer", "--quiet", "--speedup", "40",
                           "--timeout", "400", "--tlog", str(tlog), "--report", str(report)],
                          capture_output=True, text=True, timeout=480, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return tlog, json.loads(report.read_text()), report, tmp


def _uploads_in_tlog(tlog) -> dict[int, list[list]]:
    """Per vehicle: each mission the GCS sent, complete, as (seq, frame, command, params, x, y, z)
    rows by seq; a mission sent again unchanged right after (not verified) counts once."""
    m = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    sent: dict[int, list[dict]] = {}
    while (msg := m.recv_match()) is not None:
        if msg.get_srcSystem() != 255 or getattr(msg, "mission_type", None) != 0:
            continue
        if msg.get_type() == "MISSION_COUNT":
            sent.setdefault(msg.target_system, []).append({"count": msg.count, "items": {}})
        elif msg.get_type() == "MISSION_ITEM_INT" and sent.get(msg.target_system):
            sent[msg.target_system][-1]["items"][msg.seq] = (
                msg.seq, msg.frame, msg.command, msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
    out = {}
    for sysid, ups in sent.items():
        whole = [[u["items"][s] for s in range(u["count"])] for u in ups if len(u["items"]) == u["count"]]
        out[sysid] = [w for k, w in enumerate(whole) if k == 0 or not _same_rows(w, whole[k - 1])]
    return out


def _same_rows(a, b) -> bool:
    return len(a) == len(b) and all(all(x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y))
                                        for x, y in zip(r, s)) for r, s in zip(a, b))


def _as_rows(items: tuple[MissionItem, ...], frames_back: bool) -> list[tuple]:
    """File items as wire rows after ArduPilot's home (seq + 1); frames as sent (INT frames)."""
    return [(it.seq + 1, it.frame, it.command, it.param1, it.param2, it.param3, it.param4, it.x_degE7,
             it.y_degE7, it.z_m) for it in items]


def _files(out_dir):
    got: dict[tuple[int, str], list] = {}
    for p in sorted(out_dir.iterdir()):
        m = NAME.match(p.name)
        assert m, p.name  # named by vehicle, order, kind and mission time
        got.setdefault((int(m.group(1)), m.group(5)), []).append((int(m.group(2)), m.group(3), int(m.group(4)), p))
    return got


def _same_as_sent(files, sent, *, home_sent: bool = True) -> None:
    """Each vehicle's files, in their order and in both formats, are the missions ``sent``; the
    home of each is the item 0 sent with it (``home_sent``), or else the vehicle's base: the item 0
    of its first mission (the GCS sends the vehicle's position there when it knows no home, and the
    vehicles wait at their bases until their missions start)."""
    assert {vid for vid, _ in files} == set(sent)
    for sysid, missions in sent.items():
        base = missions[0][0]
        for fmt, reader in (("plan", read_plan), ("waypoints", read_wpl)):
            mine = sorted(files[(sysid, fmt)], key=lambda f: f[0])
            assert [n for n, *_ in mine] == list(range(1, len(missions) + 1))
            for (_, kind, _, path), wire in zip(mine, missions):
                mf = reader(path)
                home, *plan_rows = wire  # ArduPilot keeps home at item 0
                home = home if home_sent else base
                assert (round(mf.home_lat_deg * 1e7), round(mf.home_lon_deg * 1e7)) == (home[7], home[8])
                assert _same_rows(_as_rows(mf.items, True), [tuple(r) for r in plan_rows]), (path, kind)


def test_every_uploaded_mission_is_exported_item_for_item(flight, capsys):
    tlog, report, report_path, tmp = flight
    out = tmp / "missions"
    assert main(["export", "thesis", "--from-tlog", str(tlog), "--report", str(report_path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out.strip().splitlines()
    sent = _uploads_in_tlog(tlog)
    assert len(printed) == sum(len(v) for v in sent.values())
    _same_as_sent(_files(out), sent)


def test_the_report_gives_every_uploaded_mission_item_for_item(flight, capsys):
    """The report's record of the uploads gives the missions the log shows, item for item, under
    the names the log gives them; the time in a name is the instant the GCS asked for the upload,
    the log's its first message: later (by a few mission seconds at 40x; the vehicles' clocks and
    the rounding to whole seconds aside)."""
    tlog, report, report_path, tmp = flight
    out = tmp / "from-report"
    assert main(["export", "--from-report", str(report_path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out.strip().splitlines()
    sent = _uploads_in_tlog(tlog)
    assert len(printed) == sum(len(v) for v in sent.values())
    files = _files(out)
    _same_as_sent(files, sent, home_sent=False)
    from_log = tmp / "from-log"
    assert main(["export", "--from-tlog", str(tlog), "--report", str(report_path), "--out", str(from_log)]) == 0
    logged = _files(from_log)
    assert files.keys() == logged.keys()
    for key, got in files.items():
        mine, theirs = sorted(got), sorted(logged[key])
        assert [(n, k) for n, k, _, _ in mine] == [(n, k) for n, k, _, _ in theirs]
        assert all(-1 <= b[2] - a[2] <= 30 for a, b in zip(mine, theirs)), (mine, theirs)


@pytest.mark.parametrize("source", ["tlog", "report"])
def test_the_files_follow_the_reports_decisions(flight, tmp_path, source):
    tlog, report, report_path, _ = flight
    given = ["--from-tlog", str(tlog), "--report", str(report_path)] if source == "tlog" else \
        ["--from-report", str(report_path)]
    assert main(["export", *given, "--format", "plan", "--out", str(tmp_path)]) == 0
    follows_the_report(_files(tmp_path), report)


def follows_the_report(files, report) -> None:
    """Kinds and times of each vehicle's .plan files as the report's decisions say."""
    assert {fmt for _, fmt in files} == {"plan"}
    plans = [p for p in report["plans"] if p["reason"] != "initial"]
    dropped = set(report["dropped"])
    surveyors = set(report["surveillance"]["members"])
    for (vid, _), got in files.items():
        kinds = [k for _, k, _, _ in sorted(got)]
        times = [t for _, _, t, _ in sorted(got)]
        assert kinds[0] == "initial" and times[0] == 0
        # a re-plan file just after each re-plan the vehicle was in (one that left its mission as it
        # was -- the same path at the same speed -- is no new mission), and none at any other time
        replans = [t for k, t in zip(kinds, times) if k == "replan"]
        in_teams = [p["t_s"] for p in plans if vid in p["team"]]
        assert replans and len(replans) <= len(in_teams)
        assert all(any(0 <= t - math.floor(p) <= 5 for p in in_teams) for t in replans), (replans, in_teams)
        assert ("transit" in kinds) == (vid in dropped)
        if vid in dropped:  # to the border region just after the plan that dropped it
            t_drop = min(p["t_s"] for p in plans if vid in p["dropped"])
            assert 0 <= times[kinds.index("transit")] - math.floor(t_drop) <= 5
        assert (kinds[-1] == "survey") == (vid in surveyors)
        # the last file is the mission the report says is in force
        last = read_plan(sorted(got)[-1][3]).items
        in_force = [item_of_row(r) for r in report["missions"][str(vid)]]
        assert len(last) == len(in_force) and all(a.same_as(b) for a, b in zip(last, in_force))


def test_bad_flight_inputs_are_one_line_errors(tmp_path, capsys):
    assert main(["export", "--from-tlog", str(tmp_path / "nope.tlog"), "--out", str(tmp_path / "o")]) == 2
    junk = tmp_path / "junk.tlog"
    junk.write_bytes(b"\x00" * 100)
    assert main(["export", "--from-tlog", str(junk), "--out", str(tmp_path / "o")]) == 2
    assert main(["export", "thesis", "--out", str(tmp_path / "o")]) == 2  # a planned export needs --format
    assert main(["export", "thesis", "--format", "plan", "--report", str(junk), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(line.startswith("error: ") for line in err), err
