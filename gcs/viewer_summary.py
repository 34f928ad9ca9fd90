"""The end-of-mission summary the view shows, from the final mission record (plain words).

:func:`mission_summary` turns a :class:`gcs.report.MissionRecord` into a
:class:`gcs.viewer_records.MissionSummary`: the outcome, the plans made and why, the faults
and the repairs, the strike's arrivals and their spread, who was dropped, the surveillance team and when its
lanes were done.  Pure.
"""

from __future__ import annotations

from gcs.report import MissionRecord
from gcs.viewer_records import MissionSummary

__all__ = ["mission_summary"]


def _uavs(ids) -> str:
    return ", ".join(f"UAV{i}" for i in ids) or "none"


def _plans(record: MissionRecord) -> str | None:
    if not record.plans:
        return None
    reasons = ", ".join(str(p["reason"]) for p in record.plans)
    return f"{len(record.plans)} plan{'s' if len(record.plans) != 1 else ''}: {reasons}"


def _faults(record: MissionRecord) -> str | None:
    if not record.faults:
        return None
    parts = []
    for f in record.faults:
        what = "k" if f["kind"] == "actuator" else "sensor x"
        at = "" if f["t_s"] is None else f" at t = {f['t_s']:.1f} s"
        parts.append(f"UAV{f['vehicle']} {what}{'=' if what == 'k' else ''}{f['value']:.3f}{at}")
    return "faults: " + "; ".join(parts)


def _repairs(record: MissionRecord) -> str | None:
    if not record.repairs:
        return None
    parts = [f"UAV{r['vehicle']} {r['kind']}" + ("" if r["t_s"] is None else f" at t = {r['t_s']:.1f} s")
             for r in record.repairs]
    return "repairs: " + "; ".join(parts)


def _strike(record: MissionRecord) -> str | None:
    if not record.arrivals:
        return None
    spread = record.arrival_spread_s
    line = f"strike: {_uavs(sorted(record.arrivals))} at the target, arrival spread {spread:.3f} s"
    if record.dropped:
        line += f"; dropped from the team: {_uavs(record.dropped)}"
    return line


def _surveillance(record: MissionRecord) -> str | None:
    s = record.surveillance
    if s is None:
        return None
    line = (f"surveillance: team {_uavs(s['members'])} (alpha {s['alpha']:g}, team cost {s['team_cost']:.3f}, "
            f"planned {s['completion_h']:.2f} h)")
    if record.survey_finished:
        last = max(record.survey_finished.values())
        line += f"; lanes done by t = {last:.0f} s ({_uavs(sorted(record.survey_finished))})"
    return line


def mission_summary(record: MissionRecord, succeeded: bool) -> MissionSummary:
    """The summary of a finished mission (``succeeded`` as the executive announced it)."""
    headline = "Mission complete" if succeeded else f"Mission failed: {record.outcome or 'no reason given'}"
    if succeeded and record.outcome and record.outcome != "mission complete":
        headline += f" ({record.outcome})"
    lines = tuple(x for x in (_plans(record), _faults(record), _repairs(record), _strike(record),
                                      _surveillance(record)) if x)
    return MissionSummary(bool(succeeded), headline, lines)
