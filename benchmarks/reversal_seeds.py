"""How often the bench diagnosis names a hidden reversal mechanism as the test suite asks, over noise seeds.

The data are those of tests/models/identification/test_reversal_mechanisms.py: a Bouc-Wen damper of the UTFSM
damper's size behind a 0.3 mm gap, 3 kg and a 411 Hz contact (``--effect backlash``), or behind a 2e6 N/m
spring (``--effect series``), integrated by scipy's solve_ivp (not the project's kernels), recorded at 100 Hz
or 1 kHz with that rate's force noise, quantum and load-cell offset. Only the noise draw changes from seed to
seed (seed 0 is the test's own). A seed passes the test's own checks: the mechanism named with nothing but
force_offset beside it, its values within the test's tolerances (the backlash's gap within 10 %, at 1 kHz
also the frequency within 3 %, the mass within 15 % and the damping ratio within 50 %; the spring within
15 %), and the held-out NRMSE at most half the baseline's.

Why it exists: at 100 Hz the contact's ringing is above Nyquist, and the training cost is a needle in the
gap, the mass and the frequency: with the other values true, the training NRMSE is 0.006 at the true gap,
0.15 at a gap 7 % longer and 0.042 at one 7 % shorter. One seed cannot tell a change to the kernel or the
fit that helps from one that moves a lucky fit: the pass rate over seeds can.

Run:  python benchmarks/reversal_seeds.py [--effect backlash|series] [--seeds 6] [--rates 100,1000]
      (3 to 4 minutes for the backlash at both rates; the rates are those the suite tests: the spring's is 100 Hz)
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

# the reference integration and the recording live with the tests that use them (one definition)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "models" / "identification"))

import test_reversal_mechanisms as reversal

from sas_rig.models.identification.element.diagnose import diagnose_element

def judge(d, effect: str, rate_hz: int) -> tuple[bool, str, dict]:
    """(passes, why not, the found values) of one diagnosis: the test's own checks (``_check_found``)."""
    key, asked = reversal.ASKED[effect, rate_hz]
    found = next((f["params"] for f in d.findings if f["key"] == key), {})
    try:
        reversal._check_found(d, key, asked)
    except AssertionError as exc:
        return False, (str(exc).splitlines() or ["a check failed"])[0], found
    return True, "", found


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--effect", choices=sorted({e for e, _ in reversal.ASKED}), default="backlash",
                    help="the hidden mechanism")
    ap.add_argument("--seeds", type=int, default=6, help="noise draws per rate (from 0, the test's own)")
    ap.add_argument("--rates", help="sample rates [Hz], comma-separated (default: every rate the suite tests the "
                    "effect at: the backlash's 100 and 1000, the spring's 100)")
    args = ap.parse_args(argv)
    tested = sorted(r for e, r in reversal.ASKED if e == args.effect)
    try:
        rates = tested if args.rates is None else [int(r) for r in args.rates.split(",")]
    except ValueError:
        ap.error(f"--rates {args.rates!r}: expected comma-separated integers, from {tested}")
    if args.seeds < 1 or not set(rates) <= set(tested):
        ap.error(f"--seeds {args.seeds} --rates {args.rates}: expected at least 1 seed and rates from {tested} "
                 f"(those the suite tests {args.effect} at)")
    # the value reported per seed: the first one asked at every chosen rate (the backlash's gap)
    main_param = next(p for p in reversal.ASKED[args.effect, rates[0]][1]
                      if all(p in reversal.ASKED[args.effect, r][1] for r in rates))
    t0 = time.perf_counter()
    reversal._solved(args.effect)  # the reference solutions, once (the backlash's take 16 to 28 s)
    print(f"reference solutions: {time.perf_counter() - t0:.1f} s")
    out: dict = {}
    for rate in rates:
        passes, ratios, seconds = 0, [], []
        print(f"\n{args.effect} at {rate} Hz: seed, seconds, named, found/true {main_param}, held-out NRMSE, verdict")
        for seed in range(args.seeds):
            train, held = reversal.programme(args.effect, rate, seed)
            t = time.perf_counter()
            d = diagnose_element("bouc-wen", train, held)
            seconds.append(time.perf_counter() - t)
            ok, why, found = judge(d, args.effect, rate)
            passes += ok
            truth = reversal.ASKED[args.effect, rate][1][main_param][0]
            ratios.append(found.get(main_param, math.nan) / truth)
            print(f"  {seed}  {seconds[-1]:5.1f}  {','.join(f['key'] for f in d.findings) or '-':45s} "
                  f"{ratios[-1]:6.3f}  {d.extended['nrmse_held_out_rms']:.4f}  {'pass' if ok else 'FAIL: ' + why}")
        named = [r for r in ratios if math.isfinite(r)]
        median = statistics.median(named) if named else math.nan
        print(f"  {passes} of {args.seeds} pass; {main_param} {median:.3f} of the true value (median); "
              f"{statistics.median(seconds):.1f} s a diagnosis")
        out[f"pass_share_{rate}hz"] = passes / args.seeds
        out[f"found_over_true_median_{rate}hz"] = median if named else None
        out[f"diagnosis_median_s_{rate}hz"] = round(statistics.median(seconds), 2)
    out["seeds"], out["effect"] = args.seeds, args.effect
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
