"""The library of candidate mechanisms the diagnosis tries, each a physical effect with its parameters.

Each effect says what it needs to be testable: lags and dead times in the current path leave no mark on
constant-current drops; a non-affine current dependence needs a third current level (with 0 and 1 A only,
i^2 = i and the quadratic term is absorbed by alpha2).
"""

from __future__ import annotations

from dataclasses import dataclass

from models.identification.data import SystemTest
from models.identification.model import ACTUATOR_DELAY, SENSOR_DELAY


@dataclass(frozen=True)
class Effect:
    """A candidate mechanism: its parameters, starting points for a multi-start fit, what it needs."""

    name: str
    params: tuple[str, ...]
    starts: tuple[tuple[float, ...], ...]
    needs: str | None
    description: str


LIBRARY: tuple[Effect, ...] = (
    Effect("coulomb_friction", ("extensions.coulomb_friction_nm",), ((0.05,), (0.2,)), None,
           "dry bearing friction beside the damper (its own pre-sliding, unlike the Bouc-Wen term)"),
    Effect("stribeck_friction", ("extensions.stribeck_friction_nm", "extensions.stribeck_velocity_rad_s"),
           ((0.1, 0.03), (0.1, 0.1)), None,
           "bearing friction that is higher at low speed (breakaway), fading above the Stribeck velocity"),
    Effect("torque_offset", ("extensions.torque_offset_nm",), ((0.05,), (-0.05,)), None,
           "a constant torque (gravity imbalance or spring preload): the arm rests off zero"),
    Effect("cubic_stiffness", ("extensions.cubic_stiffness_nm_per_rad3",), ((2000.0,), (-2000.0,)), "amplitudes",
           "a spring stiffening with angle: the frequency depends on the amplitude"),
    Effect("current_lag", ("extensions.current_lag_s",), ((0.005,), (0.02,), (0.06,)), "switching",
           "a first-order lag between commanded and effective coil current (coil inductance, amplifier)"),
    Effect("actuator_delay", (ACTUATOR_DELAY,), ((0.005,), (0.02,), (0.06,)), "switching",
           "a dead time between the command and the current (communication, amplifier)"),
    Effect("sensor_delay", (SENSOR_DELAY,), ((0.002,), (0.01,)), None,
           "the angle reading lags the arm (filtering or transport in the sensor path)"),
    Effect("current_nonlinearity", ("extensions.alpha_quadratic", "extensions.c_quadratic"), ((0.1, 0.1),
           (-0.1, -0.1)), "three_currents",
           "c(i) or alpha(i) not affine in current (magnetic saturation of the MR fluid)"),
)

BY_NAME = {e.name: e for e in LIBRARY}


def untestable(effect: Effect, tests: list[SystemTest]) -> str | None:
    """Why ``effect`` cannot be tested on ``tests`` (None when it can)."""
    if effect.needs == "switching" and not any(t.switches_while_moving for t in tests):
        return (f"{effect.name}: no test switches the current while the arm moves; constant-current drops "
                f"carry no information about the current path")
    if effect.needs == "three_currents":
        levels = set().union(*(t.current_levels for t in tests))
        if len(levels) < 3:
            return (f"{effect.name}: only {len(levels)} current level(s) {sorted(levels)}; a non-affine "
                    f"dependence needs at least three")
    if effect.needs == "amplitudes":
        amps = {round(float(abs(t.theta_rad[0])), 3) for t in tests}
        if len(amps) < 2:
            return f"{effect.name}: all tests start from one amplitude; stiffening needs two"
    return None
