"""``rig fit FILES``: output-error fit of the plant (rig data) or of the damper (bench data)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

NAME = "fit"
HELP = "fit a damper model to measured tests (MCAP run logs, CSV, .mat, UTFSM bench files)"
EXAMPLES = """examples:
  rig fit logs/*_ident-*.mcap --model bouc-wen -o fitted.json       # rig drops; the last file held out
  rig fit train/*.csv --held-out test/*.csv --columns theta=angle:deg --json
  rig fit ../shared/data/mr-damper-utfsm/25mm0x25Hz*.txt --level element --model dahl -o dahl.json
"""

MODELS = ("bouc-wen", "dahl", "lugre", "bingham")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", type=Path, help="training tests, one file each")
    p.add_argument("--held-out", nargs="*", type=Path, default=None,
                   help="tests kept out of the fit to measure it (default: the last training file)")
    p.add_argument("--model", choices=MODELS, default="bouc-wen", help="damper model (default bouc-wen)")
    p.add_argument("--level", choices=("auto", "system", "element"), default="auto",
                   help="system (the rig: angle from current) or element (a bench: force from motion)")
    p.add_argument("--columns", default=None, help="column names and units, e.g. theta=angle_deg:deg,current=I:mA")
    p.add_argument("--noise-deg", type=float, default=None, help="sensor noise for the floor (default 0.02, or the "
                                                                 "log's own sim setting)")
    p.add_argument("--encoder-counts", type=int, default=4096, help="encoder counts per revolution (default 4096)")
    p.add_argument("--start", default=None, help="system level: starting plant, a preset or a parameter file "
                                                 "(default: the paper preset of --model)")
    p.add_argument("--free", default=None, help="system level: comma-separated parameters to fit (default: the "
                                                "model's usual set; delta and gamma stay fixed)")
    p.add_argument("--interp", choices=("linear", "bandlimited", "hold"), default="linear",
                   help="system level: how a torque_in column is read between samples")
    p.add_argument("--substeps", type=int, default=1, help="system level: integrator substeps per sample")
    p.add_argument("-o", "--output", type=Path, default=None, help="write the parameter file here (JSON)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")


def _progress(msg: str) -> None:
    print(f"\r{msg} ...", end="", file=sys.stderr, flush=True)


def is_element(files) -> bool:
    from rig.data_import import _UTFSM

    return all(_UTFSM.search(Path(f).name) for f in files)


def run(args: argparse.Namespace) -> int:
    level = args.level if args.level != "auto" else ("element" if is_element(args.files) else "system")
    if level == "element":
        from rig.commands.fit_element import run_element

        return run_element(args)
    return _run_system(args)


def split_files(args) -> tuple[list[Path], list[Path]]:
    from control.errors import ConfigError

    train = list(args.files)
    if args.held_out is None:
        held = [train.pop()] if len(train) > 1 else []
    else:
        held = list(args.held_out)
    if not train:
        raise ConfigError("no training tests left")
    return train, held


def sensor_floor(args, tests) -> float:
    from models.identification.model import sensor_floor_rad

    noise = args.noise_deg
    counts = args.encoder_counts
    sim = next((t.meta.get("sim_options") for t in tests if t.meta.get("sim_options")), None)
    if noise is None:
        noise = float(sim.get("noise_deg", 0.02)) if sim else 0.02
    if sim:
        counts = int(sim.get("encoder_counts", counts))
    return sensor_floor_rad(math.radians(noise), counts)


def _run_system(args: argparse.Namespace) -> int:
    from control.errors import ConfigError
    from models.identification.fit import DEFAULT_FREE, SystemFit
    from models.identification.model import SystemModel
    from rig.data_import import load_system_test, parse_column_map
    from rig.params_file import write_params
    from rig.plants import load_plant

    if args.model == "bingham":
        raise ConfigError("the Bingham model has no memory and no plant form; fit it at element level "
                          "(--level element)")
    mapping = parse_column_map(args.columns)
    train_f, held_f = split_files(args)
    train = [load_system_test(f, mapping) for f in train_f]
    held = [load_system_test(f, mapping) for f in held_f]
    start = SystemModel(load_plant(args.start or args.model))
    free = tuple(f.strip() for f in args.free.split(",")) if args.free else DEFAULT_FREE[type(start.plant.damper)]
    fit = SystemFit(start, free, progress=None if args.json else _progress, substeps=args.substeps,
                    torque_interp=args.interp)
    fit.fit(train)
    if not args.json:
        print(file=sys.stderr)
    rep = fit.report()
    floor = sensor_floor(args, train)
    held_rmse = fit.held_out_rmse(held) if held else {}
    result = {
        "level": "system", "model": args.model, "params": rep.params, "stderr": rep.stderr,
        "largest_correlations": rep.largest_correlations, "identifiable": rep.identifiable,
        "fixed": {"damper.delta": getattr(fit.model_.plant.damper, "delta", None),
                  "damper.gamma": getattr(fit.model_.plant.damper, "gamma", None), "J_kgm2": fit.model_.plant.J_kgm2},
        "rmse_train_rad": rep.rmse_train_rad, "rmse_per_test_rad": rep.rmse_per_test_rad,
        "rmse_held_out_rad": held_rmse, "sensor_floor_rad": floor,
        "rmse_train_over_floor": rep.rmse_train_rad / floor,
        "rmse_held_out_over_floor": {k: v / floor for k, v in held_rmse.items()},
        "theta0_rad": rep.theta0_rad, "evaluations": rep.nfev, "success": rep.success,
        "train_files": [str(f) for f in train_f], "held_out_files": [str(f) for f in held_f],
    }
    if args.output:
        write_params(args.output, level="system", model=args.model,
                     payload={"plant": fit.model_.plant, "actuator_delay_s": fit.model_.actuator_delay_s,
                              "sensor_delay_s": fit.model_.sensor_delay_s}, report=result)
        result["output"] = str(args.output)
    if args.json:
        print(json.dumps(result, default=float))
    else:
        _print_system(result)
    return 0


def _print_system(r: dict) -> None:
    print(f"rig fit: {r['model']} plant, {len(r['train_files'])} training and {len(r['held_out_files'])} held-out tests")
    print("  parameter                        value        std. error")
    for k, v in r["params"].items():
        print(f"  {k:30s} {v:12.5g}  {r['stderr'].get(k, float('nan')):12.3g}")
    print("  fixed: " + ", ".join(f"{k} = {v:g}" for k, v in r["fixed"].items() if v is not None)
          + " (the Bouc-Wen scale redundancy: z can be rescaled with alpha and delta)")
    print("  identifiable: " + ", ".join(f"{k} = {v:.4g}" for k, v in r["identifiable"].items()))
    if r["largest_correlations"]:
        a, b, c = r["largest_correlations"][0]
        print(f"  largest correlation: {a} with {b}: {c:+.3f}")
    f = r["sensor_floor_rad"]
    print(f"  RMSE training {math.degrees(r['rmse_train_rad']):.4f} deg = {r['rmse_train_over_floor']:.2f}x the "
          f"sensor floor ({math.degrees(f):.4f} deg)")
    for k, v in r["rmse_held_out_rad"].items():
        print(f"  RMSE held out {k}: {math.degrees(v):.4f} deg = {v / f:.2f}x the floor")
    if "output" in r:
        print(f"  parameters written to {r['output']}")
