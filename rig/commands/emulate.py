"""``rig emulate``: an emulated rig bridge, driven by the simulated plant, for another program to drive."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from sas_rig.rig.backends.options import SimOptions
from sas_rig.rig.options import add_option_arguments, options_from_args, options_from_mapping

EMULATOR_PRIORITY = 40  # below the loop's SCHED_FIFO 50: on a shared core the host's loop goes first
HELP = "serve an emulated rig bridge on a pseudo-terminal (--serial) or a CAN channel (--can CHANNEL)"
EXAMPLES = """examples:
  rig emulate --serial                           # prints the pty path; in another terminal:
  rig run --backend serial --port /dev/pts/N     #   drive it
  rig emulate --serial --faults corrupt=0.01 --torque sine:2,1.66
  rig emulate --can can0 --interface socketcan   # on a real or virtual SocketCAN channel
  rig emulate --serial --json                    # first line {"port": "/dev/pts/N", ...}; last line its figures
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--serial", action="store_true", help="create a pseudo-terminal and print its path")
    where.add_argument("--can", metavar="CHANNEL", help="serve on this CAN channel")
    p.add_argument("--interface", default="socketcan", help="python-can interface for --can (default socketcan)")
    p.add_argument("--config", type=Path, default=None, help="TOML file with [sim] and [emulator] tables; flags "
                                                            "override it")
    p.add_argument("--rate", type=float, default=1000.0, help="the bridge's sample rate [Hz] (default 1000)")
    p.add_argument("--watchdog-ms", type=float, default=None,
                   help="drop to 0 A when no command or heartbeat came for this long (default 50 ms)")
    p.add_argument("--faults", default=None,
                   help="drop=F, corrupt=F, stall=T:D, disconnect=T, stuck=T, repeat=T, seed=N")
    p.add_argument("--run-for", type=float, default=None, help="stop after this many seconds (default: Ctrl-C)")
    p.add_argument("--realtime", action="store_true",
                   help=f"run the bridge's clock under SCHED_FIFO (priority {EMULATOR_PRIORITY}, below rig run's "
                        f"loop) where the OS permits, so that a busy machine does not hold its samples up")
    p.add_argument("--json", action="store_true",
                   help="for a script: the endpoint as one JSON object on the first stdout line, as soon as it "
                        "serves (port, or interface and channel), and the closing figures as one on the last, "
                        "when it stops (Ctrl-C, SIGTERM, --run-for); nothing else on stdout")
    p.add_argument("--stop-with-stdin", action="store_true", help=argparse.SUPPRESS)  # the host's lifeline
    p.add_argument("--stats-json", action="store_true", help=argparse.SUPPRESS)  # a last line for the host
    add_option_arguments(p, SimOptions, "emulated rig (sim options)")


def run(args: argparse.Namespace) -> int:
    from sas_rig.control.errors import ConfigError
    # imported before the bridge serves: an import holds the GIL the bridge's clock thread needs
    from sas_rig.control.loop import Terminated  # noqa: F401 - for _serve
    from sas_rig.rig.emulator.bridge import FaultInjection
    from sas_rig.rig.emulator.launch import start_can_emulator, start_serial_emulator

    from sas_rig.rig.emulator.bridge import EmulatorOptions
    from sas_rig.rig.options import finite_in

    if not finite_in(args.rate, 100, 2000):
        raise ConfigError(f"--rate {args.rate!r}: expected 100 to 2000 Hz")
    if args.run_for is not None and not (finite_in(args.run_for, 0, 1e7) and args.run_for > 0):
        raise ConfigError(f"--run-for {args.run_for!r}: expected a positive number of seconds")
    if args.serial and args.interface != "socketcan":
        raise ConfigError("--interface goes with --can CHANNEL, not --serial")
    if args.can is not None:
        from sas_rig.rig.backends.options import CanOptions

        options_from_mapping(CanOptions, {"interface": args.interface, "channel": args.can}, "--can")
    from sas_rig.rig.config_file import load_config
    from sas_rig.rig.options import typed_values

    cfg = load_config(args.config)
    period = 1.0 / args.rate
    sim = options_from_args(SimOptions, args, cfg.get("sim"), "config [sim]")
    table = typed_values(EmulatorOptions, cfg.get("emulator", {}), "config [emulator]")
    for key in ("faults", "watchdog_ms"):
        if getattr(args, key) is not None:
            table[key] = getattr(args, key)
    emu = options_from_mapping(EmulatorOptions, table, "emulator options")
    faults = FaultInjection.parse(emu.faults)
    watchdog = emu.watchdog_ms * 1e-3
    text = not args.json  # --json: stdout carries the two objects alone
    fifo = EMULATOR_PRIORITY if args.realtime else None
    if args.serial:
        path, runner = start_serial_emulator(sim, period, lockstep=False, faults=faults, watchdog_s=watchdog,
                                             fifo_priority=fifo)
        _freeze_heap()
        endpoint = {"transport": "serial", "port": path, "drive": f"rig run --backend serial --port {path}"}
        if text:
            print(f"rig emulate: serial rig bridge on {path}", flush=True)
            print(f"  drive it with: rig run --backend serial --port {path}", flush=True)
    else:
        if args.interface == "virtual":
            print("rig emulate: note: python-can's virtual interface only connects buses in one process; "
                  "use 'rig run --backend can --emulate' for it", file=sys.stderr)
        runner = start_can_emulator(sim, period, interface=args.interface, channel=args.can, lockstep=False,
                                    faults=faults, watchdog_s=watchdog, fifo_priority=fifo)
        _freeze_heap()
        endpoint = {"transport": "can", "interface": args.interface, "channel": args.can,
                    "drive": f"rig run --backend can --interface {args.interface} --channel {args.can}"}
        if text:
            print(f"rig emulate: CAN rig bridge on {args.interface}:{args.can}", flush=True)
    if args.json:
        print(json.dumps({"event": "ready", **endpoint, "rate_hz": args.rate, "pid": os.getpid()}), flush=True)
    stopped = _serve(runner, args)
    dev = runner.device
    if text:
        print(f"rig emulate: stopped after {dev.now_s:.2f} s of rig time, {runner.received} host messages, "
              f"{dev.trips} watchdog trips"
              + (f" ({dev.trips_at_0_a} with the output already at 0 A)" if dev.trips_at_0_a else "")
              + f", last command {dev.current_cmd_a:g} A", flush=True)
    else:
        error = None if runner.error is None else f"{type(runner.error).__name__}: {runner.error}"
        where = {k: v for k, v in endpoint.items() if k != "drive"}
        print(json.dumps({"event": "stopped", **where, "stopped_by": stopped, "rig_time_s": round(dev.now_s, 6),
                          **runner.stats, **_heap_figures(), "error": error}), flush=True)
    if args.stats_json:
        print(json.dumps({**runner.stats, **_heap_figures()}), flush=True)
    if runner.error is not None:
        print(f"rig emulate: error: {type(runner.error).__name__}: {runner.error}", file=sys.stderr)
        return 1
    return 0


def _freeze_heap() -> None:
    """This process is the bridge: a full collection of the heap the imports and the plant left (numba,
    scipy: ~10^5 objects) holds the GIL for 50 to 150 ms in whichever thread allocates, and the bridge's
    clock thread then sends nothing for that long (the host's 20 ms sensor timeout ended wall-clock runs).
    Frozen, that heap is never scanned again: collections see only what serving allocates. Done once the
    bridge is built and before the host is told where it is, so before any host talks to it."""
    import gc

    gc.collect()
    gc.freeze()


def _heap_figures() -> dict:
    """What a collection may still have to scan, against what it never will."""
    import gc

    return {"gc_frozen_objects": gc.get_freeze_count(), "gc_tracked_objects": len(gc.get_objects())}


def _serve(runner, args) -> str:
    """Serve until a reason to stop comes; returns it: "interrupt" (Ctrl-C), "terminate" (SIGTERM),
    "run_for", "host_gone" (stdin closed), "disconnected" (a fault's disconnect) or "error"."""
    from sas_rig.control.loop import Terminated

    t0 = time.monotonic()
    try:
        while True:
            if runner.error is not None:
                return "error"
            if runner.device.disconnected():
                return "disconnected"
            if args.run_for is not None and time.monotonic() - t0 >= args.run_for:
                return "run_for"
            if args.stop_with_stdin and _closed(sys.stdin):
                return "host_gone"  # the host is gone; the watchdog has dropped the output to 0 A
            time.sleep(0.05)
    except KeyboardInterrupt:
        return "interrupt"
    except Terminated:  # rig's SIGTERM handler: an orderly stop, as Ctrl-C is
        return "terminate"
    finally:
        runner.stop()


def _closed(stream) -> bool:
    """True once the other end of ``stream`` (a pipe) has closed: readable, and nothing to read."""
    import os
    import select

    try:
        if select.select([stream], [], [], 0)[0]:
            return os.read(stream.fileno(), 1) == b""
    except (OSError, ValueError):
        return True
    return False
