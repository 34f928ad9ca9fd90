"""Tests of gcs.cli_sweep (and gcs.sweep_summary): `uavcoord sweep` writes the results file and
prints the summary, summarises a results file, and refuses bad input in one line with code 2."""

from __future__ import annotations

import pyarrow.parquet as pq
import pytest

from gcs.cli import main

STUDY = '''name = "cli-study"
kind = "surveil"
[changes]
fault = [{t_s = 0.0, vehicle = 1, kind = "actuator", value = 0.5},
         {t_s = 0.0, vehicle = 1, kind = "sensor", value = 0.5}]
[[axis]]
key = "fault[1].value"
values = [0.5, 1.0]
[[axis]]
key = "alpha"
values = [0.1, 0.2, 0.3]
'''


def test_sweep_writes_the_rows_and_prints_the_summary(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text(STUDY)
    assert main(["sweep", "s.toml", "--workers", "0", "--no-progress", "--timeout", "60"]) == 0
    out = capsys.readouterr().out
    rows = pq.read_table(tmp_path / "cli-study.parquet").to_pylist()
    assert [(r["in.fault[1].value"], r["in.surveillance.alpha"]) for r in rows] == [
        (m, a) for m in (0.5, 1.0) for a in (0.1, 0.2, 0.3)]
    # Table 4.25 (k 0.5, m 0.5): the healthy pair for alpha 0.1 and 0.2, all three from 0.3 on
    assert [r["chosen_team"] for r in rows[:3]] == ["2,3", "2,3", "1,2,3"]
    assert "decision map: chosen_team" in out and "results: cli-study.parquet (6 rows)" in out
    # run again: every run has its row, nothing is run; the summary of the file is the same map
    assert main(["sweep", "s.toml", "--workers", "0", "--no-progress"]) == 0
    again = capsys.readouterr().out
    assert "6 of 6" in again and "nothing left to run" in again
    assert main(["sweep", "cli-study.parquet"]) == 0
    summary = capsys.readouterr().out
    assert "outcomes (chosen_team)" in summary and "66.7%" in summary  # 4 of the 6 runs: all three


@pytest.mark.parametrize("argv,expected", [
    (["sweep", "no-such-study"], "sweep: no-such-study: no such study file or built-in study"),
    (["sweep", "missing.toml"], "missing.toml: file not found"),
    (["sweep", "missing.parquet"], "missing.parquet: file not found"),
    (["sweep", "ch4-both", "--workers", "-1"], "--workers: expected 0"),
    (["sweep", "ch4-both", "--scheduler", "tcp://127.0.0.1:9", "--workers", "2"], "--workers is for the LocalCluster"),
    (["sweep", "bad.toml"], "bad.toml: axis[0].values: expected a non-empty list"),
    (["sweep", "ch4-both", "--timeout", "-1"], "--timeout: expected seconds, 0 or more"),
    (["sweep", "ch4-both", "--timeout", "nan"], "--timeout: expected a finite number"),
    (["sweep", "ch4-both", "--timeout", "soon"], "--timeout"),
    (["sweep", "ch4-both", "--scheduler", "tls://127.0.0.1:9"], "a TLS scheduler needs certificates"),
])
def test_bad_input_is_one_line_and_code_2(tmp_path, capsys, monkeypatch, argv, expected):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.toml").write_text('kind = "rollout"\n[[axis]]\nkey = "kappa"\nvalues = []\n')
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert expected in err and "\n" not in err and "Traceback" not in err
