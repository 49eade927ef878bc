"""One policy for which tests train a fit and which judge it, shared by ``fit`` and ``diagnose``.

A held-out figure is only honest when it measures interpolation: every command level, every kind of motion
and the amplitude, frequency and speed of every held-out test must lie within what training has (a fit on
0 A alone that predicts 1 A, or on slow sines that predicts the fastest, measures an extrapolation, not the
model). A command is one of three classes: held at one level, stepped between a few levels, or varying
continuously (a random or swept command: one class with its range, never a list of levels). A held-out
level between two trained levels is an interpolation, not an extrapolation. So, unless the caller names the
held-out tests:

1. a known layout (the standard identification experiment, a known bench split) is used when its held-out
   levels and motion kinds are in training (its motion ranges are checked and any excess is a warning);
2. otherwise tests are grouped by (command class, motion kind); from every group of two or more the test
   whose amplitude, frequency and peak speed lie most inside the range of the tests that stay in training is
   held out (a group whose every test is at an edge of that range keeps all of them);
3. with no such test there is no held-out figure, and the split says so rather than extrapolating.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from sas_rig.models.errors import InputDataError
from sas_rig.models.identification.core.data import SystemTest

#: Currents are compared on this grid [A] (a command of 0.499 A is the 0.5 A level).
CURRENT_BIN_A = 0.05
#: A level is held when this share of a test's samples sits on it (and its neighbouring bins).
HELD_SHARE = 0.05
#: A command whose held levels cover less than this share of the samples varies continuously.
LEVELS_COVER = 0.9
#: A held-out feature may exceed the training range by this factor and still count as inside (a 2 %
#: difference in a test's amplitude is the press's tolerance, not an extrapolation).
RANGE_TOLERANCE = 1.05


@dataclass(frozen=True)
class CommandProfile:
    """How a test's command behaves: ``kind`` is ``constant``, ``steps`` or ``varying``; ``levels`` the held
    levels (empty when varying); ``low``, ``high`` its range (1st and 99th percentiles)."""

    kind: str
    levels: frozenset[float]
    low: float
    high: float

    @property
    def key(self):
        """What groups tests: the levels, or the one class ``varying``."""
        return "varying" if self.kind == "varying" else self.levels

    def describe(self, unit: str = "A") -> str:
        if self.kind == "varying":
            return f"varying {self.low:g} to {self.high:g} {unit}"
        return f"{', '.join(f'{x:g}' for x in sorted(self.levels))} {unit}"


def command_profile(test) -> CommandProfile:
    """The test's command class (see :class:`CommandProfile`)."""
    i = np.asarray(test.current_a, dtype=float)
    bins = np.round(i / CURRENT_BIN_A).astype(np.int64)
    vals, counts = np.unique(bins, return_counts=True)
    share = dict(zip(vals.tolist(), (counts / i.size).tolist()))
    # a measured command wanders across a bin edge: a level owns its neighbouring bins
    held = [b for b in vals.tolist() if share[b] + share.get(b - 1, 0.0) + share.get(b + 1, 0.0) >= HELD_SHARE
            and share[b] >= max(share.get(b - 1, 0.0), share.get(b + 1, 0.0))]
    covered = sum(share[b] + share.get(b - 1, 0.0) + share.get(b + 1, 0.0) for b in held)
    low, high = (float(v) for v in np.percentile(i, [1.0, 99.0]))
    if not held or covered < LEVELS_COVER:
        return CommandProfile("varying", frozenset(), round(low, 3), round(high, 3))
    levels = frozenset(round(b * CURRENT_BIN_A, 3) for b in held)
    return CommandProfile("constant" if len(levels) == 1 else "steps", levels, round(low, 3), round(high, 3))


def current_levels(test) -> frozenset[float]:
    """The test's held command levels (empty for a command that varies continuously)."""
    return command_profile(test).levels


def motion_kind(test) -> str:
    """What kind of excitation a test is, in words: ``drop``/``forced`` (rig) or ``periodic``/``broadband``
    (bench), with ``switching`` when the current changes while the arm or piston moves (``varying current``
    when it varies continuously)."""
    if isinstance(test, SystemTest):
        kind = "forced" if test.torque_in_nm is not None else "drop"
        moving = test.switches_while_moving
    else:
        kind = "periodic" if _repeats(test.velocity) else "broadband"
        di = np.flatnonzero(np.abs(np.diff(test.current_a)) > 1e-6)
        moving = bool(di.size) and bool(np.any(np.abs(test.velocity[di]) > 0.05 * np.max(np.abs(test.velocity))))
    if moving and command_profile(test).kind == "varying":
        return f"{kind}, varying current"
    return f"{kind}, {'switching' if moving else 'constant current'}"


def motion_features(test) -> dict[str, float]:
    """What a held-out motion must share with training: ``amplitude`` (half the 1-99 % span of the position),
    ``peak speed`` (99th percentile of the speed) and, for a periodic bench test, ``frequency`` (of the
    velocity's largest spectral line). Positive numbers in SI units (rad or m, rad/s or m/s, Hz)."""
    if isinstance(test, SystemTest):
        pos = np.asarray(test.theta_rad, dtype=float)
        vel = np.gradient(pos, test.t_s)
    else:
        pos, vel = np.asarray(test.x, dtype=float), np.asarray(test.velocity, dtype=float)
    lo, hi = np.percentile(pos, [1.0, 99.0])
    out = {"amplitude": 0.5 * float(hi - lo), "peak speed": float(np.percentile(np.abs(vel), 99.0))}
    if not isinstance(test, SystemTest) and _repeats(vel):
        spec = np.abs(np.fft.rfft(vel - np.mean(vel)))
        f = np.fft.rfftfreq(vel.size, float(test.dt_s))
        out["frequency"] = float(f[1 + int(np.argmax(spec[1:]))]) if spec.size > 1 else 0.0
    return out


def _outside(test, train: Sequence) -> list[str]:
    """The features of ``test`` beyond the range of the training tests of its motion kind, in words."""
    kind = motion_kind(test).split(",")[0]
    peers = [motion_features(t) for t in train if motion_kind(t).split(",")[0] == kind]
    out = []
    for name, value in motion_features(test).items():
        seen = [p[name] for p in peers if name in p]
        if not seen or value <= 0:
            continue
        lo, hi = _training_range(kind, seen)
        if value > hi * RANGE_TOLERANCE or value < lo / RANGE_TOLERANCE:
            out.append(f"{name} {value:.3g} beyond the training range {lo:.3g} to {hi:.3g}")
    return out


def _interiority(test, train: Sequence) -> float:
    """How far inside the training range the test's motion lies: the smallest log-distance of any feature to
    an edge of its training range (negative: outside)."""
    kind = motion_kind(test).split(",")[0]
    peers = [motion_features(t) for t in train if motion_kind(t).split(",")[0] == kind]
    margins = []
    for name, value in motion_features(test).items():
        seen = [p[name] for p in peers if name in p and p[name] > 0]
        if not seen or value <= 0:
            continue
        lo, hi = _training_range(kind, seen)
        if lo > 0 and hi <= lo * RANGE_TOLERANCE:
            continue  # every training test has it alike: nothing to be inside of
        margins.append(min(np.log(value / lo) if lo > 0 else np.inf, np.log(hi / value)))
    return float(min(margins)) if margins else 0.0


def _training_range(kind: str, seen: Sequence[float]) -> tuple[float, float]:
    """The range of a motion feature that training tests of ``kind`` cover. A drop is a free decay: nothing
    drives the arm, whatever the current does, so it passes through every smaller amplitude and speed on its
    way to rest, and a smaller held-out drop lies inside it (the standard experiment holds out 3 deg drops
    and trains on 5 deg ones)."""
    return (0.0 if kind == "drop" else min(seen)), max(seen)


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
    unit = getattr(test, "meta", {}).get("command_unit", "A")  # a bench driven by a voltage says V
    return f"{test.name} ({command_profile(test).describe(unit)}; {motion_kind(test)})"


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
    """Held-out tests whose command or motion kind no training test covers: a level outside the trained
    levels' span (a level between two trained ones is an interpolation), a varying command beyond the
    training's command range or with no varying test in training, a motion kind training lacks."""
    profiles = [command_profile(t) for t in train]
    levels = sorted(set().union(*(p.levels for p in profiles))) if profiles else []
    varying = [p for p in profiles if p.kind == "varying"]
    span_lo = min([p.low for p in profiles] + levels, default=np.inf)
    span_hi = max([p.high for p in profiles] + levels, default=-np.inf)
    tol = 0.5 * CURRENT_BIN_A
    kinds = {motion_kind(t) for t in train}
    out = []
    for t in held:
        p = command_profile(t)
        if p.kind == "varying":
            if not varying:
                out.append(f"held-out {t.name} has a varying current ({p.describe()}) and no training test does")
            elif p.low < span_lo - tol or p.high > span_hi + tol:
                out.append(f"held-out {t.name} has a current {p.describe()}, beyond the training's {span_lo:g} to "
                           f"{span_hi:g} A: its error measures an extrapolation")
        else:
            beyond = sorted(x for x in p.levels if x not in levels and not (
                levels and levels[0] < x < levels[-1]) and not any(v.low - tol <= x <= v.high + tol for v in varying))
            if beyond:
                out.append(f"held-out {t.name} has current {', '.join(f'{x:g}' for x in beyond)} A, which no "
                           f"training test has: its error measures an extrapolation")
        if motion_kind(t) not in kinds:
            out.append(f"held-out {t.name} is {motion_kind(t)}, a motion no training test has")
    return out


def range_problems(train: Sequence, held: Sequence) -> list[str]:
    """Held-out tests whose amplitude, frequency or peak speed lies beyond the training range of their kind."""
    return [f"held-out {t.name}: {', '.join(why)}: its error measures an extrapolation"
            for t in held if (why := _outside(t, train))]


def choose_split(tests: Sequence, held_out: Sequence | None = None,
                 known: Sequence[tuple[str, Callable[[object], bool]]] = (), *, given_by: str = "as given") -> Split:
    """Split ``tests`` (see the module doc).

    ``held_out``: tests the user named (then ``tests`` all train, and coverage problems are warnings);
    ``given_by`` says where they were named (``"as given"``, ``"by tests.toml"``).
    ``known``: (name, is_held_out) layouts to try first, each a predicate on a test; the first that holds out
    some tests, trains on others and leaves no held-out level or motion kind untrained is taken.
    """
    tests = list(tests)
    if held_out is not None:
        held = list(held_out)
        return Split(tests, held, f"held-out tests {given_by}" if held else f"no held-out tests ({given_by})",
                     coverage_problems(tests, held) + range_problems(tests, held))
    for name, is_held in known:
        held = [t for t in tests if is_held(t)]
        train = [t for t in tests if not is_held(t)]
        if held and train and not coverage_problems(train, held):
            return Split(train, held, f"{name} chose the held-out tests (every held-out current level and "
                                      f"motion kind is also in training)", range_problems(train, held))
    groups: dict[tuple, list] = {}
    for t in tests:
        groups.setdefault((command_profile(t).key, motion_kind(t)), []).append(t)
    held: list = []
    edge_groups = []
    for group in groups.values():
        if len(group) < 2:
            continue
        # the most interior test first: an extreme test stays in training, so the range it spans is learnt
        remaining = lambda t: [u for u in tests if u is not t and all(u is not h for h in held)]  # noqa: E731
        ranked = sorted(group, key=lambda t: -_interiority(t, remaining(t)))
        pick = next((t for t in ranked if not _outside(t, remaining(t))
                     and not coverage_problems(remaining(t), [t])), None)
        if pick is None:
            edge_groups.append(group[0])
            continue
        held.append(pick)
    train = [t for t in tests if all(t is not h for h in held)]
    notes = [f"no test of the group of {t.name} ({command_profile(t).describe()}; {motion_kind(t)}) lies inside "
             f"the training range; none of it is held out" for t in edge_groups]
    if not held:
        return Split(tests, [], "no held-out figure: no test is one of two or more of its current level and motion "
                                "kind with its amplitude, frequency and speed inside what the other tests cover, so "
                                "any held-out test would measure an extrapolation; give --held-out to choose one "
                                "anyway", notes)
    return Split(train, held, "from every (current level, motion kind) group of two or more, the test whose "
                              "amplitude, frequency and peak speed lie most inside the training range is held out, "
                              "so every held-out level, motion and speed is also in training", notes)


def split_by(tests: Sequence, is_held: Callable[[object], bool], name: str) -> Split:
    """The split one named layout makes, whatever it leaves untrained (said in the warnings); an error
    when it holds out no test or every test."""
    tests = list(tests)
    held = [t for t in tests if is_held(t)]
    train = [t for t in tests if not is_held(t)]
    if not held or not train:
        raise InputDataError(f"{name}: it holds out {'none' if not held else 'every one'} of the {len(tests)} "
                             f"tests given")
    return Split(train, held, f"{name} chose the held-out tests", coverage_problems(train, held)
                 + range_problems(train, held))
