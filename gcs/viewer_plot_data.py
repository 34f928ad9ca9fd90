"""Plot data for the mission viewer's two charts, as plain numpy (no viser import).

- the coordination functions (thesis eqs. 3.15-3.19): each vehicle's cost versus arrival
  time theta over its arrival set, the team window and the arrival time chosen (a mission
  time, "arrives at t"; the ETA is the duration to it); for tight and loose sequencing
  (Section 3.1, Fig. 3.5) a vertical line at each vehicle's own arrival and, for
  loose sequencing, each vehicle's arrival window, in the vehicle's colour;
- the surveillance team cost versus alpha (eq. 4.1 for each candidate team, alpha of eq. 4.2),
  with a vertical marker at the scenario's alpha.

uPlot joins a series' points across NaN gaps and takes NaN into its auto-range, so every
interval of a vehicle's arrival set becomes its own series (NaN only before and after it)
and the y range is computed here and passed explicitly.  :mod:`gcs.viewer_plots` draws a
:class:`PlotData`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["split_intervals", "PlotData", "coordination_plot_data", "surveillance_plot_data"]

_TEAM_COLOURS = ((31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189), (255, 127, 14))
_WINDOW_CSS = "rgba(60,140,60,0.9)"
_ARRIVAL_CSS = "rgb(20,20,20)"
_ALPHA_CSS = "rgb(20,20,20)"
WINDOW_TICK = 0.08  # a team window's end ticks rise this fraction of the y range from the bottom
WINDOW_BASE = 0.015  # ... and its bar runs this far above the bottom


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


@dataclass(frozen=True, eq=False)
class _Series:
    label: str
    css: str
    y: np.ndarray  # on the shared x column
    width: float = 2.0
    dots: bool = False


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


def _plot_data(x: np.ndarray, series: Sequence[_Series], y_range: tuple[float, float]) -> PlotData:
    return PlotData(
        columns=(x, *(s.y for s in series)),
        labels=tuple(s.label for s in series),
        colours=tuple(s.css for s in series),
        fills=tuple(None for _ in series),
        widths=tuple(s.width for s in series),
        y_range=y_range,
        x_range=(float(x[0]), float(x[-1])),
        points=tuple(s.dots for s in series),
    )


# --------------------------------------------------------------------------- coordination


def _intervals(curves, colours) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    """(label, css, theta, cost) per interval: "UAV i", further intervals "UAV i (2)", ..."""
    pieces = []
    for vid in sorted(curves):
        theta, cost = curves[vid]
        col = _css(colours.get(vid, (60, 60, 60)))
        for k, (t, c) in enumerate(split_intervals(theta, cost)):
            pieces.append((f"UAV {vid}" if k == 0 else f"UAV {vid} ({k + 1})", col, t, c))
    return pieces


def _checked_windows(window_s) -> list[tuple[float, float]]:
    out = []
    for w in window_s:
        a, b = (float(w[0]), float(w[1]))
        if not (math.isfinite(a) and math.isfinite(b) and a <= b):
            raise ValueError(f"window_s: expected finite (a, b) with a <= b, got {w}")
        out.append((a, b))
    return out


def _shared_x(pieces, windows, arrival_t_s: float | None, marks_s=()) -> np.ndarray:
    """The union of every interval's samples, the window edges and the arrival time.  Vertical
    strokes need two samples at (almost) the same time: each window's left edge a is followed by
    a + eps, its right edge b by b + eps, and the arrival time t by t + eps."""
    lines = ([arrival_t_s] if arrival_t_s is not None else []) + [float(m) for m in marks_s]
    marks = [np.array([a, b]) for a, b in windows] + [np.array(lines, dtype=float)]
    x = np.unique(np.concatenate([t for _, _, t, _ in pieces] + marks))
    eps = max(float(x[-1] - x[0]) if len(x) > 1 else 1.0, 1.0) * 1e-7
    extra = [a + eps for a, _ in windows] + [b + eps for _, b in windows] + [t + eps for t in lines]
    return np.unique(np.concatenate([x, np.asarray(extra, dtype=float)]))


def _window_bracket(x: np.ndarray, a: float, b: float, y_lo: float, y_hi: float) -> np.ndarray:
    """A low bracket along the bottom of the chart: a short tick up at a and at b, the bar
    between them (never a full-height bar that hides the curves)."""
    y = np.full(len(x), np.nan)
    ia, ib = int(np.searchsorted(x, a)), int(np.searchsorted(x, b))
    y[ia : ib + 1] = y_lo + WINDOW_BASE * (y_hi - y_lo)
    y[ia] = y[ib + 1] = y_lo + WINDOW_TICK * (y_hi - y_lo)
    return y


def _vline(x: np.ndarray, at: float, y_lo: float, y_hi: float) -> np.ndarray:
    """A vertical line at x = ``at`` (its two samples, from :func:`_shared_x`)."""
    y = np.full(len(x), np.nan)
    i0 = int(np.searchsorted(x, at))
    y[i0] = y_lo
    y[i0 + 1] = y_hi
    return y


def _checked_coordination(curves, window_s, arrival_t_s, colours, arrivals_s, vehicle_windows_s):
    """The coordination plot's inputs checked: (pieces, team windows, arrival time, arrivals, own windows)."""
    if not curves:
        raise ValueError("coordination plot: expected at least one vehicle curve")
    pieces = _intervals(curves, colours or {})
    windows = _checked_windows(window_s)
    if arrival_t_s is not None:
        if not math.isfinite(float(arrival_t_s)):
            raise ValueError(f"arrival_t_s: expected a finite time, got {arrival_t_s}")
        arrival_t_s = float(arrival_t_s)
    if not pieces:
        raise ValueError("coordination plot: every curve is empty (all costs NaN)")
    arrivals = {int(k): float(v) for k, v in (arrivals_s or {}).items()}
    if not all(math.isfinite(t) for t in arrivals.values()):
        raise ValueError(f"arrivals_s: expected finite times, got {arrivals}")
    own = dict(zip(sorted((vehicle_windows_s or {})), _checked_windows(
        [vehicle_windows_s[k] for k in sorted(vehicle_windows_s or {})])))
    return pieces, windows, arrival_t_s, arrivals, own


def coordination_plot_data(
    curves: Mapping[int, tuple[np.ndarray, np.ndarray]],
    *,
    window_s: Sequence[tuple[float, float]] = (),
    arrival_t_s: float | None = None,
    colours: Mapping[int, Sequence[int]] | None = None,
    arrivals_s: Mapping[int, float] | None = None,
    vehicle_windows_s: Mapping[int, tuple[float, float]] | None = None,
) -> PlotData:
    """uPlot columns for the coordination functions (cost versus arrival time, as in the thesis figures).

    One series per interval of each vehicle's arrival set (labelled "UAV i", further
    intervals "UAV i (2)", ...), one low bracket per team window (a short tick at both edges,
    a bar along the bottom of the chart between them), and a vertical line at the arrival time
    chosen, ``arrival_t_s`` (mission time, labelled "arrives at t = ... s").
    All series share one x column: the union of every curve's samples, the window edges
    and the arrival time; each series is NaN outside its own interval only.  ``arrivals_s`` (tight
    and loose sequencing): a vertical line at each vehicle's own arrival T_i instead of the team's
    line; ``vehicle_windows_s``: each vehicle's window [T_S + Delta_i, T_S + Delta_i + tau_i]
    as a bracket in its colour (loose sequencing, the shaded regions of Fig. 3.5).
    """
    pieces, windows, arrival_t_s, arrivals, own = _checked_coordination(
        curves, window_s, arrival_t_s, colours, arrivals_s, vehicle_windows_s)
    yall = np.concatenate([c for _, _, _, c in pieces])
    y_lo, y_hi = _padded(float(yall.min()), float(yall.max()))
    x = _shared_x(pieces, windows + list(own.values()), None if arrivals else arrival_t_s, arrivals.values())
    series = []
    for label, col, t, c in pieces:
        y = np.full(len(x), np.nan)
        inside = (x >= t[0]) & (x <= t[-1])
        y[inside] = np.interp(x[inside], t, c)
        series.append(_Series(label, col, y, dots=len(t) == 1))
    series += [_Series("team window", _WINDOW_CSS, _window_bracket(x, a, b, y_lo, y_hi), width=3.0)
               for a, b in windows]
    vcol = lambda vid: _css((colours or {}).get(vid, (60, 60, 60)))  # noqa: E731
    for vid, (a, b) in own.items():
        series.append(_Series(f"UAV {vid} window", vcol(vid), _window_bracket(x, a, b, y_lo, y_hi), width=5.0))
    for vid, t in sorted(arrivals.items()):
        series.append(_Series(f"UAV {vid} T_i {t:.1f} s", vcol(vid), _vline(x, t, y_lo, y_hi), width=1.5))
    if arrival_t_s is not None and not arrivals:
        series.append(_Series(f"arrives at t = {arrival_t_s:.1f} s", _ARRIVAL_CSS,
                              _vline(x, arrival_t_s, y_lo, y_hi)))
    data = _plot_data(x, series, (y_lo, y_hi))
    if arrivals:  # a sequence: the x axis around the arrivals and windows (the part Fig. 3.5 shows)
        marks = list(arrivals.values()) + [t for w in own.values() for t in w]
        lo, hi = min(marks), max(marks)
        pad = max(0.5 * (hi - lo), 30.0)
        data = dataclasses.replace(data, x_range=(max(float(x[0]), lo - pad), min(float(x[-1]), hi + pad)))
    return data


# --------------------------------------------------------------------------- surveillance


def _with_alpha(a: np.ndarray, alpha: float) -> np.ndarray:
    """The alphas and the marker's two samples: at ``alpha`` and just after it."""
    eps = 1e-7 * float(a[-1] - a[0])
    return np.unique(np.concatenate([a, [alpha, alpha + eps]]))


def surveillance_plot_data(alphas, team_costs: Mapping[str, Sequence[float]], *,
                           alpha: float | None = None) -> PlotData:
    """uPlot columns for the surveillance team cost (eq. 4.1) versus alpha (eq. 4.2),
    one series per candidate team (e.g. "all", "healthy"), dots at the computed alphas, and
    with ``alpha`` (within the alphas' range) a vertical line there ("alpha 0.5 (scenario)";
    the curves are joined linearly across it)."""
    a = np.asarray(alphas, dtype=float)
    if a.ndim != 1 or a.size < 2:
        raise ValueError(f"alphas: expected shape (A,) with A >= 2, got {a.shape}")
    if np.any(~np.isfinite(a)) or np.any(np.diff(a) <= 0):
        raise ValueError("alphas: expected finite, strictly increasing values")
    if not team_costs:
        raise ValueError("team_costs: expected at least one team")
    if alpha is not None and not (math.isfinite(alpha) and a[0] <= alpha <= a[-1]):
        raise ValueError(f"alpha: expected a value in [{a[0]:g}, {a[-1]:g}], got {alpha}")
    x = a if alpha is None else _with_alpha(a, float(alpha))
    series = []
    for k, (label, costs) in enumerate(team_costs.items()):
        c = np.asarray(costs, dtype=float)
        if c.shape != a.shape:
            raise ValueError(f"team_costs[{label!r}]: expected shape {a.shape}, got {c.shape}")
        if np.any(~np.isfinite(c)):
            raise ValueError(f"team_costs[{label!r}]: expected finite costs")
        y = np.interp(x, a, c)  # exact at the alphas; joined linearly across the marker's samples
        series.append(_Series(str(label), _css(_TEAM_COLOURS[k % len(_TEAM_COLOURS)]), y, dots=True))
    yall = np.concatenate([s.y for s in series])
    y_range = _padded(float(yall.min()), float(yall.max()))
    if alpha is not None:
        series.append(_Series(f"alpha {alpha:g} (scenario)", _ALPHA_CSS, _vline(x, float(alpha), *y_range),
                              width=1.5))
    return _plot_data(x, series, y_range)
