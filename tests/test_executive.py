"""Pure parts of the flight executive (gcs.executive): remaining path, speed command, vehicle clock."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs.executive import VehicleClock, remaining_path_km, speed_command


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


def test_extend_passes_keeps_lines_and_adds_lead():
    from gcs.executive import extend_passes

    w = np.array([[0.0, 0.05], [2.0, 0.05], [2.0, 0.15], [0.0, 0.15]])
    e = extend_passes(w, 0.5)
    assert e.tolist() == [[-0.5, 0.05], [2.5, 0.05], [2.5, 0.15], [-0.5, 0.15]]
    assert np.array_equal(extend_passes(w, 0.0), w)
    with pytest.raises(ValueError):
        extend_passes(w[:3], 0.5)
