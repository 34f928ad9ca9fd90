"""The region's length-aligned frame for the surveillance lanes (thesis Sec. 4.2, Figs. 4.3, 4.4).

Stage 1 (*frame*) of the lane geometry of :mod:`planner.lanes`.  The thesis divides its 60 km x
10 km border rectangle along its length; for any polygon region the length is taken as the
orientation of the region's minimum rotated rectangle's longest side (:func:`lane_frame`).  The
region is rotated into a frame where that axis is +x ("length") and y is the width; all the lane
work happens in that frame (:class:`LaneFrame`), and results are rotated back to the local
east-north km frame.  :func:`as_region` is the one check of a region's input (a shapely polygon or
a (K, 2) vertex array, km).

Examples
--------
>>> from shapely.geometry import box
>>> lane_frame(box(0, 0, 10, 60)).angle_rad == -1.5707963267948966  # tall: length along north
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

__all__ = ["LaneFrame", "as_region", "lane_frame"]


def as_region(region) -> Polygon | MultiPolygon:
    """A valid polygon region (km) from a shapely polygon or a (K, 2) array of vertices."""
    if isinstance(region, (Polygon, MultiPolygon)):
        poly = region
    else:
        pts = np.asarray(region, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 3:
            raise ValueError(f"region: expected a shapely Polygon or a (K, 2) array with K >= 3, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("region: vertices must be finite numbers")
        poly = Polygon(pts)
    if poly.is_empty or not poly.is_valid:
        raise ValueError(f"region: not a valid simple polygon ({shapely.is_valid_reason(poly)})")
    if not poly.area > 0:
        raise ValueError("region: polygon has zero area")
    return poly


@dataclass(frozen=True)
class LaneFrame:
    """Rotation between the local east-north km frame and the region's length-aligned frame.

    ``angle_rad`` is the direction of the region's length (long axis), counter-clockwise from east,
    in [-pi/2, pi/2).  Aligned coordinates: x along the length, y across (the width).
    """

    angle_rad: float

    def _rot(self, angle: float) -> np.ndarray:
        c, s = math.cos(angle), math.sin(angle)
        return np.array([[c, -s], [s, c]])

    def to_aligned(self, pts_km: np.ndarray) -> np.ndarray:
        pts = np.asarray(pts_km, dtype=float)
        if self.angle_rad == 0.0:
            return pts.copy()
        return pts @ self._rot(-self.angle_rad).T

    def from_aligned(self, pts_km: np.ndarray) -> np.ndarray:
        pts = np.asarray(pts_km, dtype=float)
        if self.angle_rad == 0.0:
            return pts.copy()
        return pts @ self._rot(self.angle_rad).T

    def geom_to_aligned(self, geom):
        if self.angle_rad == 0.0:
            return geom
        return shapely.transform(geom, self.to_aligned)

    def geom_from_aligned(self, geom):
        if self.angle_rad == 0.0:
            return geom
        return shapely.transform(geom, self.from_aligned)


def lane_frame(region) -> LaneFrame:
    """The length-aligned frame of a region: its minimum rotated rectangle's longest side."""
    poly = as_region(region)
    mrr = poly.minimum_rotated_rectangle
    ring = np.asarray(mrr.exterior.coords)[:5]
    edges = np.diff(ring, axis=0)
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    # Longest side; among (near) equal sides the first, so a square keeps a stable axis.
    k = int(np.flatnonzero(lengths >= lengths.max() * (1 - 1e-12))[0])
    angle = math.atan2(edges[k, 1], edges[k, 0])
    # Fold into [-pi/2, pi/2): a direction and its reverse are the same axis.
    if angle >= math.pi / 2:
        angle -= math.pi
    elif angle < -math.pi / 2:
        angle += math.pi
    if abs(angle) < 1e-15:
        angle = 0.0
    return LaneFrame(angle_rad=float(angle))
