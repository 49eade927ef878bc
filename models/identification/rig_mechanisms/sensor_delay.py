"""The angle reading lags the arm (filtering or transport in the sensor path)."""

from models.identification.params import ParamSpec
from models.identification.rig_mechanism import RigMechanism, always

MECHANISM = RigMechanism(
    "sensor_delay", "the angle reading lags the arm (filtering or transport in the sensor path)",
    (ParamSpec("sensor_delay_s", "s", 0.0, 0.1, "lin", 0.005, (0.002, 0.01), "delay of the reading"),),
    always)
