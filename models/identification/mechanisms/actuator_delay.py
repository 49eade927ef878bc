"""A dead time between the command and the current (communication, amplifier)."""

from models.identification.mechanism import AtRig, Mechanism
from models.identification.params import ParamSpec
from models.identification.rig_mechanism import needs_switching

MECHANISM = Mechanism(
    "actuator_delay", "a dead time between the command and the current (communication, amplifier)",
    at_rig=AtRig((ParamSpec("actuator_delay_s", "s", 0.0, 0.2, "lin", 0.01, (0.005, 0.02, 0.06), "dead time"),),
                 needs_switching))
