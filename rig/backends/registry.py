"""Backend names -> classes, imported only when chosen, so a missing driver costs nothing until used."""

from __future__ import annotations

import importlib
from typing import Any

from control.backend import Backend
from control.clock import Clock
from control.errors import ConfigError

#: name -> (module, backend class, options class)
BACKENDS: dict[str, tuple[str, str, str]] = {
    "sim": ("rig.backends.sim", "SimBackend", "SimOptions"),
    "serial": ("rig.backends.serial", "SerialBackend", "SerialOptions"),
    "can": ("rig.backends.can", "CanBackend", "CanOptions"),
}


def _load(name: str) -> tuple[type, type]:
    if name not in BACKENDS:
        raise ConfigError(f"unknown backend {name!r}; expected one of {', '.join(sorted(BACKENDS))}")
    module_name, cls_name, opt_name = BACKENDS[name]
    module = importlib.import_module(module_name)
    return getattr(module, cls_name), getattr(module, opt_name)


def backend_class(name: str) -> type:
    """The class of backend ``name``."""
    return _load(name)[0]


def options_class(name: str) -> type:
    """The options dataclass of backend ``name``."""
    return _load(name)[1]


def create_backend(name: str, options: Any, period_s: float, clock: Clock | None = None) -> Backend:
    """Build (not open) backend ``name`` with its options for a loop of period ``period_s``; samples are
    stamped on ``clock`` (the loop's)."""
    cls, opt_cls = _load(name)
    if not isinstance(options, opt_cls):
        raise ConfigError(f"backend {name!r} needs {opt_cls.__name__}, got {type(options).__name__}")
    return cls(options, period_s, clock)
