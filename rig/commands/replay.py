"""``rig replay LOG...``: play run logs into Rerun, side by side, optionally with the model re-simulated."""

from __future__ import annotations

import contextlib

import argparse
import json
import math
import sys
import time
from pathlib import Path

HELP = "replay MCAP run logs into Rerun (live viewer or .rrd), optionally re-simulated through the model"
EXAMPLES = """examples:
  rig replay logs/20261213T101500Z_sim_run.mcap                    # opens a viewer, recorded speed
  rig replay logs/a.mcap logs/b.mcap --speed max -o both.rrd   # side by side, no window
  rig replay logs/a.mcap --resimulate --plant dahl --speed 10     # measured against simulated
  rig replay logs/a.mcap --from 2 --to 3.5 -o part.rrd --json  # a window, the result as JSON
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    from sas_rig.rig.arguments.renamed import add_renamed

    add_renamed(p, "--params", "--plant")
    add_renamed(p, "--save", "-o", " (an output file is -o in every command)")
    p.add_argument("logs", nargs="+", type=Path, help="run logs (.mcap)")
    p.add_argument("--speed", default=None, help="playback speed factor, or max (all at once); default 1 into a "
                                                 "viewer, max with -o (a file need not wait)")
    out = p.add_mutually_exclusive_group()
    out.add_argument("-o", "--output", dest="save", type=Path, default=None, metavar="FILE.rrd",
                     help="write a .rrd file instead of opening a viewer")
    out.add_argument("--connect", default=None, metavar="URL", help="stream to a running viewer")
    p.add_argument("--resimulate", action="store_true",
                   help="re-run the logged current through the plant model and show the residual")
    p.add_argument("--plant", default=None, help="plant for --resimulate: a preset or a parameter file "
                                                   "(default: the log's own model)")
    p.add_argument("--force", action="store_true", help="replace an existing -o file (never one of the logs)")
    from sas_rig.rig.arguments.window import add_window_arguments

    add_window_arguments(p)
    p.add_argument("--json", action="store_true", help="print the result as one JSON object (the last line)")


#: --speed bounds: slower than 1/1000 a replay of a second would take 17 minutes (and at 1e-300 the wait
#: overflowed); faster than a million times recorded speed is --speed max.
MIN_SPEED, MAX_SPEED = 1e-3, 1e6


def _speed(text: str) -> float | None:
    """The --speed factor (None: max, all at once); a ConfigError names the value and the range."""
    import math

    from sas_rig.control.errors import ConfigError

    if text == "max":
        return None
    try:
        speed = float(text) if "_" not in text else math.nan  # 0_5 is no factor anyone means
    except ValueError:
        speed = math.nan
    if not MIN_SPEED <= speed <= MAX_SPEED:
        raise ConfigError(f"--speed {text!r}: expected max or a factor from {MIN_SPEED:g} to {MAX_SPEED:g} "
                          f"(1 is recorded speed)")
    return speed


def run(args: argparse.Namespace) -> int:
    from sas_rig.rig.arguments.window import resimulated, window_of, windowed
    from sas_rig.rig.recording.reader import read_log

    window = window_of(args)
    if args.speed is None:
        args.speed = "max" if args.save else "1"
    speed = _speed(args.speed)
    from sas_rig.rig.viewing.viewer import check_view, parse_view

    if args.save:
        from sas_rig.rig.outputs import check_new_file

        check_new_file(args.save, force=True, inputs=args.logs, what="-o file")  # never over a log it reads
        target = parse_view(f"save={args.save}", "-o")
    elif args.connect:
        target = parse_view(f"connect={args.connect}", "--connect")
    else:
        target = parse_view("spawn", "rig replay (no -o or --connect)")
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
    from sas_rig.rig.viewing.rust_log import rerun_log_routed

    from sas_rig.rig.progress import ProgressLine

    # Rerun's start (its import, a viewer's spawn) and a whole log sent at once take seconds: a line says so
    with ProgressLine(not args.json) as line, line.ticking(f"rig replay: sending {len(logs)} log(s) "
                                                            f"{'at once' if speed is None else f'at {speed:g}x'}"):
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
    from sas_rig.rig.viewing import dashboard

    multi = len(logs) > 1
    prefixes = [f"log{k}_{log.path.stem.split('_')[-1]}" if multi else "" for k, log in enumerate(logs)]
    from contextlib import nullcontext

    from sas_rig.rig.outputs import written_new_file

    # a .rrd is written to a temporary file and put in place whole when the recording is closed (sas_rig.rig.outputs)
    saving = written_new_file(target.path, what="-o file") if target.kind == "save" else nullcontext(None)
    with saving as tmp:
        if tmp is None:
            rec, file = dashboard.open_recording(target.mode, application="sas_rig_replay"), None
        else:  # written by this process, not by Rerun's file sink (see sas_rig.rig.viewing.rrd_file)
            from sas_rig.rig.viewing.rrd_file import RrdFile

            rec = dashboard.recording("sas_rig_replay")
            file = RrdFile(rec, tmp)
        try:
            _send(args, logs, {prefixes[k]: sim for k, sim in sims.items()}, prefixes, rec, speed)
        except BaseException:  # stopped while sending (Ctrl-C, a bad log)
            with contextlib.suppress(Exception):
                rec.disconnect()  # here, not at exit: its complaints go through the routed log too
            raise
        _finish(rec, file, args.save)


def _send(args, logs, sims, prefixes, rec, speed) -> None:
    from sas_rig.rig.viewing import dashboard

    multi = len(logs) > 1
    rec.send_blueprint(dashboard.blueprint([p for p in prefixes]) if multi else dashboard.blueprint())
    for _log, prefix in zip(logs, prefixes):
        dashboard.log_static(rec, prefix, label=prefix)

    # Play in slices of 50 ms of log time, from the first row or event; at --speed max everything goes at
    # once. The slices step over stretches with nothing to send, so the loop runs at most once per row or
    # event whatever span the times cover (and the wall clock waits out such a stretch in one sleep).
    plays = [_Cursor(log) for log in logs]
    starts = [c.next_time() for c in plays if c.next_time() is not None]
    t_start = min(starts, default=0.0)
    step = math.inf if speed is None else 0.05
    t0_wall = time.monotonic()
    t = t_start
    while True:
        pending = [c.next_time() for c in plays if c.next_time() is not None]
        if not pending:
            break
        if speed is not None and min(pending) >= t + step:  # a stretch with nothing in it
            t = t_start + math.floor((min(pending) - t_start) / step) * step
            _wait_until(t0_wall + (t - t_start) / speed)
        for cursor, prefix in zip(plays, prefixes):
            rows = cursor.rows_before(t + step)
            if rows.stop > rows.start:
                cols = {name: col[rows] for name, col in cursor.log.state.items()}
                dashboard.send_rows(rec, cols, prefix)
                if prefix in sims:
                    _send_simulated(rec, sims[prefix], cols["t_s"], rows, prefix)
            for ev in cursor.events_before(t + step):
                dashboard.send_event(rec, ev["t_s"], ev["kind"], ev["detail"], prefix)
        t += step
        if speed is not None:
            _wait_until(t0_wall + (t - t_start) / speed)


def _finish(rec, file, save) -> None:
    """Flush and close the recording; a viewer that did not take it is the command's error, and so is a
    file that cannot be written (an OSError, which written_new_file turns into its storage error)."""
    from sas_rig.rig.viewing import dashboard

    if file is not None:
        try:
            file.finish(dashboard.FLUSH_TIMEOUT_S)
        except RuntimeError as exc:  # Rerun's own: the encoding did not end in time
            from sas_rig.rig.errors import StorageError

            why = str(exc).splitlines()[0] if str(exc) else repr(exc)
            raise StorageError(f"cannot write -o file {str(save)!r}: {why}") from None  # as written_new_file
        finally:
            rec.disconnect()  # an in-memory stream: nothing left to wait for
        return
    try:
        dashboard.finish_recording(rec, to_file=False)
    except Exception as exc:  # noqa: BLE001 - rerun raises RuntimeError when the viewer is gone
        from sas_rig.rig.errors import ViewerError

        why = str(exc).splitlines()[0] if str(exc) else repr(exc)
        raise ViewerError(f"the viewer did not take the replay ({why})") from None


class _Cursor:
    """How far a log has been sent: its rows (in time order, as the reader checks) and its events, by time."""

    def __init__(self, log):
        self.log = log
        self.t = log.state["t_s"]
        self.events = sorted(log.events, key=lambda e: e["t_s"])
        self.row = self.event = 0

    def next_time(self) -> float | None:
        times = []
        if self.row < self.t.size:
            times.append(float(self.t[self.row]))
        if self.event < len(self.events):
            times.append(float(self.events[self.event]["t_s"]))
        return min(times) if times else None

    def rows_before(self, t: float) -> slice:
        import numpy as np

        end = max(int(np.searchsorted(self.t, t, side="left")), self.row)
        rows, self.row = slice(self.row, end), end
        return rows

    def events_before(self, t: float) -> list[dict]:
        start = self.event
        while self.event < len(self.events) and self.events[self.event]["t_s"] < t:
            self.event += 1
        return self.events[start:self.event]


def _send_simulated(rec, sim, t_s, rows: slice, prefix: str) -> None:
    import numpy as np

    from sas_rig.rig.viewing import dashboard

    base = f"{prefix}/" if prefix else ""
    for entity, values in (("angle/simulated_deg", sim.theta_sim_rad[rows]),
                           ("residual/theta_deg", sim.residual_rad[rows])):
        ok = np.isfinite(values)  # the closing row has no measured angle
        if ok.any():
            rec.send_columns(f"{base}{entity}", indexes=[dashboard.time_column(t_s[ok])],
                             columns=dashboard.rr.Scalars.columns(scalars=np.degrees(values[ok])))


def _wait_until(deadline: float) -> None:
    """Sleep until the monotonic clock reaches ``deadline``, in pieces of at most a second (a single
    sleep of a huge wait overflows the platform's time type)."""
    while (wait := deadline - time.monotonic()) > 0:
        time.sleep(min(wait, 1.0))
