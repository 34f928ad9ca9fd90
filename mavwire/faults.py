"""Vehicle faults as the GCS and the vehicles name them: what a fault degrades, how it became known.

:class:`FaultKind`: ``ACTUATOR``, a loss of effectiveness k (v_max = k x nominal v_max,
thesis 3.4.2; a simulated vehicle takes it as SIM_ENGINE_MUL and reports AIRSPEED_MAX) or
``SENSOR``, a sensor-range multiplier m (SIM_SENSOR_MUL, reported as SENSOR_RANGE).
:class:`FaultSource`: ``REPORTED`` (the vehicle's parameters said so) or ``DETECTED`` (the GCS
found it in the vehicle's telemetry, :mod:`gcs.fault_detector`).

Both are string enums: each member equals its value as a string, so scenario files, reports
and ``--fault`` specs keep writing and reading "actuator", "sensor", "reported", "detected".
Knows nothing of ``gcs``, ``planner`` or ``mavlink_sim``; no I/O.
"""

from __future__ import annotations

import enum

__all__ = ["FaultKind", "FaultSource"]


class FaultKind(enum.StrEnum):
    """What a fault degrades (equal to its name as a string: "actuator", "sensor")."""

    ACTUATOR = "actuator"  # value: loss-of-effectiveness coefficient k in (0, 1]
    SENSOR = "sensor"  # value: sensor-range multiplier m


class FaultSource(enum.StrEnum):
    """How the GCS came to know a fault (equal to its name as a string)."""

    REPORTED = "reported"  # the vehicle's own parameters (AIRSPEED_MAX, SENSOR_RANGE)
    DETECTED = "detected"  # found in its telemetry (the vehicle announced nothing)
