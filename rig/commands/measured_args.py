"""What ``rig fit`` and ``rig diagnose`` share: the data flags, loading the files, and the split."""

from __future__ import annotations

import argparse
from pathlib import Path

#: Held-out tests of the UTFSM bench split (every current in training; other amplitudes and frequencies held).
UTFSM_SPLIT_HELD = ("10mm1Hz0x5A", "25mm0x5Hz", "2mm5Hz")


def add_data_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", type=Path, help="tests, one file each: MCAP run logs, CSV or text tables, "
                                                      ".mat files, UTFSM bench files")
    p.add_argument("--held-out", nargs="*", type=Path, default=None,
                   help="tests kept out of the fit to judge it (default: the split policy printed with the result)")
    p.add_argument("--level", choices=("auto", "system", "element"), default="auto",
                   help="system (the rig: angle from current) or element (a bench: force from motion); "
                        "default: told by the columns (theta -> system; force with x or v -> element)")
    p.add_argument("--columns", default=None,
                   help="column names and units, e.g. theta=angle_deg:deg,current=I:mA or x=pos:mm,force=F:kN")
    p.add_argument("--rate", type=float, default=None, metavar="HZ",
                   help="sample rate of files without a time column (a .mat with only the signals)")
    p.add_argument("--current-a", type=float, default=None, metavar="A",
                   help="the coil current of files without a current column (never assumed to be 0 A)")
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


def check_outputs(args, report_files=()) -> None:
    """Refuse existing outputs before any work starts (a long fit is not wasted on a name clash)."""
    from rig.outputs import check_new_file, check_new_files

    inputs = list(args.files) + list(args.held_out or [])
    if getattr(args, "output", None):
        check_new_file(args.output, force=args.force, inputs=inputs, what="parameter file", create_folder=True)
    if getattr(args, "report", None):
        check_new_files(args.report, report_files, force=args.force, inputs=inputs, what="report file")


def import_options(args):
    from rig.importing.columns import parse_column_map
    from rig.importing.measured import ImportOptions

    return ImportOptions(columns=parse_column_map(args.columns), level=args.level, rate_hz=args.rate,
                         current_a=args.current_a)


def known_layouts():
    """Held-out tests of the layouts the project knows, as (name, predicate on a test)."""
    from models.experiments.ident import standard_experiment

    std = {s.name for s in standard_experiment() if s.held_out}
    return (("standard identification experiment", lambda t: any(n in t.name for n in std)),
            ("UTFSM bench split", lambda t: any(k in t.name for k in UTFSM_SPLIT_HELD)))


def load_split(args):
    """(level, Split) of the command's files: all loaded, one level, split by the shared policy."""
    from models.errors import InputDataError
    from models.identification.split import choose_split
    from rig.importing.measured import level_of, load_tests

    opts = import_options(args)
    held_files = list(args.held_out) if args.held_out is not None else []
    overlap = {str(f) for f in args.files} & {str(f) for f in held_files}
    if overlap:
        raise InputDataError(f"{sorted(overlap)[0]}: given both as a training and as a held-out test")
    if args.scheduler:
        from rig.remote_files import load_tests_on

        tests = load_tests_on(args.scheduler, list(args.files) + held_files, opts)
    else:
        tests = load_tests(list(args.files) + held_files, opts)
    train, held = tests[: len(args.files)], tests[len(args.files):]
    split = choose_split(train, held if args.held_out is not None else None, known_layouts())
    return level_of(tests[0]), split


def system_floor(args, tests):
    """The angle sensor's floor: measured from the recorded angles, unless --noise-deg/--encoder-counts say."""
    import math

    from models.identification.noise_floor import measure_floor

    quantum = 2 * math.pi / args.encoder_counts if args.encoder_counts else None
    noise = math.radians(args.noise_deg) if args.noise_deg is not None else None
    return measure_floor([t.theta_rad for t in tests], quantum=quantum, noise_sd=noise)


def force_floor(args, tests) -> dict:
    """The force sensor's floor, measured from the recorded forces unless --force-noise-n says, and what it
    means as an NRMSE (the best a perfect model could score on these tests)."""
    import numpy as np

    from models.identification.noise_floor import measure_floor

    f = measure_floor([t.force for t in tests], noise_sd=args.force_noise_n)
    nrmse = float(np.sqrt(np.mean([(f.floor / np.std(t.force)) ** 2 for t in tests])))
    return {**f.to_dict(), "nrmse_floor": nrmse}
