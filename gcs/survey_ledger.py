"""What the surveillance phase has swept so far, from the tracks the mission core samples: pure.

:class:`CoverageLedger` keeps, per vehicle, the sensor range in force since the survey began
(a sensor fault counts from the vehicle's own stamp of it, even when the GCS learns of it
later: the footprint is computed again), the lane route each mission flies (from its items, km;
a mission that is not lanes: none) and the airspeed commanded on it. Its
:meth:`CoverageLedger.swept` is the union of the vehicles' footprints
(:func:`planner.coverage.swept_area`) over the core's track samples since the survey began.

Samples at most ``max_gap_s`` apart are joined as flown. Farther apart (a GCS that reads a
1000x simulator sees a position every 30-100 s of mission time, a link outage) they are joined
along the route, by arc length: the ledger keeps where on the route the vehicle last was (its
*anchor*), predicts where it is now from the airspeeds commanded since (route progress =
distance flown; it loiters at the route's end), and places the new sample at the foot on the
route (:func:`planner.coverage.route_places`, within ``max_off_km``) nearest that prediction,
among the feet at most one sensor range (the passes' spacing) farther from the sample than the
nearest. The stretch between (:func:`planner.coverage.route_stretch`) is swept when that foot
is within two turn diameters and 2 % of the prediction (turns are flown wider than the route's
arcs); otherwise (a vehicle that flew elsewhere, was on its way to the route, left its lanes)
that leg sweeps nothing. Passes 100 m apart put any point of the region near several feet, a
lane length apart along the route: the prediction, not the nearest foot, tells them apart. A
sample that cannot be placed keeps the anchor, so the next one is placed from it; the route's
first point, when the vehicle is on its way to it, is the first anchor; with no anchor, two
consecutive samples whose feet match the time between them (not behind the last anchor) set
one, and that leg sweeps nothing.

Deviation: a vehicle that comes back, after flying elsewhere out of contact, onto its pass or the
next within two turn diameters of where its route would have taken it in that time is taken to
have flown the route (nothing in the samples tells the two apart).

Footprints are kept per vehicle and extended with each new sample, so a call costs the new
samples only.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from planner import overlay
from planner.coverage import coverage_fraction, route_places, route_stretch, sensor_range_at, swept_area
from planner.geodesy import geodetic_to_enu_km

__all__ = ["CoverageLedger", "route_of_items"]

_NAV = (mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_LOITER_UNLIM)
SPEED_TOLERANCE = 0.02  # share of the predicted progress a placement may miss it by, beyond two turn diameters
NEAR_SHARE = 1.0  # of the sensor range (the passes' spacing): how much farther than the nearest foot a sample's place may be


def route_of_items(items, origin) -> np.ndarray:
    """(P, 2) km of a mission's waypoints and loiter point, in order."""
    pts = [(it.x_degE7 * 1e-7, it.y_degE7 * 1e-7) for it in items if it.command in _NAV]
    if not pts:
        return np.zeros((0, 2))
    lat, lon = np.asarray(pts).T
    return np.asarray(geodetic_to_enu_km(origin, lat, lon), dtype=float).reshape(-1, 2)


class _Vehicle:
    def __init__(self, t0_s: float, sensor_m: float):
        self.sensors: list[tuple[float, float]] = [(t0_s, sensor_m)]
        self.routes: list[tuple[float, np.ndarray | None, float]] = []  # (from t_s, route km or none, speed m/s)
        self.speeds: list[tuple[float, float]] = []  # (from t_s, airspeed commanded m/s)
        self.reset()

    def reset(self) -> None:
        self.geom = shapely.Polygon()
        self.used = 0  # track samples taken into geom
        self.last: tuple[float, float, float] | None = None
        self.anchor: tuple[float, float, float] | None = None  # (route's t_from, sample t_s, arc km): placed
        self.loose: tuple[float, float, np.ndarray] | None = None  # (route's t_from, t_s, arc kms): not yet
        self.started: set[float] = set()  # the routes (their t_from) it has been placed on

    def route_at(self, t_s: float):
        r = None
        for t_from, route, v_mps in self.routes:
            if t_from <= t_s:
                r = (t_from, route, v_mps)
        return None if r is None or r[1] is None else r

    def flown_km(self, t_a: float, t_b: float) -> float:
        """Distance flown from ``t_a`` to ``t_b`` at the airspeeds commanded."""
        ch = sorted(self.speeds)
        if not ch or t_b <= t_a:
            return 0.0
        ts = [t for t, _ in ch] + [math.inf]
        km = 0.0
        for k, (t, v) in enumerate(ch):
            lo, hi = max(t_a, t if k else -math.inf), min(t_b, ts[k + 1])
            if hi > lo:
                km += v * (hi - lo) / 1000.0
        return km


class CoverageLedger:
    def __init__(self, region, *, t0_s: float, max_gap_s: float = 3.0, max_off_km: float = 0.3,
                 turn_rate_dps: float = 18.0):
        self.region = region
        self.t0_s = float(t0_s)
        self.max_gap_s = float(max_gap_s)
        self.max_off_km = float(max_off_km)
        self.turn_rate_dps = float(turn_rate_dps)
        self.vehicles: dict[int, _Vehicle] = {}

    def begin(self, vid: int, sensor_m: float) -> None:
        if vid not in self.vehicles:
            self.vehicles[vid] = _Vehicle(self.t0_s, sensor_m)

    def sensor(self, vid: int, t_s: float, sensor_m: float) -> None:
        """The vehicle's sensor range became ``sensor_m`` at mission time ``t_s``."""
        v = self.vehicles.get(vid)
        if v is not None and sensor_m > 0:
            v.sensors.append((max(float(t_s), self.t0_s), float(sensor_m)))
            v.reset()  # samples since then were swept with the old range: again

    def route(self, vid: int, t_s: float, route_km, v_mps: float) -> None:
        """From mission time ``t_s`` the vehicle flies ``route_km`` (its new mission's points) at
        ``v_mps``; fewer than two points or no speed: a mission that sweeps nothing by itself."""
        v = self.vehicles.get(vid)
        if v is None:
            return
        ok = route_km is not None and len(route_km) >= 2 and v_mps > 0
        v.routes.append((float(t_s), np.asarray(route_km, dtype=float) if ok else None, float(v_mps) if ok else 0.0))
        if ok:
            v.speeds.append((float(t_s), float(v_mps)))

    def speed(self, vid: int, t_s: float, v_mps: float) -> None:
        """From mission time ``t_s`` the vehicle is commanded to fly at ``v_mps``."""
        v = self.vehicles.get(vid)
        if v is not None and v_mps > 0:
            v.speeds.append((float(t_s), float(v_mps)))

    def ahead(self, vid: int, t_s: float, position_km, dist_km: float):
        """Where the vehicle at ``position_km`` (mission time ``t_s``) will be ``dist_km`` further
        along the route it flies (its position itself when it is not placed on one)."""
        v = self.vehicles.get(vid)
        r = None if v is None or position_km is None else v.route_at(t_s)
        if r is None or not dist_km > 0 or v.anchor is None or v.anchor[0] != r[0]:
            return position_km
        s = self._place(v, r, v.anchor, t_s, position_km)
        if s is None:
            return position_km
        pts, _ = route_stretch(r[1], s + dist_km, s + dist_km)
        return (float(pts[0, 0]), float(pts[0, 1]))

    def sensor_at(self, vid: int, t_s: float) -> float:
        return self.sensor_at_vehicle(self.vehicles[vid], t_s)

    def swept(self, tracks) -> object:
        """The union of every vehicle's footprint so far; ``tracks``: id -> [(t_s, x_km, y_km)]."""
        for vid, v in self.vehicles.items():
            self._extend(v, tracks.get(vid, ()))
        return overlay.union_all([v.geom for v in self.vehicles.values()])

    def fraction(self, tracks) -> float:
        return coverage_fraction(self.region, self.swept(tracks))

    # ------------------------------------------------------------------ placing samples on the route

    def _tolerance_km(self, r, flown_km: float) -> float:
        turn_radius_km = r[2] / math.radians(self.turn_rate_dps) / 1000.0
        return 4.0 * turn_radius_km + SPEED_TOLERANCE * flown_km

    def _places(self, v: _Vehicle, r, t_s: float, xy) -> tuple[np.ndarray, np.ndarray]:
        """The feet of ``xy`` on the route about as near it as the nearest (at most one sensor range,
        the passes' spacing, farther: a vehicle converging on its pass after a turn is up to ~90 m
        off it and nearer the next; one two passes off its place is not flying it)."""
        s, d = route_places(r[1], xy, max_off_km=self.max_off_km)
        if len(d):
            keep = d <= d.min() + NEAR_SHARE * self.sensor_at_vehicle(v, t_s) / 1000.0
            s, d = s[keep], d[keep]
        return s, d

    @staticmethod
    def sensor_at_vehicle(v: _Vehicle, t_s: float) -> float:
        return float(sensor_range_at([t_s], v.sensors)[0])

    def _place(self, v: _Vehicle, r, anchor, t_s: float, xy) -> float | None:
        """Arc length of the foot of ``xy`` (at ``t_s``) nearest where the speeds since the anchor
        put the vehicle, if near enough that; None otherwise."""
        s, d = self._places(v, r, t_s, xy)
        flown = v.flown_km(anchor[1], t_s)
        at = min(anchor[2] + flown, route_stretch(r[1], 0.0, math.inf)[1][-1])  # it loiters at the route's end
        s = s[s >= anchor[2] - 1e-9]
        if not len(s):
            return None
        k = int(np.argmin(np.abs(s - at)))
        return float(s[k]) if abs(s[k] - at) <= self._tolerance_km(r, flown) else None

    def _acquire(self, v: _Vehicle, r, loose, t_s: float, xy, *, from_km: float | None) -> float | None:
        """No anchor: of the feet of ``xy`` that, with one of the previous sample's, match the
        time between them, the one nearest the route (passes 100 m apart: the vehicle's own); None
        if none does."""
        s_b, d_b = self._places(v, r, t_s, xy)
        s_a = loose[2]
        if from_km is not None:  # not behind the last placement: the missions are flown forward
            s_a = s_a[s_a >= from_km - 1e-9]
        if not (len(s_a) and len(s_b)):
            return None
        flown = v.flown_km(loose[1], t_s)
        at = np.minimum(s_a + flown, route_stretch(r[1], 0.0, math.inf)[1][-1])  # it loiters at the route's end
        miss = np.abs(s_b[None, :] - at[:, None])
        miss = np.where(s_b[None, :] >= s_a[:, None] - 1e-9, miss, np.inf).min(axis=0)
        ok = miss <= self._tolerance_km(r, flown)
        if not ok.any():
            return None
        j = int(np.argmin(np.where(ok, d_b + 0.01 * miss, np.inf)))
        return float(s_b[j])

    def _join(self, v: _Vehicle, a, b) -> np.ndarray | None:
        """Places sample ``b`` after ``a``; when the leg between them is a gap, the points (T, 3)
        of the route flown from the anchor's place to ``b``'s, if it was flown (None: not)."""
        r = v.route_at(b[0])
        gap = b[0] - a[0] > self.max_gap_s
        if r is None:
            v.anchor = v.loose = None
            return None
        anchor = v.anchor if v.anchor is not None and v.anchor[0] == r[0] else None
        start = anchor is None and r[0] not in v.started
        if start:  # not on this route yet: on its way to its first point, where it begins at arc 0
            v_mps = 1000.0 * v.flown_km(a[0], a[0] + 1.0)
            if v_mps > 0:
                anchor = (r[0], a[0] + 1000.0 * math.hypot(*(r[1][0] - a[1:])) / v_mps, 0.0)
        if anchor is not None:
            s = self._place(v, r, anchor, b[0], b[1:])
            if s is not None:
                v.anchor, v.loose = (r[0], b[0], s), None
                v.started.add(r[0])
                return self._stretch(r, anchor, (b[0], s)) if gap else None
            if start:
                anchor = None
        loose = v.loose if v.loose is not None and v.loose[0] == r[0] else None
        s = None if loose is None else self._acquire(v, r, loose, b[0], b[1:],
                                                     from_km=None if anchor is None or start else anchor[2])
        if s is not None:
            v.anchor, v.loose = (r[0], b[0], s), None
            v.started.add(r[0])
            return None
        v.anchor = anchor  # kept through a sample off the route (a wide turn): the next is placed from it
        v.loose = (r[0], b[0], self._places(v, r, b[0], b[1:])[0])
        return None

    def _stretch(self, r, anchor, b) -> np.ndarray | None:
        """The route from the anchor's place to ``b``'s, times by arc length."""
        (t_a, s_a), (t_b, s_b) = anchor[1:], b
        xy, s = route_stretch(r[1], s_a, s_b)
        if s[-1] - s[0] <= 0:
            return None
        q = np.linspace(s[0], s[-1], max(2, int(math.ceil(2 * (t_b - t_a) / self.max_gap_s))) + 1)
        allq = np.unique(np.concatenate([q, s]))  # dense enough that no leg is a gap, and every corner
        tq = t_a + (t_b - t_a) * (allq - s[0]) / (s[-1] - s[0])
        return np.column_stack([tq, np.interp(allq, s, xy[:, 0]), np.interp(allq, s, xy[:, 1])])

    def _extend(self, v: _Vehicle, track) -> None:
        new = [p for p in track[v.used:] if p[0] >= self.t0_s]
        v.used = len(track)
        if not new:
            return
        new.sort(key=lambda p: p[0])
        runs: list[np.ndarray] = []  # the track as sampled (legs over a gap sweep nothing), the gaps flown along the route
        pts: list[tuple[float, float, float]] = [] if v.last is None else [v.last]
        for p in new:
            p = tuple(p)
            if v.last is None:
                r = v.route_at(p[0])
                v.loose = None if r is None else (r[0], p[0], self._places(v, r, p[0], p[1:])[0])
            else:
                along = self._join(v, v.last, p)
                if along is not None:
                    runs.append(along)
            pts.append(p)
            v.last = p
        runs.append(np.asarray(pts, dtype=float))
        pieces = [swept_area(a[:, 1:], sensor_range_at(a[:, 0], v.sensors), t_s=a[:, 0], max_gap_s=self.max_gap_s)
                  for a in runs]
        v.geom = overlay.union_all([v.geom, *pieces])
