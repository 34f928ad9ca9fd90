"""Best paths over a velocity range: methods ``thesis``, ``exact`` and ``envelope`` (SPEC 4.3).

Cost of a path P at speed v (eqs. 3.11-3.14, v in km/s):
J(P, v) = (1 - kappa) rho T_P / v + kappa v^2 L_P, with T_P, L_P sums of the stored
per-edge T_e, L_e (:mod:`planner.threat_graph`).  Dividing by (1 - kappa) rho / v, the best
path at v minimises T_P + mu L_P with mu = kappa v^3 / ((1 - kappa) rho): the best path as a
function of v is the lower envelope of lines in mu (:mod:`planner.paths_cost`).

* ``thesis`` (Section 3.3, :mod:`planner.paths_thesis`): one shortest-path solve per velocity
  of the 1 m/s grid v_min, v_min + 1, ... (v_max itself is added when it is not on the grid, so
  the arrival set reaches L / v_max).  Dijkstra from the target by default, or the thesis's
  Floyd-Warshall all-pairs solve per velocity (``solver="floyd-warshall"``, the baseline).
  Consecutive grid velocities with the same best path form a band.
* ``exact`` (:mod:`planner.paths_exact`): the paths best for some v are the supported points of
  the (T_P, L_P) Pareto set; a dichotomic search (Aneja & Nair 1979 style) finds them with
  2 m - 1 shortest-path solves for m paths.  Band edges are where two paths cost the same:
  v^3 = rho (1 - kappa) (T_a - T_b) / (kappa (L_b - L_a)).
* ``envelope`` (:mod:`planner.paths_envelope`): candidate paths from Yen's k shortest loopless
  paths (scipy.sparse.csgraph.yen) at a few velocities plus the ``exact`` set; each is feasible
  over the whole [v_min, v_max] (the lower envelope is taken in :mod:`planner.coordination`).

All solves run on the fixed graph from the target node (undirected graph); a vehicle's
start is attached through its :class:`~planner.threat_graph.Join` edges
(:mod:`planner.paths_tree`).  This module holds the choice of method and is the façade of those
modules: every name below is importable from here.
"""

from __future__ import annotations

from planner.choices import Choice
from planner.paths_cost import (
    PathBand,
    PathInfo,
    _weights,  # noqa: F401  (tests use it through this module)
    path_cost,
    path_cost_kmps,
    velocity_grid_mps,
)
from planner.paths_envelope import _yen_in_corridor, envelope_candidates  # noqa: F401  (_yen_in_corridor: tests)
from planner.paths_exact import exact_bands, exact_bands_many
from planner.paths_thesis import thesis_bands, thesis_bands_floyd_warshall
from planner.paths_tree import TreeSolver, augmented_csr

__all__ = [
    "PathMethod",
    "ShortestPathSolver",
    "PathInfo",
    "PathBand",
    "path_cost",
    "path_cost_kmps",
    "velocity_grid_mps",
    "TreeSolver",
    "augmented_csr",
    "thesis_bands",
    "thesis_bands_floyd_warshall",
    "exact_bands",
    "exact_bands_many",
    "envelope_candidates",
]


class PathMethod(Choice):
    """How the best paths over a velocity range are found (the three methods above)."""

    THESIS = "thesis"  # Section 3.3: one solve per 1 m/s grid velocity
    EXACT = "exact"  # supported Pareto paths, exact band edges
    ENVELOPE = "envelope"  # Yen's k shortest paths + the exact set, lower envelope


class ShortestPathSolver(Choice):
    """How the ``thesis`` method solves its shortest paths (same paths either way)."""

    DIJKSTRA = "dijkstra"  # one tree from the target per grid velocity (the default)
    FLOYD_WARSHALL = "floyd-warshall"  # all pairs per grid velocity, as the thesis (the benchmarks' baseline)

