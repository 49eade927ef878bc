"""``rig log info FILE``: what a run log holds: duration, ticks, topics, faults, timing."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

HELP = "inspect run logs (rig log info FILE)"
EXAMPLES = """examples:
  rig log info logs/20261213T101500Z_sim_run.mcap
  rig log info logs/*.mcap --json
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="log_command", metavar="ACTION", required=True)
    info = sub.add_parser("info", help="summary of one or more logs", epilog=EXAMPLES,
                          formatter_class=argparse.RawDescriptionHelpFormatter)
    info.add_argument("files", nargs="+", type=Path, help="MCAP run logs")
    info.add_argument("--json", action="store_true", help="one JSON object per file, one per line")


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
        "timing": {"lateness_p50_us": pct(late, 50), "lateness_p99_us": pct(late, 99),
                   "lateness_max_us": round(float(late.max()), 2) if late.size else None,
                   "compute_p99_us": pct(comp, 99)},
        "metadata": sorted(log.metadata),
        "truncated": log.truncated,
        "problem": log.problem,
    }


def run(args: argparse.Namespace) -> int:
    from rig.recording.reader import read_log

    status = 0
    for path in args.files:
        s = summarize(read_log(path))
        if args.json:
            print(json.dumps(s))
            continue
        print(f"{s['file']}")
        print(f"  {s['backend']} backend, {s['controller']}, {s['clock']} clock; log format v{s['log_format_version']}")
        print(f"  {s['ticks']} ticks over {s['duration_s']:.3f} s; topics: "
              + ", ".join(f"{t} ({n})" for t, n in s["topics"].items()))
        t = s["timing"]
        if s["ticks"]:
            print(f"  lateness p50 {t['lateness_p50_us']} us, p99 {t['lateness_p99_us']} us, max {t['lateness_max_us']} us;"
                  f" compute p99 {t['compute_p99_us']} us")
        print(f"  ended: {s['stop'] or 'no stop event (cut short?)'}"
              + ("; closing row: 0 A" if s["closed_at_zero"] else "; no closing 0 A row"))
        for f in s["faults"]:
            print(f"  fault at {f['t_s']:.3f} s: {f['detail']}")
        if s["truncated"]:
            status = 1
            print(f"  TRUNCATED ({s['problem'] or 'no summary'}): everything up to the cut was read; "
                  f"rebuild an indexed file with: rig recover {s['file']}")
    return status
