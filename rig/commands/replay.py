"""``rig replay LOG...``: play run logs into Rerun, side by side, optionally with the model re-simulated."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HELP = "replay MCAP run logs into Rerun (live viewer or .rrd), optionally re-simulated through the model"
EXAMPLES = """examples:
  rig replay logs/20261213T101500Z_sim_run.mcap                    # opens a viewer, recorded speed
  rig replay logs/a.mcap logs/b.mcap --speed max --save both.rrd   # side by side, no window
  rig replay logs/a.mcap --resimulate --plant dahl --speed 10     # measured against simulated
  rig replay logs/a.mcap --from 2 --to 3.5 --save part.rrd --json  # a window, the result as JSON
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    from rig.commands.renamed import add_renamed

    add_renamed(p, "--params", "--plant")
    p.add_argument("logs", nargs="+", type=Path, help="run logs (.mcap)")
    p.add_argument("--speed", default=None, help="playback speed factor, or max (all at once); default 1 into a "
                                                 "viewer, max with --save (a file need not wait)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--save", type=Path, default=None, help="write a .rrd file instead of opening a viewer")
    out.add_argument("--connect", default=None, metavar="URL", help="stream to a running viewer")
    p.add_argument("--resimulate", action="store_true",
                   help="re-run the logged current through the plant model and show the residual")
    p.add_argument("--plant", default=None, help="plant for --resimulate: a preset or a parameter file "
                                                   "(default: the log's own model)")
    p.add_argument("--force", action="store_true", help="replace an existing --save file (never one of the logs)")
    from rig.commands.window_args import add_window_arguments

    add_window_arguments(p)
    p.add_argument("--json", action="store_true", help="print the result as one JSON object (the last line)")


def run(args: argparse.Namespace) -> int:
    from control.errors import ConfigError
    from rig.commands.window_args import resimulated, window_of, windowed
    from rig.recording.reader import read_log

    window = window_of(args)
    if args.speed is None:
        args.speed = "max" if args.save else "1"
    if args.speed == "max":
        speed = None
    else:
        try:
            speed = float(args.speed)
        except ValueError:
            raise ConfigError(f"--speed {args.speed!r}: expected a positive number or max") from None
        if not speed > 0:
            raise ConfigError(f"--speed {args.speed!r}: expected a positive number or max")
    from rig.viewing.viewer import check_view, parse_view

    if args.save:
        from rig.outputs import check_new_file

        check_new_file(args.save, force=True, inputs=args.logs, what="--save file")  # never over a log it reads
        target = parse_view(f"save={args.save}", "--save")
    elif args.connect:
        target = parse_view(f"connect={args.connect}", "--connect")
    else:
        target = parse_view("spawn", "rig replay (no --save or --connect)")
    check_view(target, force=args.force, inputs=args.logs)  # before reading anything: fail fast
    say = sys.stderr if args.json else sys.stdout  # with --json, stdout's last line is the result
    whole = [read_log(p) for p in args.logs]
    logs = [windowed(log, window) for log in whole]
    for log in logs:
        if log.truncated:
            print(f"rig replay: {log.path} is truncated ({log.problem or 'no summary'}); replaying its "
                  f"{log.ticks} readable ticks", file=say)
    sims = {}
    if args.resimulate:
        for k, log in enumerate(whole):
            sims[k] = resimulated(log, window, args.plant)
            print(f"rig replay: {log.path.name}: measured against simulated angle, RMS residual "
                  f"{sims[k].rmse_deg:.4f} deg" + ("" if window.whole else f" ({window.label})"), file=say)
    from rig.viewing.rust_log import rerun_log_routed

    with rerun_log_routed():  # Rerun's own (coloured) log lines: through logging, not into our error line
        _play(args, logs, sims, target, speed)
    ticks = sum(log.ticks for log in logs)
    if args.json:
        print(json.dumps({
            "logs": [str(p) for p in args.logs], "ticks": ticks, "rows": sum(int(log.state["t_s"].size) for log in logs),
            "events": sum(len(log.events) for log in logs), "window": window.to_dict(), "target": target.kind,
            "saved": str(args.save) if args.save else None, "connect": args.connect,
            "speed": "max" if speed is None else speed, "truncated": [str(log.path) for log in logs if log.truncated],
            "resimulated": [{"log": str(log.path), "plant": args.plant, "residual_rmse_deg": sims[k].rmse_deg}
                            for k, log in enumerate(logs) if k in sims]}))
        return 0
    where = f"written to {args.save}" if args.save else "sent to the viewer"
    print(f"rig replay: {ticks} ticks from {len(logs)} log(s) ({window.label}) {where}")
    return 0


def _play(args, logs, sims, target, speed) -> None:
    """Send the logs to the recording (at ``speed`` times recorded speed; None: all at once) and flush it;
    the recording is closed on every way out, inside the caller's routing of Rerun's log."""
    from rig.viewing import dashboard

    multi = len(logs) > 1
    prefixes = [f"log{k}_{log.path.stem.split('_')[-1]}" if multi else "" for k, log in enumerate(logs)]
    from contextlib import nullcontext

    from rig.outputs import written_new_file

    # a .rrd is written to a temporary file and put in place whole when the recording is closed (rig.outputs)
    saving = written_new_file(target.path, what="--save file") if target.kind == "save" else nullcontext(None)
    with saving as tmp:
        rec = dashboard.open_recording(target.mode, application="sas_rig_replay", save_to=tmp)
        try:
            _send(args, logs, {prefixes[k]: sim for k, sim in sims.items()}, prefixes, rec, speed, target)
        finally:
            try:
                rec.disconnect()  # here, not at exit: its complaints about a dead viewer go through logging too
            except Exception:  # noqa: BLE001 - the failure, if any, was reported by the flush
                pass


def _send(args, logs, sims, prefixes, rec, speed, target) -> None:
    import numpy as np

    from rig.viewing import dashboard

    multi = len(logs) > 1
    rec.send_blueprint(dashboard.blueprint([p for p in prefixes]) if multi else dashboard.blueprint())
    for log, prefix in zip(logs, prefixes):
        dashboard.log_static(rec, prefix, label=prefix)

    # Play in slices of 50 ms of log time, from the window's first row; at --speed max everything goes at once.
    t_end = max(float(log.state["t_s"][-1]) if log.ticks else 0.0 for log in logs)
    t_start = min((float(log.state["t_s"][0]) for log in logs if log.ticks), default=0.0)
    step = t_end - t_start + 1.0 if speed is None else 0.05
    t0_wall = time.monotonic()
    sent_events = [0] * len(logs)
    t = t_start
    while t <= t_end:
        for k, (log, prefix) in enumerate(zip(logs, prefixes)):
            ts = log.state["t_s"]
            sl = (ts >= t) & (ts < t + step)
            if sl.any():
                cols = {name: col[sl] for name, col in log.state.items()}
                dashboard.send_rows(rec, cols, prefix)
                if prefix in sims:
                    sim = sims[prefix]
                    base = f"{prefix}/" if prefix else ""
                    for entity, values in (("angle/simulated_deg", sim.theta_sim_rad[sl]),
                                           ("residual/theta_deg", sim.residual_rad[sl])):
                        ok = np.isfinite(values)  # the closing row has no measured angle
                        if ok.any():
                            rec.send_columns(f"{base}{entity}", indexes=[dashboard.time_column(ts[sl][ok])],
                                             columns=dashboard.rr.Scalars.columns(scalars=np.degrees(values[ok])))
            while sent_events[k] < len(log.events) and log.events[sent_events[k]]["t_s"] < t + step:
                ev = log.events[sent_events[k]]
                dashboard.send_event(rec, ev["t_s"], ev["kind"], ev["detail"], prefix)
                sent_events[k] += 1
        t += step
        if speed is not None:
            wait = t0_wall + (t - t_start) / speed - time.monotonic()
            if wait > 0:
                time.sleep(wait)
    try:
        rec.flush()
    except Exception as exc:  # noqa: BLE001 - rerun raises RuntimeError when the viewer is gone
        from rig.errors import StorageError, ViewerError

        why = str(exc).splitlines()[0] if str(exc) else repr(exc)
        if target.kind == "save":
            raise StorageError(f"cannot write {str(args.save)!r}: {why}") from None
        raise ViewerError(f"the viewer did not take the replay ({why})") from None
