"""Window-limited GLR test for a rise of unknown size in the mean of standardized residuals.

The change test of :mod:`gcs.fault_detector` (issue 12): a generalized likelihood ratio for a
jump of unknown size and instant in the mean of z = r / sigma (Willsky & Jones, "A generalized
likelihood ratio approach to the detection and estimation of jumps in linear systems", IEEE TAC
21(1), 1976; Basseville & Nikiforov, "Detection of Abrupt Changes: Theory and Application",
Prentice-Hall 1993, Sect. 2.4), over a limited window (Lai, JRSS-B 57(4), 1995): over the last
``size`` samples no older than ``max_age_s``, 2 g = max_j (sum_{i>=j} z_i)_+^2 / n_j. For one
j, 2 g_j is chi-square(1) under H0; the threshold bounds the per-sample false alarm probability
by FALSE_ALARMS_PER_HOUR at MAX_SAMPLE_HZ over the window (Bonferroni, :func:`glr_threshold`,
scipy.stats).
"""

from __future__ import annotations

import numpy as np
from scipy import stats

__all__ = ["FALSE_ALARMS_PER_HOUR", "MAX_SAMPLE_HZ", "GLR_WINDOW", "GLR_WINDOW_S", "glr_threshold", "GlrWindow"]

#: false alarms per vehicle flight hour allowed by the Gaussian bound, at the highest sample rate;
#: 1e-3 puts the threshold at 2g = 37: at the fault detector's sigma of 1 m/s a 10 m/s loss
#: crosses it in one sample, a 5 m/s loss in two
FALSE_ALARMS_PER_HOUR = 1e-3
MAX_SAMPLE_HZ = 10.0
#: samples in the window (the Bonferroni factor) and their age limit (s)
GLR_WINDOW = 50
GLR_WINDOW_S = 120.0


def glr_threshold(false_alarms_per_hour: float = FALSE_ALARMS_PER_HOUR, sample_hz: float = MAX_SAMPLE_HZ,
                  window: int = GLR_WINDOW) -> float:
    """Threshold on 2g: P(max over the window's change points > h) <= window * P(Z > sqrt(h))
    = the per-sample false-alarm probability false_alarms_per_hour / (3600 sample_hz)."""
    alpha = false_alarms_per_hour / (3600.0 * sample_hz)
    return float(stats.norm.isf(alpha / window) ** 2)


class GlrWindow:
    """The samples under test: rows (t_s, z, then ``columns`` values the caller keeps with them)."""

    def __init__(self, size: int = GLR_WINDOW, max_age_s: float = GLR_WINDOW_S, columns: int = 0):
        self.size, self.max_age_s = int(size), float(max_age_s)
        self.rows = np.zeros((0, 2 + int(columns)))

    def __len__(self) -> int:
        return len(self.rows)

    def clear(self) -> None:
        self.rows = self.rows[:0]

    def add(self, t_s: float, z: float, *columns: float) -> None:
        """One sample (in time order); samples older than ``max_age_s`` and beyond ``size`` drop out."""
        row = np.array([[t_s, z, *columns]], dtype=float)
        self.rows = np.vstack([self.rows[self.rows[:, 0] >= t_s - self.max_age_s], row])[-self.size:]

    def statistic(self) -> tuple[float, int]:
        """2g and the number of samples after the most likely change point (the window must hold one)."""
        z = self.rows[::-1, 1]
        sums = np.cumsum(z)
        n = np.arange(1, len(z) + 1)
        g2 = np.where(sums > 0.0, sums * sums / n, 0.0)
        j = int(np.argmax(g2))
        return float(g2[j]), j + 1

    def after_change(self, n: int) -> np.ndarray:
        """The last ``n`` rows (those after the change point :meth:`statistic` found)."""
        return self.rows[-n:]
