"""Cost of a path at a speed, as a line in mu (thesis eqs. 3.11-3.14), and the 1 m/s velocity grid.

Cost of a path P at speed v (eqs. 3.11-3.14, v in km/s):
J(P, v) = (1 - kappa) rho T_P / v + kappa v^2 L_P (:func:`path_cost_kmps`, :func:`path_cost`),
with T_P, L_P sums of the stored per-edge T_e, L_e (:mod:`planner.threat_graph`).  Dividing by
(1 - kappa) rho / v, the best path at v minimises T_P + mu L_P with
mu = kappa v^3 / ((1 - kappa) rho) (:func:`_mu_of_v`, :func:`_v_of_mu`; edge weights (1, mu):
:func:`_weights`): the best path as a function of v is the lower envelope of lines in mu, which
is what the three path methods of :mod:`planner.paths` search.  The thesis solves once per
velocity of its 1 m/s grid (Section 3.3, :func:`velocity_grid_mps`).  :class:`PathInfo` is a
path with its L_P and T_P, :class:`PathBand` the best path over a velocity range.

Examples
--------
>>> round(float(path_cost(10.0, 0.0, 100.0, kappa=0.5, rho=0.5)), 12)  # kappa v^2 L, v = 0.1 km/s
0.05
>>> velocity_grid_mps(20, 22.5).tolist()  # v_max added when off the grid
[20.0, 21.0, 22.0, 22.5]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "PathInfo",
    "PathBand",
    "path_cost",
    "path_cost_kmps",
    "velocity_grid_mps",
]


@dataclass(frozen=True, eq=False)
class PathInfo:
    """A waypoint path from a start position to the target.

    nodes: graph nodes after the start (last = target node); waypoints_km: (P, 2) with the
    start first and the target last; length_km = L_P; exposure = T_P (km^-3, power-weighted,
    without rho).
    """

    nodes: tuple[int, ...]
    waypoints_km: np.ndarray
    length_km: float
    exposure: float

    @property
    def key(self) -> tuple[int, ...]:
        return self.nodes


@dataclass(frozen=True, eq=False)
class PathBand:
    """Best path over the velocity range [v_lo_mps, v_hi_mps]."""

    v_lo_mps: float
    v_hi_mps: float
    path: PathInfo


def path_cost_kmps(length_km, exposure, v_kmps, *, kappa: float, rho: float):
    """Eq. 3.12 for a path: (1 - kappa) rho T / v + kappa v^2 L with v in km/s (as eqs. 3.9-3.14);
    broadcasts.  The one home of the formula: :func:`path_cost` and the coordination functions'
    pieces (:meth:`planner.coordination.CoordinationFunction.piece_cost`, c = rho T, rho = 1) call it."""
    return (1.0 - kappa) * rho * np.asarray(exposure) / v_kmps + kappa * v_kmps**2 * np.asarray(length_km)


def path_cost(length_km, exposure, v_mps, *, kappa: float, rho: float):
    """Eq. 3.12 for a path at v in m/s (converted to km/s): :func:`path_cost_kmps`."""
    return path_cost_kmps(length_km, exposure, np.asarray(v_mps, dtype=float) / 1000.0, kappa=kappa, rho=rho)


def velocity_grid_mps(v_min_mps: float, v_max_mps: float) -> np.ndarray:
    """The thesis's 1 m/s velocity grid v_min, v_min + 1, ... <= v_max (m/s), plus v_max if off the
    grid (e.g. a loss-of-effectiveness k * v_max).  The ``thesis`` path method solves once per grid
    velocity (Section 3.3); the surveillance speed is chosen on the same grid (Chapter 4, eqs. 4.6-4.8,
    :mod:`planner.surveillance`)."""
    if not (0 < v_min_mps <= v_max_mps) or not math.isfinite(v_max_mps):
        raise ValueError(f"velocity grid: expected 0 < v_min <= v_max, got {v_min_mps}, {v_max_mps}")
    n = int(math.floor(v_max_mps - v_min_mps + 1e-9))
    grid = v_min_mps + np.arange(n + 1, dtype=float)
    if v_max_mps - grid[-1] > 1e-9:
        grid = np.append(grid, v_max_mps)
    return grid


def _mu_of_v(v_mps, kappa: float, rho: float):
    v = np.asarray(v_mps, dtype=float) / 1000.0
    return kappa * v**3 / ((1.0 - kappa) * rho)


def _v_of_mu(mu: float, kappa: float, rho: float) -> float:
    return 1000.0 * float(np.cbrt(mu * (1.0 - kappa) * rho / kappa))


def _weights(v_mps: float, kappa: float, rho: float) -> tuple[float, float]:
    """Edge weights (on T, on L) proportional to eq. 3.11 at speed v."""
    if (1.0 - kappa) * rho == 0.0:
        return 0.0, 1.0
    return 1.0, float(_mu_of_v(v_mps, kappa, rho))
