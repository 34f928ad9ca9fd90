"""Region division and boustrophedon surveillance lanes (thesis Sec. 4.2-4.3, Figs. 4.2-4.4; SPEC 5).

The thesis divides a 60 km x 10 km border rectangle into equal strips along its length, one per
UAV (Figs. 4.3, 4.4), and each UAV flies a lawnmower path of passes along its strip's length,
spaced by its sensor range (Fig. 4.2), whose length is eq. 4.4:

    D_i = LRA_i * (WRA / SR_i) + WRA.

This module does the geometry for any polygon region, in the stages Fields2Cover uses:

1. *Frame*: the region's long axis is the orientation of its minimum rotated rectangle's longest
   side; the region is rotated into a frame where that axis is +x ("length") and y is the width.
   All work happens in that frame; results are rotated back to the local east-north km frame.
2. *Divide*: cut lines x = const split the region into one strip per vehicle.  ``equal`` gives
   strips of equal area (equal lengths for a rectangle, as the thesis); ``balanced`` sizes them so
   that every vehicle finishes at the same time under eqs. 4.4/4.5 (see :func:`balanced_cuts`).
3. *Generate*: pass k of a strip lies at y = y_min + (k + 1/2) * SR (the last one clamped to
   y_max - SR/2 when the width is not a multiple of SR), and spans the along-track extent of the
   strip inside the swath band [y_k - SR/2, y_k + SR/2] (shapely clipping), so the footprint of
   width SR around the passes covers the strip.  For a rectangle this is the sweep line clipped to
   the strip; for slanted edges a pass may run past the edge by at most SR/2 * cot(edge angle),
   which is what makes the footprints cover the corners.
4. *Order / choose*: the passes are joined into a boustrophedon route (alternate directions,
   straight connectors across the width); of the four start corners, the one of least route
   length (plus distance from an optional entry point) is chosen.

Generalisation of eq. 4.4 used for any polygon: D_i = A_i / SR_i + W_i with A_i the strip's area
and W_i its width (across-track extent); for a rectangle A_i = LRA_i * WRA, so it is eq. 4.4.
The flown route of a rectangle strip is n * LRA_i + (n - 1) * SR_i with n = WRA / SR_i passes,
i.e. eq. 4.4 minus one pass spacing.

Deviation: for non-convex regions a pass line may meet the strip in several pieces; the route
visits them in sweep order with straight connectors (which may cross outside the region); a cell
decomposition (Fields2Cover's boustrophedon decomposition) is not attempted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import shapely
from scipy.optimize import brentq
from shapely.geometry import MultiPolygon, Polygon, box

from planner import overlay
from planner.choices import Choice

__all__ = [
    "Split",
    "LaneFrame",
    "Strip",
    "LanePlan",
    "as_region",
    "lane_frame",
    "equal_cuts",
    "balanced_cuts",
    "cut_strips",
    "divide_region",
    "strip_distance_km",
    "generate_passes",
    "order_passes",
    "plan_lanes",
    "route_length_km",
]

_REL_EPS = 1e-9
MAX_PASSES = 200_000  # guard against absurd sensor-range / region ratios


class Split(Choice):
    """How a region is divided among the vehicles (stage 2 above)."""

    EQUAL = "equal"  # strips of equal area (equal lengths for a rectangle, as the thesis)
    BALANCED = "balanced"  # strips sized so that every vehicle finishes at the same time


# --------------------------------------------------------------------------- frame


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


# --------------------------------------------------------------------------- division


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


# --------------------------------------------------------------------------- lanes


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


# --------------------------------------------------------------------------- fixed-wing route


def fixed_wing_route(waypoints_km, *, turn_radius_km: float, lead_km: float, arc_points: int = 2) -> np.ndarray:
    """Re-order and extend a boustrophedon route so that a fixed-wing vehicle can fly it.

    Passes spaced by a sensor range (100 m) are far closer than a fixed wing's turn diameter
    (2 R, ~0.8 km at 120 m/s and 18 deg/s), so flying them in order makes the vehicle loop and
    converge onto each pass inside the strip. This stage (the "order" stage of Fields2Cover's
    generate / choose / order pipeline, with a turn-feasibility objective) keeps the same passes
    and (1) orders them greedily so that consecutive passes are at least 2 R apart across the
    strip where possible (a skip / racetrack pattern), (2) extends every pass by ``lead_km`` at
    both ends, so the vehicle is on the pass line before its footprint enters the strip, and
    (3) joins consecutive passes by a semicircle outside the strip, ``arc_points`` waypoints
    on it. The surveyed lines are those of eq. 4.4; only the connectors are longer.

    waypoints_km: (2M, 2) pass end points in flying order (pass k: rows 2k -> 2k+1), as
    :func:`plan_lanes` makes them. Returns (P, 2) waypoints.
    """
    w = np.asarray(waypoints_km, dtype=float)
    if w.ndim != 2 or w.shape[1] != 2 or len(w) % 2:
        raise ValueError(f"expected (2M, 2) pass end points, got shape {w.shape}")
    if not (turn_radius_km >= 0 and lead_km >= 0 and arc_points >= 0):
        raise ValueError("turn_radius_km, lead_km and arc_points must be >= 0")
    m = len(w) // 2
    if m == 0:
        return w.copy()
    a, b = w[0::2].copy(), w[1::2].copy()
    d0 = b[0] - a[0]
    n0 = float(np.hypot(*d0))
    if n0 == 0:
        return w.copy()
    u = d0 / n0
    nrm = np.array([-u[1], u[0]])
    back = (b - a) @ u < 0  # orient every pass along u
    a[back], b[back] = b[back].copy(), a[back].copy()
    lat = a @ nrm
    order = _skip_order(lat, 2.0 * turn_radius_km)
    flip = [k % 2 == 1 for k in range(m)]  # each pass starts at the end where the previous one finished
    pts = []
    prev_end, prev_out = None, None
    order = [int(j) for j in order]
    for j, f in zip(order, flip):
        s_, e_ = (b[j], a[j]) if f else (a[j], b[j])
        dirv = (e_ - s_) / max(float(np.hypot(*(e_ - s_))), 1e-12)
        start, end = s_ - lead_km * dirv, e_ + lead_km * dirv
        if prev_end is not None and arc_points > 0:
            mid = 0.5 * (prev_end + start)
            e = prev_end - mid
            r = float(np.hypot(*e))
            for k in range(1, arc_points + 1):
                th = np.pi * k / (arc_points + 1)
                pts.append(mid + e * np.cos(th) + prev_out * r * np.sin(th))
        pts += [start, end]
        prev_end, prev_out = end, dirv
    return np.asarray(pts)


def _skip_order(lat_km: np.ndarray, gap_km: float) -> list[int]:
    """Pass order in which consecutive passes are >= gap_km apart across the strip where possible.

    Passes sorted by lateral offset are cut into blocks of at least 2 s passes (s - 1 spacings
    >= gap); a block of B passes is flown interleaved (0, h, 1, h + 1, ... with h = ceil(B / 2)),
    a racetrack pattern whose jumps are h and h - 1 spacings; each block starts with its low or
    its high half, whichever is farther from where the previous block ended. The first pass is the
    one the boustrophedon route began with (the end nearest the vehicle's entry).
    """
    m = len(lat_km)
    srt = np.argsort(lat_km, kind="stable")
    if m <= 2:
        return [int(i) for i in (srt if srt[0] == 0 else srt[::-1])]
    spacing = float(np.min(np.diff(lat_km[srt]))) if m > 1 else 0.0
    s = int(np.ceil(gap_km / spacing)) + 1 if spacing > 0 else m
    nb = max(1, m // (2 * s))
    if srt[-1] == 0:  # the route starts at the high side: sweep downwards
        srt = srt[::-1]
    bounds = np.linspace(0, m, nb + 1).round().astype(int)
    out: list[int] = []
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        blk = srt[lo:hi]
        h = (len(blk) + 1) // 2
        low, high = blk[:h], blk[h:]
        inter_lh = [int(x) for pair in zip(low, high) for x in pair] + [int(x) for x in low[len(high):]]
        inter_hl = [int(x) for pair in zip(high, low) for x in pair] + [int(x) for x in low[len(high):]]
        options = [inter_lh] if not out else [inter_lh, inter_hl]
        prev = out[-1] if out else None
        best = max(options, key=lambda o: 0.0 if prev is None else abs(lat_km[o[0]] - lat_km[prev]))
        out += best
    return out
