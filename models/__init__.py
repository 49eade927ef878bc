"""Models layer: hysteresis elements, the SAS plant, its simulator and the paper's experiments.

Arrays in, arrays out: nothing here touches files, hardware or the wall clock.
"""

from models.elements import BoucWenDamper, DahlDamper, LuGreDamper
from models.errors import InputDataError, ParameterError, RigError, SimulationError
from models.friction import BinghamDamper
from models.plant import PlantExtensions, SASPlant
from models.simulation import default_substeps, simulate, simulate_batch
from models.trace import BatchTrace, Trace

__all__ = [
    "BatchTrace",
    "BinghamDamper",
    "BoucWenDamper",
    "DahlDamper",
    "InputDataError",
    "LuGreDamper",
    "ParameterError",
    "PlantExtensions",
    "RigError",
    "SASPlant",
    "SimulationError",
    "Trace",
    "default_substeps",
    "simulate",
    "simulate_batch",
]
