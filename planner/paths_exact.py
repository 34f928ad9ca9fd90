"""The ``exact`` path method: supported Pareto paths by dichotomic search, exact band edges (eqs. 3.12-3.14).

At speed v the best path minimises T_P + mu L_P with mu = kappa v^3 / ((1 - kappa) rho)
(:mod:`planner.paths_cost`), so the paths best for some v are the supported points of the
(T_P, L_P) Pareto set.  A dichotomic search (Aneja & Nair 1979 style, :func:`_dichotomic_search`)
finds them with 2 m - 1 shortest-path solves for m paths.  Band edges are where two paths cost
the same (eq. 3.12 equal for both):

    v^3 = rho (1 - kappa) (T_a - T_b) / (kappa (L_b - L_a)).

Unlike the 1 m/s grid of the ``thesis`` method (:mod:`planner.paths_thesis`), the band edges are
exact, and a path best only between two grid velocities is not missed.
"""

from __future__ import annotations

from planner.paths_cost import PathBand, _mu_of_v, _v_of_mu
from planner.paths_tree import TreeSolver
from planner.threat_graph import Join

__all__ = ["exact_bands", "exact_bands_many"]


def exact_bands(solver: TreeSolver, join: Join, v_min_mps: float, v_max_mps: float, *,
                kappa: float, rho: float, rel_tol: float = 1e-12) -> list[PathBand]:
    """Exact method: supported Pareto paths by dichotomic search, exact band edges."""
    return exact_bands_many(solver, [join], [(v_min_mps, v_max_mps)], kappa=kappa, rho=rho, rel_tol=rel_tol)[0]


def exact_bands_many(solver: TreeSolver, joins: list[Join], v_ranges_mps, *, kappa: float, rho: float,
                     rel_tol: float = 1e-12) -> list[list[PathBand]]:
    """:func:`exact_bands` of several starts: their dichotomic searches advance together, one
    level of the recursion at a time, so that each level's trees are solved in one batched
    call (:meth:`TreeSolver.prefetch`).  Same bands as one search per start."""
    v_ranges = [(float(lo), float(hi)) for lo, hi in v_ranges_mps]
    for lo, hi in v_ranges:
        if not (0 < lo <= hi):
            raise ValueError(f"expected 0 < v_min <= v_max, got {lo}, {hi}")
    if (1.0 - kappa) * rho == 0.0 or kappa == 0.0:
        w = (0.0, 1.0) if kappa > 0 else (1.0, 0.0)
        return [[PathBand(lo, hi, solver.best(j, *w))] for j, (lo, hi) in zip(joins, v_ranges)]
    mus = [(float(_mu_of_v(lo, kappa, rho)), float(_mu_of_v(hi, kappa, rho))) for lo, hi in v_ranges]
    solver.prefetch([(1.0, m) for pair in mus for m in pair])
    ends = [(solver.best(j, 1.0, lo), solver.best(j, 1.0, hi)) for j, (lo, hi) in zip(joins, mus)]
    found = _dichotomic_search(solver, joins, ends, mus, rel_tol)
    out = []
    for (v_min, v_max), (pa, _), brk in zip(v_ranges, ends, found):
        bands: list[PathBand] = []
        v_lo, current = v_min, pa
        for mu, _key, q in sorted(brk, key=lambda f: f[:2]):
            v = min(max(_v_of_mu(mu, kappa, rho), v_min), v_max)
            if v > v_lo:
                bands.append(PathBand(v_lo, v, current))
                v_lo = v
            current = q
        bands.append(PathBand(v_lo, v_max, current))
        out.append(bands)
    return out


def _dichotomic_search(solver: TreeSolver, joins, ends, mus, rel_tol: float):
    """Per start, the breakpoints (mu, position in the recursion, path right of mu) between
    the supported Pareto paths best at the ends of [mu_lo, mu_hi] (Aneja & Nair): split
    (p, q) at the mu where they cost the same; a path cheaper there than both is a new
    supported path, else p and q meet at mu.  Sorting by (mu, position) gives the order of
    a depth-first search."""
    found: list[list] = [[] for _ in joins]
    # pending splits: (start, p best at lo, q best at hi, lo, hi, position in the recursion)
    pending = [(i, pa, pb, lo, hi, ()) for i, ((pa, pb), (lo, hi)) in enumerate(zip(ends, mus))]
    while pending:
        work = []
        for i, p, q, lo, hi, key in pending:
            if p.key == q.key or q.length_km >= p.length_km or len(key) > 60:
                continue  # one path, or equal (T, L): a tie, keep p (same cost everywhere)
            mu = min(max((q.exposure - p.exposure) / (p.length_km - q.length_km), lo), hi)
            work.append((i, p, q, lo, hi, key, mu))
        solver.prefetch([(1.0, w[-1]) for w in work])
        pending = []
        for i, p, q, lo, hi, key, mu in work:
            j, nodes = solver.best_nodes(joins[i], 1.0, mu)
            if nodes not in (p.key, q.key):
                c = solver.make_path(joins[i], j, nodes)
                ref = p.exposure + mu * p.length_km
                if c.exposure + mu * c.length_km < ref - rel_tol * abs(ref):
                    pending += [(i, p, c, lo, mu, key + (0,)), (i, c, q, mu, hi, key + (1,))]
                    continue
            found[i].append((mu, key, q))
    return found
