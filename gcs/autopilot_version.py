"""What an autopilot says it is: AUTOPILOT_VERSION's firmware version and capability bits.

HEARTBEAT.autopilot chooses the autopilot's profile (:mod:`gcs.autopilot`); AUTOPILOT_VERSION
(message 148) says which firmware it runs and what of MAVLink it implements. The GCS asks for
it when a vehicle is discovered, with MAV_CMD_REQUEST_MESSAGE param1 = 148 (ArduPilot's
``GCS_MAVLINK::handle_command_request_message``, PX4's ``MavlinkReceiver``; the simulator
answers as ArduPlane), or, where that command is not supported, with the older
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES param1 = 1. A vehicle that never answers is flown on
its HEARTBEAT alone.

- ``flight_sw_version``: major << 24 | minor << 16 | patch << 8 | FIRMWARE_VERSION_TYPE, the
  encoding ArduPilot (``AP_FWVersion``) and PX4 (``px4_firmware_version``) both use;
  :attr:`AutopilotVersion.version_text` writes it as "4.5.7" (official) or "4.7.0-dev".
- ``capabilities``: MAV_PROTOCOL_CAPABILITY bits. The ones the GCS depends on are checked
  against what it does (:func:`capability_notes`): its mission transfers send MISSION_ITEM_INT
  (MISSION_INT), its parameter decoding follows the profile's encoding (PARAM_ENCODE_BYTEWISE /
  PARAM_ENCODE_C_CAST), and signing needs MAVLink 2 (MAVLINK2). A bit not announced is said,
  once per vehicle; nothing is refused on it (an autopilot may do more than it announces).

Pure: the request and the wait are :meth:`gcs.vehicle_client.GcsClient.autopilot_version`.
"""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.autopilot import AutopilotProfile

__all__ = ["AutopilotVersion", "REQUEST_WAIT_S", "capability_notes", "describe"]

REQUEST_WAIT_S = 3.0  # wall: how long the GCS waits for an answer it has asked for (then flies without)

_TYPES = ((mavlink.FIRMWARE_VERSION_TYPE_OFFICIAL, ""), (mavlink.FIRMWARE_VERSION_TYPE_RC, "rc"),
          (mavlink.FIRMWARE_VERSION_TYPE_BETA, "beta"), (mavlink.FIRMWARE_VERSION_TYPE_ALPHA, "alpha"),
          (mavlink.FIRMWARE_VERSION_TYPE_DEV, "dev"))


@dataclass(frozen=True)
class AutopilotVersion:
    """One vehicle's AUTOPILOT_VERSION, as far as the GCS uses it."""

    flight_sw_version: int
    capabilities: int
    uid: int = 0

    @classmethod
    def from_message(cls, msg) -> "AutopilotVersion":
        return cls(flight_sw_version=int(msg.flight_sw_version), capabilities=int(msg.capabilities),
                   uid=int(getattr(msg, "uid", 0)))

    @property
    def version(self) -> tuple[int, int, int]:
        v = self.flight_sw_version
        return (v >> 24) & 0xFF, (v >> 16) & 0xFF, (v >> 8) & 0xFF

    @property
    def release_type(self) -> str:
        """"" for an official release, else "rc", "beta", "alpha" or "dev" (the nearest type below)."""
        t = self.flight_sw_version & 0xFF
        return next(name for value, name in _TYPES if t >= value)

    @property
    def version_text(self) -> str:
        """"4.5.7", "4.7.0-dev"; "" when the autopilot fills in no version (0)."""
        if self.flight_sw_version == 0:
            return ""
        text = ".".join(str(n) for n in self.version)
        return f"{text}-{self.release_type}" if self.release_type else text

    def supports(self, capability: int) -> bool:
        """Is MAV_PROTOCOL_CAPABILITY bit ``capability`` announced?"""
        return bool(self.capabilities & capability)


def describe(profile: AutopilotProfile, version: AutopilotVersion | None) -> str:
    """"ArduPlane 4.7.0-dev", "PX4 1.15.4"; the profile's name alone without an answer."""
    if version is None:
        return f"{profile.name} (no AUTOPILOT_VERSION)"
    return f"{profile.name} {version.version_text}".rstrip()


def capability_notes(profile: AutopilotProfile, version: AutopilotVersion, *, signing: bool = False) -> list[str]:
    """What the GCS does that the announced capabilities do not cover (empty: nothing)."""
    C = mavlink
    notes = []
    if not version.supports(C.MAV_PROTOCOL_CAPABILITY_MISSION_INT):
        notes.append("it does not announce MISSION_INT, and missions are sent as MISSION_ITEM_INT")
    bytewise = version.supports(C.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE)
    c_cast = version.supports(C.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST)
    if (bytewise or c_cast) and bytewise != profile.params_bytewise:
        said = "byte-wise" if bytewise else "C-cast"
        read = "byte-wise" if profile.params_bytewise else "C-cast"
        notes.append(f"it announces {said} parameter values, and {profile.name}'s are read {read}")
    if signing and not version.supports(C.MAV_PROTOCOL_CAPABILITY_MAVLINK2):
        notes.append("it does not announce MAVLink 2, which signing needs")
    return notes
