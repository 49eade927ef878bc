"""Quantiles of an unbounded stream in fixed memory: counts in bins about 1 % wide on a log scale.

A day at 1 kHz is 86.4 million ticks; keeping each tick's lateness costs 0.7 GB per series. A histogram
whose bins grow by 2^(1/70) (1.0 % apart) gives any quantile to within half a bin (0.5 %) from 7001 counts
(56 kB), whatever the length. Zero, as virtual time's lateness, has its own bin and comes back exactly;
negative values mirror the positive ones. Values are folded in blocks (numpy), never one at a time.
"""

from __future__ import annotations

import math

import numpy as np

BINS_PER_OCTAVE = 70
LOWEST_OCTAVE, HIGHEST_OCTAVE = -40, 10  # 0.9 ps to 1024 s: beyond, values count in the end bins
_SIDE = (HIGHEST_OCTAVE - LOWEST_OCTAVE) * BINS_PER_OCTAVE  # bins per sign
#: Of a value equal to zero, or smaller in size than the lowest bin (below a picosecond).
_TINY = 2.0 ** LOWEST_OCTAVE


class LogHistogram:
    """Counts of values in log-spaced bins, for quantiles to within 0.5 %.

    >>> h = LogHistogram()
    >>> h.add(np.array([0.0, 1e-6, 2e-6, 3e-6, 4e-6, np.nan]))
    >>> h.count, h.quantile(0), round(h.quantile(50) / 2e-6, 2), round(h.quantile(100) / 4e-6, 2)
    (5, 0.0, 1.0, 1.0)
    """

    def __init__(self):
        self.counts = np.zeros(2 * _SIDE + 1, dtype=np.int64)  # negatives (largest first), zero, positives

    @property
    def count(self) -> int:
        return int(self.counts.sum())

    def add(self, values: np.ndarray) -> None:
        """Count ``values`` (NaN left out)."""
        v = np.asarray(values, dtype=float)
        v = v[np.isfinite(v)]
        if v.size:
            self.counts += np.bincount(_index(v), minlength=self.counts.size)

    def merge(self, other: LogHistogram) -> LogHistogram:
        out = LogHistogram()
        out.counts = self.counts + other.counts
        return out

    def quantile(self, q: float) -> float:
        """The ``q``-th percentile (0 to 100): the centre of the bin holding that rank (NaN when empty)."""
        n = self.count
        if n == 0:
            return math.nan
        rank = round(q / 100.0 * (n - 1))  # the order statistic np.percentile interpolates from
        k = int(np.searchsorted(np.cumsum(self.counts), rank, side="right"))
        return _centre(k)


def _index(v: np.ndarray) -> np.ndarray:
    mag = np.abs(v)
    pos = np.floor((np.log2(np.maximum(mag, _TINY)) - LOWEST_OCTAVE) * BINS_PER_OCTAVE).astype(np.int64)
    pos = np.clip(pos, 0, _SIDE - 1) + 1  # 1.._SIDE from the zero bin
    pos[mag < _TINY] = 0
    return _SIDE + np.where(v < 0, -pos, pos)


def _centre(k: int) -> float:
    off = k - _SIDE
    if off == 0:
        return 0.0
    octave = LOWEST_OCTAVE + (abs(off) - 0.5) / BINS_PER_OCTAVE  # the bin's geometric centre
    return math.copysign(2.0 ** octave, off)
