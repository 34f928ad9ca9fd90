"""Fault response latency (SPEC 11, issue 5): wall time from a fault's PARAM_VALUE reaching the GCS
to every new mission acknowledged (and verified by read-back), flying the built-in scenarios with
the in-process simulated vehicles over UDP loopback.  Also prints the planning time of each re-plan.

    python benchmarks/bench_fault_latency.py [--runs 3] [--speedup 20]
"""

from __future__ import annotations

import argparse
import asyncio
import statistics
import tempfile
from pathlib import Path

from gcs.cli import build_parser
from gcs.cli_demo import run_demo
from planner.scenario import load_scenario


def one(name: str, speedup: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        args = build_parser().parse_args(["demo", "--scenario", name, "--no-viewer", "--quiet", "--no-survey",
                                          "--speedup", str(speedup), "--report", str(Path(tmp) / "r.json")])
        rec = asyncio.run(run_demo(load_scenario(name), args))
    return {"fault_ms": rec.fault_latency_ms, "plan_ms": [p["plan_ms"] for p in rec.plans if p["reason"] == "fault"],
            "spread_s": rec.arrival_spread_s}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--speedup", type=float, default=20.0)
    a = ap.parse_args()
    for name in ("thesis", "thesis-multi"):
        fault, plan, spread = [], [], []
        for _ in range(a.runs):
            r = one(name, a.speedup)
            fault += r["fault_ms"]
            plan += r["plan_ms"]
            spread.append(r["spread_s"])
        print(f"{name:13s} fault PARAM_VALUE -> all new missions ACKed + verified: "
              f"median {statistics.median(fault):6.1f} ms, max {max(fault):6.1f} ms  (n={len(fault)}); "
              f"re-plan median {statistics.median(plan):5.2f} ms (ratio plan/total "
              f"{statistics.median(plan) / statistics.median(fault):.3f}); arrival spread max {max(spread):.3f} s")


if __name__ == "__main__":
    main()
