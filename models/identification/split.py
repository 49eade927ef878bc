"""One policy for which tests train a fit and which judge it, shared by ``fit`` and ``diagnose``.

A held-out figure is only honest when it measures interpolation: every current level and every kind of
motion a held-out test has must also be in training (a fit on 0 A alone that predicts 1 A measures an
extrapolation, not the model). So, unless the caller names the held-out tests:

1. a known layout (the standard identification experiment, a known bench split) is used when it keeps
   that rule;
2. otherwise tests are grouped by (current levels, motion kind) and the last test of every group of two or
   more is held out;
3. with no such group there is no held-out figure, and the split says so rather than extrapolating.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from models.identification.data import SystemTest

#: Currents are compared on this grid [A] (a command of 0.499 A is the 0.5 A level).
CURRENT_BIN_A = 0.05


def current_levels(test) -> frozenset[float]:
    i = np.asarray(test.current_a, dtype=float)
    return frozenset(np.unique(np.round(i / CURRENT_BIN_A) * CURRENT_BIN_A).round(3).tolist())


def motion_kind(test) -> str:
    """What kind of excitation a test is, in words: ``drop``/``forced`` (rig) or ``periodic``/``broadband``
    (bench), with ``switching`` when the current changes while the arm or piston moves."""
    if isinstance(test, SystemTest):
        kind = "forced" if test.torque_in_nm is not None else "drop"
        moving = test.switches_while_moving
    else:
        kind = "periodic" if _repeats(test.velocity) else "broadband"
        di = np.flatnonzero(np.abs(np.diff(test.current_a)) > 1e-6)
        moving = bool(di.size) and bool(np.any(np.abs(test.velocity[di]) > 0.05 * np.max(np.abs(test.velocity))))
    return f"{kind}, {'switching' if moving else 'constant current'}"


def _repeats(v: np.ndarray) -> bool:
    """True when the signal comes back to itself: its autocorrelation, after first crossing zero, peaks
    above 0.8 again (a sine or a multisine over several periods; not random motion or a single sweep)."""
    v = np.asarray(v, dtype=float) - np.mean(v)
    if not np.any(v):
        return False
    f = np.fft.rfft(v, 2 * v.size)
    ac = np.fft.irfft(f * np.conj(f))[: v.size]
    ac = ac / ac[0] * v.size / (v.size - np.arange(v.size))  # unbiased: each lag over its own overlap
    crossed = np.flatnonzero(ac < 0)
    if crossed.size == 0:
        return False
    return bool(np.max(ac[crossed[0]: int(0.75 * v.size)], initial=-1.0) > 0.8)


def _describe(test) -> str:
    levels = ", ".join(f"{x:g}" for x in sorted(current_levels(test)))
    return f"{test.name} ({levels} A; {motion_kind(test)})"


@dataclass
class Split:
    """Training and held-out tests, the rule that chose them, and anything the reader must know."""

    train: list
    held: list
    policy: str
    warnings: list[str] = field(default_factory=list)

    @property
    def notes(self) -> list[str]:
        """What the importer derived rather than read (a velocity differentiated from x, ...)."""
        return [f"{t.name}: {n}" for t in self.train + self.held for n in getattr(t, "meta", {}).get("notes", [])]

    def to_dict(self) -> dict:
        return {"train": [t.name for t in self.train], "held_out": [t.name for t in self.held],
                "policy": self.policy, "warnings": self.warnings, "notes": self.notes}

    def describe(self) -> str:
        held = "; ".join(_describe(t) for t in self.held) or "none"
        return (f"split: {len(self.train)} training, {len(self.held)} held out ({held}); {self.policy}"
                + "".join(f"\n  WARNING: {w}" for w in self.warnings)
                + "".join(f"\n  note: {n}" for n in self.notes))


def coverage_problems(train: Sequence, held: Sequence) -> list[str]:
    """Held-out tests whose current level or motion kind no training test has."""
    levels = set().union(*(current_levels(t) for t in train)) if train else set()
    kinds = {motion_kind(t) for t in train}
    out = []
    for t in held:
        missing = sorted(current_levels(t) - levels)
        if missing:
            out.append(f"held-out {t.name} has current {', '.join(f'{x:g}' for x in missing)} A, which no "
                       f"training test has: its error measures an extrapolation")
        if motion_kind(t) not in kinds:
            out.append(f"held-out {t.name} is {motion_kind(t)}, a motion no training test has")
    return out


def choose_split(tests: Sequence, held_out: Sequence | None = None,
                 known: Sequence[tuple[str, Callable[[object], bool]]] = ()) -> Split:
    """Split ``tests`` (see the module doc).

    ``held_out``: tests the user named (then ``tests`` all train, and coverage problems are warnings).
    ``known``: (name, is_held_out) layouts to try first, each a predicate on a test.
    """
    tests = list(tests)
    if held_out is not None:
        held = list(held_out)
        return Split(tests, held, "held-out tests as given" if held else "no held-out tests (as given)",
                     coverage_problems(tests, held))
    for name, is_held in known:
        held = [t for t in tests if is_held(t)]
        train = [t for t in tests if not is_held(t)]
        if held and train and not coverage_problems(train, held):
            return Split(train, held, f"the {name}'s held-out tests (every held-out current level and motion "
                                      f"kind is also in training)")
    groups: dict[tuple, list] = {}
    for t in tests:
        groups.setdefault((current_levels(t), motion_kind(t)), []).append(t)
    held = [g[-1] for g in groups.values() if len(g) >= 2]
    train = [t for t in tests if all(t is not h for h in held)]
    if not held:
        return Split(tests, [], "no held-out figure: every test is the only one of its current level and motion "
                                "kind, so any held-out test would measure an extrapolation; give --held-out to "
                                "choose one anyway")
    return Split(train, held, "the last test of every (current level, motion kind) group of two or more is held "
                              "out, so every held-out level and motion is also in training")
