"""Division of a region into one strip per UAV (thesis Sec. 4.2-4.3, Figs. 4.3, 4.4, eqs. 4.4/4.5).

Stage 2 (*divide*) of the lane geometry of :mod:`planner.lanes`, in the region's aligned frame
(:mod:`planner.lanes_frame`): cut lines x = const split the region into one strip per vehicle.
``equal`` (:func:`equal_cuts`) gives strips of equal area (equal lengths for a rectangle, as the
thesis's Figs. 4.3, 4.4); ``balanced`` (:func:`balanced_cuts`) sizes them so that every vehicle
finishes at the same time under eqs. 4.4/4.5, in closed form for a rectangle and by bisection
otherwise.

Eq. 4.4, the distance of UAV i's lawnmower path over its strip, D_i = LRA_i * (WRA / SR_i) + WRA,
is generalised to any polygon strip (:func:`strip_distance_km`): D_i = A_i / SR_i + W_i with A_i
the strip's area and W_i its width (across-track extent); for a rectangle A_i = LRA_i * WRA, so it
is eq. 4.4.

Examples
--------
>>> from shapely.geometry import box
>>> equal_cuts(box(0, 0, 60, 10), 3).tolist()
[0.0, 20.0, 40.0, 60.0]
>>> strip_distance_km(20 * 10, 10, 0.1)  # eq. 4.4: 20 * (10 / 0.1) + 10
2010.0
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import shapely
from scipy.optimize import brentq
from shapely.geometry import MultiPolygon, Polygon, box

from planner import overlay
from planner.choices import Choice
from planner.lanes_frame import LaneFrame, as_region, lane_frame

__all__ = [
    "Split",
    "Strip",
    "equal_cuts",
    "balanced_cuts",
    "cut_strips",
    "divide_region",
    "strip_distance_km",
]


class Split(Choice):
    """How a region is divided among the vehicles (stage 2 above)."""

    EQUAL = "equal"  # strips of equal area (equal lengths for a rectangle, as the thesis)
    BALANCED = "balanced"  # strips sized so that every vehicle finishes at the same time


@dataclass(frozen=True)
class Strip:
    """One vehicle's share of the region.

    ``polygon`` is in the local east-north km frame, ``aligned`` in the region's aligned frame;
    ``x_lo_km`` / ``x_hi_km`` are the cut positions along the length (aligned frame).
    ``length_km`` is the along-track extent, ``width_km`` the across-track extent.
    """

    polygon: Polygon | MultiPolygon
    aligned: Polygon | MultiPolygon
    x_lo_km: float
    x_hi_km: float
    length_km: float
    width_km: float
    area_km2: float

    @property
    def ring_km(self) -> np.ndarray:
        """(K, 2) exterior ring(s); pieces of a multi-part strip are separated by a NaN row."""
        parts = list(shapely.get_parts(self.polygon))
        rings = []
        for i, p in enumerate(parts):
            if i:
                rings.append(np.full((1, 2), np.nan))
            rings.append(np.asarray(p.exterior.coords))
        return np.vstack(rings) if rings else np.zeros((0, 2))


def _aligned_bounds(aligned) -> tuple[float, float, float, float]:
    return tuple(float(b) for b in aligned.bounds)  # type: ignore[return-value]


def _is_box(aligned) -> bool:
    x0, y0, x1, y1 = _aligned_bounds(aligned)
    return isinstance(aligned, Polygon) and abs(aligned.area - (x1 - x0) * (y1 - y0)) <= 1e-12 * (x1 - x0) * (y1 - y0)


def _slab(aligned, x_lo: float, x_hi: float):
    x0, y0, x1, y1 = _aligned_bounds(aligned)
    pad = 1.0 + (y1 - y0)
    if x_lo <= x0 and x_hi >= x1:
        return aligned
    return overlay.intersection(aligned, box(x_lo, y0 - pad, x_hi, y1 + pad))


def _area_left_of(aligned, x: float) -> float:
    x0, _, _, _ = _aligned_bounds(aligned)
    if x <= x0:
        return 0.0
    return float(_slab(aligned, x0 - 1.0, x).area)


def equal_cuts(aligned, n: int) -> np.ndarray:
    """Cut positions (n + 1,) along the length giving n strips of equal area (equal lengths for a box)."""
    if n < 1:
        raise ValueError(f"equal_cuts: expected at least one vehicle, got {n}")
    x0, _, x1, _ = _aligned_bounds(aligned)
    if _is_box(aligned):
        return x0 + (x1 - x0) * np.arange(n + 1) / n
    total = aligned.area
    cuts = [x0]
    for k in range(1, n):
        target = total * k / n
        cuts.append(brentq(lambda x: _area_left_of(aligned, x) - target, cuts[-1], x1, xtol=1e-12, rtol=1e-14))
    cuts.append(x1)
    return np.asarray(cuts)


def strip_distance_km(area_km2: float, width_km: float, sensor_range_km: float) -> float:
    """Eq. 4.4 generalised to a polygon strip: D = A / SR + W (= LRA * WRA / SR + WRA for a box)."""
    if not sensor_range_km > 0:
        raise ValueError(f"sensor range must be > 0 km, got {sensor_range_km}")
    if area_km2 <= 0:
        return 0.0
    return area_km2 / sensor_range_km + width_km


def _strip_time_h(aligned, x_lo: float, x_hi: float, sr_km: float, v_kmph: float) -> float:
    if x_hi <= x_lo:
        return 0.0
    s = _slab(aligned, x_lo, x_hi)
    if s.is_empty or s.area <= 0:
        return 0.0
    _, y0, _, y1 = s.bounds
    return strip_distance_km(s.area, y1 - y0, sr_km) / v_kmph


def balanced_cuts(aligned, speed_kmph: Sequence[float], sensor_range_km: Sequence[float]) -> np.ndarray:
    """Cut positions (n + 1,) so that every vehicle finishes its strip at the same time.

    Vehicle i flies D_i = A_i / SR_i + W_i (eq. 4.4) at speed v_i, taking t_i = D_i / v_i (eq. 4.5).
    Strip areas therefore go as the coverage rate v_i * SR_i, corrected for the turn term W_i; for a
    box of length L and width W the exact answer is T = W (L + sum SR_i) / sum(v_i SR_i) and
    L_i = (T v_i - W) SR_i / W.  For any polygon, T is found by bisection (brentq) on the time of the
    last strip after cutting the others sequentially at time T.
    """
    v = np.asarray(speed_kmph, dtype=float)
    sr = np.asarray(sensor_range_km, dtype=float)
    if v.ndim != 1 or v.shape != sr.shape or v.size < 1:
        raise ValueError(f"balanced_cuts: expected equal-length 1-D speeds and sensor ranges, got {v.shape}, {sr.shape}")
    if np.any(~(v > 0)) or np.any(~(sr > 0)):
        raise ValueError("balanced_cuts: speeds and sensor ranges must be > 0")
    n = v.size
    x0, y0, x1, y1 = _aligned_bounds(aligned)
    if n == 1:
        return np.array([x0, x1])
    if _is_box(aligned):
        L, W = x1 - x0, y1 - y0
        T = W * (L + sr.sum()) / float(np.sum(v * sr))
        lengths = (T * v - W) * sr / W
        if np.any(lengths <= 0):
            raise ValueError("balanced split: a vehicle is too slow to get a strip of positive length")
        return x0 + np.concatenate([[0.0], np.cumsum(lengths)[:-1], [L]])

    def sweep(T: float) -> tuple[list[float], float]:
        cuts = [x0]
        for i in range(n - 1):
            lo = cuts[-1]
            if _strip_time_h(aligned, lo, x1, sr[i], v[i]) <= T:
                cuts.append(x1)
                continue
            f = lambda x: _strip_time_h(aligned, lo, x, sr[i], v[i]) - T  # noqa: E731
            if f(lo + 1e-12 * (x1 - x0)) >= 0:
                cuts.append(lo)
                continue
            cuts.append(brentq(f, lo + 1e-12 * (x1 - x0), x1, xtol=1e-12, rtol=1e-14))
        return cuts, _strip_time_h(aligned, cuts[-1], x1, sr[-1], v[-1])

    t_all = max(_strip_time_h(aligned, x0, x1, sr[i], v[i]) for i in range(n))
    T = brentq(lambda T: sweep(T)[1] - T, 0.0, t_all, xtol=1e-12 * t_all, rtol=1e-14)
    cuts, _ = sweep(T)
    cuts.append(x1)
    cuts = np.asarray(cuts)
    if np.any(np.diff(cuts) <= 0):
        raise ValueError("balanced split: a vehicle is too slow to get a strip of positive length")
    return cuts


def cut_strips(region, frame: LaneFrame, cuts_km: np.ndarray) -> tuple[Strip, ...]:
    """Strips between consecutive cut positions (aligned frame x), in order of increasing x."""
    poly = as_region(region)
    aligned = frame.geom_to_aligned(poly)
    cuts = np.asarray(cuts_km, dtype=float)
    if cuts.ndim != 1 or cuts.size < 2 or np.any(np.diff(cuts) < 0):
        raise ValueError(f"cut_strips: expected a non-decreasing 1-D array of >= 2 cut positions, got {cuts}")
    x0, _, x1, _ = _aligned_bounds(aligned)
    strips = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        lo = x0 - 1.0 if a <= x0 else a
        hi = x1 + 1.0 if b >= x1 else b
        s = _slab(aligned, lo, hi) if b > a else Polygon()
        if not s.is_empty:
            s = shapely.make_valid(s)
            parts = [p for p in shapely.get_parts(s) if isinstance(p, Polygon) and p.area > 0]
            s = parts[0] if len(parts) == 1 else MultiPolygon(parts) if parts else Polygon()
        if s.is_empty:
            strips.append(Strip(Polygon(), Polygon(), float(a), float(b), 0.0, 0.0, 0.0))
            continue
        sx0, sy0, sx1, sy1 = s.bounds
        strips.append(
            Strip(
                polygon=frame.geom_from_aligned(s),
                aligned=s,
                x_lo_km=float(a),
                x_hi_km=float(b),
                length_km=float(sx1 - sx0),
                width_km=float(sy1 - sy0),
                area_km2=float(s.area),
            )
        )
    return tuple(strips)


def divide_region(
    region,
    n: int,
    *,
    split: Split | str = Split.EQUAL,
    speed_kmph: Sequence[float] | None = None,
    sensor_range_km: Sequence[float] | None = None,
) -> tuple[LaneFrame, tuple[Strip, ...]]:
    """Split ``region`` along its length into ``n`` strips (``equal`` area or ``balanced`` time)."""
    poly = as_region(region)
    frame = lane_frame(poly)
    aligned = frame.geom_to_aligned(poly)
    split = Split.parse(split, name="split")
    if split is Split.EQUAL:
        cuts = equal_cuts(aligned, n)
    else:  # Split.BALANCED
        if speed_kmph is None or sensor_range_km is None or len(speed_kmph) != n or len(sensor_range_km) != n:
            raise ValueError("balanced split: expected one speed and one sensor range per vehicle")
        cuts = balanced_cuts(aligned, speed_kmph, sensor_range_km)
    return frame, cut_strips(poly, frame, cuts)
