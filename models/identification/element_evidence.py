"""What a bench model's residual still correlates with: the leads for a mechanism outside the library.

Candidates are the signals a missing force could follow: the displacement, the velocity shifted by
every lag within +-50 ms (a delay or a filter shows as a peak away from zero), the acceleration, the
current, its rate, current times velocity (current enters multiplicatively) and the velocity's sign
(friction). Each test's residual is divided by its force spread first, so every test counts alike.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from models.identification.element_mechanisms import advance

#: Largest lag of the velocity tried, s.
MAX_LAG_S = 0.05


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    sa, sb = float(np.std(a)), float(np.std(b))
    if sa <= 0 or sb <= 0:
        return 0.0
    return float(np.mean((a - a.mean()) * (b - b.mean())) / (sa * sb))


def residual_correlations(tests: Sequence, predict: Callable[[object], np.ndarray], burn_in: float) -> list[dict]:
    """Correlations of the normalised residual with candidate signals, strongest first.

    Returns a list of ``{"signal", "correlation", "lag_s"}`` (``lag_s`` only for the velocity: positive
    when the residual follows the velocity late).
    """
    res, sig = [], {k: [] for k in ("displacement", "acceleration", "current", "current_rate",
                                    "current_x_velocity", "velocity_sign")}
    lags = np.linspace(-MAX_LAG_S, MAX_LAG_S, 51)
    lagged = {float(lag): [] for lag in lags}
    for t in tests:
        keep = slice(int(burn_in * t.t_s.size), None)
        f = np.asarray(t.force)
        r = (f - predict(t))[keep] / max(float(np.std(f[keep])), 1e-300)
        if not np.all(np.isfinite(r)):
            continue
        v = np.asarray(t.velocity, dtype=float)
        i = np.asarray(t.current_a, dtype=float)
        dt = float(t.dt_s)
        res.append(r)
        z = lambda a: (a[keep] - a[keep].mean()) / max(float(np.std(a[keep])), 1e-300)  # noqa: E731
        sig["displacement"].append(z(np.asarray(t.x, dtype=float)))
        sig["acceleration"].append(z(np.gradient(v, dt)))
        sig["current"].append(i[keep])
        sig["current_rate"].append(np.gradient(i, dt)[keep])
        sig["current_x_velocity"].append(z(i * v))
        sig["velocity_sign"].append(np.sign(v)[keep])
        for lag in lags:
            lagged[float(lag)].append(z(advance(v, -lag, dt)))
    if not res:
        return []
    r = np.concatenate(res)
    out = [{"signal": k, "correlation": _corr(r, np.concatenate(v)), "lag_s": None} for k, v in sig.items()]
    by_lag = [(lag, _corr(r, np.concatenate(v))) for lag, v in lagged.items()]
    best_lag, best = max(by_lag, key=lambda x: abs(x[1]))
    zero = min(by_lag, key=lambda x: abs(x[0]))[1]
    out.append({"signal": "velocity", "correlation": zero, "lag_s": 0.0})
    if abs(best_lag) > 1e-9:
        out.append({"signal": "lagged velocity", "correlation": best, "lag_s": best_lag})
    return sorted(out, key=lambda d: -abs(d["correlation"]))
