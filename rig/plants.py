"""Plants by name or from their JSON form (the ``model`` metadata of a log, or a parameter file)."""

from __future__ import annotations

import json
from pathlib import Path

from control.errors import ConfigError
from models.elements import BoucWenDamper, DahlDamper, LuGreDamper
from models.plant import PlantExtensions, SASPlant

PRESETS = {
    "bouc-wen": SASPlant.paper_bouc_wen,
    "dahl": SASPlant.paper_dahl,
    "lugre": SASPlant.nominal_lugre,
    "noel-schoukens": SASPlant.noel_schoukens_benchmark,
}


def plant_from_dict(d: dict, source: str = "plant") -> SASPlant:
    """Rebuild a plant from ``dataclasses.asdict(plant)``; the damper type follows from its fields."""
    try:
        damper_d = dict(d["damper"])
        if "sigma0" in damper_d:
            damper = LuGreDamper(**damper_d)
        elif "rho" in damper_d:
            damper = DahlDamper(**damper_d)
        else:
            damper = BoucWenDamper(**damper_d)
        return SASPlant(J_kgm2=d["J_kgm2"], k1_nm_per_rad=d["k1_nm_per_rad"], damper=damper,
                        extensions=PlantExtensions(**d.get("extensions", {})))
    except (KeyError, TypeError) as exc:
        raise ConfigError(f"{source}: not a plant description ({exc})") from None


def load_plant(spec: str) -> SASPlant:
    """A plant from a preset name or a JSON file holding a plant (``{"plant": {...}}`` or the plant)."""
    if spec in PRESETS:
        return PRESETS[spec]()
    path = Path(spec)
    if path.suffix == ".json":
        if not path.is_file():
            raise ConfigError(f"plant file {spec!r}: no such file")
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise ConfigError(f"plant file {spec!r}: not valid JSON ({exc})") from None
        return plant_from_dict(data.get("plant", data), f"plant file {spec!r}")
    raise ConfigError(f"plant {spec!r}: expected a preset ({', '.join(PRESETS)}) or a .json parameter file")
