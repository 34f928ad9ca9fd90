"""Coverage bookkeeping of the surveillance phase (thesis Ch. 4, Fig. 4.2): what has been swept.

The thesis's lanes are spaced by the sensor range SR (eq. 4.4: n = WRA / SR passes): a vehicle
sees a swath SR wide about its track. Here the swath is taken from the track as flown, not as
planned: each leg between two consecutive track samples is buffered by SR/2 (shapely, round
ends, so a standing sample is a disc of diameter SR), SR being the range *in force when the leg
began* (a sensor fault halves the swath from its instant on, thesis Section 4.5). The swept
area is the union of those footprints; what is left to survey is the region minus it.

- :func:`sensor_range_at`: the piecewise-constant sensor range of a vehicle at given times,
  from its changes ``[(t_s, range_m), ...]``.
- :func:`swept_area`: one vehicle's footprint from its samples; legs across a gap longer than
  ``max_gap_s`` (no telemetry: where it flew is unknown) sweep nothing.
- :func:`route_places`: where on the route it flies a vehicle at a sampled position may be
  (the foot on every segment near it: passes 100 m apart put a point near several), and
  :func:`route_stretch`: the route between two such places, to join samples far apart in time
  (a GCS following a simulator at 1000x reads a position every 30-100 s of mission time).
- :func:`coverage_fraction`: the share of the region swept.
- :func:`remaining_area`: region minus swept, without the slivers thinner than ``sliver_km``
  (a morphological opening): a strip of a few metres left between two passes by the vehicles'
  cross-track error is not worth a new pass of its own (each pass costs a fixed wing two
  lead-ins and a turn, about 2 km).

Deviation: the footprint is the flat-earth buffer of the straight legs between samples; the
chord of a turn sampled every second at 120 m/s and 18 deg/s is within 6 m of the arc.

Examples
--------
>>> import numpy as np
>>> from shapely.geometry import box
>>> xy = np.array([[0.0, 0.05], [1.0, 0.05]])
>>> round(coverage_fraction(box(0, 0, 1, 0.1), swept_area(xy, np.array([100.0, 100.0]))), 3)
1.0
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon

from planner import overlay

__all__ = ["sensor_range_at", "swept_area", "coverage_fraction", "remaining_area", "route_places",
           "route_stretch"]

_MITRE = {"join_style": "mitre", "mitre_limit": 10.0}


def sensor_range_at(t_s, changes: Sequence[tuple[float, float]]) -> np.ndarray:
    """The sensor range (m) in force at each time of ``t_s``: the latest change at or before it
    (before the first change: the first change's range). ``changes``: (t_s, range_m) pairs."""
    ch = sorted((float(t), float(r)) for t, r in changes)
    if not ch:
        raise ValueError("sensor_range_at: expected at least one (t_s, range_m) change")
    if any(not (r > 0 and np.isfinite(r)) for _, r in ch):
        raise ValueError("sensor_range_at: sensor ranges must be finite and > 0 m")
    ts = np.array([t for t, _ in ch])
    rs = np.array([r for _, r in ch])
    i = np.searchsorted(ts, np.asarray(t_s, dtype=float), side="right") - 1
    return rs[np.clip(i, 0, len(rs) - 1)]


def swept_area(xy_km, sensor_range_m, *, t_s=None, max_gap_s: float | None = None):
    """The footprint of one vehicle's track: the legs between consecutive samples ``xy_km``
    (N, 2) buffered by half the sensor range in force at each leg's first sample
    (``sensor_range_m`` (N,), metres). With ``t_s`` (N,) and ``max_gap_s``, a leg spanning more
    than ``max_gap_s`` sweeps nothing. Returns a shapely geometry (km), empty for no samples."""
    xy = np.asarray(xy_km, dtype=float).reshape(-1, 2)
    sr = np.asarray(sensor_range_m, dtype=float).reshape(-1)
    if sr.shape[0] != xy.shape[0]:
        raise ValueError(f"swept_area: expected one sensor range per sample, got {sr.shape[0]} for {xy.shape[0]}")
    if xy.shape[0] == 0:
        return Polygon()
    if not (np.all(np.isfinite(xy)) and np.all(np.isfinite(sr)) and np.all(sr > 0)):
        raise ValueError("swept_area: positions and sensor ranges must be finite, ranges > 0")
    brk = np.zeros(xy.shape[0], dtype=bool)  # brk[i]: the leg i -> i+1 does not sweep
    if t_s is not None and max_gap_s is not None:
        t = np.asarray(t_s, dtype=float).reshape(-1)
        if t.shape[0] != xy.shape[0]:
            raise ValueError("swept_area: expected one time per sample")
        brk[:-1] = np.diff(t) > max_gap_s
    pieces = []
    start = 0
    for i in range(1, xy.shape[0] + 1):  # runs of legs with one sensor range and no gap
        if i == xy.shape[0] or brk[i - 1] or sr[i] != sr[start]:
            run = xy[start:i + 1] if i < xy.shape[0] and not brk[i - 1] else xy[start:i]
            half_km = sr[start] / 2000.0
            geom = shapely.Point(run[0]) if len(run) == 1 else shapely.LineString(run)
            pieces.append(geom.buffer(half_km, quad_segs=8))
            start = i
    return overlay.union_all(pieces)


def coverage_fraction(region, swept) -> float:
    """The share (0..1) of ``region``'s area inside ``swept``."""
    area = float(region.area)
    if not area > 0:
        raise ValueError("coverage_fraction: the region has no area")
    return min(1.0, float(overlay.intersection(region, swept).area) / area)


def remaining_area(region, swept, *, sliver_km: float = 0.0) -> Polygon | MultiPolygon:
    """``region`` minus ``swept``, opened by ``sliver_km`` (the parts of it narrower than
    ``sliver_km`` dropped; mitred, so square corners stay square). Polygon or MultiPolygon,
    possibly empty."""
    if not sliver_km >= 0:
        raise ValueError(f"remaining_area: sliver_km must be >= 0, got {sliver_km}")
    rest = shapely.make_valid(overlay.difference(region, swept))
    if sliver_km > 0 and not rest.is_empty:
        h = 0.5 * sliver_km
        rest = overlay.intersection(rest.buffer(-h, **_MITRE).buffer(h, **_MITRE), rest)
    polys = [p for p in shapely.get_parts(rest) if isinstance(p, Polygon) and p.area > 0]
    if not polys:
        return Polygon()
    return polys[0] if len(polys) == 1 else MultiPolygon(polys)


def _route_arcs(w: np.ndarray):
    seg = np.diff(w, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    return seg, seg_len, np.concatenate([[0.0], np.cumsum(seg_len)])


def route_places(route_km, p_km, *, max_off_km: float) -> tuple[np.ndarray, np.ndarray]:
    """Every place of the polyline ``route_km`` (P, 2) a vehicle at ``p_km`` may be at: the foot
    of ``p_km`` on each segment no farther than ``max_off_km`` from it. Returns (arc lengths km,
    distances km), ascending in arc length; empty when the route is nowhere that near."""
    w = np.asarray(route_km, dtype=float).reshape(-1, 2)
    if len(w) < 2:
        return np.zeros(0), np.zeros(0)
    seg, seg_len, s0 = _route_arcs(w)
    p = np.asarray(p_km, dtype=float).reshape(2)
    u = np.clip(((p - w[:-1]) * seg).sum(axis=1) / np.maximum(seg_len ** 2, 1e-18), 0.0, 1.0)
    d = np.hypot(*(w[:-1] + u[:, None] * seg - p).T)
    keep = d <= max_off_km
    s, d = s0[:-1][keep] + u[keep] * seg_len[keep], d[keep]
    s, first = np.unique(np.round(s, 9), return_index=True)  # a corner is the end of one segment and the start of the next
    return s, d[first]


def route_stretch(route_km, from_km: float, to_km: float) -> tuple[np.ndarray, np.ndarray]:
    """The polyline ``route_km`` (P, 2) from arc length ``from_km`` to ``to_km`` (clipped to it):
    (points (K, 2) km, their arc lengths (K,) km), the route's corners between included."""
    w = np.asarray(route_km, dtype=float).reshape(-1, 2)
    _, _, s0 = _route_arcs(w)
    a, b = (float(np.clip(x, 0.0, s0[-1])) for x in (from_km, to_km))
    inner = (s0 > a) & (s0 < b)
    s = np.concatenate([[a], s0[inner], [b]])
    return np.column_stack([np.interp(s, s0, w[:, 0]), np.interp(s, s0, w[:, 1])]), s
