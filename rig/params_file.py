"""Parameter files written by ``rig fit``: JSON with the fitted plant (or damper) and the fit report.

``rig run --plant FILE``, ``--compensator-plant FILE`` and ``rig simulate --params FILE`` load them back.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from control.errors import ConfigError

FORMAT = "sas_rig.params/v1"


def write_params(path: Path, *, level: str, model: str, payload: dict, report: dict) -> Path:
    """Write a parameter file (never over an existing one unless it is a parameter file itself)."""
    path = Path(path)
    if path.exists():
        try:
            if json.loads(path.read_text()).get("format") != FORMAT:
                raise ConfigError(f"{path} exists and is not a parameter file; not overwriting it")
        except json.JSONDecodeError:
            raise ConfigError(f"{path} exists and is not a parameter file; not overwriting it") from None
    data = {"format": FORMAT, "level": level, "model": model, **payload, "fit": report}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2, default=_default))
    return path


def read_params(path: Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"parameter file {str(path)!r}: no such file")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ConfigError(f"parameter file {str(path)!r}: not valid JSON ({exc})") from None
    if data.get("format") != FORMAT:
        raise ConfigError(f"parameter file {str(path)!r}: format {data.get('format')!r}, expected {FORMAT!r}")
    return data


def _default(o):
    if dataclasses.is_dataclass(o):
        return dataclasses.asdict(o)
    if hasattr(o, "tolist"):
        return o.tolist()
    return str(o)


#: Element-level extension fields stored beside the damper's own parameters.
_ELEMENT_EXTRAS = ("force_offset_n", "mass_kg", "alpha_quadratic", "c_quadratic")


def element_model_from_params(data: dict, source: str):
    """The element model (damper plus extensions) of an element-level parameter file."""
    from models.identification.element_fit import ElementModel
    from rig.plants import plant_from_dict

    params = data.get("damper")
    if not isinstance(params, dict):
        raise ConfigError(f"parameter file {source!r}: no 'damper' table for an element-level model")
    damper = plant_from_dict({"J_kgm2": 1, "k1_nm_per_rad": 1,
                              "damper": {k: v for k, v in params.items() if k not in _ELEMENT_EXTRAS}},
                             f"parameter file {source!r}").damper
    return ElementModel(damper, **{k: params[k] for k in _ELEMENT_EXTRAS if k in params})
