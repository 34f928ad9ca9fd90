"""Shortest-path solves on the threat graph for the path methods (thesis Section 3.3, stage 3).

The thesis finds the best path at each velocity with a shortest-path search on the threat graph
(:mod:`planner.threat_graph`) weighted by eq. 3.11.  All solves here run on the fixed graph from
the target node (the graph is undirected); a vehicle's start is attached through its
:class:`~planner.threat_graph.Join` edges and picks its best first edge.

* :class:`TreeSolver`: shortest-path trees from the target (``scipy.sparse.csgraph.dijkstra``)
  for an edge weighting w_exposure * T_e + w_length * L_e, cached per weighting, several
  weightings per ``dijkstra`` call (block-diagonal copies of the graph); the best path of a
  start and its L_P, T_P (:class:`~planner.paths_cost.PathInfo`).
* :func:`augmented_csr`: the graph with each start as an extra node, for the searches that need
  the start inside the graph (the thesis's all-pairs Floyd-Warshall, Yen's k shortest paths).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import csr_array
from scipy.sparse.csgraph import dijkstra

from planner.errors import NoPathError
from planner.paths_cost import PathInfo
from planner.threat_graph import Join, ThreatGraph

__all__ = ["TreeSolver", "augmented_csr"]


class TreeSolver:
    """Shortest-path trees from the target on a fixed graph, cached per edge weighting."""

    def __init__(self, graph: ThreatGraph):
        self.graph = graph
        self._cache: dict[tuple[float, float], tuple[np.ndarray, np.ndarray]] = {}
        e = graph.edges
        self._edge_id = {(int(a), int(b)): i for i, (a, b) in enumerate(e)}
        self._length = graph.length_km.tolist()  # per edge, as Python floats for the path sums
        self._exposure = graph.exposure.tolist()
        self.solves = 0
        self._csr = graph.csr(1.0, 1.0)  # fixed pattern; data overwritten per weighting
        self._csr.indptr = self._csr.indptr.astype(np.int32)  # dijkstra's own index type: no cast per call
        self._blocks: dict[int, csr_array] = {}  # g copies of the pattern, for prefetch
        self._t = graph.exposure[graph._perm]
        self._l = graph.length_km[graph._perm]

    def tree(self, w_exposure: float, w_length: float) -> tuple[np.ndarray, np.ndarray]:
        key = (float(w_exposure), float(w_length))
        hit = self._cache.get(key)
        if hit is None:
            np.add(w_exposure * self._t, w_length * self._l, out=self._csr.data)
            dist, pred = dijkstra(self._csr, directed=True, indices=self.graph.target_node,
                                  return_predecessors=True)
            self.solves += 1
            hit = (dist, pred)
            if len(self._cache) > 4096:
                self._cache.clear()
            self._cache[key] = hit
        return hit

    def prefetch(self, weightings, *, max_entries: int = 500_000) -> None:
        """Solve the trees of several (w_exposure, w_length) weightings that are not cached yet,
        several per ``dijkstra`` call: G copies of the graph side by side (block diagonal), one
        source per copy.  Each block is searched alone, with the same relaxations in the same
        order as :meth:`tree`, so the trees are the same; only the call overhead (~25 us, most
        of a solve on a graph of the thesis's size) is shared.  max_entries bounds the
        G x (G N) distance array of one call."""
        keys = list(dict.fromkeys((float(a), float(b)) for a, b in weightings))
        keys = [k for k in keys if k not in self._cache]
        n = self.graph.n_nodes
        group = max(1, int(math.sqrt(max_entries / max(n, 1))))
        for i in range(0, len(keys), group):
            batch = keys[i:i + group]
            if len(batch) == 1:
                self.tree(*batch[0])
                continue
            g, big = len(batch), self._block(len(batch))
            w = np.array(batch)
            data = big.data.reshape(g, -1)
            np.add(np.multiply.outer(w[:, 0], self._t), np.multiply.outer(w[:, 1], self._l), out=data)
            dist, pred = dijkstra(big, directed=True, indices=self.graph.target_node + n * np.arange(g),
                                  return_predecessors=True)
            self.solves += g
            own = np.arange(g)
            dist = dist.reshape(g, g, n)[own, own]
            pred = pred.reshape(g, g, n)[own, own]
            pred = np.where(pred >= 0, pred - (n * own)[:, None], pred)
            if len(self._cache) + g > 4096:
                self._cache.clear()
            self._cache.update(zip(batch, zip(dist, pred)))

    def _block(self, g: int) -> csr_array:
        """g copies of the graph's CSR pattern on the diagonal (cached; data is overwritten)."""
        big = self._blocks.get(g)
        if big is None:
            base, n = self._csr, self.graph.n_nodes
            indices = (base.indices[None, :] + (n * np.arange(g))[:, None]).ravel()
            indptr = np.concatenate([[0], (base.indptr[1:][None, :] + (len(base.data) * np.arange(g))[:, None]).ravel()])
            big = self._blocks[g] = csr_array((np.zeros(g * len(base.data)), indices.astype(np.int32),
                                               indptr.astype(np.int32)), shape=(g * n, g * n))
        return big

    def edge_sums(self, nodes) -> tuple[float, float]:
        """(L, T) summed over consecutive graph nodes."""
        length = exposure = 0.0
        for a, b in zip(nodes[:-1], nodes[1:]):
            i = self._edge_id[(a, b) if a < b else (b, a)]
            length += self._length[i]
            exposure += self._exposure[i]
        return length, exposure

    def make_path(self, join: Join, j: int, nodes: tuple[int, ...]) -> PathInfo:
        length, exposure = self.edge_sums(nodes)
        wp = np.empty((len(nodes) + 1, 2))
        wp[0] = join.position_km
        wp[1:] = self.graph.vertices_km[list(nodes)]
        return PathInfo(nodes=nodes, waypoints_km=wp, length_km=length + float(join.length_km[j]),
                        exposure=exposure + float(join.exposure[j]))

    def best_nodes(self, join: Join, w_exposure: float, w_length: float) -> tuple[int, tuple[int, ...]]:
        """The join edge j and the graph nodes of the least w_exposure * T + w_length * L path
        (what :meth:`best` returns, without building it)."""
        dist, pred = self.tree(w_exposure, w_length)
        first = dist[join.nodes] + w_exposure * join.exposure + w_length * join.length_km
        j = int(np.argmin(first))
        if not np.isfinite(first[j]):
            raise NoPathError(f"no path from {join.position_km.tolist()} to the target")
        nodes = [int(join.nodes[j])]
        target, up = self.graph.target_node, memoryview(pred)  # memoryview: indexing gives Python ints
        while nodes[-1] != target:
            nodes.append(up[nodes[-1]])
        return j, tuple(nodes)

    def best(self, join: Join, w_exposure: float, w_length: float) -> PathInfo:
        """Least w_exposure * T + w_length * L path from the join's position to the target."""
        return self.make_path(join, *self.best_nodes(join, w_exposure, w_length))


def augmented_csr(graph: ThreatGraph, joins: list[Join], w_exposure: float, w_length: float) -> csr_array:
    """The graph with each join's position as an extra node (index n_nodes + i): for
    all-pairs (Floyd-Warshall) and Yen, which need the start inside the graph.  Join edges
    are directed out of the start, so no path can pass through another vehicle's start.
    The graph's CSR arrays with one row appended per start (columns sorted, inf edges left out)."""
    n = graph.n_nodes
    data = [w_exposure * graph.exposure[graph._perm] + w_length * graph.length_km[graph._perm]]  # graph.csr's
    indices, counts = [graph._indices], []
    for j in joins:
        w = w_exposure * j.exposure + w_length * j.length_km
        ok = np.flatnonzero(np.isfinite(w))
        ok = ok[np.argsort(j.nodes[ok], kind="stable")]
        data.append(w[ok])
        indices.append(j.nodes[ok].astype(np.int32))
        counts.append(len(ok))
    indptr = np.concatenate([graph._indptr, graph._indptr[-1] + np.cumsum(counts, dtype=np.intp)]).astype(np.int32)
    m = n + len(joins)
    return csr_array((np.concatenate(data), np.concatenate(indices), indptr), shape=(m, m))  # 32-bit, as yen wants
