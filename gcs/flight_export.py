"""Every mission a flight uploaded, read back from its MAVLink telemetry log (.tlog) or from its
report: what ``uavcoord export --from-tlog`` and ``--from-report`` write.

The log holds each datagram the GCS sent and received. An upload is a MISSION_COUNT from the
GCS (system 255) to a vehicle, the MISSION_ITEM_INTs it sent for that count, and the vehicle's
MISSION_ACK "accepted" that closes it; an upload the vehicle did not accept is left out, and a
mission sent again unchanged (a read-back that did not verify, or a re-plan that left the
vehicle's path and speed as they were) is one mission.
ArduPilot keeps home at item 0 (:mod:`gcs.plan_seq`): it is stripped from the items and becomes
the file's home.

Each mission is named by what it is (:func:`mission_kind`): the vehicle's first strike mission
is ``initial``, later ones ``replan``, a single waypoint and a loiter is ``transit`` (to the
border region, or holding there), lanes and a loiter are ``survey``, a take-off ``takeoff``;
and by its mission time, on the vehicle's own clock, from the instant its first strike mission
was accepted (or the report's exact mission zero, :attr:`gcs.report.MissionRecord.mission_zero_boot_s`).

A report (:attr:`gcs.report.MissionRecord.uploads`, any run: live, lock-step, without a log) holds
each mission a vehicle took as the GCS sent it, with the mission time it was asked for and the
vehicle's home (:func:`reported_missions`); its missions are numbered, named and deduplicated as
the log's are, so both give the same files from one flight (the times may differ by the upload's
own duration: the log dates an upload by its first message), except that a way home, which the
log can name only by its shape (``transit`` or ``survey``), is ``egress``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator, Mapping, Sequence

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.links import GCS_SYSTEM_ID
from gcs.plan_seq import home_offset, to_plan
from gcs.report import item_of_upload_row
from mavwire import MissionItem

__all__ = ["Upload", "FlightLog", "FlownMission", "read_flight", "flown_missions", "reported_missions", "mission_kind",
           "file_stem"]

_CLOCK_MESSAGES = ("SYSTEM_TIME", "GLOBAL_POSITION_INT", "ATTITUDE")
_START_COMMANDS = (mavlink.MAV_CMD_MISSION_START, mavlink.MAV_CMD_DO_SET_MISSION_CURRENT)
RATE_WINDOW_S = 1.0  # log seconds over which a vehicle's clock rate is measured


@dataclass(frozen=True, eq=False)
class Upload:
    """One mission a vehicle accepted, as the log (or a report) shows it."""

    sysid: int  # the vehicle's system id (from a report: its vehicle id)
    items: tuple[MissionItem, ...]  # plan items, seq 0..N-1 (ArduPilot's home stripped)
    home: tuple[float, float, float] | None  # lat, lon (deg), alt (m): ArduPilot's item 0
    boot_s: float | None  # the vehicle's clock when the upload began (from its stamps around it)


@dataclass(frozen=True, eq=False)
class FlightLog:
    uploads: tuple[Upload, ...]  # accepted, in the log's order
    starts_boot_s: Mapping[int, tuple[float, ...]]  # system id -> its clock at each mission start the GCS sent


@dataclass(frozen=True, eq=False)
class FlownMission:
    upload: Upload
    vehicle_id: int
    index: int  # 1, 2, ... per vehicle, in upload order
    kind: str  # initial | replan | transit | survey | takeoff | other (from a report also: egress)
    t_s: float | None  # mission time of the upload (None: the vehicle's clock is not known)


class _Clock:
    """A vehicle's clock as its stamps in the log show it: the latest stamp, moved on to the instant
    asked for at the rate (a simulator's speed-up) measured over the last :data:`RATE_WINDOW_S` of
    the log (packets of one datagram share a log time: a rate from two of them means nothing)."""

    def __init__(self) -> None:
        self.samples: list[tuple[float, float]] = []  # (log time, vehicle clock)

    def add(self, wall_s: float, boot_s: float) -> None:
        self.samples.append((wall_s, boot_s))
        while len(self.samples) > 2 and self.samples[1][0] < wall_s - RATE_WINDOW_S:
            self.samples.pop(0)

    def at(self, wall_s: float) -> float | None:
        if not self.samples:
            return None
        (w0, b0), (w1, b1) = self.samples[0], self.samples[-1]
        if w1 - w0 < 0.2 * RATE_WINDOW_S:
            return b1
        return b1 + max(0.0, (b1 - b0) / (w1 - w0)) * max(0.0, wall_s - w1)


class _Pending:
    def __init__(self, count: int, boot_s: float | None):
        self.count, self.boot_s = count, boot_s
        self.items: dict[int, MissionItem] = {}

    def complete(self) -> bool:
        return len(self.items) == self.count and all(s in self.items for s in range(self.count))


def read_flight(tlog: str | Path) -> FlightLog:
    """The missions accepted by each vehicle, in the order of the log, and the mission starts."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    pending: dict[int, _Pending] = {}
    clocks: dict[int, _Clock] = {}
    autopilot: dict[int, int] = {}
    out: list[Upload] = []
    starts: dict[int, list[float]] = {}
    while (msg := conn.recv_match()) is not None:
        kind, src = msg.get_type(), msg.get_srcSystem()
        if kind == "BAD_DATA":
            continue
        if src != GCS_SYSTEM_ID:
            if kind in _CLOCK_MESSAGES:
                clocks.setdefault(src, _Clock()).add(msg._timestamp, msg.time_boot_ms / 1000.0)
            elif kind == "HEARTBEAT" and msg.type != mavlink.MAV_TYPE_GCS:
                autopilot.setdefault(src, msg.autopilot)
            elif kind == "MISSION_ACK" and msg.mission_type == mavlink.MAV_MISSION_TYPE_MISSION \
                    and msg.type == mavlink.MAV_MISSION_ACCEPTED and src in pending and pending[src].complete():
                p = pending.pop(src)
                out.append(_upload(src, p, home_offset(autopilot.get(src))))
            continue
        if kind in ("COMMAND_LONG", "COMMAND_INT") and msg.command in _START_COMMANDS \
                or kind == "MISSION_SET_CURRENT":
            at = clocks[msg.target_system].at(msg._timestamp) if msg.target_system in clocks else None
            if at is not None:
                starts.setdefault(msg.target_system, []).append(at)
            continue
        if getattr(msg, "mission_type", None) != mavlink.MAV_MISSION_TYPE_MISSION:
            continue
        if kind == "MISSION_COUNT":
            clock = clocks.get(msg.target_system)
            pending[msg.target_system] = _Pending(msg.count, None if clock is None else clock.at(msg._timestamp))
        elif kind == "MISSION_ITEM_INT" and msg.target_system in pending:
            pending[msg.target_system].items[msg.seq] = MissionItem.from_message(msg)
    return FlightLog(tuple(_without_repeats(out)), {k: tuple(v) for k, v in starts.items()})


def _upload(sysid: int, p: _Pending, offset: int) -> Upload:
    wire = tuple(p.items[s] for s in range(p.count))
    home = None
    if offset and wire:
        h = wire[0]
        home = (h.lat_deg, h.lon_deg, float(h.z_m))
    return Upload(sysid, to_plan(wire, offset), home, p.boot_s)


def _without_repeats(uploads: list[Upload]) -> list[Upload]:
    """An upload sent again with the same items to the same vehicle, right after, is one mission."""
    last: dict[int, Upload] = {}
    out = []
    for u in uploads:
        prev = last.get(u.sysid)
        if prev is not None and len(prev.items) == len(u.items) and all(a.same_as(b) for a, b in zip(prev.items,
                                                                                                    u.items)):
            continue
        last[u.sysid] = u
        out.append(u)
    return out


def mission_kind(items, *, strike_before: bool) -> str:
    """What a mission is, from its items (see the module's docstring)."""
    commands = [it.command for it in items]
    if not commands:
        return "other"
    waypoints = commands.count(mavlink.MAV_CMD_NAV_WAYPOINT)
    if mavlink.MAV_CMD_NAV_TAKEOFF in commands:
        return "takeoff"
    if commands[-1] == mavlink.MAV_CMD_NAV_LOITER_UNLIM:
        return "transit" if waypoints <= 1 else "survey"
    if commands[0] == mavlink.MAV_CMD_DO_CHANGE_SPEED and waypoints:
        return "replan" if strike_before else "initial"
    return "other"


def _numbered(uploads: Iterable[Upload], vehicle_of) -> Iterator[tuple[Upload, int, int, str]]:
    """(upload, vehicle id, its number 1, 2, ... per vehicle, its kind) in order."""
    count: dict[int, int] = {}
    struck: set[int] = set()
    for u in uploads:
        vid = vehicle_of(u)
        kind = mission_kind(u.items, strike_before=vid in struck)
        if kind == "initial":
            struck.add(vid)
        count[vid] = count.get(vid, 0) + 1
        yield u, vid, count[vid], kind


def flown_missions(log: FlightLog, *, vehicle_ids: Mapping[int, int] | None = None,
                   mission_zero_boot_s: Mapping[int, float] | None = None) -> list[FlownMission]:
    """Each upload with its vehicle id (``vehicle_ids``: system id -> id; default the system id),
    its number and kind, and its mission time (``mission_zero_boot_s``: vehicle id -> the
    vehicle's clock at mission time 0; default: the first mission start sent after its first
    strike mission, else that mission's upload)."""
    ids = dict(vehicle_ids or {})
    zero = dict(mission_zero_boot_s or {})
    named = list(_numbered(log.uploads, lambda u: ids.get(u.sysid, u.sysid)))
    for u, vid, _, kind in named:
        if kind == "initial" and vid not in zero and u.boot_s is not None:
            later = [b for b in log.starts_boot_s.get(u.sysid, ()) if b >= u.boot_s]
            zero[vid] = min(later, default=u.boot_s)
    return [FlownMission(u, vid, n, kind, None if u.boot_s is None or vid not in zero else
                         max(0.0, u.boot_s - zero[vid]))  # before the start (take-off, holding): t = 0
            for u, vid, n, kind in named]


def reported_missions(uploads: Sequence[Mapping]) -> list[FlownMission]:
    """Each mission of a report's ``uploads`` (:meth:`gcs.report.MissionRecord.uploaded`), in
    order, numbered and named as :func:`flown_missions` names a log's (but a way home, which a log
    names by its shape, is ``egress``), at the mission time it was asked for (before the start:
    0); one taken again unchanged right after is one mission.
    ValueError or KeyError for an entry that is not an upload record."""
    ups, t_of, egress = [], {}, set()
    for u in uploads:
        items = tuple(item_of_upload_row(k, row) for k, row in enumerate(u["items"]))
        h = u.get("home")
        up = Upload(int(u["vehicle"]), items, None if h is None else (int(h[0]) / 1e7, int(h[1]) / 1e7, float(h[2])),
                    None)
        ups.append(up)
        t_of[id(up)] = None if u.get("t_s") is None else max(0.0, float(u["t_s"]))
        if u.get("purpose") == "egress":
            egress.add(id(up))
    return [FlownMission(u, vid, n, "egress" if id(u) in egress else kind, t_of[id(u)])
            for u, vid, n, kind in _numbered(_without_repeats(ups), lambda u: u.sysid)]


def file_stem(prefix: str, m: FlownMission) -> str:
    """``<prefix>-uav<id>-<nn>-<kind>-t<seconds>s``: by vehicle, in order, with its mission time."""
    t = "t-unknown" if m.t_s is None else f"t{m.t_s:.0f}s"
    return f"{prefix}-uav{m.vehicle_id}-{m.index:02d}-{m.kind}-{t}"
