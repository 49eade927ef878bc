"""The registry of element structures and mechanisms, checked as a whole when it is imported.

Each declaration checks itself when it is made; this module checks what no single one can: unique names,
no parameter name used by two declarations that can meet in one model, references (``absorbed_by``,
``overlaps``) that name something that exists. :func:`check_declarations` is public so that a test can
hand it a broken library and see it refused.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from models.errors import ParameterError
from models.identification.element_mechanisms import (CURRENT_LAG, CURRENT_NONLINEARITY, FORCE_OFFSET, INERTIA,
                                                      MEASUREMENT_FILTER, SHEAR_THINNING, STIFFNESS, Form,
                                                      Mechanism)
from models.identification.params import ParamSpec
from models.identification.element_structures import BINGHAM, BOUC_WEN, DAHL, LUGRE, SPENCER, Structure

STRUCTURES: tuple[Structure, ...] = (BINGHAM, BOUC_WEN, DAHL, LUGRE, SPENCER)
MECHANISMS: tuple[Mechanism, ...] = (CURRENT_LAG, MEASUREMENT_FILTER, STIFFNESS, CURRENT_NONLINEARITY,
                                     SHEAR_THINNING, INERTIA, FORCE_OFFSET)


@dataclass(frozen=True)
class Candidate:
    """One form of one mechanism, as the diagnosis tries it; ``key`` is ``name`` or ``name/form``."""

    mechanism: Mechanism
    form: Form

    @property
    def key(self) -> str:
        m = self.mechanism
        return m.name if len(m.forms) == 1 else f"{m.name}/{self.form.name}"

    @property
    def params(self) -> tuple[ParamSpec, ...]:
        return tuple(self.mechanism.spec(p) for p in self.form.params)


def check_declarations(structures: Sequence[Structure], mechanisms: Sequence[Mechanism]) -> None:
    """Raise :class:`ParameterError` naming the first inconsistency of a library."""
    for kind, items in (("structure", structures), ("mechanism", mechanisms)):
        names = [x.name for x in items]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ParameterError(f"{kind} {dup[0]!r} is declared twice")
    s_names = {s.name for s in structures}
    m_names = {m.name for m in mechanisms}
    owner: dict[str, str] = {}
    for m in mechanisms:
        for p in m.params:
            if p.name in owner:
                raise ParameterError(f"parameter {p.name!r} is declared by both {owner[p.name]} and mechanism {m.name!r}")
            owner[p.name] = f"mechanism {m.name!r}"
        for s in m.absorbed_by:
            if s not in s_names:
                raise ParameterError(f"mechanism {m.name!r}: absorbed_by names unknown structure {s!r}")
        for o in m.overlaps:
            if o not in m_names:
                raise ParameterError(f"mechanism {m.name!r}: overlaps names unknown mechanism {o!r}")
    for s in structures:
        for name in [p.name for p in s.params] + list(s.fixed):
            if name in owner:
                raise ParameterError(f"parameter {name!r} of structure {s.name!r} is also declared by {owner[name]}")


check_declarations(STRUCTURES, MECHANISMS)

STRUCTURE_BY_NAME = {s.name: s for s in STRUCTURES}
CANDIDATES: tuple[Candidate, ...] = tuple(Candidate(m, f) for m in MECHANISMS for f in m.forms)
CANDIDATE_BY_KEY = {c.key: c for c in CANDIDATES}


def structure(name: str) -> Structure:
    """The structure called ``name``; raises ParameterError listing the known ones."""
    try:
        return STRUCTURE_BY_NAME[name]
    except KeyError:
        raise ParameterError(f"element model {name!r}: expected one of {', '.join(STRUCTURE_BY_NAME)}") from None


def candidate(key: str) -> Candidate:
    """The candidate ``name`` or ``name/form``; a bare name of a multi-form mechanism is refused."""
    try:
        return CANDIDATE_BY_KEY[key]
    except KeyError:
        raise ParameterError(f"unknown mechanism {key!r}; known: {', '.join(CANDIDATE_BY_KEY)}") from None
