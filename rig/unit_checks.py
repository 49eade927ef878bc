"""Likely unit mix-ups behind a fit: results and data far outside what the rig or an MR damper can be.

A column read in the wrong unit still fits: a 3 deg drop given as ``theta=angle_deg`` (read as radians)
fits a friction of 47.7 N m on a rig whose friction is about 0.8 to 1.6 N m; a force in kN read as N fits
alpha1 = 0.016. Nothing fails, so these checks say what is implausible and which column map would fix it.
Each returns warning texts (empty when all is plausible); the commands print them.
"""

from __future__ import annotations

import math

import numpy as np

#: The SAS rig's damper friction level [N m]: about 0.8 (0 A) to 1.6 (1 A); a factor of about 6 either way
#: is still a damper of this rig, a factor of 57 (deg against rad) is not.
RIG_FRICTION_NM = (0.1, 10.0)
#: The arm's travel either side of rest [deg]: the rig's safety stop defaults to 15 deg.
ARM_TRAVEL_DEG = 90.0
#: Bench MR dampers: peak forces of about 100 N (small) to 200 kN (civil) [N] (the stroke is checked at import).
DAMPER_PEAK_FORCE_N = (10.0, 1e6)


def rig_unit_warnings(tests, identifiable: dict) -> list[str]:
    """Warnings for a rig (system-level) fit: the tests' angles and the fitted friction levels.

    Parameters
    ----------
    tests : sequence of SystemTest
        The fit's tests (angles in rad, as imported).
    identifiable : dict
        The fit's identifiable combinations (``friction_0A_nm``, ``friction_1A_nm``, ...).
    """
    out = []
    peak = max((float(np.nanmax(np.abs(t.theta_rad))) for t in tests), default=0.0)
    if math.degrees(peak) > ARM_TRAVEL_DEG:
        out.append(f"the angle reaches {math.degrees(peak):.0f} deg ({peak:.3g} rad), beyond the arm's travel (about "
                   f"{ARM_TRAVEL_DEG:g} deg): is it in degrees, read as radians? give theta=COLUMN:deg")
    low, high = RIG_FRICTION_NM
    for key in ("friction_0A_nm", "friction_1A_nm"):
        value = identifiable.get(key)
        if value is None or not math.isfinite(value):
            continue
        at = key.split("_")[1]
        if value > high:
            out.append(f"the fitted friction at {at} is {value:.3g} N m, far above the rig's (about 0.8 to 1.6 N m): "
                       f"is the angle in degrees, read as radians? give theta=COLUMN:deg")
        elif value < low:
            out.append(f"the fitted friction at {at} is {value:.3g} N m, far below the rig's (about 0.8 to 1.6 N m): "
                       f"is the angle in radians, given as degrees? give theta=COLUMN:rad")
    return out


def bench_unit_warnings(tests) -> list[str]:
    """Warnings for a bench (element-level) fit: the tests' peak force against any MR damper's.

    Parameters
    ----------
    tests : sequence of ElementTest
        The fit's tests (force in N, displacement in m, as imported).
    """
    out = []
    force = max((float(np.nanmax(np.abs(t.force))) for t in tests), default=float("nan"))
    low, high = DAMPER_PEAK_FORCE_N
    if force < low:
        out.append(f"the peak force is {force:.3g} N, far below any MR damper's (about 100 N to 200 kN): is it in kN, "
                   f"read as N? give force=COLUMN:kN (a small rotary damper's torque in N m can be this small)")
    elif force > high:
        out.append(f"the peak force is {force:.3g} N, far above any MR damper's (at most about 200 kN): is it in mN "
                   f"or another unit? give force=COLUMN:UNIT")
    return out
