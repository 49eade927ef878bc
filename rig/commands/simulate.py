"""``rig simulate --params FILE --input IN.csv -o OUT.csv``: a fitted model's prediction for new inputs."""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

NAME = "simulate"
HELP = "simulate a parameter file (or preset) for an input CSV: rig (t, torque_in[, current]) or bench (t, x[, v], current)"
EXAMPLES = """examples:
  rig simulate --params fitted.json --input drive.csv -o predicted.csv         # columns t, torque_in -> theta
  rig simulate --params dahl_element.json --input motion.csv -o force.csv      # columns t, x, current -> force
  rig simulate --params noel-schoukens --input uval_multisine.csv -o y.csv --substeps 20 --interp bandlimited
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params", required=True, help="a parameter file from rig fit, or a plant preset")
    p.add_argument("--input", required=True, type=Path, help="input CSV")
    p.add_argument("-o", "--output", required=True, type=Path, help="output CSV")
    p.add_argument("--columns", default=None, help="column names and units, e.g. torque_in=u:n")
    p.add_argument("--substeps", type=int, default=None, help="integrator substeps per sample (default: 1 ms)")
    p.add_argument("--interp", choices=("linear", "bandlimited", "hold"), default="linear",
                   help="how the input torque is read between samples (bandlimited for multisines)")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from control.errors import ConfigError
    from models.simulation import simulate
    from rig.data_import import _columns_from_csv, _pick, parse_column_map
    from rig.params_file import read_params
    from rig.plants import PRESETS, load_plant

    mapping = parse_column_map(args.columns)
    if args.output.exists():
        raise ConfigError(f"{args.output} exists; not overwriting it")
    if not args.input.is_file():
        raise ConfigError(f"{args.input}: no such file")
    cols = _columns_from_csv(args.input)
    t = _pick(args.input, cols, mapping, "t", True)
    level = "system" if args.params in PRESETS else read_params(Path(args.params)).get("level", "system")
    if level == "element":
        from models.identification.data import ElementTest
        from models.identification.element_fit import ElementModel
        from rig.plants import plant_from_dict

        data = read_params(Path(args.params))
        damper = plant_from_dict({"J_kgm2": 1, "k1_nm_per_rad": 1, "damper": {
            k: v for k, v in data["damper"].items() if k not in ("force_offset_n", "mass_kg", "alpha_quadratic",
                                                                 "c_quadratic")}}).damper
        extra = {k: data["damper"][k] for k in ("force_offset_n", "mass_kg", "alpha_quadratic", "c_quadratic")
                 if k in data["damper"]}
        x = _pick(args.input, cols, mapping, "x", True)
        test = ElementTest(args.input.stem, t, x, np.zeros_like(t), _pick(args.input, cols, mapping, "current", True),
                           v=_pick(args.input, cols, mapping, "v", False))
        out = {"t": t, "force": ElementModel(damper, **extra).predict(test, args.substeps or 4)}
    else:
        plant = load_plant(args.params)
        torque = _pick(args.input, cols, mapping, "torque_in", False)
        cur = _pick(args.input, cols, mapping, "current", False)
        dt = float(np.median(np.diff(t)))
        tr = simulate(plant, n_samples=t.size, dt_s=dt, current_a=0.0 if cur is None else cur,
                      torque_in_nm=0.0 if torque is None else torque, substeps=args.substeps,
                      torque_interp=args.interp, check=False)
        out = {"t": t, "theta": tr.theta_rad}
    with open(args.output, "x", newline="") as f:
        w = csv.writer(f)
        w.writerow(list(out))
        for row in zip(*out.values()):
            w.writerow([repr(float(v)) for v in row])
    print(f"rig simulate: {t.size} samples -> {args.output} ({', '.join(list(out)[1:])})")
    return 0
