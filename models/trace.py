"""Result objects of a simulation: time, states, inputs and damper torque, as named arrays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Trace:
    """One simulated trajectory, sampled at the output rate.

    Attributes
    ----------
    t_s : (N,) time [s]
    theta_rad, omega_rad_s : (N,) arm angle [rad] and rate [rad/s]
    h : (N,) hysteresis state of the damper element (z, w or the LuGre bristle state)
    i_eff_a : (N,) current reaching the damper [A] (differs from ``current_a`` only with a current lag)
    damper_torque_nm : (N,) MR damper torque T_d [N m]
    current_a, torque_in_nm : (N,) commanded current and external torque at the samples
    diverged_at : index of the first diverged sample (states are NaN from there), or None
    """

    t_s: np.ndarray
    theta_rad: np.ndarray
    omega_rad_s: np.ndarray
    h: np.ndarray
    i_eff_a: np.ndarray
    damper_torque_nm: np.ndarray
    current_a: np.ndarray
    torque_in_nm: np.ndarray
    diverged_at: int | None = None

    @property
    def theta_deg(self) -> np.ndarray:
        """Arm angle in degrees (for plots and reports)."""
        return np.degrees(self.theta_rad)

    @property
    def diverged(self) -> bool:
        """True when the integration blew up (NaN or inf)."""
        return self.diverged_at is not None

    def __len__(self) -> int:
        return len(self.t_s)


@dataclass(frozen=True)
class BatchTrace:
    """B trajectories of equal length; arrays have shape (B, N). ``diverged`` (B,) marks blown-up rows."""

    t_s: np.ndarray
    theta_rad: np.ndarray
    omega_rad_s: np.ndarray
    h: np.ndarray
    i_eff_a: np.ndarray
    damper_torque_nm: np.ndarray
    diverged: np.ndarray

    def __len__(self) -> int:
        return self.theta_rad.shape[0]
