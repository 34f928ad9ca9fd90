"""Threat graph (SPEC 4.1): clipped Voronoi of the radars, target/start joins, stored T_e, L_e."""

import numpy as np
import pytest
import shapely
from scipy.integrate import quad
from scipy.sparse.csgraph import connected_components

from planner.scenario import load_scenario
from planner.threat_graph import build_threat_graph

AREA = np.array([[0, 0], [60, 0], [60, 50], [0, 50]], dtype=float)


def quad_T(radars, p0, p1):
    u = p1 - p0
    length = float(np.hypot(*u))
    total = 0.0
    for h in radars:
        def f(x, h=h):
            d = h - (p0 + x / length * u)
            return 1.0 / float(d @ d) ** 2
        total += quad(f, 0.0, length, epsabs=0.0, epsrel=1e-12, limit=200)[0]
    return total


@pytest.fixture(scope="module")
def thesis_graph():
    s = load_scenario("thesis")
    return s, build_threat_graph(s.radars_km, s.area_km, s.target_km, connect_k=s.planner.connect_k)


def test_edges_are_voronoi_ridges(thesis_graph):
    s, g = thesis_graph
    joins = (g.edges == g.target_node).any(axis=1)
    for a, b in g.edges[~joins]:
        for t in (0.25, 0.5, 0.75):
            p = g.vertices_km[a] + t * (g.vertices_km[b] - g.vertices_km[a])
            d = np.sort(np.hypot(*(s.radars_km - p).T))
            assert d[1] - d[0] == pytest.approx(0.0, abs=1e-8)  # equidistant from its two nearest radars


def test_nodes_inside_area_and_ridges_reach_boundary(thesis_graph):
    s, g = thesis_graph
    area = s.area
    pts = shapely.points(g.vertices_km)
    assert (shapely.distance(pts, area) < 1e-9).all()
    on_boundary = shapely.distance(pts, area.exterior) < 1e-9
    assert on_boundary.sum() >= 4  # unbounded and crossing ridges were extended and clipped


def test_stored_costs_match_independent_computation(thesis_graph):
    s, g = thesis_graph
    p0, p1 = g.vertices_km[g.edges[:, 0]], g.vertices_km[g.edges[:, 1]]
    assert np.allclose(g.length_km, np.hypot(*(p1 - p0).T), rtol=1e-14)
    for e in [0, len(g.edges) // 3, len(g.edges) // 2, len(g.edges) - 1]:
        assert g.exposure[e] == pytest.approx(quad_T(s.radars_km, p0[e], p1[e]), rel=1e-9)


def test_connected_and_target_joined(thesis_graph):
    s, g = thesis_graph
    n, labels = connected_components(g.csr(1.0, 1.0), directed=False)
    assert n == 1
    assert np.allclose(g.target_km, s.target_km)
    assert (g.edges == g.target_node).any(axis=1).sum() == s.planner.connect_k


def test_join_is_k_nearest_and_does_not_touch_the_graph(thesis_graph):
    s, g = thesis_graph
    before = (g.vertices_km.copy(), g.edges.copy(), g.exposure.copy())
    rng = np.random.default_rng(0)
    for _ in range(20):
        p = rng.uniform([0, 0], [60, 50])
        j = g.join(p)
        d = np.hypot(*(g.vertices_km - p).T)
        assert set(j.nodes.tolist()) == set(np.argsort(d)[: g.connect_k].tolist())
        assert np.allclose(j.length_km, d[j.nodes])
        k = int(rng.integers(len(j.nodes)))
        assert j.exposure[k] == pytest.approx(quad_T(s.radars_km, p, g.vertices_km[j.nodes[k]]), rel=1e-9)
    assert all(np.array_equal(a, b) for a, b in zip(before, (g.vertices_km, g.edges, g.exposure)))


def test_collinear_and_few_radars_build():
    target = np.array([55.0, 25.0])
    for radars in (np.array([[10.0, 25.0], [20.0, 25.0], [30.0, 25.0]]), np.array([[30.0, 25.0]]),
                   np.array([[20.0, 10.0], [30.0, 30.0]])):
        g = build_threat_graph(radars, AREA, target, connect_k=3)
        assert np.isfinite(g.exposure).all()
        assert len(g.edges) >= (1 if len(radars) > 1 else 0)
        j = g.join([2.0, 2.0])
        assert len(j.nodes) >= 1  # a start can always be joined
        joins = (g.edges == g.target_node).any(axis=1)
        for a, b in g.edges[~joins]:
            p = 0.5 * (g.vertices_km[a] + g.vertices_km[b])
            d = np.sort(np.hypot(*(radars - p).T))
            if len(radars) > 1:
                assert d[1] - d[0] == pytest.approx(0.0, abs=1e-8)


def test_radar_on_a_ridge_gives_a_forbidden_edge_not_nan():
    # four radars in a square: the centre is a Voronoi vertex; a fifth radar there lies on ridges
    radars = np.array([[20.0, 20.0], [40.0, 20.0], [40.0, 40.0], [20.0, 40.0], [30.0, 45.0]])
    g = build_threat_graph(radars, AREA, np.array([55.0, 5.0]), connect_k=2)
    assert not np.isnan(g.exposure).any()


def test_bad_input():
    with pytest.raises(ValueError, match="distinct"):
        build_threat_graph(np.array([[1.0, 1.0], [1.0, 1.0], [5.0, 5.0]]), AREA, np.array([55.0, 25.0]))
    with pytest.raises(ValueError, match="shape"):
        build_threat_graph(np.zeros((3, 3)), AREA, np.array([55.0, 25.0]))
    with pytest.raises(ValueError, match="connect_k"):
        build_threat_graph(np.array([[1.0, 1.0], [9.0, 1.0], [5.0, 5.0]]), AREA, np.array([55.0, 25.0]), connect_k=0)
    s = load_scenario("thesis")
    g = build_threat_graph(s.radars_km, s.area_km, s.target_km)
    with pytest.raises(ValueError, match="position"):
        g.join([1.0, 2.0, 3.0])
