"""Arrival control (gcs.arrival): remaining path with turn losses, speed command; the vehicle clock
(gcs.fleet_snapshot.VehicleClock)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs.arrival import remaining_path_km, speed_command, turn_loss_km
from gcs.fleet_snapshot import VehicleClock


def test_remaining_path_sums_legs():
    wps = np.array([[1.0, 0.0], [1.0, 2.0], [4.0, 6.0]])
    # from the origin to wp0 (1 km), then 2 km, then 5 km
    assert remaining_path_km((0.0, 0.0), wps, 0) == pytest.approx(8.0)
    assert remaining_path_km((1.0, 1.0), wps, 1) == pytest.approx(1.0 + 5.0)
    assert remaining_path_km((4.0, 3.0), wps, 2) == pytest.approx(3.0)
    # an index past the end means: to the last waypoint
    assert remaining_path_km((4.0, 3.0), wps, 7) == pytest.approx(3.0)


@given(st.floats(0.1, 500), st.floats(1.0, 5000), st.floats(50, 150), st.floats(0, 150))
def test_speed_command_covers_distance_or_clamps(d_km, t_s, vmin, span):
    vmax = vmin + span
    v = speed_command(d_km, t_s, vmin, vmax)
    assert vmin <= v <= vmax
    ideal = 1000 * d_km / t_s
    if vmin <= ideal <= vmax:
        assert v == pytest.approx(ideal)
    else:
        assert v == (vmin if ideal < vmin else vmax)


def test_speed_command_late_means_full_speed():
    assert speed_command(5.0, 0.0, 89, 120) == 120
    assert speed_command(5.0, -3.0, 89, 120) == 120


@settings(max_examples=50)
@given(st.floats(1.0, 1000.0), st.floats(0.0, 1e5), st.floats(0.0, 0.004))
def test_vehicle_clock_tracks_rate_and_offset(rate, boot0, jitter):
    rng = np.random.default_rng(1)
    clk = VehicleClock(window_s=2.0)
    wall = 100.0
    for _ in range(40):  # 10 Hz samples over 4 s, with arrival jitter
        wall += 0.1
        clk.add(wall + rng.uniform(0, jitter), boot0 + rate * (wall - 100.0))
    assert clk.rate == pytest.approx(rate, rel=0.01 + 2 * jitter / 0.1)
    later = wall + 0.05
    assert clk.now(later) == pytest.approx(boot0 + rate * (later - 100.0), abs=rate * (2 * jitter + 0.002) + 1e-6)


def test_vehicle_clock_reboot_resets():
    clk = VehicleClock()
    for k in range(10):
        clk.add(k * 0.1, 500.0 + 5 * k * 0.1)
    clk.add(1.1, 0.2)  # vehicle rebooted: its clock restarted
    assert clk.now(1.1) == pytest.approx(0.2)


def flown_extra_m(phi_deg: float, v: float = 150.0, rate_dps: float = 18.0) -> float:
    """Fly two 20 km legs with a turn of phi on mavlink_sim's kinematics: extra path over 40 km (m)."""
    from mavlink_sim.kinematics import Fleet

    L = 20000.0
    f = Fleet(x_m=[-L], y_m=[0], psi_rad=[0.0], v_mps=[v], v_min_mps=[89], v_max_nom_mps=[220],
              turn_rate_max_rps=[np.radians(rate_dps)], accel_max_mps2=[5])
    f.v_cmd[:] = v
    f.set_leg(0, -L, 0, 0, 0, 50.0)  # WP_RADIUS 50 m, the simulator's default
    ph = np.radians(phi_deg)
    dt, t, stage = 0.02, 0.0, 0
    for _ in range(200000):
        ev = f.step(dt)
        t += dt
        if ev is not None and ev[0][0]:
            if stage == 0:
                f.set_leg(0, 0, 0, L * np.cos(ph), L * np.sin(ph), 50.0)
                stage = 1
            else:
                t -= dt * (1 - ev[1][0])
                break
    return t * v - 2 * L


@pytest.mark.parametrize("phi", [30.0, 90.0, 120.0, 150.0])
def test_turn_loss_table_matches_the_simulated_follower(phi):
    r_km = 150.0 / np.radians(18.0) / 1000.0
    measured_km = flown_extra_m(phi) / 1000.0
    # the acceptance radius cuts 50 m off each pair of legs; the table leaves that saving out
    assert float(turn_loss_km(np.radians(phi), r_km)) == pytest.approx(max(measured_km, 0.0), abs=0.12 * r_km)


def test_remaining_path_adds_turn_losses():
    wps = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])  # two 90 degree turns
    base = remaining_path_km((0.0, 0.0), wps, 0)
    with_turns = remaining_path_km((0.0, 0.0), wps, 0, turn_radius_km=0.5)
    assert with_turns - base == pytest.approx(2 * float(turn_loss_km(np.pi / 2, 0.5)))


def test_solve_speed_flies_the_remaining_path_at_its_own_turn_radius():
    from gcs.arrival import solve_speed, turn_radius_km

    wps = np.array([[10.0, 0.0], [10.0, 10.0], [20.0, 10.0]])
    v = solve_speed((0.0, 0.0), wps, 0, 0.0, 250.0, 150.0, 89.0, 220.0)
    d = remaining_path_km((0.0, 0.0), wps, 0, turn_radius_km=turn_radius_km(v), heading_rad=0.0)
    assert 1000 * d / v == pytest.approx(250.0, rel=1e-3)  # three fixed-point steps converge this far
    assert solve_speed((0.0, 0.0), wps, 0, 0.0, 0.5, 150.0, 89.0, 220.0) is None  # the last second
    assert solve_speed((19.9, 10.0), wps, 2, 0.0, 30.0, 150.0, 89.0, 220.0) is None  # at the target


def test_flyable_arrival_waits_for_the_slowest_member_only_if_the_others_can_slow_down():
    from gcs.arrival import flyable_arrival

    # member A needs 110 s at v_max (22 km at 200 m/s), B flies 10 km and can slow to 89 m/s
    assert flyable_arrival(100.0, 0.0, [(22.0, 89.0, 200.0), (10.0, 89.0, 200.0)]) == pytest.approx(110.0)
    # B cannot slow to 110 s on 12 km: v_min 120 m/s -> 100 s at the slowest; the plan's time stands
    assert flyable_arrival(100.0, 0.0, [(22.0, 89.0, 200.0), (12.0, 120.0, 200.0)]) == 100.0
    assert flyable_arrival(100.0, 0.0, [(10.0, 89.0, 200.0)]) == 100.0  # makeable: unchanged


def test_psi_from_compass():
    from gcs.arrival import psi_from_compass_deg

    assert psi_from_compass_deg(0.0) == pytest.approx(np.pi / 2)  # north
    assert psi_from_compass_deg(90.0) == pytest.approx(0.0)  # east
    assert psi_from_compass_deg(None) is None


def test_passing_time_is_the_tracks_closest_approach():
    """A vehicle at 169 m/s sampled every 2 s flies 30 m beside a point, then turns away: the
    instant it passed is found between its samples (to what a straight segment allows)."""
    from gcs.arrival import passing_time_s

    v_kms, t_pass = 0.169, 484.7
    t = np.arange(470.0, 487.0, 2.0)  # the last sample at 486 s, past the point
    x = (t - t_pass) * v_kms
    track = [(ti, xi, 0.03) for ti, xi in zip(t, x)]
    turn = 0.169 * 2.0 / 0.6  # then a 0.6 km turn radius, away from the point
    phi = turn * np.arange(1, 4)
    track += [(488.0 + 2.0 * k, x[-1] + 0.6 * np.sin(p), 0.03 + 0.6 * (1 - np.cos(p))) for k, p in enumerate(phi)]
    got = passing_time_s(track, (0.0, 0.0), until_s=490.1)
    assert got == pytest.approx(t_pass, abs=0.01)
    assert passing_time_s(track, (0.0, 0.0), until_s=484.0) == pytest.approx(484.0)  # not passed yet: its last point
    assert passing_time_s(track, (0.0, 0.0), until_s=480.0) is None  # 0.8 km short of it
    assert passing_time_s(track, (0.0, 5.0), until_s=490.1) is None  # never near it
    assert passing_time_s(track[:1], (0.0, 0.0), until_s=490.1) is None


def test_a_point_reached_after_the_tracks_last_sample_is_dated_by_flying_on():
    """The arrival seen (its MISSION_CURRENT) before any position past the target came in: the
    track's last sample is 0.27 km short of it at 138 m/s. The instant is the last segment flown
    on (2 s after the sample), not the sample's; never later than the instant it was seen; and
    a point well beside the way it flies, or far ahead, is not dated from the track."""
    from gcs.arrival import passing_time_s

    v_kms, t_pass = 0.138, 624.3
    t = np.arange(600.3, 623.0, 2.0)  # samples to 622.3 s
    heading = np.array([0.35, -0.94]) / np.hypot(0.35, -0.94)
    target = np.array([57.9, 5.1])
    track = [(ti, *(target + (ti - t_pass) * v_kms * heading)) for ti in t]
    assert passing_time_s(track, target, until_s=625.0) == pytest.approx(t_pass, abs=0.01)
    assert passing_time_s(track, target, until_s=623.5) == pytest.approx(623.5)  # seen there by then
    aside = target + 0.8 * np.array([0.94, 0.35])  # 0.8 km to the side of its way
    assert passing_time_s(track, aside, until_s=625.0) is None
    assert passing_time_s(track, target + 2.0 * heading, until_s=640.0) is None  # 2 km further on: not from this
