"""``rig log info FILE``: what a run log holds: duration, ticks, topics, signals, faults, timing;
``rig log export FILE -o X.csv`` (:mod:`sas_rig.rig.commands.log_export`): its ticks as a table.

A truncated log (cut short: a killed recorder) is summarised up to the cut and the command exits with
:class:`sas_rig.models.errors.InputDataError`'s code (4), in text and in JSON alike.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

HELP = "inspect run logs (rig log info FILE) or export their ticks as a table (rig log export FILE -o X.csv)"
EXAMPLES = """examples:
  rig log info logs/20261213T101500Z_sim_run.mcap
  rig log info logs/*.mcap --json
  rig log export logs/20261213T101500Z_sim_run.mcap -o run.csv --from 0.5 --to 2
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="log_command", metavar="ACTION", required=True)
    info = sub.add_parser("info", help="summary of one or more logs", epilog=EXAMPLES,
                          formatter_class=argparse.RawDescriptionHelpFormatter)
    info.add_argument("files", nargs="+", type=Path, help="MCAP run logs")
    info.add_argument("--json", action="store_true", help="one JSON object per file, one per line")
    from sas_rig.rig.commands import log_export

    log_export.add_parser(sub)


def summarize(log) -> dict:
    import numpy as np

    st = log.state
    late = st.get("lateness_us", np.array([]))
    comp = st.get("compute_us", np.array([]))
    late, comp = late[np.isfinite(late)], comp[np.isfinite(comp)]  # the closing row has neither
    run = log.metadata.get("run", {})

    def pct(x, q):
        return round(float(np.percentile(x, q)), 2) if x.size else None

    return {
        "file": str(log.path),
        "log_format_version": run.get("log_format_version"),
        "backend": run.get("backend"),
        "controller": run.get("controller"),
        "clock": run.get("clock"),
        "ticks": log.ticks,
        "closed_at_zero": log.closed,
        "duration_s": round(log.duration_s, 6),
        "topics": log.counts,
        "events": log.events,
        "faults": [e for e in log.events if e.get("kind") == "fault"],
        "stop": next((e["detail"] for e in reversed(log.events) if e.get("kind") in ("stop", "fault")), None),
        "signals": _signals(st, log.ticks),
        "timing": {"lateness_p50_us": pct(late, 50), "lateness_p99_us": pct(late, 99),
                   "lateness_max_us": round(float(late.max()), 2) if late.size else None,
                   "compute_p99_us": pct(comp, 99), **_deadlines(st, log.ticks)},
        "device_clock": _device_clock(st.get("device_time_s")),
        "metadata": sorted(log.metadata),
        "truncated": log.truncated,
        "problem": log.problem,
    }


def _signals(st: dict, ticks: int) -> dict:
    """RMS arm angle [deg] and mean and largest |commanded current| [A] over the ticks (the closing row,
    with no angle and 0 A after the stop, is not one); None without ticks."""
    import numpy as np

    theta = st.get("theta_rad", np.array([]))[:ticks]
    theta = theta[np.isfinite(theta)]
    cur = np.abs(st.get("current_cmd_a", np.array([]))[:ticks])
    return {"theta_rms_deg": float(np.degrees(np.sqrt(np.mean(theta**2)))) if theta.size else None,
            "current_mean_abs_a": float(cur.mean()) if cur.size else None,
            "current_max_abs_a": float(cur.max()) if cur.size else None}


def _deadlines(st: dict, ticks: int) -> dict:
    """Missed deadlines and overruns, from the rows. The pacer's own counts are not per row (only in the
    ``result`` metadata of a complete log, and there from 0.1 s on), but the rows say the same: a row's
    ``tick`` is its deadline's index, so a gap between two rows' ticks (the closing row's included: it takes
    the deadline after the last) is deadlines the loop skipped after an overrun; and a tick overran when its
    lateness plus compute time exceeded the period, the pacer's own test."""
    import numpy as np

    tick, t = st.get("tick", np.array([], dtype=np.int64)), st.get("t_s", np.array([]))
    if tick.size < 2 or tick[-1] == tick[0]:
        return {"period_us": None, "missed_deadlines": 0 if tick.size else None, "overruns": 0 if tick.size else None}
    period = float(t[-1] - t[0]) / float(tick[-1] - tick[0])  # t_s is tick x period
    busy = (st["lateness_us"] + st["compute_us"])[:ticks]
    return {"period_us": round(period * 1e6, 3), "missed_deadlines": int(np.sum(np.maximum(np.diff(tick) - 1, 0))),
            "overruns": int(np.sum(busy[np.isfinite(busy)] > period * 1e6))}


def _num(x, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def _device_clock(device_time_s) -> dict:
    """The spacing of the rows' device time stamps, as the device's clock measured it: a bridge's sample
    period (0 for a sample repeated); ``steps_back`` counts the stamps that went back (the clock wrapped, as
    a bridge's does: serial every 71.6 min, CAN every 16.8 s). No stamps (a log written before
    ``device_time_s``, or a backend that gives none): ``stamped_rows`` 0 and no spacing."""
    import numpy as np

    t = np.asarray(device_time_s if device_time_s is not None else [], dtype=float)
    t = t[np.isfinite(t)]
    d = np.diff(t) * 1e6
    ahead = d[d >= 0]
    out = {"stamped_rows": int(t.size), "spacing_p50_us": None, "spacing_min_us": None, "spacing_max_us": None,
           "steps_back": int(np.sum(d < 0))}
    if ahead.size:
        out.update(spacing_p50_us=round(float(np.median(ahead)), 3), spacing_min_us=round(float(ahead.min()), 3),
                   spacing_max_us=round(float(ahead.max()), 3))
    return out


def run(args: argparse.Namespace) -> int:
    if args.log_command == "export":
        from sas_rig.rig.commands import log_export

        return log_export.run(args)
    from sas_rig.rig.recording.reader import read_log

    from sas_rig.models.errors import InputDataError

    status = 0
    for path in args.files:
        s = summarize(read_log(path))
        if s["truncated"]:  # readable up to the cut, but a defect of the input: the same code in text and JSON
            status = InputDataError.exit_code
        if args.json:
            print(json.dumps(s))
            continue
        print(f"{s['file']}")
        print(f"  {s['backend']} backend, {s['controller']}, {s['clock']} clock; log format v{s['log_format_version']}")
        print(f"  {s['ticks']} ticks over {s['duration_s']:.3f} s; topics: "
              + ", ".join(f"{t} ({n})" for t, n in s["topics"].items()))
        t = s["timing"]
        if s["ticks"]:
            if s["clock"] == "virtual":  # its time only moves tick by tick: every figure would read 0
                print("  timing: none to measure in virtual time (no lateness, no compute time)")
            else:
                print(f"  lateness p50 {t['lateness_p50_us']} us, p99 {t['lateness_p99_us']} us, max "
                      f"{t['lateness_max_us']} us; compute p99 {t['compute_p99_us']} us")
            print(f"  missed deadlines {t['missed_deadlines']}, overruns {t['overruns']} (lateness + compute beyond "
                  f"the {t['period_us']} us period)")
            g = s["signals"]
            print(f"  arm angle RMS {_num(g['theta_rms_deg'], '.4f')} deg; |commanded current| mean "
                  f"{_num(g['current_mean_abs_a'], '.4f')} A, max {_num(g['current_max_abs_a'], '.4f')} A")
        dc = s["device_clock"]
        if dc["spacing_p50_us"] is not None:
            print(f"  device clock: {dc['stamped_rows']} stamped rows, spacing p50 {dc['spacing_p50_us']} us "
                  f"(min {dc['spacing_min_us']}, max {dc['spacing_max_us']})"
                  + (f", {dc['steps_back']} steps back (wraps)" if dc["steps_back"] else ""))
        else:
            print(f"  device clock: {dc['stamped_rows']} stamped rows (a log from before device_time_s, or a "
                  f"backend without time stamps)")
        print(f"  ended: {s['stop'] or 'no stop event (cut short?)'}"
              + ("; closing row: 0 A" if s["closed_at_zero"] else "; no closing 0 A row"))
        for f in s["faults"]:
            print(f"  fault at {f['t_s']:.3f} s: {f['detail']}")
        if s["truncated"]:
            print(f"  TRUNCATED ({s['problem'] or 'no summary'}): everything up to the cut was read; "
                  f"rebuild an indexed file with: rig recover {s['file']}")
    return status
