"""Plant presets by name (and, with the fit issue, parameter files) for backends and commands."""

from __future__ import annotations

from control.errors import ConfigError
from models.plant import SASPlant

PRESETS = {
    "bouc-wen": SASPlant.paper_bouc_wen,
    "dahl": SASPlant.paper_dahl,
    "lugre": SASPlant.nominal_lugre,
    "noel-schoukens": SASPlant.noel_schoukens_benchmark,
}


def load_plant(spec: str) -> SASPlant:
    """A plant from a preset name; parameter files come with ``rig fit``."""
    if spec in PRESETS:
        return PRESETS[spec]()
    raise ConfigError(f"plant {spec!r}: expected a preset ({', '.join(PRESETS)})")
