"""``rig run``: the fixed-rate loop on a backend, with a current schedule."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

from rig.backends.can import CanOptions
from rig.backends.serial import SerialOptions
from rig.backends.sim import SimOptions
from rig.options import add_option_arguments, options_from_args

NAME = "run"
HELP = "run the control loop on a backend (sim, serial, can) with a current schedule"
EXAMPLES = """examples:
  rig run --backend sim                          # drop from 5 deg, 0 A then 1 A from t = 1 s, virtual time
  rig run --backend sim --clock wall --duration 10 --schedule "prbs:0,1,0.05"
  rig run --backend serial --emulate             # the serial protocol against an emulated rig on a pty
  rig run --backend can --emulate --json
  rig run --backend serial --port /dev/ttyACM0 --schedule "step:0@0,0.5@2" --duration 5
  rig run --controller skyhook --torque drum:10,1.66 --theta0-deg 0 --duration 20
  rig run --controller damping:3 --compensator dahl --plant dahl --torque drum:6,1.66
"""

DEFAULT_SCHEDULE = "step:0@0,1@1"
OPTION_CLASSES = {"sim": SimOptions, "serial": SerialOptions, "can": CanOptions}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--backend", choices=sorted(OPTION_CLASSES), default="sim", help="what to drive (default sim)")
    p.add_argument("--duration", type=float, default=None, help="run length [s] (default 4)")
    p.add_argument("--rate", type=float, default=None, help="loop rate [Hz], 100 to 2000 (default 1000)")
    p.add_argument("--schedule", default=None,
                   help=f"current schedule, e.g. const:0.5, step:0@0,1@2, prbs:0,1,0.05, or ident (the standard "
                        f"identification experiment, one log per test) (default {DEFAULT_SCHEDULE})")
    p.add_argument("--controller", default="schedule",
                   help="schedule (open loop, --schedule), skyhook[:I_HIGH[,I_LOW]] (on-off), or damping:C "
                        "(continuous damping c omega through --compensator)")
    p.add_argument("--compensator", choices=("bouc-wen", "dahl", "static"), default="bouc-wen",
                   help="inverse of the damper for torque-requesting laws (default bouc-wen)")
    p.add_argument("--compensator-plant", default=None,
                   help="damper parameters of the compensator: a plant preset (default: the sim plant)")
    p.add_argument("--clock", choices=("wall", "virtual"), default=None,
                   help="wall: real time; virtual: as fast as possible, deterministic (sim or --emulate only). "
                        "Default: virtual for sim, wall otherwise")
    p.add_argument("--i-max-a", type=float, default=None, help="current limit of the supervisor [A] (default 1)")
    p.add_argument("--theta-limit-deg", type=float, default=None,
                   help="stop at 0 A beyond this arm angle [deg] (default 15)")
    p.add_argument("--emulate", action="store_true",
                   help="serial/can: start a rig emulator in this process (a pty, or a bus on --channel) "
                        "driven by the sim options")
    p.add_argument("--faults", default="", help="with --emulate: faults to inject, e.g. drop=0.01,corrupt=0.01,"
                                                 "stall=2:0.5,disconnect=3,stuck=1")
    p.add_argument("--config", type=Path, default=None, help="TOML file with [run], [safety], [sim], [serial], "
                                                            "[can] tables; flags override it")
    p.add_argument("--json", action="store_true", help="print the summary (with the log's path) as one JSON object")
    p.add_argument("--view", nargs="?", const="spawn", default=None, metavar="MODE",
                   help="live view in Rerun: spawn (default: open a viewer), connect[=URL] (a running viewer) "
                        "or save=FILE.rrd (no window)")
    p.add_argument("--name", default="run", help="name in the log file's name (default run)")
    p.add_argument("--log-dir", type=Path, default=Path("logs"), help="folder of the run logs (default logs)")
    p.add_argument("--realtime", choices=("auto", "on", "off"), default="auto",
                   help="SCHED_FIFO, locked memory and a frozen gc for the loop; auto: on with the wall clock")
    for name, cls in OPTION_CLASSES.items():
        add_option_arguments(p, cls, f"{name} backend options" if name != "sim" else
                             "sim backend options (also the emulated rig's)")


def _run_settings(args, cfg: dict) -> dict:
    from control.errors import ConfigError

    table = dict(cfg.get("run", {}))
    known = {"duration", "rate", "schedule", "clock"}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ConfigError(f"config [run]: unknown key {unknown[0]!r}; expected {', '.join(sorted(known))}")
    out = {
        "duration": args.duration if args.duration is not None else table.get("duration", 4.0),
        "rate": args.rate if args.rate is not None else table.get("rate", 1000.0),
        "schedule": args.schedule or table.get("schedule", DEFAULT_SCHEDULE),
        "clock": args.clock or table.get("clock"),
    }
    if not (isinstance(out["duration"], (int, float)) and 0 < out["duration"] <= 24 * 3600):
        raise ConfigError(f"--duration {out['duration']!r}: expected (0, 86400] s")
    if not (isinstance(out["rate"], (int, float)) and 100 <= out["rate"] <= 2000):
        raise ConfigError(f"--rate {out['rate']!r}: expected 100 to 2000 Hz")
    return out


def run(args: argparse.Namespace) -> int:
    from control.errors import ConfigError
    from control.supervisor import SafetyLimits
    from rig.controllers import build_controller
    from rig.config_file import load_config
    from rig.options import options_from_mapping
    from rig.session import RunRequest, run_session

    cfg = load_config(args.config)
    settings = _run_settings(args, cfg)
    backend_name = args.backend
    sim = options_from_args(SimOptions, args, cfg.get("sim"))
    options = sim if backend_name == "sim" else options_from_args(OPTION_CLASSES[backend_name], args,
                                                                  cfg.get(backend_name))
    clock_name = settings["clock"] or ("virtual" if backend_name == "sim" else "wall")
    if clock_name == "virtual" and backend_name != "sim" and not args.emulate:
        raise ConfigError("--clock virtual needs the sim backend or --emulate: a real rig runs in real time")
    if args.emulate and backend_name == "sim":
        raise ConfigError("--emulate goes with --backend serial or can")
    safety_table = dict(cfg.get("safety", {}))
    if args.i_max_a is not None:
        safety_table["i_max_a"] = args.i_max_a
    if args.theta_limit_deg is not None:
        safety_table["theta_limit_rad"] = math.radians(args.theta_limit_deg)
    limits = options_from_mapping(SafetyLimits, safety_table, "safety limits")
    rt = {"auto": clock_name == "wall", "on": True, "off": False}[args.realtime]
    ident = settings["schedule"] == "ident"  # the standard experiment: each test brings its own schedule
    controller, controller_spec = build_controller(
        args.controller, schedule="const:0" if ident else settings["schedule"], compensator=args.compensator,
        compensator_plant=args.compensator_plant or sim.plant, i_max_a=limits.i_max_a)
    req = RunRequest(
        backend=backend_name, options=options, sim_options=sim, controller=controller,
        controller_spec=controller_spec, limits=limits, duration_s=settings["duration"],
        rate_hz=settings["rate"], clock=clock_name, realtime=rt, name=args.name, log_dir=args.log_dir,
        emulate=args.emulate, faults=args.faults, view=args.view)
    if ident:
        return _run_ident(req, args)
    outcome = run_session(req)
    result = outcome.result
    summary = {
        "backend": backend_name + (" (emulated)" if args.emulate else ""),
        "clock": clock_name,
        "rate_hz": settings["rate"],
        "controller": controller_spec,
        "stop_reason": result.reason.name.lower(),
        "detail": result.detail,
        "exit_code": result.exit_code,
        "ticks": result.ticks,
        "duration_s": round(result.duration_s, 6),
        "clamped_ticks": result.clamped,
        "timing": result.timing.to_dict(),
        "realtime": outcome.realtime.to_dict(),
        "log": str(outcome.log),
        "view": args.view,
        "rows_not_viewed": outcome.rows_not_viewed,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        _print_summary(summary)
    if result.exit_code:
        print(f"rig run: stopped at 0 A: {result.detail}", file=sys.stderr)
    return result.exit_code


class _SpecSchedule:
    """The current of one test of the standard experiment, as a schedule."""

    def __init__(self, spec):
        import numpy as np

        self.spec = spec
        self._np = np

    def __call__(self, t: float) -> float:
        return float(self.spec.current(self._np.array([t]))[0])


def _run_ident(req, args) -> int:
    """The standard identification experiment: one run and one log per test."""
    import dataclasses

    from control.errors import ConfigError
    from control.schedules import ScheduleController
    from models.experiments.ident import standard_experiment
    from rig.session import run_session

    if req.backend != "sim" and not req.emulate:
        if not sys.stdin.isatty():
            raise ConfigError("--schedule ident on a real rig needs a terminal: each test starts with the arm "
                              "held at its angle")
    results = []
    for spec in standard_experiment():
        if req.backend != "sim" and not req.emulate:
            input(f"press the arm to {spec.theta0_deg:g} deg, hold it, and press Enter to release ")
        sim = dataclasses.replace(req.sim_options, theta0_deg=spec.theta0_deg)
        r = dataclasses.replace(req, sim_options=sim, options=sim if req.backend == "sim" else req.options,
                                controller=ScheduleController(_SpecSchedule(spec)),
                                controller_spec=f"ident test {spec.name}", duration_s=spec.duration_s,
                                name=f"{args.name}-{spec.name}")
        out = run_session(r)
        results.append({"test": spec.name, "held_out": spec.held_out, "log": str(out.log),
                        "stop_reason": out.result.reason.name.lower(), "ticks": out.result.ticks})
        if out.result.exit_code:
            break
    if args.json:
        print(json.dumps({"experiment": "ident", "runs": results}))
    else:
        print(f"rig run: standard identification experiment, {len(results)} tests")
        for x in results:
            print(f"  {x['test']:28s} {'held out' if x['held_out'] else 'training':9s} {x['stop_reason']:10s} {x['log']}")
        print(f"  next: rig diagnose {Path(results[0]['log']).parent}/*{args.name}-*.mcap")
    return max((0,) + tuple(20 if x["stop_reason"] != "completed" else 0 for x in results))


def _print_summary(s: dict) -> None:
    t = s["timing"]
    print(f"rig run: {s['backend']} backend, {s['clock']} clock, {s['rate_hz']:g} Hz, {s['controller']}")
    ended = s["stop_reason"] if s["detail"] == "completed" else f"{s['stop_reason']} ({s['detail']})"
    print(f"  {s['ticks']} ticks, {s['duration_s']:.3f} s, ended: {ended}")
    print(f"  lateness p50 {t['lateness_p50_us']:.1f} us, p99 {t['lateness_p99_us']:.1f} us, "
          f"max {t['lateness_max_us']:.1f} us; compute p99 {t['compute_p99_us']:.1f} us")
    print(f"  overruns {t['overruns']}, missed deadlines {t['missed_deadlines']}, clamped ticks {s['clamped_ticks']}")
    rt = s["realtime"]
    if rt["requested"]:
        got = [k for k in ("sched_fifo", "memory_locked", "gc_frozen") if rt[k]]
        print(f"  real time: {', '.join(got) or 'nothing applied'}" + "".join(f"; {n}" for n in rt["notes"]))
    else:
        print("  real time: off (virtual clock)" if s["clock"] == "virtual" else "  real time: off")
    print(f"  log: {s['log']}")
