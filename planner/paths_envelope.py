"""The ``envelope`` path method's candidates: Yen's k shortest loopless paths plus the exact set.

The best path over a velocity range is the lower envelope, in v, of the costs of eq. 3.12 of
candidate paths (the envelope itself is taken in :mod:`planner.coordination`).  The candidates
(:func:`envelope_candidates`) are the ``exact`` set (:mod:`planner.paths_exact`) plus Yen's k
shortest loopless paths (``scipy.sparse.csgraph.yen``) at v_min, v_max and the middle of every
exact band; each is feasible over the whole [v_min, v_max].  Yen runs on a corridor of the graph
around the best path (:func:`_yen_in_corridor`), with the same paths as on the whole graph.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra, yen

from planner.paths_cost import PathBand, PathInfo, _weights
from planner.paths_exact import exact_bands
from planner.paths_tree import TreeSolver, augmented_csr
from planner.threat_graph import Join

__all__ = ["envelope_candidates"]


_CORRIDOR_MIN_NODES = 300  # below this, Yen on the whole graph is as fast as the corridor's extra solve


def _yen_in_corridor(g: csr_array, source: int, target: int, k: int, to_target: np.ndarray) -> np.ndarray:
    """``yen(g, source, target, k)`` predecessors (M, N), computed on the corridor of nodes v
    with d(source, v) + d(v, target) <= C.  Every node of a path of cost <= C is in that
    corridor, so when the corridor's k shortest loopless paths all cost <= C they are the
    graph's own (paths of cost <= C are the same in both); else C grows and Yen runs again.
    The corridor keeps the nodes' order, so Yen meets them in the same order.  to_target:
    d(v, target) for every node (the tree from the target at the same weights)."""
    n = g.shape[0]
    if n <= _CORRIDOR_MIN_NODES:
        return np.atleast_2d(yen(g, source, target, k, directed=True, return_predecessors=True)[1])
    via = dijkstra(g, directed=True, indices=source) + to_target
    reachable = int(np.isfinite(via).sum())  # nodes on no source-target path are never needed
    if not np.isfinite(via[target]):
        return np.full((0, n), -9999, dtype=np.int64)
    best, margin = float(via[target]), 0.02
    while True:
        limit = best * (1.0 + margin)
        keep = np.flatnonzero(via <= limit * (1.0 + 1e-9))
        sub = g[keep][:, keep].tocsr()
        sub.indices, sub.indptr = sub.indices.astype(np.int32), sub.indptr.astype(np.int32)
        dist, pred = yen(sub, int(np.searchsorted(keep, source)), int(np.searchsorted(keep, target)), k,
                         directed=True, return_predecessors=True)
        if len(keep) >= reachable or (len(dist) == k and dist.max() <= limit):
            break
        margin *= 4.0
    pred = np.atleast_2d(pred)
    full = np.full((len(pred), n), -9999, dtype=np.int64)
    full[:, keep] = np.where(pred >= 0, keep[np.maximum(pred, 0)], -9999)
    return full


def envelope_candidates(solver: TreeSolver, join: Join, v_min_mps: float, v_max_mps: float, *,
                        kappa: float, rho: float, k: int = 8,
                        exact: list[PathBand] | None = None) -> list[PathInfo]:
    """Envelope method's candidates: the exact set plus Yen's k shortest loopless paths at
    v_min, v_max and the middle of every exact band (deduplicated by node sequence)."""
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    graph = solver.graph
    if exact is None:
        exact = exact_bands(solver, join, v_min_mps, v_max_mps, kappa=kappa, rho=rho)
    out: dict[tuple[int, ...], PathInfo] = {b.path.key: b.path for b in exact}
    vs = {float(v_min_mps), float(v_max_mps)} | {0.5 * (b.v_lo_mps + b.v_hi_mps) for b in exact}
    n = graph.n_nodes
    weights = [_weights(v, kappa, rho) for v in sorted(vs)]
    solver.prefetch(weights)
    for a, b in weights:
        g = augmented_csr(graph, [join], a, b)
        to_target = solver.tree(a, b)[0]
        via_join = to_target[join.nodes] + a * join.exposure + b * join.length_km
        pred = _yen_in_corridor(g, n, graph.target_node, k, np.append(to_target, via_join.min()))
        for row in pred:
            seq = [graph.target_node]
            while seq[-1] != n:
                p = int(row[seq[-1]])
                if p < 0:
                    break
                seq.append(p)
            if seq[-1] != n:
                continue
            nodes = tuple(reversed(seq[:-1]))
            if nodes in out or n in nodes:
                continue
            hits = np.flatnonzero(join.nodes == nodes[0])
            out[nodes] = solver.make_path(join, int(hits[0]), nodes)
    return list(out.values())
