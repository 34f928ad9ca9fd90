"""MAVLink wire vocabulary shared by a GCS and a vehicle: the mission item, message signing; no I/O.

Knows nothing of ``gcs``, ``planner`` or ``mavlink_sim``: both sides of the mission protocol
import the same :class:`MissionItem` from here.

Modules: mission_item (the frozen :class:`MissionItem`, its validation, and its conversions
to and from MISSION_ITEM_INT and the legacy MISSION_ITEM; the global frames); signing
(:class:`mavwire.signing.MessageSigning`: MAVLink 2 signatures checked before any stream
timestamp is recorded, timestamps from the clock, every rejection counted); threat_report (a pop-up threat as a
STATUSTEXT of a fixed form: :func:`format_threat_report`, :func:`parse_threat_report`); param_id (a
parameter's name in ``param_id``: cut at the first NUL, :func:`decode_param_id`, :func:`encode_param_id`);
faults (:class:`mavwire.faults.FaultKind`, actuator or sensor, and :class:`mavwire.faults.FaultSource`,
reported or detected: the one fault vocabulary of the GCS and the simulated vehicles).
"""

from mavwire.mission_item import (FRAME_FLOAT_TO_INT, FRAME_INT_TO_FLOAT, GLOBAL_FRAMES, LAT_LIMIT_DEGE7,
                                  LON_LIMIT_DEGE7, MissionItem)

__all__ = ["MissionItem", "GLOBAL_FRAMES", "FRAME_INT_TO_FLOAT", "FRAME_FLOAT_TO_INT", "LAT_LIMIT_DEGE7",
           "LON_LIMIT_DEGE7"]
