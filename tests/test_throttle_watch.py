"""gcs.throttle_watch: a loss of thrust suspected from the throttle a speed needs, never from noise
or a change of speed."""

from __future__ import annotations

import numpy as np

from gcs.throttle_watch import BAND_MPS, RISE_MIN_PCT, SUSPECT_SAMPLES, ThrottleWatch


def steady_throttle(v_mps, thrust_mul=1.0):
    """Throttle (%) a drag-dominated airframe needs at v: thrust ~ v^2, 90 % at 30 m/s healthy."""
    return 90.0 * (v_mps / 30.0) ** 2 / thrust_mul


def test_healthy_noise_over_a_long_flight_is_never_suspected():
    rng = np.random.default_rng(3)
    w = ThrottleWatch()
    for i in range(20000):  # an hour at ~5 Hz, a slow speed wander inside the band, 1.5 % noise
        v = 14.0 + 0.4 * np.sin(i / 700.0)
        w.add(v, steady_throttle(v) + rng.normal(0.0, 1.5))
        assert not w.suspected, (i, w.rise_pct)


def test_half_thrust_at_the_same_speed_is_suspected_within_a_few_samples():
    rng = np.random.default_rng(4)
    w = ThrottleWatch()
    for _ in range(200):
        w.add(14.0, steady_throttle(14.0) + rng.normal(0.0, 1.0))
    assert not w.suspected and abs(w.rise_pct) < 1.5
    seen = None
    for i in range(50):
        w.add(14.0, steady_throttle(14.0, 0.5) + rng.normal(0.0, 1.0))
        if w.suspected:
            seen = i + 1
            break
    assert seen is not None and seen <= SUSPECT_SAMPLES
    assert abs(w.rise_pct - steady_throttle(14.0)) < 3.0  # 42 - 21 %
    # the suspect samples did not become the reference: it stays suspected while the loss lasts
    for _ in range(500):
        w.add(14.0, steady_throttle(14.0, 0.5) + rng.normal(0.0, 1.0))
    assert w.suspected


def test_a_new_speed_has_no_reference_until_learned_and_a_small_rise_is_not_a_loss():
    rng = np.random.default_rng(5)
    w = ThrottleWatch()
    for _ in range(100):
        w.add(14.0, steady_throttle(14.0) + rng.normal(0.0, 0.5))
    for _ in range(300):  # a re-plan's new speed: 3.5 % more throttle per m/s, nothing to compare with
        w.add(20.0, steady_throttle(20.0) + rng.normal(0.0, 0.5))
        assert not w.suspected
    rise = 0.6 * RISE_MIN_PCT  # below the least rise that counts (an airframe's drift, a payload)
    for _ in range(300):
        w.add(20.0, steady_throttle(20.0) + rise + rng.normal(0.0, 0.5))
        assert not w.suspected
    # a speed within the band compares with the reference there
    for _ in range(SUSPECT_SAMPLES):
        w.add(20.0 + 0.5 * BAND_MPS, steady_throttle(20.0, 0.7))
    assert w.suspected


def test_reset_forgets_the_characteristic():
    w = ThrottleWatch()
    for _ in range(100):
        w.add(14.0, 20.0)
    for _ in range(SUSPECT_SAMPLES):
        w.add(14.0, 40.0)
    assert w.suspected
    w.reset()
    assert not w.suspected and w.rise_pct is None
    for _ in range(100):
        w.add(14.0, 40.0)
        assert not w.suspected
