"""A boustrophedon lane route re-ordered and extended for a fixed wing's turn radius.

Not in the thesis: its lawnmower paths (Sec. 4.2, Fig. 4.2) are flown as straight legs, as its
model's vehicles turn instantly, and passes spaced by a sensor range (100 m) are far closer than a
real fixed wing's turn diameter.  This is the "order" stage of Fields2Cover's generate / choose /
order pipeline with a turn-feasibility objective, applied to the route of
:func:`planner.lanes_passes.plan_lanes` (:func:`fixed_wing_route`, its pass order
:func:`_skip_order`).  The surveyed lines stay those of eq. 4.4; only the connectors are longer.

Examples
--------
>>> import numpy as np
>>> w = np.array([[0, 0], [5, 0], [5, 0.1], [0, 0.1]], dtype=float)  # two passes, 100 m apart
>>> fixed_wing_route(w, turn_radius_km=0.4, lead_km=0.5, arc_points=0).round(3).tolist()
[[-0.5, 0.0], [5.5, 0.0], [5.5, 0.1], [-0.5, 0.1]]
"""

from __future__ import annotations

import numpy as np

__all__ = ["fixed_wing_route"]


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
