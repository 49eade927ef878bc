"""Inverse-hysteresis compensation: the coil current that makes the MR damper give a requested torque.

The damper torque is affine in current, T = c(i) v + alpha(i) h = (c1 v + alpha1 h) + i (c2 v + alpha2 h),
so with an estimate of the hysteresis state h the current follows by division. An observer runs the
element's state equation on the measured angle: (BW-2) or (D-2) written in the angle are rate
independent, so the observer advances h exactly by each encoder increment, with no time step and no
differentiated noise. The velocity in the torque is the loop's estimate.

A semi-active damper can only dissipate: where the request is not dissipative (T_d v <= 0) the current is
0, and otherwise it is clipped to the amplifier range (the torque at 0 A is the least the damper gives).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from models.elements import BoucWenDamper, DahlDamper
from models.elements.bouc_wen import z_after_travel
from models.elements.dahl import w_after_travel


class Compensator(Protocol):
    """Turns a requested damper torque into a current."""

    name: str

    def reset(self, theta_rad: float) -> None: ...

    def update(self, theta_rad: float) -> None: ...

    def current_for(self, torque_nm: float, omega_rad_s: float, i_max_a: float) -> float: ...


def _solve(torque_nm: float, omega: float, passive: float, per_amp: float, i_max: float) -> float:
    """i from T = passive + i per_amp, only for a dissipative request, clipped to [0, i_max]."""
    if torque_nm * omega <= 0.0 or per_amp * omega <= 0.0:
        return 0.0
    i = (torque_nm - passive) / per_amp
    return min(max(i, 0.0), i_max)


@dataclass
class BoucWenCompensator:
    """Observer-based inverse of the Bouc-Wen damper (BW-1, BW-2)."""

    damper: BoucWenDamper
    name: str = "bouc-wen"

    def __post_init__(self):
        self.z = 0.0
        self._theta = math.nan

    def reset(self, theta_rad: float) -> None:
        self.z = 0.0
        self._theta = theta_rad

    def update(self, theta_rad: float) -> None:
        d = self.damper
        if math.isfinite(self._theta):
            self.z = z_after_travel(self.z, theta_rad - self._theta, d.gamma, d.beta, d.delta, d.n)
        self._theta = theta_rad

    def current_for(self, torque_nm: float, omega_rad_s: float, i_max_a: float) -> float:
        d = self.damper
        return _solve(torque_nm, omega_rad_s, d.c1 * omega_rad_s + d.alpha1 * self.z,
                      d.c2 * omega_rad_s + d.alpha2 * self.z, i_max_a)


@dataclass
class DahlCompensator:
    """Observer-based inverse of the Dahl damper (D-1, D-2)."""

    damper: DahlDamper
    name: str = "dahl"

    def __post_init__(self):
        self.w = 0.0
        self._theta = math.nan

    def reset(self, theta_rad: float) -> None:
        self.w = 0.0
        self._theta = theta_rad

    def update(self, theta_rad: float) -> None:
        if math.isfinite(self._theta):
            self.w = w_after_travel(self.w, theta_rad - self._theta, self.damper.rho)
        self._theta = theta_rad

    def current_for(self, torque_nm: float, omega_rad_s: float, i_max_a: float) -> float:
        d = self.damper
        return _solve(torque_nm, omega_rad_s, d.k_x * omega_rad_s + d.k_wa * self.w, d.k_wb * self.w, i_max_a)


def _affine_coefficients(damper) -> tuple[float, float, float, float, float]:
    """(c1, c2, alpha1, alpha2, h_sat) with T = (c1 + c2 i) v + (alpha1 + alpha2 i) h, h -> h_sat sgn(v)."""
    if isinstance(damper, DahlDamper):
        return damper.k_x, 0.0, damper.k_wa, damper.k_wb, 1.0
    return damper.c1, damper.c2, damper.alpha1, damper.alpha2, damper.z_max


@dataclass
class StaticCompensator:
    """The inverse that ignores hysteresis: the damper's steady sliding torque, h = h_sat sgn(v)."""

    damper: BoucWenDamper | DahlDamper
    name: str = "static"

    def reset(self, theta_rad: float) -> None:
        pass

    def update(self, theta_rad: float) -> None:
        pass

    def current_for(self, torque_nm: float, omega_rad_s: float, i_max_a: float) -> float:
        c1, c2, a1, a2, h_sat = _affine_coefficients(self.damper)
        h = math.copysign(h_sat, omega_rad_s) if omega_rad_s != 0 else 0.0
        return _solve(torque_nm, omega_rad_s, c1 * omega_rad_s + a1 * h, c2 * omega_rad_s + a2 * h, i_max_a)


def make_compensator(kind: str, damper) -> Compensator:
    """``bouc-wen``, ``dahl`` or ``static`` for the given damper model."""
    from control.errors import ConfigError

    if kind == "bouc-wen":
        if not isinstance(damper, BoucWenDamper):
            raise ConfigError(f"compensator bouc-wen needs a Bouc-Wen damper, got {type(damper).__name__}")
        return BoucWenCompensator(damper)
    if kind == "dahl":
        if not isinstance(damper, DahlDamper):
            raise ConfigError(f"compensator dahl needs a Dahl damper, got {type(damper).__name__}")
        return DahlCompensator(damper)
    if kind == "static":
        if not isinstance(damper, (BoucWenDamper, DahlDamper)):
            raise ConfigError(f"compensator static needs a Bouc-Wen or Dahl damper, got {type(damper).__name__}")
        return StaticCompensator(damper)
    raise ConfigError(f"compensator {kind!r}: expected bouc-wen, dahl or static")
