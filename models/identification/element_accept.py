"""When does a candidate mechanism count as found? One function, :func:`judge`, so that the rule lives in
one place.

A candidate must lower the held-out error clearly: the paired test of
:mod:`models.identification.acceptance` over blocks of the held-out tests (no sensor floor needed) must
call it significant, and the held-out mean squared error must drop by at least what a ``min_gain`` drop
of the NRMSE means (19 % for 10 %). Residuals are divided by each test's force spread first, so every
test's blocks count alike. A block is half a second or one period of the test's motion, whichever is
longer: the residual of a wrong model repeats with the motion, and blocks shorter than a period would
not be independent.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass

import numpy as np

from models.errors import InputDataError, ParameterError
from models.identification.acceptance import paired_gain, segment_errors

#: Smallest relative drop of the held-out NRMSE that counts as a finding.
MIN_GAIN = 0.10
#: Significance level of the paired test.
ALPHA = 0.01
#: Shortest block, s.
MIN_BLOCK_S = 0.5


@dataclass(frozen=True)
class Verdict:
    """The outcome of comparing a candidate with the current model on the held-out tests."""

    accepted: bool
    #: 1 - (held-out mean squared error after) / (before), over the paired blocks.
    relative_gain: float
    p_value: float
    n_blocks: int
    text: str

    def to_dict(self) -> dict:
        return asdict(self)


def block_length(test) -> float:
    """Block length for ``test`` [s]: one period of a periodic motion, at least :data:`MIN_BLOCK_S`.

    >>> import numpy as np
    >>> from models.identification.data import ElementTest
    >>> t = np.arange(4000) * 5e-3
    >>> x = 0.01 * np.sin(2 * np.pi * 0.25 * t)
    >>> block_length(ElementTest("s", t, x, x, 0 * t))
    4.0
    """
    v = np.asarray(test.velocity, dtype=float)
    v = v - v.mean()
    power = np.abs(np.fft.rfft(v)) ** 2
    if v.size < 8 or power.sum() <= 0:
        return MIN_BLOCK_S
    k = int(np.argmax(power[1:])) + 1
    if power[max(k - 1, 1):k + 2].sum() < 0.5 * power.sum():  # not one dominant period: broadband
        return MIN_BLOCK_S
    period = v.size * float(test.dt_s) / k
    return float(max(MIN_BLOCK_S, round(period, 6)))


def judge(before: Mapping[str, np.ndarray], after: Mapping[str, np.ndarray], dt_s: Mapping[str, float],
          block_s: Mapping[str, float], *, min_gain: float = MIN_GAIN) -> Verdict:
    """Accept ``after`` over ``before``: normalised held-out residuals by test name (same tests).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> before = {"a": rng.normal(size=20000)}
    >>> judge(before, {"a": 0.8 * before["a"]}, {"a": 1e-3}, {"a": 0.5}).accepted
    True
    >>> judge(before, {"a": 0.97 * before["a"]}, {"a": 1e-3}, {"a": 0.5}).accepted   # significant, not clear
    False
    """
    if not 0 < min_gain < 1:
        raise ParameterError(f"min_gain = {min_gain}: expected a fraction in (0, 1)")
    if set(before) != set(after) or not before:
        raise InputDataError("judge needs residuals of the same, non-empty set of held-out tests before and after")
    mse_b, mse_a = [], []
    for name in sorted(before):
        b, a = np.asarray(before[name], dtype=float), np.asarray(after[name], dtype=float)
        if b.shape != a.shape:
            raise InputDataError(f"{name}: residuals before and after have different lengths")
        # a diverged simulation is a very bad model, not a reason to refuse the comparison
        b, a = (np.where(np.isfinite(r), r, 1e3) for r in (b, a))
        mse_b.append(segment_errors([b], [dt_s[name]], block_s[name]))
        mse_a.append(segment_errors([a], [dt_s[name]], block_s[name]))
    g = paired_gain(np.concatenate(mse_b), np.concatenate(mse_a), alpha=ALPHA,
                    min_relative_gain=1.0 - (1.0 - min_gain) ** 2)
    need = 1.0 - (1.0 - min_gain) ** 2
    text = f"{g.text} (needs {100 * need:.0f} % lower: a {100 * min_gain:.0f} % lower NRMSE)"
    return Verdict(g.significant, g.relative_gain, g.p_value, g.n_blocks, text)
