"""Which file column is which signal, in which unit: ``--columns theta=angle_deg:deg,current=I:mA``.

Also the plausibility limits that catch a column in the wrong unit: a value that cannot be SI for its
signal is an error that suggests the mapping, never a fit that quietly goes wrong.

The command (``current``) is a coil current in A, or, for a damper driven through its amplifier, a
voltage: ``current=U:V`` (or ``mV``) keeps it in volts, and everything downstream says V (see
:mod:`sas_rig.rig.importing.command_unit`).
"""

from __future__ import annotations

import math
import re
from typing import NamedTuple

import numpy as np

from sas_rig.models.errors import InputDataError

_INCH_M = 0.0254
_LBF_N = 4.4482216152605

#: unit (lower case) -> (quantity, factor to the SI unit of that quantity).
UNITS = {
    "m": ("length", 1.0), "cm": ("length", 1e-2), "mm": ("length", 1e-3), "um": ("length", 1e-6),
    "in": ("length", _INCH_M),
    "m/s": ("speed", 1.0), "cm/s": ("speed", 1e-2), "mm/s": ("speed", 1e-3), "in/s": ("speed", _INCH_M),
    "n": ("force", 1.0), "kn": ("force", 1e3), "lbf": ("force", _LBF_N), "kip": ("force", 1e3 * _LBF_N),
    "nm": ("torque", 1.0),
    "rad": ("angle", 1.0), "deg": ("angle", math.pi / 180.0),
    "rad/s": ("angular speed", 1.0), "deg/s": ("angular speed", math.pi / 180.0),
    "s": ("time", 1.0), "ms": ("time", 1e-3), "us": ("time", 1e-6),
    "a": ("current", 1.0), "ma": ("current", 1e-3),
    "v": ("voltage", 1.0), "mv": ("voltage", 1e-3),
}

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
#: A voltage command's plausibility (a driver's input or a band's supply, not a coil current).
VOLTAGE_LIMIT = (60.0, "mV")

#: signal -> the quantities its unit may be (a rotary damper's x is an angle, its force a torque).
QUANTITIES = {
    "t": ("time",), "theta": ("angle",), "omega": ("angular speed",), "current": ("current", "voltage"),
    "current_meas": ("current",), "torque_in": ("torque",), "x": ("length", "angle"),
    "v": ("speed", "angular speed"), "force": ("force", "torque"),
}


class Column(NamedTuple):
    """One mapped column: its name in the file, the factor to SI, and the command's unit (``current``
    only: "A" or "V"; otherwise "")."""

    source: str
    scale: float
    command_unit: str = ""


def parse_unit(signal: str, unit: str, where: str) -> tuple[float, str]:
    """(factor to SI, command unit) of ``unit`` on ``signal``; an unknown unit or one of another quantity
    (a length on a force) is an error naming both.

    >>> parse_unit("x", "in", "--columns x")
    (0.0254, '')
    >>> parse_unit("current", "mV", "--columns current")
    (0.001, 'V')
    """
    if unit == "":
        return 1.0, "A" if signal == "current" else ""
    known = UNITS.get(unit.lower())
    if known is None:
        raise InputDataError(f"{where}: unknown unit {unit!r}; known: {', '.join(UNITS)}")
    quantity, scale = known
    allowed = QUANTITIES[signal]
    if quantity not in allowed:
        raise InputDataError(f"{where}: {unit!r} is a {quantity} unit and {signal} is a {' or '.join(allowed)}")
    command = {"current": "A", "voltage": "V"}.get(quantity, "") if signal == "current" else ""
    return scale, command


def parse_column_map(spec: str | None, where: str = "--columns") -> dict[str, Column]:
    """``theta=angle_deg:deg,current=I:mA`` -> {"theta": Column("angle_deg", pi/180), "current": ...}.

    >>> parse_column_map("x=pos:mm")["x"].scale
    0.001
    >>> parse_column_map("force=F:lbf,current=U:V")["current"]
    Column(source='U', scale=1.0, command_unit='V')
    """
    out: dict[str, Column] = {}
    if not spec:
        return out
    for item in spec.split(","):
        target, eq, source = item.partition("=")
        target = target.strip()
        if not eq or not target or not source.strip():
            raise InputDataError(f"{where} item {item!r}: expected NAME=COLUMN[:UNIT]")
        if target not in SIGNALS:
            raise InputDataError(f"{where} {target}: not a signal; known: {', '.join(SIGNALS)}")
        if target in out:  # the later one silently won
            raise InputDataError(f"{where} {target}: mapped twice ({out[target].source!r} and {source.strip()!r}); "
                                 f"give each signal once")
        col, _, unit = source.rpartition(":") if ":" in source else (source, "", "")
        scale, command = parse_unit(target, unit.strip(), f"{where} {target}")
        out[target] = Column(col.strip(), scale, command)
    return out


def check_magnitude(path, signal: str, values: np.ndarray, source: str, command_unit: str = "A") -> None:
    """Refuse values that cannot be SI for ``signal``, suggesting the unit they are probably in (a
    voltage command has its own range)."""
    unit, limit, likely = SIGNALS[signal]
    if signal == "current" and command_unit == "V":
        unit, (limit, likely) = "V", VOLTAGE_LIMIT
    if limit is None or values.size == 0:
        return
    k = int(np.argmax(np.abs(values)))
    if abs(values[k]) > limit:
        voltage = signal == "current" and unit == "A" and abs(values[k]) <= VOLTAGE_LIMIT[0]
        raise InputDataError(
            f"{path}: column {source!r} ({signal}), row {k + 1}: {values[k]:.6g} {unit} is beyond the plausible "
            f"{limit:.3g} {unit}; is it in {likely}? (map it with --columns {signal}={source}:{likely}"
            + (f", or, for a command voltage, {signal}={source}:V)" if voltage else ")"))


#: Words a column's name starts with, per signal, in the languages labs write their headers in (a guess for
#: an error message's suggestion, never a mapping taken without being asked).
NAME_WORDS = {
    "t": ("t", "time", "zeit", "tiempo", "temps", "tempo"),
    "theta": ("theta", "angle", "winkel", "angulo", "phi"),
    "x": ("x", "disp", "displacement", "position", "pos", "stroke", "travel", "weg", "desplazamiento"),
    "v": ("v", "vel", "velocity", "speed", "geschwindigkeit", "velocidad"),
    "force": ("force", "f", "load", "kraft", "fuerza"),
    "current": ("current", "i", "coil", "strom", "corriente"),
}


def _name_and_unit(column: str) -> tuple[str, str]:
    """('time', 'ms') from 'Time [ms]', 'Time (ms)' or 'time_ms'; (name, '') when no unit is written."""
    m = re.match(r"^\s*(.*?)\s*[\[(]\s*([^\])]+?)\s*[\])]\s*$", column)
    if m:
        return m.group(1).lower(), m.group(2)
    base, sep, unit = column.rpartition("_")
    if sep and unit.lower() in UNITS:
        return base.lower(), unit
    return column.lower(), ""


def suggest_column_map(columns) -> str | None:
    """A ``--columns`` value for a table whose names are not the signals' (``Time [s]``, ``Disp [mm]``,
    ``Force [kN]``), or None when its names do not say enough for a rig or a bench test."""
    found: dict[str, str] = {}
    for column in columns:
        if any(c in column for c in ",=") or ":" in column:
            continue  # a name --columns cannot carry
        name, unit = _name_and_unit(column)
        word = re.split(r"[^a-z]+", name.strip())[0] if name.strip() else ""
        for signal, words in NAME_WORDS.items():
            if signal not in found and word in words:
                try:
                    parse_unit(signal, unit, "")
                except InputDataError:
                    unit = ""  # a unit of another quantity: left for the user to give
                found[signal] = f"{signal}={column}" + (f":{unit}" if unit else "")
                break
    if "theta" not in found and not ("force" in found and ("x" in found or "v" in found)):
        return None
    return "'" + ",".join(found.values()) + "'"
