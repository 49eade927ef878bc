"""Which file column is which signal, in which unit: ``--columns theta=angle_deg:deg,current=I:mA``.

Also the plausibility limits that catch a column in the wrong unit: a value that cannot be SI for its
signal is an error that suggests the mapping, never a fit that quietly goes wrong.
"""

from __future__ import annotations

import math

import numpy as np

from models.errors import InputDataError

UNITS = {"": 1.0, "s": 1.0, "ms": 1e-3, "us": 1e-6, "rad": 1.0, "deg": math.pi / 180.0, "a": 1.0, "ma": 1e-3,
         "m": 1.0, "mm": 1e-3, "um": 1e-6, "n": 1.0, "kn": 1e3, "nm": 1.0, "m/s": 1.0, "mm/s": 1e-3,
         "rad/s": 1.0, "deg/s": math.pi / 180}

#: signal -> (SI unit, largest plausible magnitude, the unit a too-large value probably is in).
SIGNALS = {
    "t": ("s", None, None),
    "theta": ("rad", 2 * math.pi, "deg"),
    "omega": ("rad/s", 200.0, "deg/s"),
    "current": ("A", 10.0, "mA"),
    "current_meas": ("A", 10.0, "mA"),
    "torque_in": ("N m", None, None),
    "x": ("m", 1.0, "mm"),
    "v": ("m/s", 20.0, "mm/s"),
    "force": ("N", None, None),
}


def parse_column_map(spec: str | None) -> dict[str, tuple[str, float]]:
    """``theta=angle_deg:deg,current=I:mA`` -> {"theta": ("angle_deg", pi/180), "current": ("I", 1e-3)}.

    >>> parse_column_map("x=pos:mm")
    {'x': ('pos', 0.001)}
    """
    out: dict[str, tuple[str, float]] = {}
    if not spec:
        return out
    for item in spec.split(","):
        target, eq, source = item.partition("=")
        target = target.strip()
        if not eq or not target or not source.strip():
            raise InputDataError(f"--columns item {item!r}: expected NAME=COLUMN[:UNIT]")
        if target not in SIGNALS:
            raise InputDataError(f"--columns {target}: not a signal; known: {', '.join(SIGNALS)}")
        col, _, unit = source.rpartition(":") if ":" in source else (source, "", "")
        if unit.lower() not in UNITS:
            raise InputDataError(f"--columns {target}: unknown unit {unit!r}; known: {', '.join(u for u in UNITS if u)}")
        out[target] = (col.strip(), UNITS[unit.lower()])
    return out


def check_magnitude(path, signal: str, values: np.ndarray, source: str) -> None:
    """Refuse values that cannot be SI for ``signal``, suggesting the unit they are probably in."""
    unit, limit, likely = SIGNALS[signal]
    if limit is None or values.size == 0:
        return
    k = int(np.argmax(np.abs(values)))
    if abs(values[k]) > limit:
        raise InputDataError(
            f"{path}: column {source!r} ({signal}), row {k + 1}: {values[k]:.6g} {unit} is beyond the plausible "
            f"{limit:.3g} {unit}; is it in {likely}? (map it with --columns {signal}={source}:{likely})")
