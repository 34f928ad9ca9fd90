"""The events the GCS's telemetry reports, one frozen type per kind of news (SPEC 6.2, 7).

:class:`gcs.telemetry.TelemetryStore` returns them from ``update`` / ``poll`` in order of
occurrence, and :class:`gcs.vehicle_client.GcsClient` hands them to its subscribers.  ``at_s``
is always the GCS's monotonic clock when the event was made; ``time_boot_s`` (where present)
is the vehicle's own simulated instant of the event, with the ``position`` stamped at that
instant (the stamping convention is described in :mod:`gcs.telemetry`).  Mission seqs are
*plan* seqs (:mod:`gcs.plan_seq`); ``raw_seq`` keeps the wire value.
"""

from __future__ import annotations

from dataclasses import dataclass

from gcs.vehicle_telemetry import Position, VehicleLimits

__all__ = [
    "VehicleDiscovered",
    "LinkLost",
    "LinkRegained",
    "ParamChanged",
    "LimitsChanged",
    "MissionItemReached",
    "MissionProgress",
    "StatusText",
    "ThreatReported",
    "FlightData",
    "TelemetryEvent",
]


@dataclass(frozen=True)
class VehicleDiscovered:
    sysid: int
    autopilot: int
    vehicle_type: int
    at_s: float


@dataclass(frozen=True)
class LinkLost:
    sysid: int
    silent_s: float
    at_s: float


@dataclass(frozen=True)
class LinkRegained:
    sysid: int
    outage_s: float
    at_s: float


@dataclass(frozen=True)
class ParamChanged:
    sysid: int
    name: str
    value: float
    previous: float | None  # None: first value seen
    time_boot_s: float | None
    position: Position | None
    at_s: float


@dataclass(frozen=True)
class LimitsChanged:
    sysid: int
    limits: VehicleLimits
    previous: VehicleLimits
    time_boot_s: float | None
    position: Position | None
    at_s: float


@dataclass(frozen=True)
class MissionItemReached:
    sysid: int
    seq: int  # plan seq
    raw_seq: int
    time_boot_s: float | None  # the vehicle's simulated instant of arrival
    position: Position | None
    at_s: float
    inferred: bool = False  # told from MISSION_CURRENT (the report was lost): time_boot_s is when that was seen
    stamped: bool = True  # False: its stamp was lost (gcs.held_events): time_boot_s is the latest known before it


@dataclass(frozen=True)
class MissionProgress:
    sysid: int
    seq: int  # plan seq of the current item
    total: int
    mission_state: int
    at_s: float


@dataclass(frozen=True)
class StatusText:
    sysid: int
    severity: int
    text: str
    time_boot_s: float | None
    position: Position | None
    at_s: float


@dataclass(frozen=True)
class ThreatReported:
    """A vehicle's sensor found a threat (a pop-up radar): the STATUSTEXT of
    :mod:`mavwire.threat_report`, with the vehicle's stamp of the instant it found it."""

    sysid: int
    lat_deg: float
    lon_deg: float
    range_m: float  # the threat's exposure range
    xy_km: tuple[float, float] | None  # local east-north km of the threat (None without an origin)
    time_boot_s: float | None
    position: Position | None  # the vehicle's, at that instant
    at_s: float


@dataclass(frozen=True)
class FlightData:
    """One VFR_HUD, with the latest ATTITUDE: what a fault detector reads (:mod:`gcs.fault_detector`)."""

    sysid: int
    time_boot_s: float | None  # the vehicle's latest stamp (VFR_HUD carries none of its own)
    airspeed_mps: float
    groundspeed_mps: float
    throttle_pct: float
    climb_mps: float
    roll_rad: float | None
    yawspeed_rps: float | None
    at_s: float


TelemetryEvent = (VehicleDiscovered | LinkLost | LinkRegained | ParamChanged | LimitsChanged
                  | MissionItemReached | MissionProgress | StatusText | ThreatReported | FlightData)
