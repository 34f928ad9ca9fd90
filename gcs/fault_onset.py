"""When a loss of effectiveness began to limit a vehicle, from its airspeed history (issue 12).

The dating step of :mod:`gcs.fault_detector`: the deficit against the rate-limited response
v_pred (the command reached at a_max) is traced back from the change point the GLR found to the
first sample t_b of its run above the onset tolerance; slowing at a_max puts the fault at
t_b - deficit_b / a_max (not before the last sample without a deficit). A fault struck below
the speed flown is dated when it first limited the vehicle: nothing in the telemetry can tell
earlier.
"""

from __future__ import annotations

import numpy as np

__all__ = ["fault_onset"]


def fault_onset(history, t_change: float, accel_max_mps2: float,
                tol_mps: float) -> tuple[float, tuple[float, float]]:
    """The instant the deficit began and its bounds; ``history``: rows (t_s, V, v_pred), in time order."""
    a_max, tol = accel_max_mps2, tol_mps
    h = np.array(history)
    h = h[h[:, 0] <= t_change]
    deficit = h[:, 2] - h[:, 1]
    ok = np.flatnonzero(deficit <= tol)
    b = int(ok[-1]) + 1 if len(ok) else 0  # the run of deficits that ends at the change starts here
    if b >= len(h):
        return t_change, (t_change, t_change)
    t_b = float(h[b, 0])
    extrapolated = t_b - deficit[b] / a_max
    earliest = float(h[b - 1, 0]) - tol / a_max if b > 0 else extrapolated
    t_fault = min(max(extrapolated, earliest), t_b)
    return float(t_fault), (float(min(earliest, t_fault)), t_b)
