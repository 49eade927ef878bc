"""Controllers by name for ``rig run --controller``: open-loop schedules and the closed-loop laws."""

from __future__ import annotations

from control.compensation import make_compensator
from control.controller import Controller
from control.errors import ConfigError
from control.laws import ContinuousDamping, OnOffSkyhook
from control.schedules import ScheduleController, parse_schedule
from rig.plants import load_plant

FORMS = "schedule, skyhook[:I_HIGH[,I_LOW]] or damping:C (C in N m s/rad, with --compensator)"


def build_controller(spec: str, *, schedule: str, compensator: str, compensator_plant: str,
                     i_max_a: float) -> tuple[Controller, str]:
    """The controller for ``spec`` and a one-line description of it for the log."""
    kind, _, rest = spec.partition(":")
    args = [a for a in rest.split(",") if a] if rest else []
    try:
        if kind == "schedule" and not args:
            return ScheduleController(parse_schedule(schedule)), f"schedule {schedule}"
        if kind == "skyhook" and len(args) <= 2:
            hi = float(args[0]) if args else i_max_a
            lo = float(args[1]) if len(args) > 1 else 0.0
            return OnOffSkyhook(hi, lo), f"skyhook on-off {hi:g}/{lo:g} A"
        if kind == "damping" and len(args) == 1:
            c = float(args[0])
            comp = make_compensator(compensator, load_plant(compensator_plant).damper)
            return ContinuousDamping(c, comp, i_max_a), f"damping {c:g} N m s/rad, {compensator} compensator " \
                                                        f"({compensator_plant} parameters)"
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"--controller {spec!r}: {exc}") from None
    raise ConfigError(f"--controller {spec!r}: expected {FORMS}")
