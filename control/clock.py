"""Clocks for the control loop: the wall clock (sleep, then spin to the deadline) or virtual time.

A :class:`VirtualClock` makes a simulated run deterministic and as fast as the plant allows: waiting for a
deadline just moves the time there.
"""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    """What the pacer needs from a clock."""

    def now(self) -> float:
        """Current time [s]."""

    def wait_until(self, deadline_s: float) -> float:
        """Return at (or just after) ``deadline_s``; returns the time of return."""


class WallClock:
    """``time.perf_counter`` with sleep-then-spin waiting.

    Sleeping to the deadline alone wakes 50 to 80 us late (timer slack and scheduler); sleeping to
    ``spin_s`` before it and spinning the rest brings the wake-up to within a microsecond when the process
    is not preempted.
    """

    def __init__(self, spin_s: float = 200e-6):
        self.spin_s = spin_s

    def now(self) -> float:
        return time.perf_counter()

    def wait_until(self, deadline_s: float) -> float:
        remaining = deadline_s - time.perf_counter()
        if remaining > self.spin_s:
            time.sleep(remaining - self.spin_s)
        while True:
            now = time.perf_counter()
            if now >= deadline_s:
                return now


class VirtualClock:
    """Simulated time: ``wait_until`` jumps to the deadline at once."""

    def __init__(self, start_s: float = 0.0):
        self._t = start_s

    def now(self) -> float:
        return self._t

    def wait_until(self, deadline_s: float) -> float:
        if deadline_s > self._t:
            self._t = deadline_s
        return self._t
