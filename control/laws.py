"""Closed-loop semi-active laws: on-off skyhook, and continuous damping through a compensator.

On the SAS rig the damper sits between the arm and the frame, so the arm's velocity is both the absolute
and the relative velocity of classical skyhook; the on-off law then switches on the relative motion of arm
and rest position: full current while the arm moves away from rest (theta omega > 0), least current while
the spring brings it back, so the damper does not fight the restoring spring.
"""

from __future__ import annotations

import math

from control.compensation import Compensator
from control.controller import ControlOutput
from control.errors import ConfigError


class OnOffSkyhook:
    """i_high while theta * omega > 0 and |omega| > ``min_speed_rad_s``, else i_low."""

    def __init__(self, i_high_a: float = 1.0, i_low_a: float = 0.0, min_speed_rad_s: float = 0.0):
        if not (0 <= i_low_a <= i_high_a):
            raise ConfigError(f"skyhook: expected 0 <= i_low ({i_low_a}) <= i_high ({i_high_a})")
        self.i_high, self.i_low, self.min_speed = i_high_a, i_low_a, min_speed_rad_s
        self.name = "skyhook"

    def reset(self) -> None:
        pass

    def compute(self, sample, t_s: float, omega_rad_s: float) -> ControlOutput:
        away = sample.theta_rad * omega_rad_s > 0 and abs(omega_rad_s) > self.min_speed
        return ControlOutput(self.i_high if away else self.i_low)


class TorqueTracking:
    """Asks for a damper torque T_d = f(t, omega) and gets the current from ``compensator``."""

    def __init__(self, torque_of_t_omega, compensator: Compensator, i_max_a: float = 1.0, name: str | None = None):
        self.torque_of = torque_of_t_omega
        self.compensator = compensator
        self.i_max = i_max_a
        self.name = name or f"track ({compensator.name})"
        self._started = False

    def reset(self) -> None:
        self._started = False

    def compute(self, sample, t_s: float, omega_rad_s: float) -> ControlOutput:
        if not self._started:
            self.compensator.reset(sample.theta_rad)
            self._started = True
        else:
            self.compensator.update(sample.theta_rad)
        torque = float(self.torque_of(t_s, omega_rad_s))
        return ControlOutput(self.compensator.current_for(torque, omega_rad_s, self.i_max), torque_request_nm=torque)


class ContinuousDamping(TorqueTracking):
    """Asks for a viscous damper torque T_d = c omega (sky-hook damping of the arm) and gets the current
    from ``compensator``."""

    def __init__(self, c_nm_s_per_rad: float, compensator: Compensator, i_max_a: float = 1.0):
        if not (math.isfinite(c_nm_s_per_rad) and c_nm_s_per_rad > 0):
            raise ConfigError(f"damping: c = {c_nm_s_per_rad!r}: expected a positive N m s/rad")
        self.c = c_nm_s_per_rad
        super().__init__(lambda t, w: c_nm_s_per_rad * w, compensator, i_max_a,
                         name=f"damping:{c_nm_s_per_rad:g} ({compensator.name})")
