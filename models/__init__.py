"""Models layer: hysteresis elements, the SAS plant, its simulator and the paper's experiments.

Arrays in, arrays out: nothing here touches files, hardware or the wall clock.

The names below are imported on first use (PEP 562), so that ``from models.errors import RigError`` (every
layer does that) does not load numba and scipy: the command line's ``--help`` stays quick.
"""

from __future__ import annotations

import importlib

from models import numba_cache as _numba_cache

_numba_cache.use_user_cache()  # before any kernel module defines a cached kernel (not into the source tree)

#: Public name -> the module that defines it.
_EXPORTS = {
    "BoucWenDamper": "models.elements", "DahlDamper": "models.elements", "LuGreDamper": "models.elements",
    "InputDataError": "models.errors", "ParameterError": "models.errors", "RigError": "models.errors",
    "SimulationError": "models.errors", "BinghamDamper": "models.friction", "PlantExtensions": "models.plant",
    "SASPlant": "models.plant", "default_substeps": "models.simulation", "simulate": "models.simulation",
    "simulate_batch": "models.simulation", "BatchTrace": "models.trace", "Trace": "models.trace",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    raise AttributeError(f"module 'models' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
