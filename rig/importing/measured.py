"""One file, one measured test: the level (rig or bench) told by its columns, SI units, nothing assumed.

System level (the rig): ``t`` [s], ``theta`` [rad], ``current`` [A] (commanded), optional ``torque_in``
[N m] and ``omega`` [rad/s] (the first sample is taken at rest otherwise). Element level (a damper on a
bench): ``t``, ``force`` [N], ``x`` [m] and/or ``v`` [m/s], ``current`` (a coil current in A, or a command
voltage kept in V: ``--columns current=U:V``). Other names and units map with ``--columns``; a file without
a time column takes ``--rate``; a file without a command column takes ``--current-a`` or ``--command``
(a missing command is never taken as 0). The project's MCAP run logs are read in their own format; the
UTFSM bench files (``<amp>mm<freq>Hz<current>A.txt``) are tables whose manifest entry is made from the
name (:func:`sas_rig.rig.importing.manifest.utfsm_entry`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from sas_rig.models.errors import InputDataError
from sas_rig.models.identification.core.data import ElementTest, SystemTest
from sas_rig.rig.importing.columns import VOLTAGE_LIMIT, Column, check_magnitude, suggest_column_map
from sas_rig.rig.importing.tables import Table, read_table

LEVELS = ("system", "element")
#: A median sample step this long is a time column in the wrong unit (ms taken as s), not a record.
SLOWEST_STEP_S = 0.5


@dataclass(frozen=True)
class ImportOptions:
    """How to read measured files: column map, level, and what the files do not say themselves.

    ``current_a`` or ``command_v``: the constant command of a file without a command column (a coil
    current in A, or a voltage, kept in V). ``name`` replaces the file's stem as the test's name; ``meta``
    is added to the test's (a manifest's constants: temperature, ...).
    """

    columns: dict[str, Column] = field(default_factory=dict)
    level: str = "auto"
    rate_hz: float | None = None
    current_a: float | None = None
    command_v: float | None = None
    name: str | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.level not in ("auto", *LEVELS):
            raise InputDataError(f"level {self.level!r}: expected auto, system or element")
        if self.rate_hz is not None and not (np.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise InputDataError(f"--rate {self.rate_hz!r}: expected a positive sample rate in Hz")
        if self.current_a is not None and not (np.isfinite(self.current_a) and 0 <= self.current_a <= 10):
            raise InputDataError(f"--current-a {self.current_a!r}: expected a current in [0, 10] A")
        limit = VOLTAGE_LIMIT[0]
        if self.command_v is not None and not (np.isfinite(self.command_v) and 0 <= self.command_v <= limit):
            raise InputDataError(f"--command {self.command_v!r} V: expected a voltage in [0, {limit:g}] V")
        if self.current_a is not None and self.command_v is not None:
            raise InputDataError("a current and a voltage command for the same files: give one")

    @property
    def command_unit(self) -> str:
        """The command unit these options give: "V" from a voltage column or ``command_v``, else "A"."""
        col = self.columns.get("current")
        if col is not None:
            return col.command_unit or "A"
        return "V" if self.command_v is not None else "A"


def load_tests(paths, options: ImportOptions = ImportOptions()) -> list[SystemTest] | list[ElementTest]:
    """Load every file as a test; all must be of one level."""
    return check_one_level(paths, [load_test(p, options) for p in paths])


def check_one_level(paths, tests):
    """``tests``, refused when they are not all of one level (named by their ``paths``)."""
    first = level_of(tests[0]) if tests else None
    for p, t in zip(paths, tests):
        if level_of(t) != first:
            raise InputDataError(f"{p}: a {level_of(t)}-level test among {first}-level ones ({paths[0]}); "
                                 f"fit one level at a time")
    return tests


def level_of(test) -> str:
    return "system" if isinstance(test, SystemTest) else "element"


def load_test(path, options: ImportOptions = ImportOptions()) -> SystemTest | ElementTest:
    """One test from an MCAP run log, a UTFSM bench file, a text table or a .mat file."""
    from sas_rig.rig.importing.manifest import is_utfsm, utfsm_entry

    path = Path(path)
    if is_utfsm(path) and options.level != "system":
        _refuse_extras(path, options, "a UTFSM file's columns and current are fixed by its format and name")
        return utfsm_entry(path).load()
    return load_file(path, options)


def load_file(path: Path, options: ImportOptions) -> SystemTest | ElementTest:
    """One test from a file read as ``options`` say (no file-name layouts)."""
    path = Path(path)
    if path.is_dir():
        raise InputDataError(f"{path}: a folder, not a test file; give its files (e.g. {path}/*.mcap)")
    if not path.is_file():
        raise InputDataError(f"{path}: no such file")
    if path.suffix.lower() == ".mcap":
        if options.level == "element":
            raise InputDataError(f"{path}: a run log holds rig (system-level) tests, not bench tests")
        _refuse_extras(path, options, "a run log has its own time, current and column names")
        from sas_rig.rig.importing.run_logs import load_run_log

        test = load_run_log(path)
        test.meta.update(options.meta)
        return replace(test, name=options.name) if options.name else test
    table = read_table(path)
    cols = _Columns(table, options)
    level = options.level if options.level != "auto" else cols.level()
    return _system(cols) if level == "system" else _element(cols)


def _refuse_extras(path, options: ImportOptions, why: str) -> None:
    given = [flag for flag, v in (("--columns", options.columns), ("--rate", options.rate_hz),
                                  ("--current-a", options.current_a), ("--command", options.command_v))
             if v is not None and v != {}]
    if given:
        raise InputDataError(f"{path}: {given[0]} does not apply ({why})")


class _Columns:
    """The table's columns under their signal names, in SI units, with the file named in every error."""

    def __init__(self, table: Table, options: ImportOptions):
        self.table, self.options, self.path = table, options, table.path
        for signal, (source, *_) in options.columns.items():
            if source not in table.columns:
                raise InputDataError(f"{self.path}: --columns {signal}={source}: no column {source!r}; columns are "
                                     f"{', '.join(table.columns)}")

    def source(self, signal: str) -> str:
        return self.options.columns.get(signal, Column(signal, 1.0)).source

    def has(self, signal: str) -> bool:
        return self.source(signal) in self.table.columns

    def get(self, signal: str) -> np.ndarray | None:
        if not self.has(signal):
            return None
        source, scale, _ = self.options.columns.get(signal, Column(signal, 1.0))
        values = self.table.columns[source] * scale
        check_magnitude(self.path, signal, values, source, self.options.command_unit)
        return values

    def require(self, signal: str, needed_for: str) -> np.ndarray:
        v = self.get(signal)
        if v is None:
            header = "" if self.table.has_header else " (the file has no header: columns are numbered from 1)"
            raise InputDataError(f"{self.path}: no column {self.source(signal)!r} ({signal}, needed for "
                                 f"{needed_for}); columns are {', '.join(self.table.columns)}{header}; map one with "
                                 f"--columns {signal}=COLUMN[:UNIT]")
        return v

    def level(self) -> str:
        if self.has("theta"):
            return "system"
        if self.has("force") and (self.has("x") or self.has("v")):
            return "element"
        header = "" if self.table.has_header else " (no header: columns are numbered from 1)"
        guess = suggest_column_map(self.table.columns) if self.table.has_header else None
        raise InputDataError(f"{self.path}: cannot tell the level from the columns {', '.join(self.table.columns)}"
                             f"{header}: a rig test has t, theta, current; a bench test has t, x and/or v, force, "
                             f"current; map names with --columns or give --level"
                             + (f" (from the names, perhaps: --columns {guess})" if guess else ""))

    def time(self) -> np.ndarray:
        rate = self.options.rate_hz
        if self.has("t"):
            if rate is not None:
                raise InputDataError(f"{self.path}: has a time column {self.source('t')!r}; --rate is for files "
                                     f"without one")
            t = self.get("t")
            step = float(np.median(np.diff(t))) if t.size > 1 else 0.0
            if step >= SLOWEST_STEP_S:
                raise InputDataError(f"{self.path}: column {self.source('t')!r} (t): samples {step:.4g} s apart, "
                                     f"slower than any rig or bench record; is it in ms? (map it with --columns "
                                     f"t={self.source('t')}:ms)")
            return t - t[0]
        if rate is None:
            raise InputDataError(f"{self.path}: no time column {self.source('t')!r} (columns are "
                                 f"{', '.join(self.table.columns)}); map one with --columns t=COLUMN[:ms] or give "
                                 f"the sample rate with --rate HZ")
        return np.arange(self.table.n_rows) / rate

    def current(self, n: int) -> np.ndarray:
        """The command, in A or (a voltage) in V: :attr:`ImportOptions.command_unit` says which."""
        given = self.options.current_a if self.options.command_v is None else self.options.command_v
        if self.has("current"):
            if given is not None:
                raise InputDataError(f"{self.path}: has a current column {self.source('current')!r}; --current-a "
                                     f"and --command are for files without one")
            return self.get("current")
        if given is None:
            raise InputDataError(f"{self.path}: no current column {self.source('current')!r} (columns are "
                                 f"{', '.join(self.table.columns)}); map it with --columns current=COLUMN[:mA|:V], "
                                 f"or say what it was with --current-a A or --command VALUE:V (it is never "
                                 f"assumed to be 0)")
        return np.full(n, float(given))

    def meta(self, notes: list[str]) -> dict:
        comma = getattr(self.table.columns, "decimal_comma", [])
        if comma:  # read, not assumed: the column was no number otherwise
            notes = [*notes, f"{', '.join(repr(c) for c in comma)} read with a decimal comma"]
        return {"source": str(self.path), "notes": notes, "command_unit": self.options.command_unit,
                **self.options.meta}

    def name(self) -> str:
        return self.options.name or self.path.stem

    def same_length(self, arrays: dict[str, np.ndarray | None]) -> None:
        sizes = {k: v.size for k, v in arrays.items() if v is not None}
        if len(set(sizes.values())) > 1:
            raise InputDataError(f"{self.path}: columns of different lengths: "
                                 f"{', '.join(f'{self.source(k)} {n}' for k, n in sizes.items())}")


def _system(c: _Columns) -> SystemTest:
    if c.options.command_unit != "A":
        raise InputDataError(f"{c.path}: a rig test's command is the coil current in A; a voltage command is for "
                             f"bench (element-level) tests")
    theta = c.require("theta", "a rig test")
    t = c.time()
    omega = c.get("omega")
    if omega is not None and omega.size == theta.size == t.size:
        _check_rate_consistency(c, "theta", theta, "omega", omega, t)
    torque = c.get("torque_in")
    current = c.current(theta.size)
    c.same_length({"t": t, "theta": theta, "current": current, "omega": omega, "torque_in": torque})
    return SystemTest(c.options.name or c.path.name, t, theta, current, torque_in_nm=torque,
                      omega0_rad_s=float(omega[0]) if omega is not None else 0.0,
                      meta=c.meta([]), command_in_gaps="midway")


def _element(c: _Columns) -> ElementTest:
    force = c.require("force", "a bench test")
    x, v = c.get("x"), c.get("v")
    if x is None and v is None:
        c.require("x", "a bench test (or give v)")
    t = c.time()
    current = c.current(force.size)
    c.same_length({"t": t, "force": force, "x": x, "v": v, "current": current})
    notes = []
    if v is not None and x is not None:
        _check_rate_consistency(c, "x", x, "v", v, t)
    if v is None:
        notes.append("v differentiated from x (central differences)")
    if x is None:
        x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
        notes.append("x integrated from v (trapezoid, starting at 0)")
    return ElementTest(c.name(), t, x, force, current, v=v, meta=c.meta(notes))


def _check_rate_consistency(c: _Columns, pos_name: str, pos: np.ndarray, rate_name: str, rate: np.ndarray,
                            t: np.ndarray) -> None:
    """A position and its rate must agree in scale: a factor of ~1000 is a column in mm beside one in m."""
    if pos.size != rate.size or pos.size != t.size:
        return
    d = np.gradient(pos, t)
    sd, sr = float(np.std(d)), float(np.std(rate))
    if sd == 0 or sr == 0:
        return
    ratio = sr / sd
    if not 1 / 3 < ratio < 3:
        raise InputDataError(
            f"{c.path}: column {c.source(rate_name)!r} ({rate_name}) is {ratio:.3g} times the rate of change of "
            f"{c.source(pos_name)!r} ({pos_name}); are the two in different units? (map them with --columns, "
            f"e.g. {pos_name}={c.source(pos_name)}:mm)")
