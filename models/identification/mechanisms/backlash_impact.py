"""Backlash with impact: a gap between the actuator and the piston, closed by a contact with its own
stiffness and damping, the piston and rod a mass of their own.

The load cell sees the contact force: zero while the actuator crosses the gap after a reversal, then a
spike as it strikes the piston, which rings on the contact stiffness against the damper. Integrated by
:func:`models.coupled_kernel.backlash_element`. ``free_play`` is its massless, rigid-contact limit, an
accepted backlash also holds the moving mass (``inertia``) and, in contact, a spring in series
(``series_compliance``): it replaces them, and they are no candidates beside it.
"""

import math

import numpy as np

from models.coupled_kernel import backlash_element
from models.identification.element_coupling import hysteretic_parts
from models.identification.mechanism import AtBench, Mechanism
from models.identification.mechanisms.series_compliance import needs_reversals
from models.identification.params import ParamSpec

#: Trapezoidal steps per period of the contact's ringing (2 pi / sqrt(k_c / m)) and per time constant of
#: the piston's damping m / (c + c_c); 25 per period keeps the ringing's phase within 0.5 % per cycle.
STEPS_PER_RING = 25
#: Most steps per sample (bounds the cost of a fit wandering to a stiff, light contact).
MAX_SUBSTEPS = 400


def substeps(values, c_max: float, dt_s: float) -> int:
    """Integration steps per sample for the contact's ringing and the piston's damping to be resolved."""
    m = float(values["backlash_mass"])
    ring = 2.0 * math.pi / math.sqrt(float(values["contact_stiffness"]) / m) / STEPS_PER_RING
    damp = m / max(c_max + float(values["contact_damping"]), 1e-300)
    return int(min(MAX_SUBSTEPS, max(1, math.ceil(dt_s / min(ring, damp)))))


def _apply_backlash(values, structure, structure_values, inputs, mods) -> np.ndarray:
    p = hysteretic_parts(structure, structure_values, inputs, mods)
    out = np.empty(inputs.n)
    backlash_element(p.c, p.a, p.v_shear, p.delta, p.gamma, p.beta, float(values["backlash_gap"]),
                     float(values["backlash_mass"]), float(values["contact_stiffness"]),
                     float(values["contact_damping"]), inputs.x, inputs.v, inputs.n,
                     substeps(values, float(np.max(np.abs(p.c))), inputs.dt_s), inputs.dt_s, out)
    return out


MECHANISM = Mechanism(
    "backlash_impact",
    "backlash with impact: the actuator crosses a gap after each reversal and strikes the piston, a force "
    "spike and ringing; check the rod-end bearings, the clevis pins and the load cell's thread for play",
    at_bench=AtBench((ParamSpec("backlash_gap", "m", 1e-6, 5e-3, "log", starts=(1e-4, 5e-4),
                                description="total width of the gap"),
                      ParamSpec("backlash_mass", "kg", 0.1, 100.0, "log", starts=(2.0,),
                                description="mass of the piston and rod behind the gap"),
                      ParamSpec("contact_stiffness", "N/m", 1e5, 1e10, "log", starts=(1e7,),
                                description="stiffness of the contact once the gap closes"),
                      ParamSpec("contact_damping", "N s/m", 1.0, 1e6, "log", starts=(300.0,),
                                description="damping of the contact once the gap closes")),
                     "element", _apply_backlash, needs_reversals,
                     overlaps=frozenset({"free_play", "inertia", "series_compliance"})))
