"""Coordination functions, team window and team ETA (eqs. 3.15-3.19) vs the thesis (SPEC 4.4)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from planner.coordination import (CoordinationFunction, intersect_intervals, merge_intervals, team_optimum,
                                  team_window, window_integrals)

K = 0.5


def cf(paths, lo, hi):
    return CoordinationFunction.from_paths([p[0] for p in paths], [p[1] for p in paths], lo, hi, kappa=K)


# SPEC 4.4 reference vectors (Tables 3.1-3.3: per-path (L km, c), bands in m/s)
UAV1 = cf([(92.2658, 0.10988), (79.1078, 0.12342), (63.8956, 0.15375)], [89, 101, 126], [100, 125, 220])
UAV2 = cf([(75.8189, 0.10848), (54.1408, 0.12724), (47.8556, 0.13614)], [89, 96, 113], [95, 112, 220])
UAV3 = cf([(48.3932, 0.12645)], [89], [220])


def test_piece_costs_reproduce_tables_3_1_to_3_3():
    # Table 3.1 cost ranges, e.g. band 126-220 on 63.8956 km: 1.1173 - 1.8957
    assert UAV1.piece_cost(1000 * 63.8956 / 126)[2] == pytest.approx(1.1173, abs=1e-3)
    assert UAV1.piece_cost(1000 * 63.8956 / 220)[2] == pytest.approx(1.8957, abs=1e-3)
    ends = sorted(UAV2.piece_cost(1000 * 54.1408 / np.array([96.0, 112.0]))[:, 1])
    assert ends == pytest.approx([0.9076, 0.9122], abs=1e-3)  # printed as min - max
    th = np.linspace(1000 * 48.3932 / 220, 1000 * 48.3932 / 89, 20001)
    j3 = UAV3(th)  # Table 3.3 / Fig. 3.13: UAV3's cost falls until about 441 s, then rises
    assert j3.min() == pytest.approx(0.8675, abs=1e-3) and th[np.argmin(j3)] == pytest.approx(441, abs=3)
    assert max(j3[0], j3[-1]) == pytest.approx(1.4585, abs=1e-3)
    # SPEC 2: UAV1's fuel share at 126 m/s
    assert K * 0.126**2 * 63.8956 == pytest.approx(0.5072, abs=1e-4)


def test_table_3_4_healthy_team_eta():
    w = team_window([UAV1, UAV2, UAV3])
    assert len(w) == 2
    assert w[0] == pytest.approx((290.4, 423.5), abs=0.05)
    assert w[1] == pytest.approx((483.4, 507.1), abs=0.05)
    o = team_optimum([UAV1, UAV2, UAV3])
    assert o.theta_s == pytest.approx(507.1, abs=0.05)  # at a window edge
    assert o.team_cost == pytest.approx(2.9047, abs=1e-3)
    v = [1000 * f.length_km[k] / o.theta_s for f, k in zip((UAV1, UAV2, UAV3), o.pieces)]
    assert v == pytest.approx([126.0, 106.8, 95.4], abs=0.05)
    # the other window's best (Table 3.4, first row) is at its right edge, and worse
    o1 = team_optimum([UAV1, UAV2, UAV3], (w[0],))
    assert o1.theta_s == pytest.approx(423.5, abs=0.05) and o1.team_cost > o.team_cost


def test_table_3_7_pair_optima():
    a1 = cf([(26.6471, 0.02804)], 89, 110)
    a2 = cf([(22.3277, 0.0645)], 89, 220)
    a3 = cf([(18.2988, 0.0416)], 89, 220)
    assert team_window([a1, a2, a3]) == ()
    w12, w23 = team_window([a1, a2]), team_window([a2, a3])
    assert w12[0] == pytest.approx((242.25, 250.87), abs=0.01)
    assert w23[0] == pytest.approx((101.49, 205.60), abs=0.01)
    o12, o23 = team_optimum([a1, a2]), team_optimum([a2, a3])
    assert o12.theta_s == pytest.approx(248.0, abs=3) and o12.team_cost == pytest.approx(0.7330, abs=1e-3)
    assert o23.theta_s == pytest.approx(188.4, abs=3) and o23.team_cost == pytest.approx(0.7294, abs=1e-3)


def brute_min(funcs, window, scale=1.0, slope=0.0, step=1e-2):
    # a fine grid plus every piece endpoint (phi jumps there; its minimum may sit on one)
    ends = np.concatenate([np.concatenate([f.theta_lo_s, f.theta_hi_s]) for f in funcs])
    ends = ends[[any(a <= e <= b for a, b in window) for e in ends]]
    th = np.concatenate([np.arange(a, b, step) for a, b in window] + [np.array([b for _, b in window]), ends])
    obj = scale * sum(f(th) for f in funcs) + slope * th
    i = int(np.argmin(obj))
    return th[i], obj[i]


@st.composite
def random_function(draw, overlapping=False):
    n = draw(st.integers(1, 4))
    lengths = sorted((draw(st.floats(15, 90)) for _ in range(n)), reverse=True)
    cs = [draw(st.floats(0.005, 0.2)) for _ in range(n)]
    if overlapping:
        lo, hi = [89.0] * n, [draw(st.floats(100, 220)) for _ in range(n)]
    else:
        edges = sorted(draw(st.floats(90, 219)) for _ in range(n - 1))
        lo, hi = [89.0] + edges, edges + [220.0]
    return CoordinationFunction.from_paths(lengths, cs, lo, hi, kappa=K)


@settings(max_examples=40, deadline=None)
@given(st.lists(random_function(overlapping=True), min_size=1, max_size=3),
       st.floats(0, 1), st.floats(0, 0.01))
def test_team_optimum_beats_a_fine_grid(funcs, scale, slope):
    w = team_window(funcs)
    if not w:
        assert team_optimum(funcs) is None
        return
    o = team_optimum(funcs, w, scale=scale, slope=slope)
    th, val = brute_min(funcs, w, scale, slope)
    assert o.objective <= val + 1e-12
    assert o.objective >= val - 1e-5 * max(1.0, abs(val))  # grid is within 0.01 s of the optimum
    assert any(a <= o.theta_s <= b for a, b in w)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 100), st.floats(0, 30)), min_size=1, max_size=6),
       st.lists(st.tuples(st.floats(0, 100), st.floats(0, 30)), min_size=1, max_size=6))
def test_interval_algebra_against_sampling(xs, ys):
    x = merge_intervals([a for a, _ in xs], [a + d for a, d in xs])
    y = merge_intervals([a for a, _ in ys], [a + d for a, d in ys])
    z = intersect_intervals(x, y)
    pts = np.concatenate([np.linspace(-1, 131, 2001), np.array([v for iv in x + y for v in iv])])

    def inside(iv, p):
        return any(a <= p <= b for a, b in iv)

    for p in pts:
        assert inside(x, p) == any(a <= p <= a + d for a, d in xs)
        assert inside(z, p) == (inside(x, p) and inside(y, p))
    assert all(a1 < a2 for (_, a1), (a2, _) in zip(z[:-1], z[1:]))


def test_min_over_overlapping_pieces_and_outside_is_inf():
    f = CoordinationFunction.from_paths([60.0, 50.0], [0.05, 0.15], [89, 89], [220, 220], kappa=K)
    th = np.array([300.0, 500.0, 600.0])
    both = f.piece_cost(th)
    inside = (th[:, None] >= f.theta_lo_s) & (th[:, None] <= f.theta_hi_s)
    assert np.allclose(f(th), np.where(inside, both, np.inf).min(axis=1))
    assert f(1.0) == np.inf and f.active(1.0) == -1
    # a crossing point is where the two pieces cost the same
    for x in f.crossings():
        c = f.piece_cost(x)
        assert c[0] == pytest.approx(c[1], rel=1e-10)


def test_window_integrals_against_quadrature():
    funcs = [UAV1, UAV2, UAV3]
    w = team_window(funcs)
    ij, it, width = window_integrals(funcs, w)
    ref_j = sum(quad(lambda t: sum(float(f(t)) for f in funcs), a, b, epsrel=1e-12, limit=200)[0] for a, b in w)
    assert ij == pytest.approx(ref_j, rel=1e-9)
    assert it == pytest.approx(sum((b * b - a * a) / 2 for a, b in w), rel=1e-12)
    assert width == pytest.approx(sum(b - a for a, b in w))


def test_validation():
    with pytest.raises(ValueError):
        CoordinationFunction.from_paths([10.0], [0.1], [120], [110], kappa=K)
    with pytest.raises(ValueError):
        CoordinationFunction.from_paths([-1.0], [0.1], [89], [110], kappa=K)
    with pytest.raises(ValueError):
        team_window([])
