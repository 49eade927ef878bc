"""What ``rig fit`` and ``rig diagnose`` share: the data flags, the typed request they make, loading the
files, and the split."""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

def add_data_arguments(p: argparse.ArgumentParser, *, split: bool = True) -> None:
    """The data flags; ``split=False`` for a command that applies no split policy (``rig compare``), which
    must not take a --split it would ignore."""
    p.add_argument("files", nargs="*", type=Path, help="tests, one file each: MCAP run logs, CSV or text tables, "
                                                      ".mat files, UTFSM bench files (or give --tests)")
    p.add_argument("--tests", type=Path, default=None, metavar="TESTS.TOML",
                   help="a test manifest instead of FILES: each test's file, columns, rate, constant command and "
                        "role (train or held_out); see \"Measured data in\" in docs/guide/fit-and-diagnose.md")
    p.add_argument("--held-out", nargs="*", type=Path, default=None,
                   help="tests kept out of the fit to judge it (default: the split policy printed with the result)")
    if split:
        from sas_rig.models.identification.split_presets import SPLIT_PRESETS, split_choices

        p.add_argument("--split", choices=split_choices(), default="auto",
                       help="how held-out tests are chosen when --held-out is not given: auto (a known layout's "
                            "preset when the files fit one, else the general policy), a preset ("
                            + ", ".join(f"{q.name}: the {q.title}" for q in SPLIT_PRESETS)
                            + ") or policy (the general policy alone)")
    p.add_argument("--level", choices=("auto", "system", "element"), default="auto",
                   help="system (the rig: angle from current) or element (a bench: force from motion); "
                        "default: told by the columns (theta -> system; force with x or v -> element)")
    p.add_argument("--columns", default=None,
                   help="column names and units, e.g. theta=angle_deg:deg,current=I:mA or x=pos:mm,force=F:kN")
    p.add_argument("--rate", type=float, default=None, metavar="HZ",
                   help="sample rate of files without a time column (a .mat with only the signals)")
    p.add_argument("--current-a", type=float, default=None, metavar="A",
                   help="the coil current of files without a current column (never assumed to be 0 A)")
    p.add_argument("--command", dest="command_value", default=None, metavar="VALUE:UNIT",  # "command" is the subcommand
                   help="the constant command of files without a command column, with its unit: 0.5:A, 500:mA, "
                        "24:V or 800:mV (a voltage stays a voltage: parameters read per volt)")
    p.add_argument("--noise-deg", type=float, default=None,
                   help="system level: angle noise [deg] (default: measured from the data)")
    p.add_argument("--encoder-counts", type=int, default=None,
                   help="system level: encoder counts per revolution (default: measured from the data)")
    p.add_argument("--force-noise-n", type=float, default=None,
                   help="element level: force sensor noise [N] (default: measured from the data)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--force", action="store_true", help="replace existing output files (-o, --report)")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="load the files on this Dask scheduler, one task per file (the workers must see them)")


@dataclass(frozen=True)
class MeasuredRequest:
    """The data side of a ``rig fit`` or ``rig diagnose`` call, typed and checked once (one line per bad
    value, naming its flag), so that the helpers below take this and not an argparse namespace."""

    files: tuple[Path, ...]
    tests: Path | None = None
    command: str | None = None
    held_out: tuple[Path, ...] | None = None
    level: str = "auto"
    split: str = "auto"
    columns: str | None = None
    rate_hz: float | None = None
    current_a: float | None = None
    noise_deg: float | None = None
    encoder_counts: int | None = None
    force_noise_n: float | None = None
    scheduler: str | None = None
    output: Path | None = None
    report: Path | None = None
    force: bool = False

    def __post_init__(self) -> None:
        from sas_rig.rig.options import require_flag as check

        check("--rate", self.rate_hz, lambda v: math.isfinite(v) and 0 < v <= 1e7, "a sample rate above 0 Hz")
        check("--current-a", self.current_a, lambda v: math.isfinite(v) and 0 <= v <= 10, "0 to 10 A")
        check("--noise-deg", self.noise_deg, lambda v: math.isfinite(v) and 0 <= v <= 10, "0 to 10 deg")
        check("--encoder-counts", self.encoder_counts, lambda v: 4 <= v <= 1 << 24, "4 to 16777216 counts")
        check("--force-noise-n", self.force_noise_n, lambda v: math.isfinite(v) and 0 <= v <= 1e6, "0 to 1e6 N")

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> MeasuredRequest:
        return cls(files=tuple(args.files), tests=getattr(args, "tests", None), command=getattr(args, "command_value", None),
                   held_out=None if args.held_out is None else tuple(args.held_out),
                   level=args.level, split=getattr(args, "split", "auto"), columns=args.columns, rate_hz=args.rate, current_a=args.current_a,
                   noise_deg=args.noise_deg, encoder_counts=args.encoder_counts, force_noise_n=args.force_noise_n,
                   scheduler=args.scheduler, output=getattr(args, "output", None),
                   report=getattr(args, "report", None), force=args.force)


def check_outputs(req: MeasuredRequest, report_files=()) -> None:
    """Refuse existing outputs before any work starts (a long fit is not wasted on a name clash)."""
    from sas_rig.rig.outputs import check_new_file, check_new_files

    inputs = list(req.files) + list(req.held_out or []) + ([req.tests] if req.tests else [])
    if req.output:
        check_new_file(req.output, force=req.force, inputs=inputs, what="parameter file", create_folder=True)
    if req.report:
        check_new_files(req.report, report_files, force=req.force, inputs=inputs, what="report file")


def import_options(req: MeasuredRequest):
    from sas_rig.control.errors import ConfigError
    from sas_rig.rig.importing.columns import parse_column_map
    from sas_rig.rig.importing.manifest import parse_command
    from sas_rig.rig.importing.measured import ImportOptions

    command = {"current_a": req.current_a} if req.current_a is not None else {}
    if req.command is not None:
        if command:
            raise ConfigError("--current-a and --command both give the command; give one")
        command = parse_command(req.command, "--command")
    return ImportOptions(columns=parse_column_map(req.columns), level=req.level, rate_hz=req.rate_hz, **command)


def split_presets(choice: str):
    """(name, predicate on a test) of the presets ``--split`` lets the split try: all of them (auto), one, or
    none (policy)."""
    from sas_rig.models.identification.split_presets import AUTO, POLICY, SPLIT_PRESETS, preset_named

    if choice == POLICY:
        return ()
    presets = SPLIT_PRESETS if choice == AUTO else (preset_named(choice),)
    return tuple((f"the {p.title} preset (--split {p.name})", p.holds_out) for p in presets)


def _split(req: MeasuredRequest, tests, held=None):
    """The split of ``tests``: the held-out tests named, else the preset ``--split`` names (whatever it
    leaves untrained, said as warnings), else the presets that fit, then the general policy."""
    from sas_rig.models.identification.split_presets import AUTO, POLICY
    from sas_rig.models.identification.core.split import choose_split, split_by

    if held is not None and req.split != AUTO:
        from sas_rig.control.errors import ConfigError

        raise ConfigError(f"--split {req.split} and the held-out tests given both choose the held-out tests; give one")
    if held is None and req.split not in (AUTO, POLICY):
        ((name, is_held),) = split_presets(req.split)
        return split_by(tests, is_held, name)
    return choose_split(tests, held, split_presets(req.split))


def load_split(req: MeasuredRequest):
    """(level, Split) of the request's files: all loaded, one level, split by the shared policy."""
    from sas_rig.models.errors import InputDataError
    from sas_rig.rig.importing.command_unit import shared_command_unit
    from sas_rig.rig.importing.measured import level_of, load_tests

    if req.tests is not None:
        return _load_manifest_split(req)
    if not req.files:
        from sas_rig.control.errors import ConfigError

        raise ConfigError("no tests: give the files, or a manifest with --tests TESTS.TOML")
    opts = import_options(req)
    held_files = list(req.held_out) if req.held_out is not None else []
    overlap = {str(f) for f in req.files} & {str(f) for f in held_files}
    if overlap:
        raise InputDataError(f"{sorted(overlap)[0]}: given both as a training and as a held-out test")
    if req.scheduler:
        from sas_rig.rig.remote_files import load_tests_on

        tests = load_tests_on(req.scheduler, list(req.files) + held_files, opts)
    else:
        tests = load_tests(list(req.files) + held_files, opts)
    shared_command_unit(tests)
    train, held = tests[: len(req.files)], tests[len(req.files):]
    split = _split(req, train, held if req.held_out is not None else None)
    return level_of(tests[0]), split


def _load_manifest_split(req: MeasuredRequest):
    """(level, Split) of a manifest's tests: roles given in it decide the split, else the shared policy."""
    from sas_rig.control.errors import ConfigError
    from sas_rig.models.errors import InputDataError
    from sas_rig.models.identification.core.split import choose_split
    from sas_rig.rig.importing.command_unit import shared_command_unit
    from sas_rig.rig.importing.manifest import read_manifest
    from sas_rig.rig.importing.measured import check_one_level, level_of

    if req.files:
        raise ConfigError(f"--tests {req.tests} and files on the command line ({req.files[0]}): give the tests "
                          f"one way (list every file in the manifest)")
    for flag, value in (("--held-out", req.held_out), ("--columns", req.columns), ("--rate", req.rate_hz),
                        ("--current-a", req.current_a), ("--command", req.command), ("--scheduler", req.scheduler)):
        if value is not None:
            raise ConfigError(f"{flag} does not apply with --tests: say it in {req.tests} (per test, or columns, "
                              f"rate_hz and command at its top; roles instead of --held-out)"
                              if flag != "--scheduler" else "--scheduler does not take --tests yet; give the files")
    manifest = read_manifest(req.tests, req.level)
    tests = check_one_level([e.path for e in manifest.entries], [e.load() for e in manifest.entries])
    shared_command_unit(tests)
    if manifest.roles_given:
        if req.split != "auto":
            raise ConfigError(f"--split {req.split}: {req.tests} gives each test its role; give one or the other")
        train = [t for t, e in zip(tests, manifest.entries) if e.role == "train"]
        held = [t for t, e in zip(tests, manifest.entries) if e.role == "held_out"]
        if not train:
            raise InputDataError(f"{req.tests}: every test has role = \"held_out\"; a fit needs training tests")
        split = choose_split(train, held)
        split.policy = f"held-out tests as given by {req.tests.name}" if held else \
            f"no held-out tests (as given by {req.tests.name})"
    else:
        split = _split(req, tests)
    return level_of(tests[0]), split



def announce_split(args, split) -> None:
    """Each imported signal's range (one line each) and the ``split:`` line on stderr (text mode), once
    every check of the data has passed: an error then stands alone rather than after a split never used."""
    import sys

    if not args.json:
        from sas_rig.rig.column_ranges import range_lines

        print("imported signals (range over all tests):", file=sys.stderr)
        for line in range_lines(split.train + split.held, args.columns, manifest=args.tests is not None):
            print(line, file=sys.stderr)
        print(split.describe(), file=sys.stderr)


def system_floor(req: MeasuredRequest, tests):
    """The angle sensor's floor: measured from the recorded angles, unless --noise-deg/--encoder-counts say."""
    from sas_rig.models.identification.core.noise_floor import measure_floor

    quantum = 2 * math.pi / req.encoder_counts if req.encoder_counts else None
    noise = math.radians(req.noise_deg) if req.noise_deg is not None else None
    if quantum is None and noise is None:
        _require_some_change(tests, "theta_rad", "angle", "--encoder-counts N (the encoder's counts per turn) or "
                             "--noise-deg SD")
    return measure_floor([t.theta_rad for t in tests], quantum=quantum, noise_sd=noise)


def _require_some_change(tests, field: str, what: str, flags: str) -> None:
    """A floor measured from the data needs a signal that moves; else name the CLI flags that state it
    (the library's message names its own arguments, which the command line does not have)."""
    import numpy as np

    from sas_rig.models.errors import InputDataError

    if all(np.all(getattr(t, field) == getattr(t, field)[0]) for t in tests):
        raise InputDataError(f"{', '.join(t.name for t in tests[:3])}{' ...' if len(tests) > 3 else ''}: every "
                             f"recorded {what} is constant, so the sensor's noise and step cannot be measured; "
                             f"give {flags}")


def force_floor(req: MeasuredRequest, tests) -> dict:
    """The force sensor's floor, measured from the recorded forces unless --force-noise-n says, and what it
    means as an NRMSE (the best a perfect model could score on these tests)."""
    import numpy as np

    from sas_rig.models.identification.core.noise_floor import measure_floor

    if req.force_noise_n is None:
        _require_some_change(tests, "force", "force", "--force-noise-n SD")
    f = measure_floor([t.force for t in tests], noise_sd=req.force_noise_n)
    nrmse = float(np.sqrt(np.mean([(f.floor / np.std(t.force)) ** 2 for t in tests])))
    return {**f.to_dict(), "nrmse_floor": nrmse}
