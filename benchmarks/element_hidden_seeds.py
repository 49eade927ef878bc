"""How often the bench diagnosis names each hidden mechanism of tests/models/identification/test_element_diagnose.py
as that test asks, over noise seeds.

The data are the test's own: a Bouc-Wen element of the UTFSM damper's size with one mechanism hidden (or an
acquisition-chain effect), the standard bench programme, 2 N of force noise and a 1 N quantum. Only the noise
draw changes from seed to seed; seed 0 is the test's own (100 for training, 200 for held-out). A seed passes
the test's own checks (its ``check_hidden_case``): exactly the expected mechanism named, each value within the
test's tolerance and with its unit, the held-out NRMSE halved.
(The backlash and the series spring, whose data come from solve_ivp: benchmarks/reversal_seeds.py.)

Run:  python benchmarks/element_hidden_seeds.py [--seeds 3] [--cases free_play,cycle_average]
      (about 4 s a diagnosis on this 2-core machine: 11 cases of 3 seeds in under 3 minutes)
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

# the cases and their tolerances live with the test that uses them (one definition)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "models" / "identification"))

import test_element_diagnose as hidden

from sas_rig.models.identification.element.diagnose import diagnose_element


def judge(d, case: str) -> tuple[bool, str]:
    """(passes, why not) of one diagnosis: the test's own checks (``check_hidden_case``)."""
    try:
        hidden.check_hidden_case(d, case)
    except AssertionError as exc:
        return False, (str(exc).splitlines() or ["a check failed"])[0]
    return True, ""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="noise draws per case (from 0, the test's own)")
    ap.add_argument("--cases", default=",".join(hidden.HIDDEN), help="comma-separated cases of the test")
    args = ap.parse_args(argv)
    cases = [c for c in args.cases.split(",") if c]
    unknown = [c for c in cases if c not in hidden.HIDDEN]
    if args.seeds < 1 or unknown or not cases:
        ap.error(f"--seeds {args.seeds} --cases {args.cases}: expected at least 1 seed and cases from "
                 f"{', '.join(hidden.HIDDEN)}")
    out: dict = {}
    total, passed, seconds = 0, 0, []
    print("case, seed, seconds, verdict")
    for case in cases:
        n_ok = 0
        for seed in range(args.seeds):
            train, held = hidden.hidden_case_data(case, draw=seed)
            t = time.perf_counter()
            d = diagnose_element("bouc-wen", train, held)
            seconds.append(time.perf_counter() - t)
            ok, why = judge(d, case)
            n_ok += ok
            print(f"  {case:22s} {seed}  {seconds[-1]:5.1f}  {'pass' if ok else 'FAIL: ' + why}", flush=True)
        total, passed = total + args.seeds, passed + n_ok
        out[f"pass_share_{case}"] = n_ok / args.seeds
    print(f"{passed} of {total} pass ({len(cases)} cases, {args.seeds} seeds each); "
          f"{statistics.median(seconds):.1f} s a diagnosis (median)")
    out.update(pass_share_all=passed / total, diagnosis_median_s=round(statistics.median(seconds), 2),
               seeds=args.seeds)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
