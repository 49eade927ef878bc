"""The rig-level mechanism library: one module per mechanism, listed once in :data:`MECHANISMS`.

Adding a mechanism is one module here (its :class:`RigMechanism`) plus its hidden-effect test; the
checks below fail at import if its parameters cannot be set on the rig model or collide with another's.
"""

from __future__ import annotations

from models.identification.rig_mechanism import RigMechanism
from models.identification.rig_mechanisms import (actuator_delay, coulomb_friction, cubic_stiffness, current_lag,
                                                  current_nonlinearity, sensor_delay, stribeck_friction,
                                                  torque_offset)

MECHANISMS: tuple[RigMechanism, ...] = (
    coulomb_friction.MECHANISM, stribeck_friction.MECHANISM, torque_offset.MECHANISM, cubic_stiffness.MECHANISM,
    current_lag.MECHANISM, actuator_delay.MECHANISM, sensor_delay.MECHANISM, current_nonlinearity.MECHANISM,
)


def check_library(mechanisms: tuple[RigMechanism, ...]) -> dict[str, RigMechanism]:
    """Names unique, parameters settable on the rig model and owned by one mechanism; returns by name."""
    from models.errors import ParameterError
    from models.identification.model import DELAYS
    from models.identification.rig_params import BASE
    from models.plant import SASPlant

    settable = set(SASPlant.paper_bouc_wen().parameter_names()) | set(DELAYS)
    by_name: dict[str, RigMechanism] = {}
    owner: dict[str, str] = {n: "the base model" for n in BASE.names}
    for m in mechanisms:
        if m.name in by_name:
            raise ParameterError(f"rig mechanism {m.name!r} is listed twice")
        by_name[m.name] = m
        for p in m.params:
            if p.name not in settable:
                raise ParameterError(f"rig mechanism {m.name!r}: parameter {p.name!r} is not a parameter of the "
                                     f"rig model")
            if p.name in owner:
                raise ParameterError(f"rig mechanism {m.name!r}: parameter {p.name!r} is already declared by "
                                     f"{owner[p.name]}")
            owner[p.name] = f"mechanism {m.name!r}"
    return by_name


BY_NAME = check_library(MECHANISMS)
