"""The mission core's vocabulary with its driver: the actions it asks for, the outcomes it is told.

The core (:mod:`gcs.mission_core`) never does I/O: ``handle``/``poll`` return a list of
*actions*; the driver (:mod:`gcs.executive`) performs them and feeds back what came of the
ones that take time as *outcomes* (through ``handle``, like telemetry events).

Actions: :class:`UploadMissions`, :class:`StartMissions`, :class:`ChangeSpeed`,
:class:`SetSpeedup`, :class:`Announce` (news for the listeners: :mod:`gcs.listeners`),
:class:`Finish`. Outcomes: :class:`UploadsDone`, :class:`MissionsStarted`, :class:`SpeedChanged`.
Requests the core keeps between an event and the re-plan it causes: :class:`ReplanRequest`.
System ids (``sysid``) address vehicles on the wire; vehicle ids (``vehicle_id``) are the
scenario's.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Mapping, Union

from gcs.autopilot import FlightMode
from gcs.listeners import News
from planner.rendezvous import PlanReason

__all__ = ["UploadPurpose", "UploadMissions", "StartBy", "start_by", "join_by", "completes_on_upload", "StartMissions",
           "ChangeSpeed", "SetSpeedup", "Announce", "Finish", "Action", "UploadsDone", "MissionsStarted", "SpeedChanged",
           "Outcome", "ReplanRequest"]


class UploadPurpose(enum.Enum):
    STRIKE = "strike"  # a strike plan's missions (and the dropped vehicles' way to the region)
    SURVEY = "survey"  # the surveillance lanes (and the standby vehicles' loiter)
    REGION = "region"  # one vehicle sent to hold at the region
    EGRESS = "egress"  # vehicles sent home by their egress paths


@dataclass(frozen=True, eq=False)
class UploadMissions:
    """Upload and verify these missions concurrently (system id -> items)."""

    missions: Mapping[int, tuple]
    purpose: UploadPurpose
    reason: PlanReason | None = None  # the strike plan's reason
    first: bool = False  # the initial missions: every vehicle must take its own
    attempt: int = 1  # the core asks again for the vehicles that did not take theirs (a lossy link)
    t_s: float | None = None  # mission time when asked (the report's record of the upload)


class StartBy(enum.Enum):
    MISSION_START = "MAV_CMD_MISSION_START"
    SET_CURRENT = "MAV_CMD_DO_SET_MISSION_CURRENT"  # flying AUTO already: jump to the first item
    #: an autopilot that keeps its current index across uploads, not in AUTO: first item, then start
    SET_CURRENT_AND_START = "MAV_CMD_DO_SET_MISSION_CURRENT + MAV_CMD_MISSION_START"


def completes_on_upload(s, items: int | None) -> bool:
    """Whether a vehicle (its :class:`gcs.fleet_snapshot.VehicleSnapshot`) flying AUTO completes
    its mission on taking a new one of ``items`` plan items: its autopilot keeps the current
    index across uploads (ArduPilot) and that index, as last reported, is at or past the new
    mission's last item (one more may have been reached while the mission uploaded). ArduPlane
    then ends the mission and switches to RTL ("Mission complete, changing mode to RTL"), and a
    DO_SET_MISSION_CURRENT alone leaves it there: such a vehicle is set, then started again."""
    return (s is not None and s.keeps_index_on_upload and items is not None and s.mission_seq is not None
            and s.mission_seq >= items - 1)


def _flying_it(s, items: int | None) -> bool:
    return (s is not None and s.mode == FlightMode.AUTO and s.mission_active is not False
            and not completes_on_upload(s, items))


def start_by(s, all_of_them: bool, items: int | None = None) -> StartBy | None:
    """How a vehicle (its :class:`gcs.fleet_snapshot.VehicleSnapshot`) begins a new mission (of
    ``items`` plan items, where known) at its first item. One flying AUTO switches to a new
    mission on acceptance, at the first item, unless its autopilot keeps the current index (then
    it is set); one that is not flying it (holding, mission complete, or completing it on
    acceptance: :func:`completes_on_upload`) is started; ``all_of_them``: the initial start,
    every vehicle begins. None: nothing to do."""
    keeps = s is not None and s.keeps_index_on_upload
    if _flying_it(s, items):
        return StartBy.SET_CURRENT if keeps or all_of_them else None
    if all_of_them or (s is not None and (s.mission_active is False or completes_on_upload(s, items))):
        return StartBy.SET_CURRENT_AND_START if keeps else StartBy.MISSION_START
    return None


def join_by(s, items: int | None = None) -> StartBy:
    """How a vehicle begins a new mission (of ``items`` plan items) past its first item: flying
    AUTO, that item is set current; otherwise (or completing its mission on acceptance) it is
    set, then the mission started."""
    return StartBy.SET_CURRENT if _flying_it(s, items) else StartBy.SET_CURRENT_AND_START


@dataclass(frozen=True)
class StartMissions:
    """Begin each vehicle's mission at its first item (system id, how); ``mission_zero``: that
    instant is the mission clock's zero."""

    starts: tuple[tuple[int, StartBy], ...]
    mission_zero: bool = False
    attempt: int = 1  # asked again for the vehicles that did not answer (a lossy link)
    #: (system id, plan seq) of a vehicle that begins past its first item (it passed the leading
    #: waypoints while its mission uploaded); the others begin at item 0
    at: tuple[tuple[int, int], ...] = ()

    @property
    def sysids(self) -> tuple[int, ...]:
        return tuple(s for s, _ in self.starts)

    def seq_of(self, sysid: int) -> int:
        """The plan seq this vehicle's mission begins at."""
        return dict(self.at).get(sysid, 0)


@dataclass(frozen=True)
class ChangeSpeed:
    sysid: int
    airspeed_mps: float


@dataclass(frozen=True)
class SetSpeedup:
    """SIM_SPEEDUP on every live vehicle (simulators; 0 pauses; others ignore it)."""

    speedup: float


@dataclass(frozen=True, eq=False)
class Announce:
    news: News


@dataclass(frozen=True)
class Finish:
    succeeded: bool
    why: str


Action = Union[UploadMissions, StartMissions, ChangeSpeed, SetSpeedup, Announce, Finish]


@dataclass(frozen=True, eq=False)
class UploadTaken:
    """One vehicle of an :class:`UploadMissions` has accepted its mission (its MISSION_ACK; the
    read back still to come) while the others' uploads go on (a driver may say so;
    :class:`UploadsDone`, with what was verified, follows once all have finished). A re-planned
    strike mission is begun at once: on a lossy link neither its read back nor another vehicle's
    slow upload may hold the vehicle on its old mission."""

    request: UploadMissions
    sysid: int


@dataclass(frozen=True, eq=False)
class UploadsDone:
    """What came of an :class:`UploadMissions`: ``failed`` maps system id -> reason."""

    request: UploadMissions
    failed: Mapping[int, str] = field(default_factory=dict)
    elapsed_ms: float = 0.0

    @property
    def took(self) -> tuple[int, ...]:
        return tuple(s for s in self.request.missions if s not in self.failed)


@dataclass(frozen=True, eq=False)
class MissionsStarted:
    request: StartMissions
    failed: Mapping[int, str] = field(default_factory=dict)
    start_uncertainty_s: float = 0.0  # vehicle seconds: a zero estimated from the command's round trip


@dataclass(frozen=True)
class SpeedChanged:
    sysid: int
    ok: bool
    airspeed_mps: float | None = None  # the speed commanded


Outcome = Union[UploadsDone, MissionsStarted, SpeedChanged]


@dataclass(frozen=True)
class ReplanRequest:
    """A reason to plan the strike again, kept until the core acts on it."""

    reason: PlanReason
    vehicle_id: int | None = None
    fault_t_s: float | None = None  # mission time of the fault (the vehicle's own stamp)
