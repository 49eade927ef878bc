"""Velocity estimation from quantised encoder angles."""

from __future__ import annotations

import math


class VelocityEstimator:
    """Backward difference of the angle through a first-order low-pass at ``cutoff_hz``.

    A raw difference of a 4096-count encoder at 1 kHz jumps in steps of 1.5 rad/s; the filter trades a few
    milliseconds of lag for a usable signal (the damper laws need the sign of the velocity most).
    """

    def __init__(self, period_s: float, cutoff_hz: float = 40.0):
        self.period_s = period_s
        self._a = 1.0 - math.exp(-2 * math.pi * cutoff_hz * period_s)
        self.reset()

    def reset(self) -> None:
        self._last = math.nan
        self.omega_rad_s = 0.0

    def update(self, theta_rad: float) -> float:
        """Feed the newest angle; returns the velocity estimate [rad/s]."""
        if math.isfinite(self._last):
            raw = (theta_rad - self._last) / self.period_s
            self.omega_rad_s += self._a * (raw - self.omega_rad_s)
        self._last = theta_rad
        return self.omega_rad_s
