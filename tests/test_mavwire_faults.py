"""The fault vocabulary (mavwire.faults) is one: the GCS's panel and core, and the simulated
vehicles use the same enums, whose JSON form is the plain strings reports and scenarios write."""

from __future__ import annotations

import json
import subprocess
import sys

import mavlink_sim
from gcs import viewer_faults
from gcs.report import MissionRecord
from mavlink_sim.config import FAULT_KINDS, ScheduledFault, parse_fault_spec
from mavwire.faults import FaultKind, FaultSource


def test_one_fault_kind_for_the_gcs_and_the_simulator():
    assert mavlink_sim.FaultKind is FaultKind and viewer_faults.FaultKind is FaultKind
    assert FAULT_KINDS == ("actuator", "sensor")
    assert ScheduledFault(1, 5.0, "sensor", 0.5).kind is FaultKind.SENSOR
    assert parse_fault_spec("2@100:k=0.5")[2] is FaultKind.ACTUATOR
    assert viewer_faults.REPAIR not in FaultKind.__members__.values()  # a repair is a request, not a kind


def test_the_report_keeps_the_plain_strings():
    rec = MissionRecord("s", "exact")
    rec.fault(1.0, 1, FaultKind.ACTUATOR, 0.5, source=FaultSource.DETECTED)
    rec.repair(2.0, 1, FaultKind.ACTUATOR, 1.0)
    d = json.loads(json.dumps(rec.to_json()))
    assert (d["faults"][0]["kind"], d["faults"][0]["source"], d["repairs"][0]["kind"]) == ("actuator", "detected",
                                                                                           "actuator")
    assert type(rec.faults[0]["kind"]) is str  # not the enum: the record compares equal to its JSON


def test_the_simulator_imports_nothing_of_the_gcs():
    code = "import sys, mavlink_sim, mavwire.faults; print(sorted(m for m in sys.modules if m.split('.')[0] in " \
           "('gcs', 'planner')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert out.stdout.strip() == "[]"
