"""``rig experiment NAME``: run one of the paper's experiments, print its numbers, write a PNG."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

NAME = "experiment"
HELP = "run one of the paper's experiments (static, resonance, drop, loops) on the simulated plant"
EXAMPLES = """examples:
  rig experiment drop                      # drop test, figure in logs/figures/drop.png
  rig experiment resonance --torque-nm 2 --json
  rig experiment loops -o /tmp/figs --no-plot
"""

CHOICES = ("static", "resonance", "drop", "loops")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", choices=CHOICES, help="which experiment")
    p.add_argument("-o", "--out-dir", type=Path, default=Path("logs/figures"),
                   help="folder for the PNG (default: logs/figures)")
    p.add_argument("--json", action="store_true", help="print the numbers as one JSON object")
    p.add_argument("--no-plot", action="store_true", help="skip the figure")
    p.add_argument("--force", action="store_true", help="replace the figure if it exists")
    p.add_argument("--torque-nm", type=float, default=2.0,
                   help="resonance: amplitude of the sinusoidal input torque (default 2 N m)")
    p.add_argument("--theta0-deg", type=float, default=5.0, help="drop: release angle (default 5 deg)")
    p.add_argument("--amplitude-deg", type=float, default=5.0,
                   help="static and loops: amplitude of the forced sine angle (default 5 deg)")


def run(args: argparse.Namespace) -> int:
    from models import experiments
    from rig.figures import experiments as figures
    from rig.reports import experiment_text

    from control.errors import ConfigError
    from rig.options import finite_in

    for flag, value, low, high in (("--torque-nm", args.torque_nm, 0.0, 1e4), ("--theta0-deg", args.theta0_deg, -90, 90),
                                   ("--amplitude-deg", args.amplitude_deg, 0.0, 90.0)):
        if not finite_in(value, low, high) or (low == 0.0 and value == 0):
            raise ConfigError(f"{flag} {value!r}: expected {'more than ' if low == 0 else ''}{low:g} to {high:g}")
    runners = {
        "static": lambda: experiments.static_characteristic(amplitude_deg=args.amplitude_deg),
        "resonance": lambda: experiments.resonance_sweep(torque_amplitude_nm=args.torque_nm),
        "drop": lambda: experiments.drop_test(theta0_deg=args.theta0_deg),
        "loops": lambda: experiments.hysteresis_loops(amplitude_deg=args.amplitude_deg),
    }
    figure = None
    if not args.no_plot:  # checked before the experiment runs: a refusal costs nothing
        from rig.outputs import check_new_files

        (figure,) = check_new_files(args.out_dir, [f"{args.name}.png"], force=args.force, what="figure")
    result = runners[args.name]()
    summary = result.summary()
    if figure is not None:
        path = figures.plot(args.name, result, figure)
        summary["figure"] = str(path)
    if args.json:
        print(json.dumps(summary))
    else:
        print(experiment_text.render(summary))
    return 0
