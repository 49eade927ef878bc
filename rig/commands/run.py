"""``rig run``: the fixed-rate loop on a backend, with a current schedule."""

from __future__ import annotations

import argparse
import json
import math
import sys
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from sas_rig.models.names import COMPENSATORS
from sas_rig.rig.backends.options import SimOptions
from sas_rig.rig.backends.registry import REGISTRY, SIM, Registry, RegistryError
from sas_rig.rig.options import add_option_arguments, options_from_args

HELP = f"run the control loop on a backend ({', '.join(REGISTRY)}) with a current schedule"
EXAMPLES = """examples:
  rig run --backend sim                          # drop from 5 deg, 0 A then 1 A from t = 1 s, virtual time
  rig run --backend sim --clock wall --duration 10 --schedule "prbs:0,1,0.05"
  rig run --backend serial --emulate             # the serial protocol against an emulated rig on a pty
  rig run --backend can --emulate --json
  rig run --backend serial --port /dev/ttyACM0 --schedule "step:0@0,0.5@2" --duration 5
  rig run --backend serial --emulate --schedule file:logs/20261213T101500Z_sim_run.mcap   # replay a run's current
  rig run --controller skyhook --torque drum:10,1.66 --theta0-deg 0 --duration 20
  rig run --controller damping:3 --compensator dahl --plant dahl --torque drum:6,1.66
  rig run --controller scheduled --torque drum:2,2.0 --theta0-deg 0 --duration 20
"""

DEFAULT_SCHEDULE = "step:0@0,1@1"


#: Fields of the sim options that act on every run, not only the simulated rig's: the plant is also the
#: compensator's default (--compensator-plant).
RUN_WIDE_SIM_FIELDS = ("plant",)


def add_arguments(p: argparse.ArgumentParser, registry: Registry = REGISTRY) -> None:
    """``rig run``'s flags; the backends' (and the lists in the help) come from ``registry``."""
    from sas_rig.rig.config_file import tables

    emulated = [registry[name] for name in registry.emulated()]
    p.add_argument("--backend", choices=list(registry), default=SIM,
                   help=f"what to drive (default {SIM}): " + "; ".join(f"{e.name}: {e.summary}"
                                                                      for e in registry.values()))
    p.add_argument("--duration", type=float, default=None, help="run length [s] (default 4)")
    p.add_argument("--rate", type=float, default=None, help="loop rate [Hz], 100 to 2000 (default 1000)")
    p.add_argument("--schedule", default=None,
                   help=f"current schedule, e.g. const:0.5, step:0@0,1@2, prbs:0,1,0.05, ident (the standard "
                        f"identification experiment, one log per test), or file:PATH, a recorded current played "
                        f"back: a run log's commanded current or a table's t [s] and current [A] columns "
                        f"(file:PATH,t=COL:ms,current=COL:mA to map them), times from its first row, each row "
                        f"held until the next, 0 A after the last; beyond --i-max-a clamped as const: is "
                        f"(default {DEFAULT_SCHEDULE})")
    p.add_argument("--controller", default="schedule",
                   help="schedule (open loop, --schedule), skyhook[:I_HIGH[,I_LOW]] (on-off), damping:C "
                        "(continuous damping c omega through --compensator), restoring[:I_HIGH[,I_LOW]] or "
                        "scheduled[:I_HIGH[,I_LOW]] (model-based: see rig experiment controllers)")
    p.add_argument("--compensator", choices=COMPENSATORS, default="bouc-wen",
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
                   help=f"{'/'.join(e.name for e in emulated)}: start a rig emulator in this process "
                        f"({', or '.join(e.emulator.where for e in emulated)}) driven by the sim options")
    p.add_argument("--faults", default=None, help="with --emulate: faults to inject, e.g. drop=0.01,corrupt=0.01,"
                                                   "stall=2:0.5,disconnect=3,stuck=1,repeat=2")
    p.add_argument("--config", type=Path, default=None,
                   help=f"TOML file with {', '.join(f'[{t}]' for t in tables(registry))} tables; flags override it")
    p.add_argument("--json", action="store_true", help="print the summary (with the log's path) as one JSON object")
    p.add_argument("--view", nargs="?", const="spawn", default=None, metavar="MODE",
                   help="live view in Rerun: spawn[=HOST:PORT] (default: open a viewer listening on 127.0.0.1), "
                        "connect[=URL] (a running viewer) or save=FILE.rrd (no window)")
    p.add_argument("--view-bind-any", action="store_true", help="allow --view spawn=HOST:PORT off loopback")
    p.add_argument("--force", action="store_true", help="replace an existing --view save=FILE.rrd")
    p.add_argument("--name", default="run", help="name in the log file's name (default run)")
    p.add_argument("--log-dir", type=Path, default=Path("logs"), help="folder of the run logs (default logs)")
    p.add_argument("--realtime", choices=("auto", "on", "off"), default="auto",
                   help="SCHED_FIFO, locked memory and a frozen gc for the loop; auto: on with the wall clock")
    own = set(p._option_string_actions)  # rig run's own flags: no backend option may take one
    for e in registry.values():
        for field in e.fields():
            flag = "--" + field.replace("_", "-")
            if flag in own:
                raise RegistryError(f"backend {e.name!r}: option {field} would be the flag {flag}, which is rig "
                                    f"run's own; rename the option")
        add_option_arguments(p, e.options, f"{e.name} backend options" if e.name != SIM else
                             f"{SIM} backend options (also the emulated rig's)")


@dataclass(frozen=True)
class RunSettings:
    """The ``[run]`` table of a config file (and ``--duration``, ``--rate``, ``--schedule``, ``--clock``)."""

    duration: float = 4.0
    rate: float = 1000.0
    schedule: str = DEFAULT_SCHEDULE
    clock: str | None = None

    def __post_init__(self):
        from sas_rig.rig.options import finite_in, require

        require(finite_in(self.duration, 0.0, 24 * 3600) and self.duration > 0, "duration", self.duration,
                "more than 0 and at most 86400 s")
        require(finite_in(self.rate, 100.0, 2000.0), "rate", self.rate, "100 to 2000 Hz")
        require(self.schedule.strip() != "", "schedule", self.schedule, "a schedule such as const:0.5 or ident")
        require(self.clock in (None, "wall", "virtual"), "clock", self.clock, "wall or virtual")


def _check_flags_apply(args, registry: Registry = REGISTRY) -> None:
    """Flags that cannot act on this run are errors, not silently ignored: a backend option belongs to the
    backends whose options declare it (the registry says which), the sim options also to an emulated rig."""
    from sas_rig.control.errors import ConfigError

    entry = registry[args.backend]
    given = sorted({f for e in registry.values() for f in e.fields() if getattr(args, f"opt.{f}", None) is not None},
                   key=lambda f: f.replace("_", "-"))
    sim_fields = registry[SIM].fields()
    for field in given:
        flag = "--" + field.replace("_", "-")
        if field in entry.fields() or field in RUN_WIDE_SIM_FIELDS:
            continue
        if field in sim_fields:
            if args.emulate:
                continue
            raise ConfigError(f"{flag} sets the simulated rig; a real rig ({entry.name}, no --emulate) has its own")
        raise ConfigError(f"{flag} is a {' and '.join(registry.owners(field))} backend option; this run uses "
                          f"--backend {entry.name}")
    if args.emulate and entry.emulator is not None:
        for field in entry.emulator.fills:
            if field in given:
                raise ConfigError(f"--{field.replace('_', '-')} with --emulate: the emulator makes its own {field}")
    if args.faults is not None and not args.emulate:
        raise ConfigError("--faults needs --emulate: faults are injected by the emulated rig, not a real one")


def _settings(args, cfg: dict) -> RunSettings:
    from sas_rig.rig.options import _construct, typed_values

    table = typed_values(RunSettings, cfg.get("run", {}), "config [run]")
    flags = {key for key in ("duration", "rate", "schedule", "clock") if getattr(args, key) is not None}
    table.update({key: getattr(args, key) for key in flags})
    return _construct(RunSettings, table, "config [run]", flags=flags)


def _check_tables(cfg: dict, registry: Registry = REGISTRY) -> None:
    """Every table of the config file is checked (keys, types, ranges), also those this run does not use:
    a typo in the [can] table must not wait for the day the CAN backend is used."""
    from sas_rig.control.supervisor import SafetyLimits
    from sas_rig.rig.emulator.bridge import EmulatorOptions
    from sas_rig.rig.options import options_from_mapping

    backends = ((name, e.options) for name, e in registry.items())
    for name, cls in (*backends, ("safety", SafetyLimits), ("emulator", EmulatorOptions)):
        if name in cfg:
            options_from_mapping(cls, cfg[name], f"config [{name}]")


def resolve(args: argparse.Namespace, registry: Registry = REGISTRY):
    """The run that ``args`` (and its config file) ask for, every option checked, nothing started yet; the
    backends are ``registry``'s (pass the same one to :func:`sas_rig.rig.session.run_session`)."""
    from sas_rig.control.errors import ConfigError
    from sas_rig.control.supervisor import SafetyLimits
    from sas_rig.rig.config_file import load_config
    from sas_rig.rig.controllers import build_controller
    from sas_rig.rig.emulator.bridge import EmulatorOptions
    from sas_rig.rig.options import options_from_mapping, typed_values
    from sas_rig.rig.session import RunRequest

    cfg = load_config(args.config, registry)
    _check_tables(cfg, registry)
    _check_flags_apply(args, registry)
    settings = _settings(args, cfg)
    backend_name = args.backend
    sim = options_from_args(SimOptions, args, cfg.get("sim"), "config [sim]")
    options = sim if backend_name == SIM else options_from_args(registry[backend_name].options, args,
                                                                cfg.get(backend_name), f"config [{backend_name}]")
    emu_table = typed_values(EmulatorOptions, cfg.get("emulator", {}), "config [emulator]")
    if args.faults is not None:
        emu_table["faults"] = args.faults
    emu = options_from_mapping(EmulatorOptions, emu_table, "emulator options")
    if emu.faults and not args.emulate:
        raise ConfigError("config [emulator] faults needs --emulate: faults are injected by the emulated rig")
    clock_name = settings.clock or ("virtual" if backend_name == "sim" else "wall")
    if clock_name == "virtual" and backend_name != "sim" and not args.emulate:
        raise ConfigError("--clock virtual needs the sim backend or --emulate: a real rig runs in real time")
    if args.emulate and registry[backend_name].emulator is None:
        raise ConfigError(f"--emulate goes with --backend {' or '.join(registry.emulated())}")
    safety_table = typed_values(SafetyLimits, cfg.get("safety", {}), "config [safety]")
    if args.i_max_a is not None:
        safety_table["i_max_a"] = args.i_max_a
    if args.theta_limit_deg is not None:  # checked in the flag's own unit: a user who typed degrees reads degrees
        from sas_rig.rig.options import finite_in, require_flag

        require_flag("--theta-limit-deg", args.theta_limit_deg, lambda v: finite_in(v, 0.0, 180.0) and v > 0,
                     "more than 0 and at most 180 deg (the arm's angle either side of rest)")
        safety_table["theta_limit_rad"] = math.radians(args.theta_limit_deg)
    limits = options_from_mapping(SafetyLimits, safety_table, "safety limits (--i-max-a, --theta-limit-deg, "
                                                              "config [safety])")
    view = None
    if args.view is not None:
        from sas_rig.rig.viewing.viewer import check_view, parse_view

        target = parse_view(args.view)
        check_view(target, force=args.force, bind_any=args.view_bind_any)  # before the run: fail now, not later
        view = target.mode
    elif args.force:
        raise ConfigError("--force replaces an existing --view save=FILE.rrd; there is none (a log is never "
                          "replaced)")
    if backend_name == "sim" or args.emulate:
        sim.rig_config(1.0 / settings.rate)  # the plant file and the torque profile, checked before the run
    rt = {"auto": clock_name == "wall", "on": True, "off": False}[args.realtime]
    ident = settings.schedule == "ident"  # the standard experiment: each test brings its own schedule
    from sas_rig.rig.schedule_files import resolve_schedule

    schedule = "const:0" if ident else resolve_schedule(settings.schedule)  # file: comes read from its file
    controller, controller_spec = build_controller(
        args.controller, schedule=schedule, compensator=args.compensator,
        compensator_plant=args.compensator_plant or sim.plant, i_max_a=limits.i_max_a, period_s=1.0 / settings.rate)
    req = RunRequest(
        backend=backend_name, options=options, sim_options=sim, controller=controller,
        controller_spec=controller_spec, limits=limits, duration_s=settings.duration,
        rate_hz=settings.rate, clock=clock_name, realtime=rt, name=args.name, log_dir=args.log_dir,
        emulate=args.emulate, faults=emu.faults, view=view, watchdog_s=emu.watchdog_ms * 1e-3)
    from sas_rig.rig.log_naming import _check_name

    _check_name(args.name)
    return req, ident


def run(args: argparse.Namespace) -> int:
    from sas_rig.control.signals import StopSignals
    from sas_rig.rig.session import run_session

    # the models' imports and the backend's start take seconds before the first tick: the line says so
    what = f"{args.backend} backend" + (" and emulator" if args.emulate else "")
    # from the first tick a Ctrl-C or SIGTERM stops the run; any more are held until the summary is out
    with StopSignals() as signals:
        with run_progress(args, starting=f"rig run: loading models, starting the {what}") as progress:
            req, ident = resolve(args)
            if not ident:
                outcome = run_session(req, on_row=progress, signals=signals)
        if ident:
            return _run_ident(req, args)
        try:
            _report(req, args, outcome)
        except Exception as exc:  # a bug in the summary must not hide the run's log and exit code
            import os

            if os.environ.get("RIG_TRACEBACK"):
                raise
            print(f"rig run: internal error in the summary: {type(exc).__name__}: {exc} (set RIG_TRACEBACK=1 to "
                  f"see where); the run ended {outcome.result.reason.name.lower()}, log: {outcome.log}",
                  file=sys.stderr)
        if signals.received:  # told to stop: nothing may change the exit code on the way out
            signals.release(ignore=True)
        return outcome.exit_code


def _report(req, args, outcome) -> None:
    """The run's summary (text or JSON) and, for a run that did not simply complete, one line on stderr."""
    backend_name, clock_name, controller_spec = req.backend, req.clock, req.controller_spec
    result = outcome.result
    summary = {
        "backend": backend_name + (" (emulated)" if args.emulate else ""),
        "clock": clock_name,
        "rate_hz": req.rate_hz,
        "controller": controller_spec,
        "stop_reason": result.reason.name.lower(),
        "detail": result.detail,
        "exit_code": outcome.exit_code,
        "ticks": result.ticks,
        "duration_s": round(result.duration_s, 6),
        "clamped_ticks": result.clamped,
        "i_max_a": req.limits.i_max_a,
        "timing": result.timing.to_dict(),
        "realtime": outcome.realtime.to_dict(),
        "link": outcome.link,
        "log": str(outcome.log) if outcome.log else None,  # None: lost (deleted during the run)
        "log_problem": outcome.log_problem,
        "log_lost_rows": outcome.log_lost_rows,
        "log_lost_ms": outcome.log_lost_ms,
        "view": args.view,
        "view_problem": outcome.view_problem,
        "rows_not_viewed": outcome.rows_not_viewed,
        "signals_held": list(outcome.signals_held),
        **outcome.stats,  # RMS angle and mean current, kept by the recorder as the rows went by
    }
    if args.json:
        print(json.dumps(summary))
    else:
        _print_summary(summary)
    _print_ending(result, outcome.log_problem)


class RunProgress:
    """The progress line of a run, once a second on a terminal: the run's time, the arm angle, the
    commanded current and the worst lateness since the last line. Called with every row, in the loop's
    thread: it only compares, and formats once a second; the line is written by a background thread, so a
    terminal that stops reading never holds up the loop."""

    def __init__(self, line):
        self.line = line
        self.worst_s = 0.0
        self.first = True  # the first row's line replaces the start-up line at once, not a second later

    def __call__(self, row) -> None:
        if row.lateness_s > self.worst_s:  # NaN (the closing row) compares False
            self.worst_s = row.lateness_s
        if (self.first or self.line.due()) and math.isfinite(row.theta_rad):
            self.line.say(f"rig run {row.t_s:6.1f} s  angle {math.degrees(row.theta_rad):+7.3f} deg  current "
                          f"{row.current_cmd_a:5.3f} A  late max {self.worst_s * 1e3:.2f} ms", now=self.first)
            self.worst_s = 0.0
            self.first = False


@contextmanager
def run_progress(args, starting: str | None = None):
    """The row callback that shows a run's progress (None when there is nothing to show: not a terminal,
    or --json); ``starting`` is shown until the first row's line; the line is cleared on the way out."""
    from sas_rig.rig.progress import ProgressLine

    with ProgressLine(not args.json, every_s=1.0, background=True) as line:
        if starting and line.say:
            line.say(starting)
        yield RunProgress(line) if line.enabled else None


def _print_ending(result, log_problem: str | None) -> None:
    """One line on stderr for a run that did not simply complete."""
    from sas_rig.control.supervisor import StopReason

    if result.reason is StopReason.LOG_FAILED and log_problem:
        print(f"rig run: stopped at 0 A: the run log failed: {log_problem}", file=sys.stderr)
    elif result.exit_code:
        more = f"; the run log failed: {log_problem}" if log_problem else ""
        print(f"rig run: stopped at 0 A: {result.detail}{more}", file=sys.stderr)
    elif log_problem:
        print(f"rig run: the run log failed: {log_problem}", file=sys.stderr)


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

    from sas_rig.control.errors import ConfigError
    from sas_rig.control.schedules import ScheduleController
    from sas_rig.models.experiments.ident import standard_experiment
    from sas_rig.rig.session import run_session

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
        with run_progress(args) as progress:
            out = run_session(r, on_row=progress)
        results.append({"test": spec.name, "held_out": spec.held_out, "log": None if out.log is None else str(out.log),
                        "stop_reason": out.result.reason.name.lower(), "ticks": out.result.ticks,
                        "exit_code": out.exit_code, "detail": out.result.detail, "log_problem": out.log_problem})
        if out.exit_code:
            break
    if args.json:
        print(json.dumps({"experiment": "ident", "runs": results}))
    else:
        print(f"rig run: standard identification experiment, {len(results)} tests")
        for x in results:
            where = x["log"] if x["log"] is not None else f"log LOST: {x['log_problem']}"
            print(f"  {x['test']:28s} {'held out' if x['held_out'] else 'training':9s} {x['stop_reason']:10s} {where}")
        logged = [x["log"] for x in results if x["log"] is not None]
        if logged:
            print(f"  next: rig diagnose {Path(logged[0]).parent}/*{args.name}-*.mcap")
    last = results[-1]
    if last["exit_code"]:
        more = f"; the run log failed: {last['log_problem']}" if last["log_problem"] else ""
        print(f"rig run: test {last['test']} stopped at 0 A: {last['detail']}{more}; the experiment stopped there",
              file=sys.stderr)
    return last["exit_code"]


def _print_summary(s: dict) -> None:
    t = s["timing"]
    print(f"rig run: {s['backend']} backend, {s['clock']} clock, {s['rate_hz']:g} Hz, {s['controller']}")
    ended = s["stop_reason"] if s["detail"] == "completed" else f"{s['stop_reason']} ({s['detail']})"
    print(f"  {s['ticks']} ticks, {s['duration_s']:.3f} s, ended: {ended}")
    if "rms_angle_deg" in s:
        print(f"  RMS arm angle {s['rms_angle_deg']:.4f} deg, mean current {s['mean_current_a']:.3f} A")
    if s["clock"] == "virtual":  # its time only moves tick by tick: every figure would read 0
        print("  timing: none to measure in virtual time (no lateness, no compute time); --clock wall measures it")
    else:
        print(f"  lateness p50 {t['lateness_p50_us']:.1f} us, p99 {t['lateness_p99_us']:.1f} us, "
              f"max {t['lateness_max_us']:.1f} us; compute p99 {t['compute_p99_us']:.1f} us")
    held = f" (commands outside 0 to {s['i_max_a']:g} A, the --i-max-a limit, held to it)" if s["clamped_ticks"] else ""
    print(f"  overruns {t['overruns']}, missed deadlines {t['missed_deadlines']}, clamped ticks {s['clamped_ticks']}"
          + held)
    if t.get("phase_locked"):
        ages = (f"sample age p50 {_us(t['sample_age_p50_us'])}, p99 {_us(t['sample_age_p99_us'])} when the loop had "
                f"them" if t["sample_age_p50_us"] is not None else "no sample age measured (too few samples)")
        print(f"  phase-locked to the bridge's samples: {ages}; deadlines moved {_us(t['phase_offset_us'])}")
    rt = s["realtime"]
    if rt["requested"]:
        got = [k for k in ("sched_fifo", "memory_locked", "gc_frozen") if rt[k]]
        print(f"  real time: {', '.join(got) or 'nothing applied'}" + "".join(f"; {n}" for n in rt["notes"]))
    else:
        print("  real time: off (virtual clock)" if s["clock"] == "virtual" else "  real time: off")
    link = s["link"]
    if link:
        faults = ", ".join(f"{name} x{n}" for name, n in link.get("faults", {}).items()) or "none"
        print(f"  link: {link['frames_rejected']} frames rejected, {link['sequence_gaps']} sequence gaps "
              f"({link['samples_lost']} samples lost), {link['samples_skipped']} samples skipped, "
              f"{link['samples_repeated']} repeated, {link['watchdog_trips']} watchdog trips; faults: {faults}")
        emu = link.get("emulator")
        if emu:
            at_zero = emu.get("watchdog_trips_at_0_a") or 0
            idle = (f" ({at_zero} with the output already at 0 A, as when the host falls silent after its last "
                    f"command)" if at_zero else "")
            print(f"  emulated bridge: {emu.get('host_messages')} host messages, {emu.get('watchdog_trips')} "
                  f"watchdog trips{idle}, last command {emu.get('last_command_a')} A")
    if s["view"]:
        if s["view_problem"]:
            print(f"  view: WARNING: {s['view_problem']}")
        elif s["rows_not_viewed"]:
            print(f"  view: {s['rows_not_viewed']} rows not shown (the viewer was too slow)")
    if s.get("signals_held"):
        names = ", ".join(f"{n} x{s['signals_held'].count(n)}" for n in dict.fromkeys(s["signals_held"]))
        print(f"  held while stopping: {names} (the run was already stopping; its stop reason stands)")
    if s["log"] is None:
        print(f"  log: LOST: {s['log_problem']}")
    else:
        print(f"  log: {s['log']}" + (f" (FAILED: {s['log_problem']})" if s["log_problem"] else ""))


def _us(x) -> str:
    """A time in microseconds for the summary; None (not measured: a run too short to tell) says so."""
    return "unknown" if x is None else f"{x:.0f} us"
