"""A dead time between the command and the current (communication, amplifier)."""

from models.identification.params import ParamSpec
from models.identification.rig_mechanism import RigMechanism, needs_switching

MECHANISM = RigMechanism(
    "actuator_delay", "a dead time between the command and the current (communication, amplifier)",
    (ParamSpec("actuator_delay_s", "s", 0.0, 0.2, "lin", 0.01, (0.005, 0.02, 0.06), "dead time"),),
    needs_switching("actuator_delay"))
