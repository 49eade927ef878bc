"""``rig simulate --plant FILE --input IN.csv -o OUT.csv``: a fitted model's prediction for new inputs."""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

HELP = ("simulate a parameter file (or preset) for an input file: rig (t, torque_in[, current]) -> theta, "
        "or bench (t, x and/or v, current) -> force")
EXAMPLES = """examples:
  rig simulate --plant fitted.json --input drive.csv -o predicted.csv         # columns t, torque_in -> theta
  rig simulate --plant dahl_element.json --input motion.csv -o force.csv      # columns t, x, current -> force
  rig simulate --plant p.json --input uval_multisine.csv -o y.csv --interp bandlimited
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    from rig.commands.renamed import add_renamed

    p.add_argument("--plant", required=True, help="a parameter file from rig fit or rig diagnose, or a plant preset")
    add_renamed(p, "--params", "--plant")
    p.add_argument("--input", required=True, type=Path, help="input file (CSV, text table or .mat)")
    p.add_argument("-o", "--output", required=True, type=Path, help="output CSV (never overwritten)")
    p.add_argument("--columns", default=None, help="column names and units, e.g. torque_in=u or x=pos:mm")
    p.add_argument("--rate", type=float, default=None, metavar="HZ", help="sample rate of an input without a time column")
    p.add_argument("--current-a", type=float, default=None, metavar="A",
                   help="the coil current of an input without a current column (needed when the model depends on it)")
    p.add_argument("--substeps", type=int, default=None,
                   help="integrator substeps per sample (default: the fit's choice, else 1 ms steps)")
    p.add_argument("--interp", choices=("linear", "bandlimited", "hold"), default="linear",
                   help="how the input torque is read between samples (bandlimited for multisines)")
    p.add_argument("--force", action="store_true", help="replace an existing output file")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from control.errors import ConfigError
    from models.errors import SimulationError
    from rig.importing.columns import parse_column_map
    from rig.importing.measured import ImportOptions, _Columns
    from rig.importing.tables import read_table
    from rig.params_file import read_params
    from rig.plants import PRESETS

    from rig.outputs import check_new_file

    check_new_file(args.output, force=args.force, inputs=[args.input], what="output file")
    if args.substeps is not None and not 1 <= args.substeps <= 1000:
        raise ConfigError(f"--substeps {args.substeps}: expected an integer in [1, 1000]")
    data = None if args.plant in PRESETS else read_params(Path(args.plant))
    level = "system" if data is None else data.get("level", "system")
    cols = _Columns(read_table(args.input), ImportOptions(columns=parse_column_map(args.columns), rate_hz=args.rate,
                                                         current_a=args.current_a))
    t = cols.time()
    if level == "element":
        out = {"t": t, "force": _element(args, data, cols, t)}
    else:
        out = {"t": t, "theta": _system(args, data, cols, t)}
    bad = np.flatnonzero(~np.isfinite(out[list(out)[1]]))
    if bad.size:
        raise SimulationError(f"the simulation diverged at t = {t[bad[0]]:.6g} s (row {bad[0] + 1}); try more "
                              f"--substeps; nothing written")
    _write_csv_atomically(args.output, out)
    print(f"rig simulate: {t.size} samples -> {args.output} ({', '.join(list(out)[1:])})", file=sys.stderr)
    return 0


def _current(cols, n: int, depends: bool):
    import numpy as np

    if cols.has("current") or cols.options.current_a is not None or depends:
        return cols.current(n)
    return np.zeros(n)  # the model has no current dependence: any value gives the same output


def _system(args, data, cols, t):
    from models.identification.model import Drive, SystemModel, simulate_rows
    from models.simulation import default_substeps
    from rig.plants import load_plant

    plant = load_plant(args.plant)
    d = plant.damper
    e = plant.extensions
    depends = any(abs(getattr(d, k, 0.0)) > 0 for k in ("c2", "alpha2", "k_wb")) or e.alpha_quadratic or e.c_quadratic
    current = _current(cols, t.size, bool(depends))
    torque = cols.get("torque_in")
    cols.same_length({"t": t, "current": current, "torque_in": torque})
    model = SystemModel(plant, actuator_delay_s=float((data or {}).get("actuator_delay_s", 0.0)),
                        sensor_delay_s=float((data or {}).get("sensor_delay_s", 0.0)))
    drive = Drive(args.input.stem, t, current, torque_in_nm=torque, command_in_gaps="midway")  # a file
    fitted = (data or {}).get("fit", {}).get("substeps")
    substeps = args.substeps or (int(fitted) if fitted else default_substeps(drive.grid.dt_s))
    theta0 = float((data or {}).get("theta0_rad", 0.0))
    return simulate_rows([(model, drive, theta0)], substeps, args.interp)[0]


def _element(args, data, cols, t):
    import numpy as np

    from models.identification.element_fit import force_on_grid
    from models.time_grid import TimeGrid
    from rig.bench_params import bench_model_from_params

    model = bench_model_from_params(data, args.plant)
    x, v = cols.get("x"), cols.get("v")
    if x is None and v is None:
        cols.require("x", "a bench prediction (or give v)")
    if x is None:
        x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    if v is None:
        v = np.gradient(x, t)
    current = cols.current(t.size)
    cols.same_length({"t": t, "x": x, "v": v, "current": current})
    # the motion on its own grid, as a fit simulates it
    return force_on_grid(model, TimeGrid.from_times(t, str(args.input)), x, v, current)


def _write_csv_atomically(path: Path, columns: dict) -> None:
    """The whole CSV or nothing: written beside the target, renamed over it when complete."""
    import os
    import tempfile

    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(list(columns))
            for row in zip(*columns.values()):
                w.writerow([repr(float(v)) for v in row])
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
