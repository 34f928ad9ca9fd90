"""Boustrophedon passes and route of one strip (thesis Sec. 4.2, Fig. 4.2, eq. 4.4).

Stages 3 and 4 of the lane geometry of :mod:`planner.lanes`, in the region's aligned frame
(:mod:`planner.lanes_frame`), on a strip of :mod:`planner.lanes_division`:

3. *Generate* (:func:`generate_passes`): pass k of a strip lies at y = y_min + (k + 1/2) * SR
   (the last one clamped to y_max - SR/2 when the width is not a multiple of SR), and spans the
   along-track extent of the strip inside the swath band [y_k - SR/2, y_k + SR/2] (shapely
   clipping), so the footprint of width SR around the passes covers the strip.  For a rectangle
   this is the sweep line clipped to the strip; for slanted edges a pass may run past the edge by
   at most SR/2 * cot(edge angle), which is what makes the footprints cover the corners.
4. *Order / choose* (:func:`order_passes`, :func:`plan_lanes`): the passes are joined into a
   boustrophedon route (alternate directions, straight connectors across the width, the thesis's
   lawnmower of Fig. 4.2); of the four start corners, the one of least route length (plus
   distance from an optional entry point) is chosen.

The flown route of a rectangle strip is n * LRA_i + (n - 1) * SR_i with n = WRA / SR_i passes,
i.e. eq. 4.4 minus one pass spacing.

Deviation: for non-convex regions a pass line may meet the strip in several pieces; the route
visits them in sweep order with straight connectors (which may cross outside the region); a cell
decomposition (Fields2Cover's boustrophedon decomposition) is not attempted.

Examples
--------
>>> pass_offsets_km(0.0, 0.25, 0.1).round(6).tolist()  # the last pass clamped to y_max - SR/2
[0.05, 0.15, 0.2]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from planner import overlay
from planner.lanes_division import Strip
from planner.lanes_frame import LaneFrame

__all__ = [
    "LanePlan",
    "pass_offsets_km",
    "generate_passes",
    "order_passes",
    "plan_lanes",
    "route_length_km",
]

_REL_EPS = 1e-9
MAX_PASSES = 200_000  # guard against absurd sensor-range / region ratios


def pass_offsets_km(y_lo_km: float, y_hi_km: float, sensor_range_km: float) -> np.ndarray:
    """Across-track pass positions: y_lo + (k + 1/2) SR, the last clamped to y_hi - SR/2."""
    if not sensor_range_km > 0:
        raise ValueError(f"sensor range must be > 0 km, got {sensor_range_km}")
    width = y_hi_km - y_lo_km
    if width < sensor_range_km * (1 - _REL_EPS):
        raise ValueError(
            f"region too small for one lane: width {width:.6g} km < sensor range {sensor_range_km:.6g} km"
        )
    n = max(1, math.ceil(width / sensor_range_km - _REL_EPS))
    if n > MAX_PASSES:
        raise ValueError(f"too many passes ({n}) for width {width:.6g} km and sensor range {sensor_range_km:.6g} km")
    y = y_lo_km + (np.arange(n) + 0.5) * sensor_range_km
    y[-1] = min(y[-1], y_hi_km - 0.5 * sensor_range_km)
    return y


def generate_passes(strip_aligned, sensor_range_km: float) -> np.ndarray:
    """(M, 2, 2) pass segments [[x_a, y], [x_b, y]] (x_a <= x_b) in the aligned frame, sorted by (y, x).

    Each pass spans the along-track extent of the strip inside its swath band (see module doc).
    """
    if strip_aligned.is_empty or strip_aligned.area <= 0:
        return np.zeros((0, 2, 2))
    x0, y0, x1, y1 = strip_aligned.bounds
    ys = pass_offsets_km(y0, y1, sensor_range_km)
    h = 0.5 * sensor_range_km
    bands = shapely.box(x0 - 1.0, ys - h, x1 + 1.0, ys + h)
    pieces = overlay.intersection(strip_aligned, bands)
    parts, idx = shapely.get_parts(pieces, return_index=True)
    keep = shapely.area(parts) > 1e-12 * sensor_range_km * max(x1 - x0, sensor_range_km)
    parts, idx = parts[keep], idx[keep]
    if parts.size == 0:
        return np.zeros((0, 2, 2))
    b = shapely.bounds(parts)
    segs = np.empty((parts.size, 2, 2))
    segs[:, 0, 0], segs[:, 1, 0] = b[:, 0], b[:, 2]
    segs[:, 0, 1] = segs[:, 1, 1] = ys[idx]
    order = np.lexsort((segs[:, 0, 0], segs[:, 0, 1]))
    return segs[order]


def order_passes(passes: np.ndarray, *, from_top: bool = False, first_reverse: bool = False) -> np.ndarray:
    """Boustrophedon order of passes sorted by (y, x): alternate direction per pass row.

    Returns (2M, 2) waypoints.  ``from_top`` starts at the largest y, ``first_reverse`` flies the
    first row towards -x.
    """
    passes = np.asarray(passes, dtype=float)
    if passes.ndim != 3 or passes.shape[1:] != (2, 2):
        raise ValueError(f"order_passes: expected (M, 2, 2) passes, got {passes.shape}")
    if passes.shape[0] == 0:
        return np.zeros((0, 2))
    ys = passes[:, 0, 1]
    rows = np.unique(ys)
    if from_top:
        rows = rows[::-1]
    out = []
    for r, y in enumerate(rows):
        row = passes[ys == y]
        rev = (r % 2 == 1) != first_reverse
        row = row[::-1, ::-1] if rev else row
        out.append(row.reshape(-1, 2))
    return np.vstack(out)


def route_length_km(waypoints_km: np.ndarray) -> float:
    """Length of the polyline through the waypoints (km)."""
    w = np.asarray(waypoints_km, dtype=float)
    if w.shape[0] < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(w, axis=0).T)))


@dataclass(frozen=True)
class LanePlan:
    """A strip's lanes: ``passes_km`` (M, 2, 2) in flying order, ``waypoints_km`` (2M, 2), both in the
    local east-north km frame; ``length_km`` is the route length including the connectors."""

    passes_km: np.ndarray
    waypoints_km: np.ndarray
    length_km: float
    sensor_range_km: float


def plan_lanes(strip: Strip, sensor_range_km: float, frame: LaneFrame, *, entry_km=None) -> LanePlan:
    """Generate, order and choose the boustrophedon route of one strip (see module doc)."""
    passes = generate_passes(strip.aligned, sensor_range_km)
    if passes.shape[0] == 0:
        empty = np.zeros((0, 2))
        return LanePlan(np.zeros((0, 2, 2)), empty, 0.0, float(sensor_range_km))
    entry = None if entry_km is None else frame.to_aligned(np.asarray(entry_km, dtype=float).reshape(1, 2))[0]
    best = None
    for from_top in (False, True):
        for first_reverse in (False, True):
            w = order_passes(passes, from_top=from_top, first_reverse=first_reverse)
            score = route_length_km(w)
            if entry is not None:
                score += float(np.hypot(*(w[0] - entry)))
            if best is None or score < best[0] - 1e-12:
                best = (score, w)
    w_aligned = best[1]
    w = frame.from_aligned(w_aligned)
    return LanePlan(
        passes_km=w.reshape(-1, 2, 2),
        waypoints_km=w,
        length_km=route_length_km(w_aligned),
        sensor_range_km=float(sensor_range_km),
    )
