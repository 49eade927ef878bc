"""A constant torque (gravity imbalance or spring preload): the arm rests off zero."""

from models.identification.params import ParamSpec
from models.identification.rig_mechanism import RigMechanism, always

MECHANISM = RigMechanism(
    "torque_offset", "a constant torque (gravity imbalance or spring preload): the arm rests off zero",
    (ParamSpec("extensions.torque_offset_nm", "N m", -5.0, 5.0, "lin", 0.1, (0.05, -0.05), "offset torque"),),
    always)
