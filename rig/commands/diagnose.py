"""``rig diagnose FILES``: what the simulation gets wrong, the physical cause, the extended model, the gain."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

NAME = "diagnose"
HELP = "find what the plant model misses in measured rig tests, name the mechanism and measure the gain"
EXAMPLES = """examples:
  rig run --schedule ident --name ident                    # the standard identification experiment (sim)
  rig diagnose logs/*_ident-*.mcap --report report/        # held-out tests chosen as the experiment says
  rig diagnose train/*.csv --held-out test/*.csv --json
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", type=Path, help="tests (MCAP run logs, CSV or .mat), one file each")
    p.add_argument("--held-out", nargs="*", type=Path, default=None,
                   help="tests to judge candidates on (default: the standard experiment's held-out tests by "
                        "name, else the last file)")
    p.add_argument("--params", default="bouc-wen", help="the nominal plant: a preset or a parameter file")
    p.add_argument("--columns", default=None, help="column names and units, e.g. theta=angle_deg:deg")
    p.add_argument("--noise-deg", type=float, default=None, help="sensor noise for the floor (default 0.02)")
    p.add_argument("--encoder-counts", type=int, default=4096, help="encoder counts per revolution (default 4096)")
    p.add_argument("--report", type=Path, default=None, help="write residual plots and a markdown summary here")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--model", choices=("bouc-wen", "dahl", "lugre", "bingham"), default="bouc-wen",
                   help="element level (bench files): the damper model to diagnose (default bouc-wen)")


def _split(args, tests):
    from control.errors import ConfigError

    if args.held_out is not None:
        from rig.data_import import load_system_test, parse_column_map

        return tests, [load_system_test(f, parse_column_map(args.columns)) for f in args.held_out]
    from models.experiments.ident import standard_experiment

    held_names = {s.name for s in standard_experiment() if s.held_out}
    held = [t for t in tests if any(n in t.name for n in held_names)]
    train = [t for t in tests if t not in held]
    if not held or not train:
        if len(tests) < 2:
            raise ConfigError("diagnose needs at least two tests (one to fit, one to judge on)")
        train, held = tests[:-1], tests[-1:]
    return train, held


def run_element(args) -> int:
    from models.identification.element_fit import diagnose_element
    from rig.commands.fit_element import load_element_split

    _, _, train, held = load_element_split(args)

    def progress(msg):
        if not args.json:
            print(f"\r{msg:70s}", end="", file=sys.stderr, flush=True)

    d = diagnose_element(args.model, train, held, progress=progress)
    if not args.json:
        print("\r" + " " * 72 + "\r", end="", file=sys.stderr)
    out = {"level": "element", "model": args.model, "baseline": d.baseline, "findings": d.findings,
           "extended": d.extended, "candidates": d.candidates, "untestable": [],
           "train": [t.name for t in train], "held_out": [t.name for t in held]}
    if args.report:
        from rig.reports.element_diagnosis import write_element_report

        out["report"] = str(write_element_report(args.report, args.model, d, train, held))
    if args.json:
        print(json.dumps(out, default=float))
        return 0
    print(f"rig diagnose: {args.model} element, {len(train)} training and {len(held)} held-out bench tests")
    print(f"  baseline held-out NRMSE {d.baseline['nrmse_held_out_rms']:.4f}")
    for f in d.findings:
        params = ", ".join(f"{k} = {v:.4g}" for k, v in f["params"].items())
        print(f"  FOUND {f['effect']}: {params}; held-out NRMSE {f['nrmse_before']:.4f} -> {f['nrmse_after']:.4f}")
    if not d.findings:
        print("  nothing found: no candidate lowers the held-out error significantly")
    print(f"  extended model: held-out NRMSE {d.extended['nrmse_held_out_rms']:.4f}")
    if "report" in out:
        print(f"  report: {out['report']}")
    return 0


def run(args: argparse.Namespace) -> int:
    from rig.commands.fit import is_element

    if is_element(args.files):
        return run_element(args)
    return run_system(args)


def run_system(args: argparse.Namespace) -> int:
    from models.identification.diagnose import diagnose
    from models.identification.model import SystemModel
    from rig.commands.fit import sensor_floor
    from rig.data_import import load_system_test, parse_column_map
    from rig.plants import load_plant

    mapping = parse_column_map(args.columns)
    tests = [load_system_test(f, mapping) for f in args.files]
    train, held = _split(args, tests)
    floor = sensor_floor(args, tests)

    def progress(msg):
        if not args.json:
            print(f"\r{msg:60s}", end="", file=sys.stderr, flush=True)

    d = diagnose(train, held, SystemModel(load_plant(args.params)), floor, progress=progress)
    if not args.json:
        print("\r" + " " * 62 + "\r", end="", file=sys.stderr)
    out = d.to_dict()
    out["train"] = [t.name for t in train]
    out["held_out"] = [t.name for t in held]
    if args.report:
        from rig.reports.diagnosis import write_report

        out["report"] = str(write_report(args.report, d, train, held))
    if args.json:
        print(json.dumps(out, default=float))
    else:
        print(render(out))
    return 0


def render(d: dict) -> str:
    f = d["sensor_floor_rad"]

    def deg(x):
        return f"{math.degrees(x):.4f} deg ({x / f:.2f}x floor)"

    lines = [f"rig diagnose: {len(d['train'])} training tests, {len(d['held_out'])} held out; "
             f"sensor floor {math.degrees(f):.4f} deg",
             f"  nominal parameters, held-out RMSE {deg(d['nominal']['rmse_held_out'])}",
             f"  baseline refitted,  held-out RMSE {deg(d['baseline']['rmse_held_out'])}"
             "  (parameter drift is not a structural cause)"]
    if d["findings"]:
        for x in d["findings"]:
            params = ", ".join(f"{k.split('.')[-1]} = {v:.4g}" for k, v in x["params"].items())
            lines.append(f"  FOUND {x['effect']}: {params}; held-out RMSE {math.degrees(x['rmse_before']):.4f} -> "
                         f"{math.degrees(x['rmse_after']):.4f} deg")
            lines.append(f"        evidence: {x['evidence']}")
    else:
        lines.append("  nothing found: no candidate lowers the held-out error significantly")
    lines.append(f"  extended model: held-out RMSE {deg(d['extended']['rmse_held_out'])}")
    for u in d["untestable"]:
        lines.append(f"  cannot test {u}")
    for w in d["warnings"]:
        lines.append(f"  WARNING: {w}")
    if d.get("report"):
        lines.append(f"  report: {d['report']}")
    return "\n".join(lines)
