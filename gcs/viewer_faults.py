"""What the panel's fault controls may send: a pure check of one request against the vehicle.

The panel asks :func:`check_request` before it calls the GCS, and shows the answer's message:

- an actuator fault k (loss of effectiveness, v_max = k * nominal v_max, thesis 3.4.2) and a
  sensor fault m (sensor range = m * nominal) must lie in (0, 1]; anything else is *rejected*
  (never clamped: k = 1.7 is not a repair);
- an actuator fault with k * nominal v_max below v_min is sent with a *warning*: the vehicle
  cannot fly slower than v_min, so it will fly at v_min with no speed range left;
- a request equal to what the vehicle already has is *not sent*, and says so ("no change");
- a repair (k = 1 and m = 1) is its own request (:data:`REPAIR`); a vehicle with neither fault
  has "no change".

The kinds are :class:`mavwire.faults.FaultKind`, the GCS's and the simulated vehicles' one
vocabulary; the repair is a request, not a kind of fault.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from mavwire.faults import FaultKind

__all__ = ["FaultKind", "Repair", "REPAIR", "Request", "Verdict", "FaultTarget", "FaultCheck", "check_request",
           "SAME_TOLERANCE"]

#: two multipliers closer than this are the same (the panel shows three decimals)
SAME_TOLERANCE = 5e-4


class Repair(enum.Enum):
    """The panel's third request besides a fault of a :class:`~mavwire.faults.FaultKind`
    (actuator k: SIM_ENGINE_MUL, sensor m: SIM_SENSOR_MUL): both back to 1. Not a fault kind."""

    BOTH = "repair"


REPAIR = Repair.BOTH
#: what the panel may ask for: a fault of a kind, or the repair
Request = FaultKind | Repair


class Verdict(enum.Enum):
    SEND = "send"
    WARN = "warn"  # sent, with a warning
    NO_CHANGE = "no change"  # not sent: the vehicle already has it
    REJECT = "reject"  # not sent: invalid


@dataclass(frozen=True)
class FaultTarget:
    """The vehicle a request is for, as the panel last saw it (None: not known)."""

    id: int
    v_min_mps: float | None = None
    v_max_nominal_mps: float | None = None
    k: float | None = None  # current actuator effectiveness (1: healthy)
    sensor_mul: float | None = None  # current sensor range multiplier (1: healthy)


@dataclass(frozen=True)
class FaultCheck:
    verdict: Verdict
    kind: Request
    vehicle_id: int
    value: float | None  # the multiplier to send (None for a repair: both to 1)
    message: str

    @property
    def send(self) -> bool:
        return self.verdict in (Verdict.SEND, Verdict.WARN)


def _same(a: float | None, b: float) -> bool:
    return a is not None and abs(a - b) < SAME_TOLERANCE


def check_request(kind: Request, value: float | None, target: FaultTarget) -> FaultCheck:
    """Whether (and what) to send for ``kind`` with multiplier ``value`` to ``target``."""
    uav = f"UAV{target.id}"
    if kind is REPAIR:
        if _same(target.k, 1.0) and _same(target.sensor_mul, 1.0):
            return FaultCheck(Verdict.NO_CHANGE, kind, target.id, None, f"{uav} has no fault: no change")
        return FaultCheck(Verdict.SEND, kind, target.id, None, f"{uav}: repair requested (k = 1, sensor x1)")
    name = "k" if kind is FaultKind.ACTUATOR else "m"
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        x = math.nan
    if not (math.isfinite(x) and 0.0 < x <= 1.0):
        shown = "nothing" if value is None else f"{value}"
        why = " (a repair is its own button)" if math.isfinite(x) and x > 1.0 else ""
        return FaultCheck(Verdict.REJECT, kind, target.id, None,
                          f"{uav}: {name} = {shown} rejected: {name} must be in (0, 1]{why}")
    current = target.k if kind is FaultKind.ACTUATOR else target.sensor_mul
    if _same(current, x):
        return FaultCheck(Verdict.NO_CHANGE, kind, target.id, x, f"{uav} already has {name} = {x:.3f}: no change")
    if kind is FaultKind.SENSOR:
        return FaultCheck(Verdict.SEND, kind, target.id, x, f"{uav}: sensor fault requested, m = {x:.3f}")
    msg = f"{uav}: actuator fault requested, k = {x:.3f}"
    vmin, vnom = target.v_min_mps, target.v_max_nominal_mps
    if vmin is not None and vnom is not None and x * vnom < vmin:
        return FaultCheck(Verdict.WARN, kind, target.id, x,
                          f"{msg}; warning: k * v_max = {x * vnom:.0f} m/s is below v_min {vmin:.0f} m/s, "
                          f"so the vehicle can only fly at v_min")
    return FaultCheck(Verdict.SEND, kind, target.id, x, msg)
