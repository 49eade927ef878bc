"""The Noel-Schoukens system in its own equations, integrated as a structural code would: Newmark's average
acceleration at the data set's 15 kHz (20 steps a sample), the force read on the band-limited fine grid.

Written from the equations in ../shared/data/boucwen-benchmark/README.md, not from the project's simulator
(classical RK4 on the plant's parametrisation): a second "true" output, to tell how much of a test error
at 1e-7 m is the fit and how much the integrator behind the reference. The data set names its rate, not its
integrator; Newmark is the usual one for this system. Used by noel_schoukens_fit.py.
"""

from __future__ import annotations

import numpy as np
import scipy.signal
from numba import njit

FS_HZ = 750.0
#: Integration steps per sample: 15 kHz, as the data set's README says
FACTOR = 20
M_KG, C_NS_M, K_N_M = 2.0, 10.0, 5e4
ALPHA_N_M, BETA_1_M, GAMMA, DELTA = 5e4, 1e3, 0.8, -1.1  # nu = 1


@njit(cache=False)
def _z_rate(v, z):
    return ALPHA_N_M * v - BETA_1_M * (GAMMA * abs(v) * z + DELTA * v * abs(z))


@njit(cache=False)
def _newmark(u, h):
    """Displacement [m] at every step; y, y' and z start at rest. Each step solves the equation of motion
    and the trapezoidal z update together by Newton's method (y and z unknown)."""
    y = np.zeros(u.size)
    yy, vv, zz = 0.0, 0.0, 0.0
    aa = u[0] / M_KG
    stiff = 4.0 * M_KG / (h * h) + 2.0 * C_NS_M / h + K_N_M
    for i in range(u.size - 1):
        Y, Z = yy + h * vv, zz
        rate0 = _z_rate(vv, zz)  # the step's start: fixed through the iterations
        for _ in range(50):
            V = 2.0 / h * (Y - yy) - vv
            A = 4.0 / (h * h) * (Y - yy) - 4.0 / h * vv - aa
            r1 = M_KG * A + C_NS_M * V + K_N_M * Y + Z - u[i + 1]
            r2 = Z - zz - 0.5 * h * (rate0 + _z_rate(V, Z))
            dv = 2.0 / h  # dV/dY
            d21 = -0.5 * h * (ALPHA_N_M - BETA_1_M * (GAMMA * np.sign(V) * Z + DELTA * abs(Z))) * dv
            d22 = 1.0 - 0.5 * h * (-BETA_1_M * (GAMMA * abs(V) + DELTA * V * np.sign(Z)))
            det = stiff * d22 - d21
            dY, dZ = (r1 * d22 - r2) / det, (stiff * r2 - d21 * r1) / det
            Y -= dY
            Z -= dZ
            if abs(dY) < 1e-16 and abs(dZ) < 1e-13:
                break
        V = 2.0 / h * (Y - yy) - vv
        aa = 4.0 / (h * h) * (Y - yy) - 4.0 / h * vv - aa
        yy, vv, zz = Y, V, Z
        y[i + 1] = yy
    return y


def newmark_output(u: np.ndarray, factor: int = FACTOR) -> np.ndarray:
    """The displacement [m] at the samples of force ``u`` [N] (750 Hz), from rest."""
    fine = scipy.signal.resample(np.asarray(u, dtype=float), u.size * factor)
    return _newmark(fine, 1.0 / (FS_HZ * factor))[::factor]
