"""Thesis Chapter 4's tables (4.2-4.25) reproduced by sweeps: the built-in ``ch4-both`` study
(UAV1's k x its sensor multiplier m x alpha, the thesis layout's 60 x 10 km region) against every
table, ``ch4-actuator`` (k x alpha, m = 1) against the tables of an actuator fault alone (4.2-4.7)
and ``ch4-sensor`` (m x alpha, k = 1) against those of a sensor fault alone (4.8-4.11), each with
the healthy pair's table; the printed tables are tests/data/surveillance_tables_ch4.json.

Each printed team cost is the members' costs summed, then printed (rounded, or truncated as a
few are), or the sum of their printed costs; a team's row is compared both ways, each vehicle's
cost to its printed digits
(:func:`thesis_tables.matches_printed`); the team chosen is the one the printed costs make
cheaper (on a tie, the healthy one).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from thesis_tables import REF, decimals, matches_printed

from gcs.sweep_builtin import builtin_study
from gcs.sweep_engine import SweepSettings, run_sweep
from planner.surveillance import ALPHAS

SHARED = Path(__file__).resolve().parents[2] / "shared" / "reference" / "surveillance_tables_ch4.json"
TABLES = json.loads(SHARED.read_text()) if SHARED.exists() else REF
V_MAX_NOMINAL, SENSOR_NOMINAL = 220.0, 100.0


STUDIES = ("ch4-actuator", "ch4-sensor", "ch4-both")


@pytest.fixture(scope="module")
def study_rows(tmp_path_factory):
    """Study name -> {(k, m, alpha): row} of its sweep (k and m 1.0 where the study has no axis)."""
    made: dict[str, dict] = {}

    def rows_of(name: str) -> dict:
        if name not in made:
            out = run_sweep(builtin_study(name), tmp_path_factory.mktemp(name) / f"{name}.parquet",
                            SweepSettings(workers=0, progress=False))
            assert out.complete and not any(out.table.column("error").to_pylist())
            made[name] = {(r.get("in.fault[0].value", 1.0), r.get("in.fault[1].value", 1.0),
                           r["in.surveillance.alpha"]): r for r in out.table.to_pylist()}
        return made[name]
    return rows_of


@pytest.fixture(scope="module")
def rows(study_rows):
    return study_rows("ch4-both")


def _k_m(case) -> tuple[float, float]:
    return case["vmax_mps"][0] / V_MAX_NOMINAL, case["sensor_range_m"][0] / SENSOR_NOMINAL


def _covers(name: str, case) -> bool:
    """The study sweeps this table's fault: ch4-actuator an actuator fault alone (m = 1),
    ch4-sensor a sensor fault alone (k = 1), ch4-both every one."""
    k, m = _k_m(case)
    return {"ch4-actuator": m == 1.0, "ch4-sensor": k == 1.0, "ch4-both": True}[name]


COVERED = [(name, case) for name in STUDIES for case in TABLES["cases"] if _covers(name, case)]


def _team_matches(costs, printed: float, digits: int) -> bool:
    """The printed team cost is the members' costs summed and then printed (rounded or
    truncated), or their printed costs summed."""
    return matches_printed(sum(costs), printed) or \
        abs(sum(round(c, digits) for c in costs) - printed) <= 0.5 * 10 ** -digits * (1 + 1e-6)


def _digits(values) -> int:
    return max(decimals(x) for x in values)


def test_the_reference_is_the_one_the_other_tests_use():
    assert TABLES == REF


def test_each_study_covers_the_tables_of_its_fault():
    covered = {name: [c["tables"] for n, c in COVERED if n == name] for name in STUDIES}
    assert covered["ch4-actuator"] == ["Table 4.2 / Table 4.5", "Table 4.6 / Table 4.7"]
    assert covered["ch4-sensor"] == ["Table 4.8 / Table 4.9", "Table 4.10 / Table 4.11"]
    assert len(covered["ch4-both"]) == len(TABLES["cases"]) == 11


@pytest.mark.parametrize("name,case", COVERED, ids=[f"{n}: {c['tables']}" for n, c in COVERED])
def test_every_row_of_the_faulty_tables(study_rows, name, case):
    rows = study_rows(name)
    k, m = _k_m(case)
    assert case["vmax_mps"][1:] == [V_MAX_NOMINAL] * 2 and case["sensor_range_m"][1:] == [SENSOR_NOMINAL] * 2
    d_all, d_two = _digits(case["team_cost_all_three"]), _digits(case["team_cost_two_healthy"])
    for alpha, uav1, all3, two in zip(ALPHAS, case["uav1"], case["team_cost_all_three"],
                                      case["team_cost_two_healthy"]):
        r = rows[(k, m, alpha)]
        assert uav1["alpha"] == alpha and r["survey_ids"] == [1, 2, 3] and r["faulty"] == "1"
        assert matches_printed(r["survey_cost"][0], uav1["cost"]), (alpha, r["survey_cost"][0], uav1)
        assert abs(r["survey_v_mps"][0] - uav1["v"]) <= 2  # the flat minimum (docs/surveillance.md)
        assert _team_matches(r["survey_cost"], all3, d_all), (alpha, r["survey_cost"], all3)
        assert _team_matches(r["healthy_survey_cost"], two, d_two), (alpha, r["healthy_survey_cost"], two)
        assert r["chosen_team"] == ("1,2,3" if all3 < two else "2,3")
        assert r["chosen_team_cost"] == min(r["whole_team_cost"], r["healthy_team_cost"])


@pytest.mark.parametrize("name", ["ch4-actuator", "ch4-sensor"])
def test_the_healthy_pair_table_in_the_single_fault_studies(study_rows, name):
    rows = study_rows(name)
    assert len(rows) == {"ch4-actuator": 5, "ch4-sensor": 2}[name] * len(ALPHAS)
    for (k, m, alpha), r in rows.items():
        printed = TABLES["healthy_case_II_uav2_uav3"][ALPHAS.index(alpha)]
        assert r["survey_ids"] == [1, 2, 3] and len(r["healthy_survey_cost"]) == 2
        assert all(matches_printed(c, printed["cost"]) for c in r["healthy_survey_cost"]), (k, m, alpha, printed)


@pytest.mark.parametrize("key,members", [("healthy_case_I_uav2_uav3", 3), ("healthy_case_II_uav2_uav3", 2)])
def test_the_healthy_tables(rows, key, members):
    for alpha, printed in zip(ALPHAS, TABLES[key]):
        if members == 3:  # k = m = 1: three healthy vehicles, no other team to compare
            r = rows[(1.0, 1.0, alpha)]
            costs = r["survey_cost"]
            assert r["healthy_team_cost"] is None and r["chosen_team"] == "1,2,3"
        else:  # the healthy pair of any faulty case
            costs = rows[(0.5, 0.5, alpha)]["healthy_survey_cost"]
        assert len(costs) == members
        assert all(matches_printed(c, printed["cost"]) for c in costs), (alpha, costs, printed)


def test_the_decision_map_has_the_thesis_choices(rows):
    # Table 4.7 (k 0.5, m 1): three always; Table 4.11 (k 1, m 0.5): two always;
    # Table 4.25 (k 0.5, m 0.5): two for alpha 0.1 and 0.2, three from 0.3 on
    for (k, m), expect in {(0.5, 1.0): ["1,2,3"] * 9, (1.0, 0.5): ["2,3"] * 9,
                           (0.5, 0.5): ["2,3"] * 2 + ["1,2,3"] * 7}.items():
        assert [rows[(k, m, a)]["chosen_team"] for a in ALPHAS] == expect
