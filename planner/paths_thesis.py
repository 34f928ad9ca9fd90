"""The ``thesis`` path method: one shortest-path solve per 1 m/s grid velocity (thesis Section 3.3).

The thesis finds the best path at each velocity v_min, v_min + 1, ... of its 1 m/s grid (v_max
itself is added when it is not on the grid, so the arrival set reaches L / v_max:
:func:`~planner.paths_cost.velocity_grid_mps`), each under the edge cost of eq. 3.11.
Consecutive grid velocities with the same best path form a band (:func:`_group_grid`).

* :func:`thesis_bands`: Dijkstra from the target per grid velocity (the default; trees of
  :class:`~planner.paths_tree.TreeSolver`, batched).
* :func:`thesis_bands_floyd_warshall`: the thesis's Floyd-Warshall all-pairs solve per grid
  velocity, as printed, on the graph with every start inside it (the benchmarks' baseline).
  Same paths either way.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse.csgraph import floyd_warshall

from planner.errors import NoPathError
from planner.paths_cost import PathBand, PathInfo, _weights, velocity_grid_mps
from planner.paths_tree import TreeSolver, augmented_csr
from planner.threat_graph import Join

__all__ = ["thesis_bands", "thesis_bands_floyd_warshall"]


def _group_grid(grid: np.ndarray, paths: list[PathInfo]) -> list[PathBand]:
    bands: list[PathBand] = []
    start = 0
    for i in range(1, len(grid) + 1):
        if i == len(grid) or paths[i].key != paths[start].key:
            bands.append(PathBand(float(grid[start]), float(grid[i - 1]), paths[start]))
            start = i
    return bands


def thesis_bands(solver: TreeSolver, join: Join, v_min_mps: float, v_max_mps: float, *,
                 kappa: float, rho: float) -> list[PathBand]:
    """Thesis method with Dijkstra: best path per 1 m/s grid velocity, grouped into bands."""
    grid = velocity_grid_mps(v_min_mps, v_max_mps)
    weights = [_weights(v, kappa, rho) for v in grid]
    solver.prefetch(weights)
    paths = [solver.best(join, *w) for w in weights]
    return _group_grid(grid, paths)


def thesis_bands_floyd_warshall(solver: TreeSolver, joins: list[Join], v_ranges_mps, *, kappa: float,
                                rho: float) -> list[list[PathBand]]:
    """Thesis method as printed: an all-pairs Floyd-Warshall solve per grid velocity on the
    graph with every start inside it (the baseline of the benchmarks)."""
    graph = solver.graph
    n = graph.n_nodes
    grids = [velocity_grid_mps(lo, hi) for lo, hi in v_ranges_mps]
    vels = np.unique(np.concatenate(grids))
    best: dict[float, list[PathInfo]] = {}
    for v in vels:
        a, b = _weights(float(v), kappa, rho)
        _, pred = floyd_warshall(augmented_csr(graph, joins, a, b), directed=True, return_predecessors=True)
        row = []
        for i, join in enumerate(joins):
            s = n + i
            seq = [graph.target_node]
            while seq[-1] != s:
                p = int(pred[s, seq[-1]])
                if p < 0:
                    raise NoPathError(f"no path from {join.position_km.tolist()} to the target")
                seq.append(p)
            nodes = tuple(reversed(seq[:-1]))
            j = int(np.flatnonzero(join.nodes == nodes[0])[0])
            row.append(solver.make_path(join, j, nodes))
        best[float(v)] = row
    return [_group_grid(g, [best[float(v)][i] for v in g]) for i, g in enumerate(grids)]
