"""gcs.throttle_watch: a loss of thrust suspected from the throttle a speed needs, never from noise,
a height oscillation or a change of speed."""

from __future__ import annotations

import numpy as np

from gcs.throttle_watch import BAND_MPS, MIN_REFERENCE, RISE_MIN_PCT, SUSPECT_WINDOWS, WINDOW_S, ThrottleWatch

DT_S = 0.1  # 10 Hz of mission time


def steady_throttle(v_mps, thrust_mul=1.0):
    """Throttle (%) a drag-dominated airframe needs at v: thrust ~ v^2, 90 % at 30 m/s healthy."""
    return 90.0 * (v_mps / 30.0) ** 2 / thrust_mul


def fly(w, t0_s, seconds, v_mps, thrust_mul=1.0, rng=None, noise_pct=1.5, phugoid=True):
    """Feed ``seconds`` of steady flight from ``t0_s``: TECS's slow height oscillation (ArduPlane
    at 13 m/s: climb +-2.5 m/s, throttle +-3 % with it) and noise; returns the end time and
    whether it was suspected at any sample."""
    rng = rng or np.random.default_rng(0)
    t, seen = t0_s, False
    for _ in range(int(round(seconds / DT_S))):
        t += DT_S
        wave = np.sin(2 * np.pi * t / 20.0) if phugoid else 0.0
        w.add(t, v_mps, steady_throttle(v_mps, thrust_mul) + 3.0 * wave + rng.normal(0.0, noise_pct),
              2.5 * np.cos(2 * np.pi * t / 20.0) if phugoid else 0.0)
        seen = seen or w.suspected
    return t, seen


def test_healthy_flight_with_its_height_oscillation_is_never_suspected():
    rng = np.random.default_rng(3)
    w = ThrottleWatch()
    t, seen = fly(w, 0.0, 3600.0, 14.0, rng=rng)  # an hour
    assert not seen and w.rise_pct is not None and abs(w.rise_pct) < 2.0


def test_half_thrust_at_the_same_speed_is_suspected_within_a_few_windows():
    rng = np.random.default_rng(4)
    w = ThrottleWatch()
    t, seen = fly(w, 0.0, 120.0, 14.0, rng=rng)
    assert not seen
    t_fault = t
    while not w.suspected and t < t_fault + 10 * WINDOW_S:
        t, _ = fly(w, t, DT_S, 14.0, thrust_mul=0.5, rng=rng)
    # the phugoid leaves some windows with a net climb (no point): a few windows more than the two
    assert w.suspected and t - t_fault <= (SUSPECT_WINDOWS + 3) * WINDOW_S + 1.0
    assert abs(w.rise_pct - steady_throttle(14.0)) < 2.0  # twice the throttle: +21 %
    # the suspect windows did not become the reference: it stays suspected while the loss lasts
    t, _ = fly(w, t, 300.0, 14.0, thrust_mul=0.5, rng=rng)
    assert w.suspected


def test_a_new_speed_has_no_reference_until_learned_and_a_small_rise_is_not_a_loss():
    rng = np.random.default_rng(5)
    w = ThrottleWatch()
    t, _ = fly(w, 0.0, 100.0, 14.0, rng=rng, noise_pct=0.5)
    # a re-plan's new speed: 3.5 % more throttle per m/s, nothing to compare with at first
    t, seen = fly(w, t, MIN_REFERENCE * WINDOW_S, 20.0, rng=rng, noise_pct=0.5)
    assert not seen and w.rise_pct is None
    t, seen = fly(w, t, 300.0, 20.0, rng=rng, noise_pct=0.5)
    assert not seen
    # below the least rise that counts (an airframe's drift, a payload): not a loss
    w2 = ThrottleWatch()
    t2, _ = fly(w2, 0.0, 100.0, 20.0, rng=rng, noise_pct=0.5)
    t2, seen = fly(w2, t2, 300.0, 20.0, thrust_mul=steady_throttle(20.0) / (steady_throttle(20.0) + 0.6 * RISE_MIN_PCT),
                   rng=rng, noise_pct=0.5)
    assert not seen
    # a speed within the band compares with the reference there
    t, seen = fly(w, t, 8 * WINDOW_S, 20.0 + 0.5 * BAND_MPS, thrust_mul=0.7, rng=rng, noise_pct=0.5)
    assert seen


def test_a_window_that_climbs_or_changes_speed_is_no_point_and_reset_forgets():
    w = ThrottleWatch()
    t = 0.0
    for _ in range(int(5 * WINDOW_S / DT_S)):  # climbing at 2 m/s all along: energy into height
        t += DT_S
        w.add(t, 14.0, 40.0, 2.0)
    assert w.rise_pct is None and not w.suspected
    t, _ = fly(w, t, 100.0, 14.0, phugoid=False, noise_pct=0.0)
    t, seen = fly(w, t, 60.0, 14.0, thrust_mul=0.5, phugoid=False, noise_pct=0.0)
    assert seen
    w.reset()
    assert not w.suspected and w.rise_pct is None
    t, seen = fly(w, t, 100.0, 14.0, thrust_mul=0.5, phugoid=False, noise_pct=0.0)
    assert not seen  # the faulty throttle is the new normal
