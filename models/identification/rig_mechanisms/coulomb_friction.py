"""Dry bearing friction beside the damper, with its own pre-sliding (unlike the Bouc-Wen term)."""

from models.identification.params import ParamSpec
from models.identification.rig_mechanism import RigMechanism, always

MECHANISM = RigMechanism(
    "coulomb_friction", "dry bearing friction beside the damper (its own pre-sliding, unlike the Bouc-Wen term)",
    (ParamSpec("extensions.coulomb_friction_nm", "N m", 0.0, 5.0, "lin", 0.1, (0.05, 0.2), "friction level"),),
    always)
