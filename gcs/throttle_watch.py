"""A loss of effectiveness suspected from the throttle, while the vehicle still makes its speed.

A vehicle that flies below the speed its lost thrust still allows shows no airspeed deficit
(:mod:`gcs.fault_detector` has nothing to test), but it needs more throttle for the same
airspeed: ArduPlane SITL at 14 m/s holds 20 % healthy and 36-45 % with SIM_ENGINE_MUL 0.5 on its
engine; mavlink_sim's steady throttle is (V - v_min) / (k v_max - v_min). The achievable speed
itself cannot be read off the throttle (the throttle-to-thrust map and the drag polar are the
airframe's), so a suspicion only tells the executive to *probe*: to command the limit it plans
with and let the airspeed test measure k (:mod:`gcs.speed_probe`).

Method: limit checking of a residual against a nominal characteristic learned in healthy flight
(Isermann, "Fault-Diagnosis Systems", Springer 2006, Sect. 7.1 and 10.1, signal-model- and
characteristic-based detection). Single samples say little: at 13 m/s ArduPlane's TECS holds
its height with a phugoid of +-2.5 m/s climb and +-3 % throttle, and energy moves between
height and throttle. So the samples the detector passes (command settled, airspeed on it, wings
level, throttle below its stop: :meth:`gcs.fault_detector.VehicleFaultDetector.update`) are
averaged over windows of WINDOW_S; a window whose mean climb is within CLIMB_MEAN_MPS (no net
energy to or from height) and whose airspeed stays within BAND_MPS is a point (V, throttle) of
the characteristic. Residual of a window = its throttle - median(reference windows within
BAND_MPS of its airspeed); spread = 1.4826 MAD of those (Hampel's robust scale). Suspected when
SUSPECT_WINDOWS windows in a row rise more than max(RISE_MIN_PCT, SPREAD_SIGMAS spreads). No
reference at the current speed (a new speed after a re-plan): nothing is suspected until
MIN_REFERENCE windows are learned there.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ThrottleWatch", "RISE_MIN_PCT", "BAND_MPS", "WINDOW_S", "SUSPECT_WINDOWS", "MIN_REFERENCE"]

#: airspeed band (m/s) of a window and of the reference compared with it; ArduPlane's throttle
#: moves ~3.5 %/(m/s) near 14-22 m/s, mavlink_sim's 100 % / (v_max - v_min)
BAND_MPS = 0.6
#: least rise (throttle percent) suspected: ArduPlane's 15-s means wander +-1-2 %; its engine at
#: 0.7 x thrust needs ~+9 % at 14 m/s, at 0.5 x ~+20 %
RISE_MIN_PCT = 6.0
SPREAD_SIGMAS = 4.0
WINDOW_S = 15.0
MIN_WINDOW_SAMPLES = 3
CLIMB_MEAN_MPS = 0.5
SUSPECT_WINDOWS = 2
MIN_REFERENCE = 3
REFERENCE_WINDOWS = 500


class ThrottleWatch:
    """The throttle characteristic of one vehicle and the rise against it."""

    def __init__(self):
        self._ref = np.zeros((REFERENCE_WINDOWS, 2))  # ring of windows (V, throttle %)
        self._n = 0
        self._win: list[tuple[float, float, float, float]] = []  # (t, V, throttle, climb) of the open window
        self._rises = 0  # windows in a row above the threshold
        self.rise_pct: float | None = None  # the last window's residual (None: no reference)
        self.at_mps: float | None = None  # the last window's airspeed
        self.suspected = False

    def reset(self) -> None:
        """Forget the characteristic (the vehicle's normal changed: a fault, a probe that found none)."""
        self._n, self._rises, self._win = 0, 0, []
        self.rise_pct, self.suspected = None, False

    def interrupt(self) -> None:
        """A sample that is not steady flight: the open window is dropped."""
        self._win = []

    def add(self, t_s: float, airspeed_mps: float, throttle_pct: float, climb_mps: float) -> None:
        """One sample of steady flight below the limit (mission time ``t_s``)."""
        if self._win and (abs(airspeed_mps - self._win[0][1]) > BAND_MPS or t_s < self._win[-1][0]):
            self._win = []
        self._win.append((float(t_s), float(airspeed_mps), float(throttle_pct), float(climb_mps)))
        if t_s - self._win[0][0] < WINDOW_S:
            return
        w, self._win = np.array(self._win), []
        if len(w) >= MIN_WINDOW_SAMPLES and abs(w[:, 3].mean()) <= CLIMB_MEAN_MPS:
            self._window(float(w[:, 1].mean()), float(w[:, 2].mean()))

    def _window(self, v: float, thr: float) -> None:
        ref = self._ref[:min(self._n, REFERENCE_WINDOWS)]
        near = ref[np.abs(ref[:, 0] - v) <= BAND_MPS, 1]
        if len(near) < MIN_REFERENCE:
            self._rises, self.rise_pct, self.suspected = 0, None, False
            self._keep(v, thr)
            return
        med = float(np.median(near))
        spread = 1.4826 * float(np.median(np.abs(near - med)))
        self.rise_pct, self.at_mps = thr - med, v
        self._rises = self._rises + 1 if self.rise_pct > max(RISE_MIN_PCT, SPREAD_SIGMAS * spread) else 0
        self.suspected = self._rises >= SUSPECT_WINDOWS
        if not self._rises:  # a suspect window does not become the reference
            self._keep(v, thr)

    def _keep(self, v: float, thr: float) -> None:
        self._ref[self._n % REFERENCE_WINDOWS] = (v, thr)
        self._n += 1
