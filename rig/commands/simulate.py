"""``rig simulate --plant FILE --input IN.csv -o OUT.csv``: a fitted model's prediction for new inputs."""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

HELP = ("simulate a parameter file (or preset) for an input file: rig (t, torque_in[, current]) -> theta, "
        "or bench (t, x and/or v, current) -> force")
EXAMPLES = """examples:
  rig simulate --plant fitted.json --input drive.csv -o predicted.csv         # columns t, torque_in -> theta
  rig simulate --plant dahl_element.json --input motion.csv -o force.csv      # columns t, x, current -> force
  rig simulate --plant p.json --input uval_multisine.csv -o y.csv --interp bandlimited
  rig simulate --plant bouc-wen --input drive.csv -o theta.csv --json       # rows, duration, RMS angle as JSON
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    from sas_rig.rig.arguments.renamed import add_renamed

    p.add_argument("--plant", required=True, help="a parameter file from rig fit or rig diagnose, or a plant preset")
    add_renamed(p, "--params", "--plant")
    p.add_argument("--input", required=True, type=Path, help="input file (CSV, text table or .mat)")
    p.add_argument("-o", "--output", required=True, type=Path, help="output CSV (never overwritten)")
    p.add_argument("--columns", default=None, help="column names and units, e.g. torque_in=u or x=pos:mm")
    p.add_argument("--rate", type=float, default=None, metavar="HZ", help="sample rate of an input without a time column")
    p.add_argument("--current-a", type=float, default=None, metavar="A",
                   help="the coil current of an input without a current column (needed when the model depends on it)")
    p.add_argument("--torque-in", type=float, default=None, metavar="NM",
                   help="rig: a constant drum torque [N m] for an input without a torque_in column (say 0 for none)")
    p.add_argument("--theta0-deg", type=float, default=None, metavar="DEG",
                   help="rig: the arm's initial angle, released from rest (default: the fit's, else 0)")
    p.add_argument("--substeps", type=int, default=None,
                   help="integrator substeps per sample (default: the fit's choice, else 1 ms steps)")
    p.add_argument("--interp", choices=("linear", "bandlimited", "hold"), default="linear",
                   help="how the input torque is read between samples (bandlimited for multisines)")
    p.add_argument("--force", action="store_true", help="replace an existing output file")
    p.add_argument("--json", action="store_true",
                   help="print the result (output file, rows, duration, plant, RMS and peak of the output) as one "
                        "JSON object")


@dataclass(frozen=True)
class SimulateRequest:
    """What ``rig simulate`` is asked, typed and checked once (one line per bad value, naming its flag)."""

    plant: str
    input: Path
    output: Path
    columns: str | None = None
    rate_hz: float | None = None
    current_a: float | None = None
    substeps: int | None = None
    interp: str = "linear"
    force: bool = False
    torque_in_nm: float | None = None
    theta0_deg: float | None = None
    json: bool = False

    def __post_init__(self) -> None:
        from sas_rig.rig.options import require_flag as check

        check("--substeps", self.substeps, lambda v: 1 <= v <= 1000, "an integer in [1, 1000]")
        check("--rate", self.rate_hz, lambda v: math.isfinite(v) and 0 < v <= 1e7, "a sample rate above 0 Hz")
        check("--current-a", self.current_a, lambda v: math.isfinite(v) and 0 <= v <= 10, "0 to 10 A")
        check("--torque-in", self.torque_in_nm, lambda v: math.isfinite(v) and abs(v) <= 1e3, "-1000 to 1000 N m")
        check("--theta0-deg", self.theta0_deg, lambda v: math.isfinite(v) and abs(v) <= 90, "-90 to 90 deg")

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> SimulateRequest:
        return cls(plant=args.plant, input=args.input, output=args.output, columns=args.columns,
                   rate_hz=args.rate, current_a=args.current_a, substeps=args.substeps, interp=args.interp,
                   force=args.force, torque_in_nm=args.torque_in, theta0_deg=args.theta0_deg, json=args.json)


def run(args: argparse.Namespace) -> int:
    from sas_rig.rig.progress import ProgressLine

    req = SimulateRequest.from_args(args)
    # on a terminal, what it does meanwhile: the models' imports, a long input's reading, simulating and writing
    with ProgressLine(not req.json) as line:
        if line.say:
            line.say("rig simulate: loading models")
        result = simulate(req, progress=line)
    if req.json:
        print(json.dumps(result))
    else:
        print(_text(result), file=sys.stderr)
    return 0


def _text(r: dict) -> str:
    what = (f"RMS angle {r['rms_angle_deg']:.4g} deg, peak {r['peak_angle_deg']:.4g} deg" if r["level"] == "system"
            else f"RMS force {r['rms_force_n']:.4g} N, peak {r['peak_force_n']:.4g} N")
    return (f"rig simulate: {r['rows']} samples ({r['duration_s']:.6g} s) -> {r['output']} "
            f"({', '.join(r['columns'][1:])}); {what}")


def simulate(req: SimulateRequest, progress=None) -> dict:
    """Simulate ``req`` and write its output; returns the result's figures (what ``--json`` prints).
    ``progress`` (a :class:`sas_rig.rig.progress.ProgressLine`), when given, shows what it is doing."""
    import numpy as np

    from sas_rig.rig.progress import ProgressLine

    from sas_rig.models.errors import SimulationError
    from sas_rig.rig.importing.columns import parse_column_map
    from sas_rig.rig.importing.measured import ImportOptions, _Columns
    from sas_rig.rig.importing.tables import read_table
    from sas_rig.rig.params_file import load_params
    from sas_rig.rig.plants import PRESETS

    from sas_rig.rig.outputs import check_new_file

    if req.output.suffix.lower() != ".csv":  # the format follows the suffix, and this command writes CSV
        from sas_rig.control.errors import ConfigError

        raise ConfigError(f"-o {str(req.output)!r}: rig simulate writes CSV; give a name ending in .csv")
    check_new_file(req.output, force=req.force, inputs=[req.input], what="output file")
    if req.input.suffix.lower() == ".mcap":  # read_table's own message lists .mcap, which only fit and diagnose read
        from sas_rig.models.errors import InputDataError

        raise InputDataError(f"{req.input}: a run log; rig simulate takes a table of inputs (CSV, text or .mat). "
                             f"To set a log against the model: rig replay {req.input} --resimulate --plant "
                             f"{req.plant} -o OUT.rrd")
    line = progress or ProgressLine(False)
    say = line.say or (lambda text: None)
    params = None if req.plant in PRESETS else load_params(Path(req.plant))
    data = None if params is None else params.data
    level = "system" if params is None else params.level
    with line.ticking(f"rig simulate: reading {req.input}"):
        cols = _Columns(read_table(req.input), ImportOptions(columns=parse_column_map(req.columns),
                                                             rate_hz=req.rate_hz, current_a=req.current_a))
        t = cols.time()
    extra = {}
    if level == "element":
        for flag, value in (("--torque-in", req.torque_in_nm), ("--theta0-deg", req.theta0_deg)):
            if value is not None:
                from sas_rig.control.errors import ConfigError

                raise ConfigError(f"{flag} is for a rig model; {req.plant} is a bench (element) model")
    with line.ticking(f"rig simulate: simulating {t.size} rows ({level} model {req.plant})"):
        if level == "element":
            out = {"t": t, "force": _element(req, params, cols, t)}
        else:
            theta, extra["substeps"] = _system(req, data, cols, t, say)
            out = {"t": t, "theta": theta}
    bad = np.flatnonzero(~np.isfinite(out[list(out)[1]]))
    if bad.size:  # a model that went NaN without saying why
        raise SimulationError(f"the simulation diverged at t = {t[bad[0]]:.6g} s (row {bad[0] + 1}); nothing written")
    _write_csv_atomically(req.output, out, say)
    return {"output": str(req.output), "input": str(req.input), "plant": req.plant, "level": level,
            "columns": list(out), "rows": int(t.size), "duration_s": float(t[-1] - t[0]) if t.size else 0.0,
            **extra, **_figures(level, out)}


def _figures(level: str, out: dict) -> dict:
    """RMS and peak of the output: the arm's angle in degrees (rig), the force in N (bench)."""
    import numpy as np

    if level == "system":
        y, unit = np.degrees(out["theta"]), "angle_deg"
    else:
        y, unit = out["force"], "force_n"
    return {f"rms_{unit}": float(np.sqrt(np.mean(y ** 2))), f"peak_{unit}": float(np.max(np.abs(y)))}


def _current(cols, n: int, depends: bool):
    import numpy as np

    if cols.has("current") or cols.options.current_a is not None or depends:
        return cols.current(n)
    return np.zeros(n)  # the model has no current dependence: any value gives the same output


def _system(req: SimulateRequest, data, cols, t, say):
    import numpy as np

    from sas_rig.models.identification.system.model import Drive, SystemModel, simulate_rows
    from sas_rig.models.simulation import default_substeps
    from sas_rig.rig.plants import load_plant

    plant = load_plant(req.plant)
    d = plant.damper
    e = plant.extensions
    depends = any(abs(getattr(d, k, 0.0)) > 0 for k in ("c2", "alpha2", "k_wb")) or e.alpha_quadratic or e.c_quadratic
    current = _current(cols, t.size, bool(depends))
    torque = cols.get("torque_in")
    if torque is None:  # never a silently assumed drive: zero torque must be asked for
        if req.torque_in_nm is None:
            from sas_rig.models.errors import InputDataError

            raise InputDataError(f"{req.input}: no torque_in column (the drum torque [N m] that drives the rig "
                                 f"model); map one with --columns torque_in=NAME, or give a constant one with "
                                 f"--torque-in NM (--torque-in 0 for a free drop)")
        torque = np.full(t.size, req.torque_in_nm)
    elif req.torque_in_nm is not None:
        from sas_rig.control.errors import ConfigError

        raise ConfigError(f"--torque-in and the torque_in column of {req.input}: give the drum torque one way")
    cols.same_length({"t": t, "current": current, "torque_in": torque})
    model = SystemModel(plant, actuator_delay_s=float((data or {}).get("actuator_delay_s", 0.0)),
                        sensor_delay_s=float((data or {}).get("sensor_delay_s", 0.0)))
    drive = Drive(req.input.stem, t, current, torque_in_nm=torque, command_in_gaps="midway")  # a file
    fitted = (data or {}).get("fit", {}).get("substeps")
    substeps = req.substeps or (int(fitted) if fitted else default_substeps(drive.grid.dt_s))
    theta0 = math.radians(req.theta0_deg) if req.theta0_deg is not None else \
        float((data or {}).get("theta0_rad", 0.0))
    def run(n):
        return simulate_rows([(model, drive, theta0)], n, req.interp)[0]

    theta = run(substeps)
    if not np.all(np.isfinite(theta)):
        say(f"rig simulate: diverged with {substeps} substeps; looking for a count that works")
    _explain_divergence(plant, t, theta, drive.grid.dt_s, substeps, run)
    return theta, substeps


#: Most substeps ``rig simulate`` tries when it looks for a count that works (the flag's own limit).
MAX_SUBSTEPS = 1000


def _explain_divergence(plant, t, theta, dt_s: float, substeps: int, run) -> None:
    """A diverged rig simulation as one error with the row, the damper's rate at the speed reached before,
    and a substep count that works: from ``sas_rig.models.simulation.stable_substeps`` up, doubled until the run
    is finite and agrees with one at twice the substeps (RK4 near its stability limit can chatter boundedly;
    the speed before the blow-up can be below the input's later peak)."""
    import numpy as np

    from sas_rig.models.errors import SimulationError
    from sas_rig.models.simulation import STABLE_STEP_RATE, hysteresis_rate, stable_substeps

    bad = ~np.isfinite(theta)
    if not bad.any():
        return
    k = int(np.argmax(bad))
    before = theta[:max(k - 5, 2)]  # RK4 blows up within a few samples: the speed before that is the model's
    speed = float(np.max(np.abs(np.diff(before)))) / dt_s if before.size > 1 and np.all(np.isfinite(before)) else 0.0
    rate = hysteresis_rate(plant.damper, speed)
    where = f"the simulation diverged at t = {t[k]:.6g} s (row {k + 1}) with {substeps} RK4 substep(s) per sample"
    h = dt_s / substeps
    need = max(stable_substeps(plant, dt_s, speed), substeps + 1)
    while need <= MAX_SUBSTEPS:
        a = run(need)
        if np.all(np.isfinite(a)):
            b = run(min(2 * need, 10 * MAX_SUBSTEPS))
            if np.all(np.isfinite(b)) and np.max(np.abs(a - b)) <= 1e-4 * max(float(np.max(np.abs(b))), 1e-9):
                break
        need *= 2
    if rate * h > STABLE_STEP_RATE and need <= MAX_SUBSTEPS:
        raise SimulationError(
            f"{where}: the damper's hysteresis equation runs at about {rate:.3g} 1/s at the {speed:.3g} rad/s "
            f"reached before, and a step of {h:.3g} s is stable only below {STABLE_STEP_RATE / h:.3g} 1/s; "
            f"--substeps {need} runs (within 1e-4 of twice as many); nothing written")
    hint = (f"--substeps {need} runs" if need <= MAX_SUBSTEPS else
            f"it diverges with up to {MAX_SUBSTEPS} substeps too: the model itself is unstable for this input "
            f"(check its parameters)")
    raise SimulationError(f"{where}; its hysteresis rate was about {rate:.3g} 1/s at the {speed:.3g} rad/s reached "
                          f"before; {hint}; nothing written")


def _element(req: SimulateRequest, params, cols, t):
    import numpy as np

    from sas_rig.models.errors import SimulationError, StiffnessError
    from sas_rig.models.identification.element.fit import force_on_grid
    from sas_rig.models.time_grid import TimeGrid
    from sas_rig.rig.element_params import check_command_unit

    model = params.element
    check_command_unit(params.command_unit, cols.options.command_unit, req.plant)
    x, v = cols.get("x"), cols.get("v")
    if x is None and v is None:
        cols.require("x", "a bench prediction (or give v)")
    if x is None:
        x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    if v is None:
        v = np.gradient(x, t)
    current = cols.current(t.size)
    cols.same_length({"t": t, "x": x, "v": v, "current": current})
    grid = TimeGrid.from_times(t, str(req.input))
    try:  # the motion on its own grid, as a fit simulates it
        return force_on_grid(model, grid, x, v, current)
    except StiffnessError as exc:
        row = int(np.searchsorted(t, grid.t0_s + exc.time_s - 0.5 * grid.dt_s)) + 1
        raise SimulationError(f"row {row} of {req.input}: {exc}; the bench integrators choose their own substeps "
                              f"(--substeps does not apply): refit on tests that reach this speed; nothing "
                              f"written") from None


#: Rows written between two progress messages.
WRITE_BLOCK_ROWS = 50_000


def _write_csv_atomically(path: Path, columns: dict, say=lambda text: None) -> None:
    """The whole CSV or nothing: written beside the target, put in place when complete (:mod:`sas_rig.rig.outputs`)."""
    import itertools

    from sas_rig.rig.outputs import written_new_file

    n = len(next(iter(columns.values())))
    with written_new_file(path, what="output file") as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(list(columns))
        rows = zip(*columns.values())
        for start in range(0, n, WRITE_BLOCK_ROWS):
            say(f"rig simulate: writing {path}: {100 * start // max(n, 1)} %")
            w.writerows([repr(float(v)) for v in row] for row in itertools.islice(rows, WRITE_BLOCK_ROWS))
