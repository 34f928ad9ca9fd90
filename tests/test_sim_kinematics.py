"""mavlink_sim.kinematics: eq. 3.6 integration, limits, L1 line tracking, leg completion."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import solve_ivp

from mavlink_sim.kinematics import Fleet, unicycle_step, wrap_pi


def fleet(n=1, *, v=150.0, psi=0.0, rmax_dps=18.0, amax=5.0, vmin=89.0, vmax=220.0):
    return Fleet(x_m=np.zeros(n), y_m=np.zeros(n), psi_rad=np.full(n, psi), v_mps=np.full(n, v),
                 v_min_mps=np.full(n, vmin), v_max_nom_mps=np.full(n, vmax),
                 turn_rate_max_rps=np.full(n, math.radians(rmax_dps)), accel_max_mps2=np.full(n, amax))


@pytest.mark.parametrize("u1,u2,dt", [(0.3, 5.0, 0.1), (-0.31, -5.0, 0.5), (1e-9, 4.0, 0.5),
                                      (0.0, 0.0, 0.2), (0.2, 0.0, 1.0)])
def test_unicycle_step_matches_quadrature_of_eq_3_6(u1, u2, dt):
    def rhs(t, s):
        return [s[3] * math.cos(s[2]), s[3] * math.sin(s[2]), u1, u2]

    ref = solve_ivp(rhs, (0.0, dt), [10.0, -5.0, 0.4, 150.0], rtol=1e-12, atol=1e-12).y[:, -1]
    x, y, psi, v = unicycle_step(np.array([10.0]), np.array([-5.0]), np.array([0.4]), np.array([150.0]),
                                 np.array([u1]), np.array([u2]), dt)
    # the acceleration-turn coupling is kept to first order: error ~ u2 u1^3 dt^5
    assert abs(x[0] - ref[0]) < 5e-4 and abs(y[0] - ref[1]) < 5e-4
    assert abs(wrap_pi(psi[0] - ref[2])) < 1e-12 and abs(v[0] - ref[3]) < 1e-9


@settings(max_examples=40, deadline=None)
@given(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4), st.floats(80.0, 230.0),
       st.floats(-math.pi, math.pi), st.floats(0.05, 0.5))
def test_limits_hold_whatever_the_target(bx, by, v_cmd, psi0, dt):
    """|psi'| <= turn-rate limit, |V'| <= accel limit, V within [v_min, k v_max] once settled."""
    f = fleet(psi=psi0)
    f.k[:] = 0.545
    f.v_cmd[:] = v_cmd
    f.set_leg(0, 0.0, 0.0, bx, by, 0.0)
    rmax, amax = math.radians(18.0), 5.0
    for _ in range(int(60 / dt)):
        x0, y0, p0, v0 = f.x.copy(), f.y.copy(), f.psi.copy(), f.v.copy()
        f.step(dt)
        dpsi = abs(wrap_pi(f.psi[0] - p0[0]))
        assert dpsi <= rmax * dt + 1e-12
        assert abs(f.v[0] - v0[0]) <= amax * dt + 1e-9
        # distance flown never exceeds the mean speed times dt (a chord of the arc)
        assert math.hypot(f.x[0] - x0[0], f.y[0] - y0[0]) <= 0.5 * (f.v[0] + v0[0]) * dt + 1e-9
    # after 60 s the speed has settled on the clamped command
    assert f.v[0] == pytest.approx(min(max(v_cmd, 89.0), 0.545 * 220.0), abs=1e-9)


@pytest.mark.parametrize("dt", [0.05, 0.1, 0.5])
def test_leg_completion_instant_is_interpolated_inside_the_step(dt):
    # straight flight east at 150 m/s towards a waypoint 10 km away: arrival at 10000/150 s
    f = fleet(v=150.0, psi=0.0)
    f.v_cmd[:] = 150.0
    f.set_leg(0, 0.0, 0.0, 10_000.0, 0.0, 0.0)
    t = 0.0
    while True:
        res = f.step(dt)
        if res is not None:
            t_event = t + res[1][0] * dt
            break
        t += dt
    assert t_event == pytest.approx(10_000.0 / 150.0, abs=1e-6)


def test_acceptance_radius_completes_leg_early_by_radius_over_speed():
    f = fleet(v=100.0, psi=0.0)
    f.v_cmd[:] = 100.0
    f.set_leg(0, 0.0, 0.0, 5_000.0, 0.0, 200.0)
    t = 0.0
    while (res := f.step(0.1)) is None:
        t += 0.1
    assert t + res[1][0] * 0.1 == pytest.approx(4_800.0 / 100.0, abs=1e-6)


def test_l1_converges_onto_the_line_and_holds_it():
    # start 800 m right of a northbound line, heading east (away from it)
    f = fleet(v=150.0, psi=0.0)
    f.x[:] = 800.0
    f.v_cmd[:] = 150.0
    f.set_leg(0, 0.0, 0.0, 0.0, 1e6, 0.0)
    for _ in range(1200):  # 120 s
        f.step(0.1)
    assert abs(f.x[0]) < 1.0
    assert abs(wrap_pi(f.psi[0] - math.pi / 2)) < 1e-3


def test_tight_reversal_never_orbits():
    """Boustrophedon lanes 100 m apart with a ~480 m turn radius: each lane completes."""
    f = fleet(v=150.0, psi=math.pi / 2)
    f.v_cmd[:] = 150.0
    lanes = [((100.0 * k, 0.0), (100.0 * k, 8000.0)) if k % 2 == 0 else
             ((100.0 * k, 8000.0), (100.0 * k, 0.0)) for k in range(6)]
    wps = []
    for a, b in lanes:
        wps += [a, b]
    prev = (0.0, 0.0)
    total_t = 0.0
    for wp in wps[1:]:
        f.set_leg(0, prev[0], prev[1], wp[0], wp[1], 50.0)
        t = 0.0
        while f.step(0.1) is None:
            t += 0.1
            assert t < 200.0, f"leg to {wp} did not complete (orbiting?)"
        total_t += t
        prev = wp
    # 6 lanes of 8 km plus turn-arounds: well under twice the straight-line time
    assert total_t < 2.0 * 6 * 8000.0 / 150.0


def test_loiter_settles_on_radius_and_raises_it_above_turn_radius():
    f = fleet(2, v=150.0)
    f.x[:] = [3000.0, 0.0]
    f.v_cmd[:] = 150.0
    f.set_loiter(0, 0.0, 0.0, 600.0)
    f.set_loiter(1, 0.0, 0.0, 100.0)  # tighter than the 477 m turn radius at 150 m/s
    for _ in range(3000):
        f.step(0.1)
    d = np.hypot(f.x, f.y)
    r_turn = 150.0 / math.radians(18.0)
    assert d[0] == pytest.approx(600.0, abs=2.0)
    assert d[1] == pytest.approx(1.1 * r_turn, abs=2.0)
    # clockwise: angular momentum about the centre is negative
    assert (f.x[0] * math.sin(f.psi[0]) - f.y[0] * math.cos(f.psi[0])) < 0


def test_vectorised_fleet_steps_every_vehicle_like_a_fleet_of_one():
    rng = np.random.default_rng(4)
    n = 20
    xs, ys = rng.uniform(-5e3, 5e3, n), rng.uniform(-5e3, 5e3, n)
    big = fleet(n)
    big.x[:], big.y[:] = xs, ys
    singles = []
    for i in range(n):
        s = fleet(1)
        s.x[:], s.y[:] = xs[i], ys[i]
        singles.append(s)
    for i in range(n):
        for fl, j in ((big, i), (singles[i], 0)):
            if i % 2:
                fl.set_leg(j, 0.0, 0.0, 1e4, 1e4, 50.0)
            else:
                fl.set_loiter(j, 0.0, 0.0, 700.0)
    for _ in range(500):
        big.step(0.1)
        for s in singles:
            s.step(0.1)
    np.testing.assert_allclose(big.x, [s.x[0] for s in singles], rtol=0, atol=1e-9)
    np.testing.assert_allclose(big.y, [s.y[0] for s in singles], rtol=0, atol=1e-9)


def test_bad_shapes_and_limits_are_rejected():
    with pytest.raises(ValueError, match="shape"):
        Fleet(x_m=np.zeros(2), y_m=np.zeros(3), psi_rad=np.zeros(2), v_mps=np.zeros(2),
              v_min_mps=np.ones(2), v_max_nom_mps=np.ones(2), turn_rate_max_rps=np.ones(2),
              accel_max_mps2=np.ones(2))
    with pytest.raises(ValueError, match="v_min"):
        fleet(vmin=300.0)
    with pytest.raises(ValueError, match="dt"):
        fleet().step(0.0)
