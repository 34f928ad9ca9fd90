"""Pure geometry and plot data for the mission viewer (SPEC section 8).

Everything the viewer draws is built here from plain numpy data, with no viser import,
so it can be tested on its own:

- line-segment arrays ``(N, 2, 3)`` in the scene frame (x east km, y north km, z up km)
  for polylines, closed polygons, radar exposure circles and Voronoi edges
  (viser's ``add_line_segments`` takes exactly this shape);
- small triangle meshes: the vehicle "dart" (points along +x; rotated by the heading psi of
  thesis eq. 3.6), the radar mast, and a filled polygon (shapely's constrained Delaunay
  triangulation, so concave regions fill correctly);
- the camera pose and grid step for a km-scale scene;
- uPlot series for the coordination functions (thesis eqs. 3.15-3.19: each vehicle's cost
  versus arrival time theta over its arrival set, the team window and the chosen ETA) and
  for the surveillance team cost versus alpha (eq. 4.1 for each candidate team).

uPlot joins a series' points across NaN gaps and takes NaN into its auto-range, so every
interval of a vehicle's arrival set becomes its own series (NaN only before and after
it) and the y range is computed here and passed explicitly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import shapely

__all__ = [
    "as_points_km",
    "polyline_segments",
    "polygon_segments",
    "circle_segments",
    "voronoi_segments",
    "heading_wxyz",
    "dart_mesh",
    "mast_mesh",
    "polygon_mesh",
    "nice_step",
    "SceneFrame",
    "scene_frame",
    "split_intervals",
    "PlotData",
    "coordination_plot_data",
    "surveillance_plot_data",
]


# --------------------------------------------------------------------------- validation


def as_points_km(value, *, name: str, min_points: int = 1) -> np.ndarray:
    """``value`` as a finite float array of shape (P, 2) with P >= min_points."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name}: expected an array of shape (P, 2) in km, got shape {arr.shape}")
    if arr.shape[0] < min_points:
        raise ValueError(f"{name}: expected at least {min_points} points, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite coordinates, got NaN or inf")
    return arr


def _lift(points_2d: np.ndarray, z_km: float) -> np.ndarray:
    return np.column_stack([points_2d, np.full(len(points_2d), float(z_km))])


# --------------------------------------------------------------------------- line segments


def polyline_segments(points_km, *, z_km: float = 0.0) -> np.ndarray:
    """(P, 2) polyline -> (P-1, 2, 3) segments at height z_km. Needs P >= 2."""
    p = _lift(as_points_km(points_km, name="polyline", min_points=2), z_km)
    return np.stack([p[:-1], p[1:]], axis=1)


def polygon_segments(points_km, *, z_km: float = 0.0) -> np.ndarray:
    """(K, 2) polygon ring (open or closed) -> (K', 2, 3) segments of the closed outline."""
    p = as_points_km(points_km, name="polygon", min_points=3)
    if np.allclose(p[0], p[-1]):
        p = p[:-1]
    if len(p) < 3:
        raise ValueError("polygon: expected at least 3 distinct vertices")
    q = _lift(p, z_km)
    return np.stack([q, np.roll(q, -1, axis=0)], axis=1)


def circle_segments(centres_km, radii_km, *, z_km: float = 0.0, n: int = 72) -> np.ndarray:
    """Circles of the given radii around (R, 2) centres -> (R * n, 2, 3) segments.

    ``radii_km`` is a scalar or an (R,) array of positive radii.
    """
    c = np.asarray(centres_km, dtype=float)
    if c.ndim != 2 or c.shape[1] != 2:
        raise ValueError(f"centres: expected shape (R, 2) in km, got {c.shape}")
    r = np.broadcast_to(np.asarray(radii_km, dtype=float), (len(c),)) if np.ndim(radii_km) == 0 \
        else np.asarray(radii_km, dtype=float)
    if r.shape != (len(c),):
        raise ValueError(f"radii: expected a scalar or shape ({len(c)},), got shape {r.shape}")
    if not (np.all(np.isfinite(r)) and np.all(r > 0)):
        raise ValueError("radii: expected finite positive radii in km")
    if n < 8:
        raise ValueError(f"n: expected at least 8 segments per circle, got {n}")
    t = np.linspace(0.0, 2.0 * np.pi, n + 1)
    ring = np.stack([np.cos(t), np.sin(t)], axis=1)  # (n+1, 2)
    pts = c[:, None, :] + r[:, None, None] * ring[None, :, :]  # (R, n+1, 2)
    pts3 = np.concatenate([pts, np.full(pts.shape[:2] + (1,), float(z_km))], axis=2)
    seg = np.stack([pts3[:, :-1], pts3[:, 1:]], axis=2)  # (R, n, 2, 3)
    return seg.reshape(-1, 2, 3)


def voronoi_segments(segments_km, *, z_km: float = 0.0) -> np.ndarray:
    """(S, 2, 2) edges in km -> (S, 2, 3) at height z_km."""
    s = np.asarray(segments_km, dtype=float)
    if s.ndim != 3 or s.shape[1:] != (2, 2):
        raise ValueError(f"voronoi_segments_km: expected shape (S, 2, 2), got {s.shape}")
    if not np.all(np.isfinite(s)):
        raise ValueError("voronoi_segments_km: expected finite coordinates")
    return np.concatenate([s, np.full(s.shape[:2] + (1,), float(z_km))], axis=2)


# --------------------------------------------------------------------------- meshes


def heading_wxyz(heading_rad: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) rotating +x onto the heading psi about +z.

    psi is the kinematic heading of thesis eq. 3.6 (x' = V cos psi, y' = V sin psi):
    counter-clockwise from east in the east-north frame.  A compass heading h (clockwise
    from north, as MAVLink's GLOBAL_POSITION_INT.hdg) is psi = pi/2 - h.
    """
    h = 0.5 * float(heading_rad)
    return (math.cos(h), 0.0, 0.0, math.sin(h))


def dart_mesh(length_km: float) -> tuple[np.ndarray, np.ndarray]:
    """A flat arrow-head pointing along +x, centred on the origin, with a small fin.

    Returns vertices (V, 3) and faces (F, 3) (render double-sided).
    """
    if not (length_km > 0):
        raise ValueError(f"length_km: expected > 0, got {length_km}")
    L = float(length_km)
    v = np.array(
        [
            [0.55 * L, 0.0, 0.0],  # nose
            [-0.45 * L, 0.42 * L, 0.0],  # left wing tip
            [-0.25 * L, 0.0, 0.0],  # tail notch
            [-0.45 * L, -0.42 * L, 0.0],  # right wing tip
            [-0.40 * L, 0.0, 0.22 * L],  # fin top
        ]
    )
    f = np.array([[0, 1, 2], [0, 2, 3], [0, 4, 2]], dtype=np.uint32)
    return v, f


def mast_mesh(height_km: float, radius_km: float) -> tuple[np.ndarray, np.ndarray]:
    """A square pyramid (base on z = 0, apex up): a radar site marker."""
    if not (height_km > 0 and radius_km > 0):
        raise ValueError("mast_mesh: expected positive height and radius")
    r, h = float(radius_km), float(height_km)
    v = np.array([[r, 0, 0], [0, r, 0], [-r, 0, 0], [0, -r, 0], [0, 0, h]], dtype=float)
    f = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4], [0, 2, 1], [0, 3, 2]], dtype=np.uint32)
    return v, f


def polygon_mesh(points_km, *, z_km: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Triangulate a simple polygon (constrained Delaunay, shapely) -> vertices, faces."""
    p = as_points_km(points_km, name="polygon", min_points=3)
    poly = shapely.Polygon(p)
    if not poly.is_valid or poly.area <= 0:
        raise ValueError("polygon: expected a simple polygon with positive area")
    tris = shapely.get_parts(shapely.constrained_delaunay_triangles(poly))
    verts: list[np.ndarray] = []
    for t in tris:
        ring = np.asarray(t.exterior.coords)[:3]
        verts.append(ring)
    if not verts:
        raise ValueError("polygon: triangulation produced no triangles")
    v2 = np.concatenate(verts, axis=0)
    faces = np.arange(len(v2), dtype=np.uint32).reshape(-1, 3)
    return _lift(v2, z_km), faces


# --------------------------------------------------------------------------- framing


def nice_step(span: float, *, target_cells: int = 8) -> float:
    """A 1/2/5 x 10^n step giving about ``target_cells`` cells over ``span``."""
    if not (span > 0 and math.isfinite(span)):
        raise ValueError(f"span: expected a finite positive length, got {span}")
    raw = span / max(1, target_cells)
    mag = 10.0 ** math.floor(math.log10(raw))
    for m in (1.0, 2.0, 5.0, 10.0):
        if raw <= m * mag * 1.0000001:
            return m * mag
    return 10.0 * mag  # pragma: no cover - loop always returns


@dataclass(frozen=True)
class SceneFrame:
    """Framing of a km-scale scene: bounding box, marker sizes, camera."""

    lo_km: tuple[float, float]
    hi_km: tuple[float, float]
    span_km: float  # larger side of the bounding box
    grid_step_km: float
    marker_km: float  # size of the vehicle dart
    camera_position_km: tuple[float, float, float]
    camera_look_at_km: tuple[float, float, float]
    camera_fov_rad: float

    @property
    def centre_km(self) -> tuple[float, float]:
        return (0.5 * (self.lo_km[0] + self.hi_km[0]), 0.5 * (self.lo_km[1] + self.hi_km[1]))


def scene_frame(points_km: np.ndarray, *, fov_rad: float = math.radians(45.0),
                elevation_rad: float = math.radians(58.0)) -> SceneFrame:
    """Frame everything in ``points_km`` (N, 2): camera south of the centre, looking down
    at ``elevation_rad`` from far enough that the whole box fits the vertical field of view."""
    p = as_points_km(points_km, name="scene points", min_points=1)
    lo, hi = p.min(axis=0), p.max(axis=0)
    span = float(max(hi[0] - lo[0], hi[1] - lo[1], 1e-3))
    cx, cy = 0.5 * (lo + hi)
    dist = 1.15 * (0.5 * span) / math.tan(0.5 * fov_rad)
    look = (float(cx), float(cy), 0.0)
    pos = (float(cx), float(cy - dist * math.cos(elevation_rad)), float(dist * math.sin(elevation_rad)))
    return SceneFrame(
        lo_km=(float(lo[0]), float(lo[1])),
        hi_km=(float(hi[0]), float(hi[1])),
        span_km=span,
        grid_step_km=nice_step(span),
        marker_km=span / 30.0,
        camera_position_km=pos,
        camera_look_at_km=look,
        camera_fov_rad=float(fov_rad),
    )


# --------------------------------------------------------------------------- plots


def split_intervals(theta_s, cost) -> list[tuple[np.ndarray, np.ndarray]]:
    """Split a sampled coordination function into its intervals.

    ``theta_s`` (N,) arrival times and ``cost`` (N,); a NaN in either marks a gap between
    intervals of the arrival set (so ``[*interval_1, nan, *interval_2, nan]`` works).
    Within an interval theta must not decrease; repeated theta samples (a one-velocity
    band sampled as linspace(a, a, n)) are kept once.  Returns [(theta, cost), ...], one
    per run of finite samples; a run of one sample is a point of the arrival set.
    """
    t = np.asarray(theta_s, dtype=float)
    c = np.asarray(cost, dtype=float)
    if t.ndim != 1 or c.shape != t.shape:
        raise ValueError(f"coordination curve: expected theta_s and cost of equal shape (N,), "
                         f"got {t.shape} and {c.shape}")
    if np.any(np.isinf(t)):
        raise ValueError("coordination curve: theta_s must be finite or NaN (a gap)")
    ok = np.isfinite(c) & np.isfinite(t)
    runs: list[tuple[np.ndarray, np.ndarray]] = []
    i, n = 0, len(t)
    while i < n:
        if not ok[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and ok[j + 1]:
            j += 1
        rt, rc = t[i : j + 1], c[i : j + 1]
        if np.any(np.diff(rt) < 0):
            raise ValueError("coordination curve: theta_s must be increasing within each interval")
        keep = np.concatenate([[True], np.diff(rt) > 0])
        runs.append((rt[keep], rc[keep]))
        i = j + 1
    return runs


@dataclass(frozen=True, eq=False)
class PlotData:
    """Arguments for one uPlot chart: x and y columns, series labels/colours, y range."""

    columns: tuple[np.ndarray, ...]  # x first, then one column per series, equal lengths
    labels: tuple[str, ...]  # one per y column
    colours: tuple[str, ...]  # CSS colour per y column
    fills: tuple[str | None, ...]  # CSS fill per y column (None: line only)
    widths: tuple[float, ...]
    y_range: tuple[float, float]
    x_range: tuple[float, float]
    points: tuple[bool, ...] = ()  # per y column: draw sample dots (a one-point interval)


def _css(rgb: Sequence[int], alpha: float | None = None) -> str:
    r, g, b = (int(x) for x in rgb[:3])
    return f"rgb({r},{g},{b})" if alpha is None else f"rgba({r},{g},{b},{alpha})"


def _padded(lo: float, hi: float, frac: float = 0.06) -> tuple[float, float]:
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return (0.0, 1.0)
    if hi <= lo:
        pad = max(abs(lo) * 0.05, 1e-3)
        return (lo - pad, hi + pad)
    pad = (hi - lo) * frac
    return (lo - pad, hi + pad)


def coordination_plot_data(
    curves: Mapping[int, tuple[np.ndarray, np.ndarray]],
    *,
    window_s: Sequence[tuple[float, float]] = (),
    eta_s: float | None = None,
    colours: Mapping[int, Sequence[int]] | None = None,
) -> PlotData:
    """uPlot columns for the coordination functions (cost versus arrival time, as in the thesis figures).

    One series per interval of each vehicle's arrival set (labelled "UAV i", further
    intervals "UAV i (2)", ...), one bracket per team window (up at both edges, along the
    bottom of the chart between them), and a vertical line at the chosen ETA.
    All series share one x column: the union of every curve's samples, the window edges
    and the ETA; each series is NaN outside its own interval only.
    """
    if not curves:
        raise ValueError("coordination plot: expected at least one vehicle curve")
    colours = colours or {}
    pieces: list[tuple[str, str, np.ndarray, np.ndarray]] = []
    ys: list[np.ndarray] = []
    xs: list[np.ndarray] = []
    for vid in sorted(curves):
        theta, cost = curves[vid]
        runs = split_intervals(theta, cost)
        col = _css(colours.get(vid, (60, 60, 60)))
        for k, (t, c) in enumerate(runs):
            label = f"UAV {vid}" if k == 0 else f"UAV {vid} ({k + 1})"
            pieces.append((label, col, t, c))
            xs.append(t)
            ys.append(c)
    windows = []
    for w in window_s:
        a, b = (float(w[0]), float(w[1]))
        if not (math.isfinite(a) and math.isfinite(b) and a <= b):
            raise ValueError(f"window_s: expected finite (a, b) with a <= b, got {w}")
        windows.append((a, b))
        xs.append(np.array([a, b]))
    if eta_s is not None:
        if not math.isfinite(float(eta_s)):
            raise ValueError(f"eta_s: expected a finite time, got {eta_s}")
        xs.append(np.array([float(eta_s)]))
    if not ys:
        raise ValueError("coordination plot: every curve is empty (all costs NaN)")
    yall = np.concatenate(ys)
    y_lo, y_hi = _padded(float(yall.min()), float(yall.max()))
    x = np.unique(np.concatenate(xs))
    span = float(x[-1] - x[0]) if len(x) > 1 else 1.0
    eps = max(span, 1.0) * 1e-7
    # Vertical strokes need two samples at (almost) the same time: each window's left edge
    # a is followed by a + eps, its right edge b by b + eps, and the ETA by ETA + eps.
    extra = [a + eps for a, _ in windows] + [b + eps for _, b in windows]
    if eta_s is not None:
        extra.append(float(eta_s) + eps)
    x = np.unique(np.concatenate([x, np.asarray(extra, dtype=float)]))
    cols: list[np.ndarray] = [x]
    labels, ccols, fills, widths, dots = [], [], [], [], []
    for label, col, t, c in pieces:
        y = np.full(len(x), np.nan)
        inside = (x >= t[0]) & (x <= t[-1])
        y[inside] = np.interp(x[inside], t, c)
        cols.append(y)
        labels.append(label)
        ccols.append(col)
        fills.append(None)
        widths.append(2.0)
        dots.append(len(t) == 1)
    for k, (a, b) in enumerate(windows):
        # A bracket: down the left edge at a, along the bottom, up the right edge at b.
        y = np.full(len(x), np.nan)
        ia, ib = int(np.searchsorted(x, a)), int(np.searchsorted(x, b))
        y[ia : ib + 1] = y_lo + 0.015 * (y_hi - y_lo)
        y[ia] = y_hi
        y[ib + 1] = y_hi
        cols.append(y)
        labels.append("team window")
        ccols.append("rgba(110,110,110,0.7)")
        fills.append(None)
        widths.append(4.0)
        dots.append(False)
    if eta_s is not None:
        y = np.full(len(x), np.nan)
        i0 = int(np.searchsorted(x, float(eta_s)))
        y[i0] = y_lo
        y[i0 + 1] = y_hi
        cols.append(y)
        labels.append(f"ETA {float(eta_s):.1f} s")
        ccols.append("rgb(20,20,20)")
        fills.append(None)
        widths.append(2.0)
        dots.append(False)
    return PlotData(
        columns=tuple(cols),
        labels=tuple(labels),
        colours=tuple(ccols),
        fills=tuple(fills),
        widths=tuple(widths),
        y_range=(y_lo, y_hi),
        x_range=(float(x[0]), float(x[-1])),
        points=tuple(dots),
    )


_TEAM_COLOURS = ((31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189), (255, 127, 14))


def surveillance_plot_data(alphas, team_costs: Mapping[str, Sequence[float]]) -> PlotData:
    """uPlot columns for the surveillance team cost (eq. 4.1) versus alpha (eq. 4.2),
    one series per candidate team (e.g. "all", "healthy")."""
    a = np.asarray(alphas, dtype=float)
    if a.ndim != 1 or a.size < 2:
        raise ValueError(f"alphas: expected shape (A,) with A >= 2, got {a.shape}")
    if np.any(~np.isfinite(a)) or np.any(np.diff(a) <= 0):
        raise ValueError("alphas: expected finite, strictly increasing values")
    if not team_costs:
        raise ValueError("team_costs: expected at least one team")
    cols: list[np.ndarray] = [a]
    labels, colours, fills, widths = [], [], [], []
    for k, (label, costs) in enumerate(team_costs.items()):
        c = np.asarray(costs, dtype=float)
        if c.shape != a.shape:
            raise ValueError(f"team_costs[{label!r}]: expected shape {a.shape}, got {c.shape}")
        if np.any(~np.isfinite(c)):
            raise ValueError(f"team_costs[{label!r}]: expected finite costs")
        cols.append(c)
        labels.append(str(label))
        colours.append(_css(_TEAM_COLOURS[k % len(_TEAM_COLOURS)]))
        fills.append(None)
        widths.append(2.0)
    yall = np.concatenate(cols[1:])
    return PlotData(
        columns=tuple(cols),
        labels=tuple(labels),
        colours=tuple(colours),
        fills=tuple(fills),
        widths=tuple(widths),
        y_range=_padded(float(yall.min()), float(yall.max())),
        x_range=(float(a[0]), float(a[-1])),
        points=tuple(True for _ in labels),
    )
