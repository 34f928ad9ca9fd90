"""Who may talk to and change a simulated vehicle: ArduPilot's SYSID_MYGCS / SYSID_ENFORCE, plus two rules.

Without MAVLink 2 signing (https://mavlink.io/en/guide/message_signing.html) anyone who can
reach a vehicle's port can command it.  ArduPilot (``GCS_MAVLINK::accept_packet``,
``libraries/GCS_MAVLink/GCS_Common.cpp``, called for every packet before it is handled) accepts
a packet from its own system (its other components), from ``SYSID_MYGCS`` (255 by default), a
RADIO / RADIO_STATUS from anyone, and, while ``SYSID_ENFORCE`` is 0 -- its default --
everything else too; with ``SYSID_ENFORCE = 1`` it drops every other packet, reads included.
(ArduPilot 4.7 renames them MAV_GCS_SYSID and MAV_OPTIONS bit 0.)  The simulator has both
parameters (:mod:`mavlink_sim.params`) with these meanings and defaults, read at every message,
so a GCS sets them by PARAM_SET as on ArduPlane: MAVSDK's default system id 245 flies a vehicle
as it flies an ArduPlane, and a vehicle with ``SYSID_ENFORCE = 1`` listens only to its GCS.

Broadcast messages (target system 0) are processed by every vehicle under MAVLink routing, so
one broadcast MISSION_CLEAR_ALL -- or a MISSION_COUNT frame of all zero bytes, which decodes as
"count 0 for system 0" -- clears every ArduPilot on the link.  The simulator is stricter there,
where the protocol leaves room and no GCS is hindered (a GCS always names the vehicle it talks
to), whatever SYSID_ENFORCE says:

- A *write* (:data:`WRITES`: the mission upload and clear, MISSION_SET_CURRENT, PARAM_SET,
  COMMAND_LONG / COMMAND_INT, SET_MODE) must name its vehicle: a broadcast write
  (``target_system`` 0) is refused.  (One addressed to another system is the vehicle's to
  ignore, as before.)
- A write from system id 0 (not a valid source) is refused.

A third party that claims the GCS's system id and names the vehicle is obeyed: only signing
stops it.  Sans-I/O; the parameters are read from the mapping given (the vehicle's table).
"""

from __future__ import annotations

import enum
from typing import Mapping

__all__ = ["WRITES", "GCS_SYSID", "ENFORCE_DEFAULT", "Refusal", "SenderPolicy"]

GCS_SYSID = 255  # ArduPilot's SYSID_MYGCS default
ENFORCE_DEFAULT = 0  # ArduPilot's SYSID_ENFORCE default: any system is accepted

#: message types that change the vehicle's mission, mode, parameters or the simulation
WRITES = frozenset({"MISSION_COUNT", "MISSION_ITEM", "MISSION_ITEM_INT", "MISSION_CLEAR_ALL",
                    "MISSION_SET_CURRENT", "PARAM_SET", "COMMAND_LONG", "COMMAND_INT", "SET_MODE"})
#: accepted from anyone even with SYSID_ENFORCE = 1 (accept_packet: a radio's own reports)
_ALWAYS = frozenset({"RADIO", "RADIO_STATUS"})


class Refusal(enum.Enum):
    NOT_GCS = "not_gcs"  # SYSID_ENFORCE = 1 and not from SYSID_MYGCS (or this system); a write from system 0
    NOT_ADDRESSED = "not_addressed"  # a write that does not name this vehicle (broadcast)


class SenderPolicy:
    """The rule for vehicle ``own_sysid`` (see the module doc); ``params``: where SYSID_MYGCS and
    SYSID_ENFORCE are read at each message (None: ArduPilot's defaults, 255 and 0)."""

    def __init__(self, own_sysid: int, params: Mapping[str, float] | None = None):
        self.own_sysid = own_sysid
        self.params = params

    def __repr__(self) -> str:
        return f"SenderPolicy(own_sysid={self.own_sysid}, my_gcs={self.my_gcs}, enforce={self.enforce})"

    @property
    def my_gcs(self) -> int:
        return GCS_SYSID if self.params is None else int(self.params.get("SYSID_MYGCS", GCS_SYSID))

    @property
    def enforce(self) -> bool:
        return self.params is not None and bool(self.params.get("SYSID_ENFORCE", ENFORCE_DEFAULT))

    def refusal(self, msg) -> Refusal | None:
        """Why ``msg`` (a decoded pymavlink message) must not be handled; None when it may."""
        kind, src = msg.get_type(), msg.get_srcSystem()
        if (self.enforce and src not in (self.own_sysid, self.my_gcs) and kind not in _ALWAYS):
            return Refusal.NOT_GCS
        if kind not in WRITES:
            return None
        if src == 0:
            return Refusal.NOT_GCS
        if getattr(msg, "target_system", self.own_sysid) == 0:
            return Refusal.NOT_ADDRESSED
        return None
