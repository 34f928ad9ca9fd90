"""The mission record on the console: the summary ``uavcoord demo`` and ``uavcoord run`` print.

Tables in plain words (the thesis's symbols are in docs/glossary.md): the plans (when each was
made and why, the team and who was dropped, the ETA and the arrival time flown, team and
mission cost, the speeds), the faults, the repairs, the arrivals at the target and their
spread, the surveillance team. Headers are short words on up to two lines, so they fit an 80-column
terminal as a whole (a long cell may wrap at a space); piped, the console is wide
(:func:`gcs.console_log.make_console`) and nothing wraps.
"""

from __future__ import annotations

__all__ = ["print_record", "plan_reason"]


def _table(title: str, *columns: str, wrap: tuple[str, ...] = ()):
    from rich import box
    from rich.table import Table

    t = Table(title=title, title_justify="left", box=box.SIMPLE_HEAD, padding=(0, 1), collapse_padding=True,
              show_edge=False, pad_edge=False)
    for col in columns:
        t.add_column(col, no_wrap=col not in wrap)
    return t


def plan_reason(plan: dict) -> str:
    """Why the plan was made, in words ("fault", "fault, UAV1 dropped")."""
    dropped = plan.get("dropped") or []
    return str(plan["reason"]) + (f", {', '.join(f'UAV{i}' for i in dropped)} dropped" if dropped else "")


def _num(x, spec: str) -> str:
    return "–" if x is None else f"{x:{spec}}"


def _plans(record):
    t = _table(f"plans ({record.scenario}, method {record.method})", "planned\nat t (s)", "reason", "team",
               "ETA\n(s)", "arrive\nat t (s)", "team\ncost", "mission\ncost", "speeds (m/s)",
               wrap=("reason", "speeds (m/s)"))
    for p in record.plans:
        t.add_row(f"{p['t_s']:.1f}", plan_reason(p), ",".join(map(str, p["team"])), f"{p['eta_s']:.2f}",
                  f"{p['flown_arrival_t_s']:.2f}", f"{p['team_cost']:.4f}", _num(p["mission_cost"], ".4f"),
                  " ".join(f"{v['id']}:{v['v_mps']:.1f}" for v in p["vehicles"]))
    return t


def _faults(record):
    t = _table("faults", "at t (s)", "UAV", "kind", "k or m", "how known")
    for f in record.faults:
        t.add_row(_num(f["t_s"], ".2f"), str(f["vehicle"]), f["kind"], f"{f['value']:.3f}", f.get("source", "reported"))
    return t


def _repairs(record):
    t = _table("repairs (limits back at nominal)", "at t (s)", "UAV", "kind", "k or m now")
    for r in record.repairs:
        t.add_row(_num(r["t_s"], ".2f"), str(r["vehicle"]), r["kind"], f"{r['value']:.3f}")
    return t


def _arrivals(record):
    t = _table("arrivals at the target", "UAV", "at t (s)", "vs plan (s)")
    planned = record.plans[-1]["flown_arrival_t_s"] if record.plans else float("nan")
    for vid, ts in sorted(record.arrivals.items()):  # each against its own time (sequencing: T_S + offset)
        t.add_row(f"UAV{vid}", f"{ts:.3f}", f"{ts - record.planned_arrivals.get(vid, planned):+.3f}")
    return t


def _surveillance(record):
    s = record.surveillance
    t = _table(f"surveillance: team {s['members']} ({s['split']} split, alpha {s['alpha']})", "UAV",
               "speed\n(m/s)", "cost", "fuel", "time\n(h)", "strip\n(km)", "lanes\n(km)", "route\n(km)",
               "done at\nt (s)")
    for v in s["vehicles"]:
        fin = record.survey_finished.get(v["id"])
        t.add_row(str(v["id"]), f"{v['v_mps']:.0f}", f"{v['cost']:.3f}", f"{v['fuel']:.3f}", f"{v['time_h']:.3f}",
                  f"{v['strip_length_km']:.2f}", f"{v['distance_km']:.1f}", f"{v['lane_km']:.1f}",
                  "–" if fin is None else f"{fin:.0f}")
    return t


def print_record(record, console) -> None:
    """The summary of ``record`` (a :class:`gcs.report.MissionRecord`) on a rich ``console``."""
    console.print(_plans(record))
    if record.faults:
        console.print(_faults(record))
    if record.repairs:
        console.print(_repairs(record))
    if record.arrivals:
        console.print(_arrivals(record))
        console.print(f"arrival spread: [bold]{record.arrival_spread_s:.3f} s[/bold]; "
                      f"speed corrections sent: {record.speed_corrections}; "
                      f"dropped: {', '.join(f'UAV{i}' for i in record.dropped) or 'none'}")
    if record.surveillance is not None:
        console.print(_surveillance(record))
        alt = record.surveillance.get("alternative")
        console.print(f"team cost {record.surveillance['team_cost']:.3f}" + (
            f" against {alt['team_cost']:.3f} for the team {alt['members']}" if alt else ""))
