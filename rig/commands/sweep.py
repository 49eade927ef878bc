"""``rig sweep SPEC.toml``: a study over many simulations, on Dask distributed (or serially)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HELP = ("run a study of many simulations described in a TOML file (laws x gains x drum torques x durations, "
        "optionally over plants drawn from a fit's uncertainty) on a local or existing Dask cluster")
EXAMPLES = """examples:
  rig sweep docs/sweeps/robustness.toml                    # LocalCluster of 2 workers, logs/sweeps/robustness.parquet
  rig sweep study.toml -o out/study.csv --workers 4 --json
  rig sweep study.toml --scheduler tcp://10.0.0.5:8786      # an existing cluster (dask scheduler / dask worker)
  rig sweep study.toml --serial --no-plot                  # no Dask at all: the same table
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", type=Path, help="the study file (TOML; see docs/guide/sweeps.md)")
    p.add_argument("-o", "--output", type=Path, default=None,
                   help="the table, .parquet or .csv (default logs/sweeps/SPEC-NAME.parquet)")
    p.add_argument("--out-dir", type=Path, default=None,
                   help="folder for one PNG per metric (default: the table's folder)")
    p.add_argument("--no-plot", action="store_true", help="skip the figures")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                       help="run on this existing Dask scheduler (default: a LocalCluster on this machine)")
    where.add_argument("--serial", action="store_true", help="run every task in this process, without Dask")
    p.add_argument("--connect-timeout-s", type=float, default=20.0,
                   help="how long to wait for --scheduler to answer (default 20 s)")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default 2)")
    p.add_argument("--rows-per-task", type=int, default=None,
                   help="simulations per task (default: the spec's [study] rows_per_task)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object (nothing else on stdout)")
    p.add_argument("--force", action="store_true", help="replace existing outputs")


def run(args: argparse.Namespace) -> int:
    from sas_rig.control.errors import ConfigError
    from sas_rig.rig.outputs import check_new_file, check_new_files
    from sas_rig.rig.progress import ProgressLine
    from sas_rig.rig.sweep.cluster import check_address, dask_client
    from sas_rig.rig.sweep.figures import plot_metric
    from sas_rig.rig.sweep.spec import load_spec
    from sas_rig.rig.sweep.study import run_study
    from sas_rig.rig.sweep.table import check_suffix, write_table

    spec = load_spec(args.spec)
    if not 1 <= args.workers <= 1024:
        raise ConfigError(f"--workers {args.workers}: expected 1 to 1024")
    if args.rows_per_task is not None and not 1 <= args.rows_per_task <= 100_000:
        raise ConfigError(f"--rows-per-task {args.rows_per_task}: expected 1 to 100000")
    if args.scheduler is not None:
        check_address(args.scheduler)
    if not 0.1 <= args.connect_timeout_s <= 3600:
        raise ConfigError(f"--connect-timeout-s {args.connect_timeout_s!r}: expected 0.1 to 3600 s")
    output = args.output or Path("logs/sweeps") / f"{args.spec.stem}.parquet"
    check_suffix(output)
    output = check_new_file(output, force=args.force, inputs=[args.spec], what="table", create_folder=True)
    figures = []
    if not args.no_plot:  # every output is checked before the work starts
        folder = args.out_dir or output.parent
        figures = check_new_files(folder, [f"{output.stem}_{m}.png" for m in spec.study.metrics], force=args.force,
                                  inputs=[args.spec, output], what="figure")
    from sas_rig.models.interrupts import ctrl_c_at_safe_points

    # Ctrl-C acts between steps, never inside Dask's own code: raised in the middle of a client's start it
    # left the scheduler waiting 10 s to close, and in a weakref callback Python dropped it and the study ran
    # on to exit 0 (the waits for tasks look at the same flag every 50 ms)
    with ctrl_c_at_safe_points() as check:
        with ProgressLine(not args.json, every_s=0.2) as line:  # cleared on every way out, errors included

            def progress(done: int, total: int) -> None:
                if line.say:
                    line.say(f"sweep: {bar(done, total)} {done}/{total} tasks")

            if args.serial:
                result = run_study(spec, progress=progress, rows_per_task=args.rows_per_task)
            else:
                with dask_client(args.scheduler, args.workers, args.connect_timeout_s) as client:
                    check()
                    result = run_study(spec, client=client, progress=progress, rows_per_task=args.rows_per_task)
        check()  # an interrupted study writes no table
        write_table(output, result.table)
        summary = result.summary()
        summary["table"] = str(output)
        summary["figures"] = []
        for m, path in zip(spec.study.metrics, figures):
            check()
            summary["figures"].append(str(plot_metric(result.table, m, path, f"{args.spec.stem}: {m}")))
    if args.json:
        print(json.dumps(summary))
    else:
        _print(summary)
    return 0


def bar(done: int, total: int, width: int = 24) -> str:
    """``[#########---------------]``: the share of tasks done."""
    k = round(width * done / total) if total else width
    return "[" + "#" * k + "-" * (width - k) + "]"


def _print(s: dict) -> None:
    how = f"{s['workers']} Dask worker(s)" if s["workers"] else "this process (serial)"
    print(f"rig sweep: {s['simulations']} simulations in {s['tasks']} tasks on {how}, {s['seconds']:.1f} s "
          f"({s['sims_per_s']:.1f} simulations/s)")
    print("  status: " + ", ".join(f"{k} {v}" for k, v in s["status"].items()))
    if s["drawn_parameters"]:
        print(f"  drawn: {', '.join(s['drawn_parameters'])}")
    for torque, laws in s["median"].items():
        metrics = list(next(iter(laws.values())))
        print(f"  torque {torque}: median " + ", ".join(metrics))
        for law, vals in laws.items():
            print(f"    {law:28s} " + "  ".join("    -   " if vals[m] is None else f"{vals[m]:8.4g}" for m in metrics))
    print(f"  table: {s['table']}")
    for f in s["figures"]:
        print(f"  figure: {f}", file=sys.stdout)
