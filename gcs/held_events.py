"""Telemetry events held until the vehicle stamps them with their instant and position.

The convention (mavlink_sim follows it: :func:`mavlink_sim.telemetry.event_tail`): a vehicle sends each
MISSION_ITEM_REACHED, fault PARAM_VALUE and STATUSTEXT immediately followed by a SYSTEM_TIME
whose ``time_boot_ms`` is the event's simulated instant and a GLOBAL_POSITION_INT stamped at
that instant. The events of such a group (:data:`EVENT_GROUP`) are held until that pair arrives
and carry its time and position. If another message comes first (a vehicle that does not
follow the convention), or the hold time passes, they are released with the latest known time
and position.

:class:`HeldEvents` is one vehicle's held group; :class:`gcs.telemetry.TelemetryStore` keeps
one per vehicle and says when a message stamps, releases or adds to it. Pure, on the GCS clock
the store is given.
"""

from __future__ import annotations

__all__ = ["EVENT_GROUP", "STAMP_PAIR", "HeldEvents"]

#: messages a vehicle may send inside one event group, before the SYSTEM_TIME that stamps it
#: (mavlink_sim reports a fault as PARAM_VALUEs, STATUSTEXT and the SYS_STATUS with its health bits)
EVENT_GROUP = ("MISSION_ITEM_REACHED", "PARAM_VALUE", "STATUSTEXT", "SYS_STATUS")
#: the messages that stamp a group: its instant, then its position
STAMP_PAIR = ("SYSTEM_TIME", "GLOBAL_POSITION_INT")


class HeldEvents:
    """The events of one vehicle not released yet, as (event class, its fields but the stamp)."""

    def __init__(self):
        self.events: list[tuple[type, dict]] = []
        self.time_boot_s: float | None = None  # the group's instant, once its SYSTEM_TIME came
        self.since_s = 0.0  # GCS clock of the first event held

    def __bool__(self) -> bool:
        return bool(self.events)

    def hold(self, cls: type, now: float, **fields) -> None:
        if not self.events:
            self.since_s = now
            self.time_boot_s = None
        self.events.append((cls, dict(fields, at_s=now)))

    def stamp(self, time_boot_s: float) -> None:
        """A stamping message: the group's instant is its time, unless one came before."""
        if self.events and self.time_boot_s is None:
            self.time_boot_s = time_boot_s

    def released_by(self, kind: str) -> bool:
        """Does a message of type ``kind`` release the group? Any but the stamping pair and,
        before the group is stamped, another of its kinds (a vehicle that broke the convention)."""
        return bool(self.events) and kind not in STAMP_PAIR and not (
            kind in EVENT_GROUP and self.time_boot_s is None)

    def overdue(self, now: float, hold_s: float) -> bool:
        return bool(self.events) and now - self.since_s >= hold_s

    def release(self, latest_time_boot_s: float | None, position) -> list:
        """The events, stamped with the group's instant (else ``latest_time_boot_s``, and
        ``stamped=False`` for an event class that has that field) and ``position``."""
        stamped = self.time_boot_s is not None
        t = self.time_boot_s if stamped else latest_time_boot_s

        def says_unstamped(cls) -> dict:
            return {} if stamped or "stamped" not in getattr(cls, "__dataclass_fields__", {}) else {"stamped": False}

        out = [cls(**fields, time_boot_s=t, position=position, **says_unstamped(cls)) for cls, fields in self.events]
        self.events = []
        self.time_boot_s = None
        return out
