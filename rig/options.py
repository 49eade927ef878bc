"""Typed option sets (frozen dataclasses) filled from command-line flags or a TOML table.

Each backend declares its options as a dataclass whose fields carry a ``help`` text in their metadata.
The same declaration gives the CLI flags (``--theta0-deg``) and the TOML keys (``theta0_deg``), so the two
can never drift apart, and no untyped ``**kwargs`` travel through the program.
"""

from __future__ import annotations

import argparse
import dataclasses
import types
import typing
from collections.abc import Mapping
from typing import Any

from control.errors import ConfigError


def option(default, help: str):  # noqa: A002 - mirrors argparse's name
    """A dataclass field with a help text for the CLI."""
    return dataclasses.field(default=default, metadata={"help": help})


def _field_type(cls, f: dataclasses.Field):
    hints = typing.get_type_hints(cls)
    t = hints[f.name]
    args = typing.get_args(t)
    optional = type(None) in args
    if isinstance(t, types.UnionType) or typing.get_origin(t) is typing.Union:
        t = next(a for a in args if a is not type(None))
    return t, optional


def add_option_arguments(parser: argparse.ArgumentParser, cls, title: str) -> None:
    """Add one ``--flag`` per field of ``cls`` to ``parser``, in a group called ``title``.

    A field name that an earlier option class already declared (``timeout_ms`` of serial and CAN) shares
    that flag: the name means the same thing for whichever backend is chosen.
    """
    group = parser.add_argument_group(title)
    seen = parser.__dict__.setdefault("_rig_option_fields", set())
    for f in dataclasses.fields(cls):
        if f.name in seen:
            continue
        seen.add(f.name)
        t, _ = _field_type(cls, f)
        flag = "--" + f.name.replace("_", "-")
        kwargs: dict[str, Any] = {"dest": f"opt.{f.name}", "default": None,
                                  "help": f"{f.metadata.get('help', '')} (default: {f.default})"}
        if t is bool:
            kwargs["action"] = argparse.BooleanOptionalAction
        else:
            kwargs["type"] = t
        group.add_argument(flag, **kwargs)


def options_from_args(cls, args: argparse.Namespace, base: Mapping[str, Any] | None = None):
    """Options of ``cls`` from parsed flags, over ``base`` (a TOML table), over the defaults."""
    values = dict(base or {})
    for f in dataclasses.fields(cls):
        v = getattr(args, f"opt.{f.name}", None)
        if v is not None:
            values[f.name] = v
    return options_from_mapping(cls, values, "command line")


def options_from_mapping(cls, mapping: Mapping[str, Any], source: str):
    """Options of ``cls`` from a mapping (a TOML table); unknown keys and wrong types are ConfigErrors."""
    known = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(mapping) - set(known))
    if unknown:
        raise ConfigError(f"{source}: unknown option {unknown[0]!r} for {cls.__name__}; "
                          f"expected one of {', '.join(sorted(known))}")
    values = {}
    for name, v in mapping.items():
        t, optional = _field_type(cls, known[name])
        if v is None and optional:
            values[name] = None
            continue
        if t is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if not isinstance(v, t) or (t is int and isinstance(v, bool)):
            raise ConfigError(f"{source}: option {name} = {v!r}: expected {t.__name__}")
        values[name] = v
    try:
        return cls(**values)
    except ConfigError:
        raise
    except ValueError as exc:  # the dataclass's own range checks
        raise ConfigError(f"{source}: {exc}") from None
