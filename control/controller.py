"""What a controller is: a map from the newest sample to a coil current (and, optionally, the damper
torque it asked for)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from control.backend import Sample


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """A controller's decision for one tick: coil current [A], the requested damper torque [N m] (NaN
    for laws that do not ask for a torque), and an optional note the loop logs as an event (a schedule
    step, a mode change)."""

    current_a: float
    torque_request_nm: float = math.nan
    note: str | None = None


class Controller(Protocol):
    """Maps a sample and the run time to a current. ``reset()`` is called once before the first tick."""

    name: str

    def reset(self) -> None: ...

    def compute(self, sample: Sample, t_s: float, omega_rad_s: float) -> ControlOutput: ...
