"""A first-order lag between commanded and effective coil current (coil inductance, amplifier)."""

from models.identification.params import ParamSpec
from models.identification.rig_mechanism import RigMechanism, needs_switching

MECHANISM = RigMechanism(
    "current_lag", "a first-order lag between commanded and effective coil current (coil inductance, amplifier)",
    (ParamSpec("extensions.current_lag_s", "s", 0.0, 0.3, "lin", 0.01, (0.005, 0.02, 0.06), "time constant"),),
    needs_switching("current_lag"))
