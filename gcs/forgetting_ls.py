"""Recursive least squares with exponential forgetting, for a scalar level y = theta + e.

The estimator of :mod:`gcs.fault_detector` (issue 12): the airspeed a limited vehicle reaches,
v_hi = k v_max_nominal, from the samples flown at its limit (Ljung & Soederstroem, "Theory and
Practice of Recursive Identification", MIT Press 1983; Astroem & Wittenmark, "Adaptive Control",
2nd ed. 1995, Ch. 2). The forgetting factor of a sample dt after the previous one is
exp(-dt / tau), tau the forgetting time, so uneven sample rates forget alike per second. ``p`` is
the variance of theta in units of the noise variance: its standard deviation is sigma sqrt(p).
"""

from __future__ import annotations

import math

__all__ = ["ForgettingLS"]


class ForgettingLS:
    """Recursive least squares with exponential forgetting for y = theta + e (scalar regressor 1)."""

    def __init__(self, forgetting_time_s: float):
        self.tau = forgetting_time_s
        self.theta: float | None = None
        self.p = 0.0  # variance of theta / sigma^2
        self.t: float | None = None
        self.n = 0

    def update(self, t_s: float, y: float) -> None:
        if self.theta is None:
            self.theta, self.p, self.t, self.n = y, 1.0, t_s, 1
            return
        lam = math.exp(-max(t_s - self.t, 0.0) / self.tau)
        gain = self.p / (lam + self.p)
        self.theta += gain * (y - self.theta)
        self.p = (1.0 - gain) * self.p / lam
        self.t, self.n = t_s, self.n + 1
