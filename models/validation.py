"""Small checks that turn bad numbers into clear :class:`ParameterError` messages."""

from __future__ import annotations

import math
from dataclasses import fields

from models.errors import ParameterError


def require_finite(owner: str, name: str, value: float) -> None:
    """Raise unless ``value`` is a finite real number."""
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise ParameterError(f"{owner}.{name} = {value!r}: expected a finite number")


def require_range(
    owner: str,
    name: str,
    value: float,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_open: bool = False,
) -> None:
    """Raise unless ``low <= value <= high`` (``low < value`` when ``low_open``)."""
    require_finite(owner, name, value)
    below = value <= low if low_open else value < low
    if below or value > high:
        left = "(" if low_open else "["
        raise ParameterError(f"{owner}.{name} = {value!r}: expected a value in {left}{low}, {high}]")


def require_all_finite(obj) -> None:
    """Raise unless every field of the dataclass ``obj`` is a finite number."""
    for f in fields(obj):
        require_finite(type(obj).__name__, f.name, getattr(obj, f.name))
