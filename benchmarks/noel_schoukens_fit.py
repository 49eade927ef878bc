"""Benchmark: the Noel-Schoukens Bouc-Wen benchmark fitted from the default start, and what limits it.

The training multisine (../shared/data/boucwen-benchmark) is fitted as ``rig fit train.csv --current-a 0
--interp bandlimited`` does (a start found from the data, the nonlinear output-error fit), three ways in the same
run:

- baseline: substeps chosen from the data (the 1e-3-of-RMS rule picks 2), the whole record in the cost;
- ``--substeps 16``: the integrator's step alone (2 substeps leave about 1e-6 m of bias);
- ``--burn-in S``: the first S s left out of the cost, S as the baseline fit's warning gives it (how long the
  fitted model remembers its initial state). The record does not start at rest: simulated from rest with the
  true parameters, its first 2.7 s miss the data by 9.2e-5 m, 12 times the noise, and a fit that scores them
  bends its parameters;
- both.

Then the reference: the data set was "integrated at 15 kHz" by an integrator it does not name. The best fit
is scored a second time against Newmark's average acceleration at 15 kHz (noel_schoukens_newmark.py, the
system's own equations); the two references' own distance on each test is printed beside it.

Then the floor: what any fit of this record can reach, whatever its settings. The same fit (16 substeps, the
burn-in) is run on records made with the true parameters and fresh noise of the benchmark's own spectrum (an
AR model of the true-parameter simulation's residual on the training data), several realizations; their test
errors are the spread that the noise alone leaves, and the real record's fit is placed in it.

Figures: training RMSE after the first period (the data's noise is 8e-6 m), the predictions for both test inputs
against the true-parameter simulation (the data set holds its test outputs back), against the targets (multisine
under 2e-7 m, sine sweep under 1e-6 m), and each fit's wall time.

Run:  python benchmarks/noel_schoukens_fit.py [--realizations N]   (N = 8 by default; 0 skips the floor)
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import scipy.io
import scipy.linalg
import scipy.signal

from sas_rig.models import SASPlant, simulate
from sas_rig.models.identification.core.data import SystemTest
from sas_rig.models.identification.system.fit import SystemFit, default_free
from sas_rig.models.identification.system.start import choose_substeps, find_start
from noel_schoukens_newmark import FACTOR, newmark_output

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "boucwen-benchmark"
BEST_PUBLISHED_M = 7.53e-6
TARGETS_M = {"uval_multisine": 2e-7, "uval_sinesweep": 1e-6}
#: Order of the noise's AR model (its spectrum falls to a third towards Nyquist; lag 1 correlates 0.15)
NOISE_AR_ORDER = 8


def _fit(start, train: SystemTest, substeps: int, burn_in_s: float):
    return SystemFit(start, default_free(type(start.plant.damper), [train]), substeps=substeps,
                     torque_interp="bandlimited", burn_in_s=burn_in_s).fit([train])


def _reference(u: np.ndarray) -> np.ndarray:
    return simulate(SASPlant.noel_schoukens_benchmark(), n_samples=u.size, dt_s=1 / 750, torque_in_nm=u,
                    torque_interp="bandlimited", substeps=20).theta_rad


def _scores(fit, u, y, tests: dict) -> tuple[float, dict]:
    plant, substeps = fit.model_.plant, fit.substeps
    tr = simulate(plant, n_samples=u.size, dt_s=1 / 750, torque_in_nm=u, torque_interp="bandlimited", substeps=substeps)
    train = float(np.sqrt(np.mean((tr.theta_rad[8192:] - y[8192:]) ** 2)))
    out = {}
    for name, (uv, ref) in tests.items():
        a = simulate(plant, n_samples=uv.size, dt_s=1 / 750, torque_in_nm=uv, torque_interp="bandlimited",
                     substeps=substeps, check=False).theta_rad
        out[name] = float(np.sqrt(np.mean((a - ref) ** 2))) if np.all(np.isfinite(a)) else float("inf")
    return train, out


def noise_model(residual: np.ndarray, order: int = NOISE_AR_ORDER) -> tuple[np.ndarray, float]:
    """(AR polynomial a, innovation std) of a stationary residual, by Yule-Walker: r_k = sum a_j r_{k-j} + e."""
    r = residual - residual.mean()
    acf = np.correlate(r, r, "full")[r.size - 1:r.size + order] / r.size
    phi = scipy.linalg.solve_toeplitz(acf[:order], acf[1:order + 1])
    return np.concatenate([[1.0], -phi]), float(np.sqrt(acf[0] - phi @ acf[1:order + 1]))


def coloured_noise(a: np.ndarray, sigma: float, n: int, rng: np.random.Generator) -> np.ndarray:
    warm = 10 * a.size  # the filter starts at rest; this many samples of it are dropped
    return scipy.signal.lfilter([1.0], a, sigma * rng.standard_normal(n + warm))[warm:]


def floor(u: np.ndarray, y: np.ndarray, tests: dict, burn_in_s: float, realizations: int) -> dict:
    """The best fit's test errors on records of the true parameters with fresh noise of the data's spectrum."""
    truth = _reference(u)
    resid = (y - truth)[2 * 2048:]  # past the start transient: every later block of 2,048 sits at the noise
    a, sigma = noise_model(resid)
    rng = np.random.default_rng(2026)
    runs = []
    for k in range(realizations):
        noise = coloured_noise(a, sigma, u.size, rng)
        rec = SystemTest(f"synthetic{k}", np.arange(u.size) / 750, truth + noise, np.zeros(u.size), torque_in_nm=u)
        start, _ = find_start("bouc-wen", [rec], torque_interp="bandlimited")
        fit = _fit(start, rec, 16, burn_in_s)
        runs.append(_scores(fit, u, rec.theta_rad, tests)[1])
    return {"noise_std_m": float(np.std(resid)),
            "noise_lag1_correlation": float(np.corrcoef(resid[:-1], resid[1:])[0, 1]),
            "tests": {name: sorted(r[name] for r in runs) for name in TARGETS_M}}


def _count(text: str) -> int:
    n = int(text) if text.strip().isdigit() else -1
    if n < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number of realizations, 0 or more")
    return n


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--realizations", type=_count, default=8, help="noise realizations for the floor (0: skip it)")
    args = ap.parse_args(argv)
    u = scipy.io.loadmat(DATA / "uest_multisine.mat")["u"].ravel()
    y = scipy.io.loadmat(DATA / "yest_multisine.mat")["y"].ravel()
    train = SystemTest("train", np.arange(u.size) / 750, y, np.zeros(u.size), torque_in_nm=u)
    tests = {}
    for name in TARGETS_M:
        uv = scipy.io.loadmat(DATA / f"{name}.mat")[name].ravel()
        tests[name] = (uv, _reference(uv))
    t0 = time.perf_counter()
    start, how = find_start("bouc-wen", [train], torque_interp="bandlimited")
    start_s = time.perf_counter() - t0
    chosen = choose_substeps(start, [train], torque_interp="bandlimited")
    runs, fits = {}, {}
    burn_in_s = 0.0
    for label, substeps, burn in (("baseline", chosen, 0.0), ("16_substeps", 16, 0.0), ("burn_in", chosen, None),
                                  ("burn_in_16_substeps", 16, None)):
        burn = burn_in_s if burn is None else burn
        t1 = time.perf_counter()
        fit = fits[label] = _fit(start, train, substeps, burn)
        if label == "baseline":  # the burn-in rig fit's warning names, rounded up as it prints it
            burn_in_s = math.ceil(max(s.burn_in_s for s in fit.start_transients()) * 10) / 10
        wall = time.perf_counter() - t1
        tr, out = _scores(fit, u, y, tests)
        runs[label] = {"substeps": substeps, "burn_in_s": burn, "train": tr, "tests": out, "wall_s": wall,
                       "params": fit.report().params,
                       "start_transients": [(s.test, round(s.seconds, 3), round(s.ratio, 2), round(s.burn_in_s, 3))
                                            for s in fit.start_transients()]}
    print("Noel-Schoukens benchmark, fit from the default start")
    print(f"  start: {how} ({start_s:.1f} s); substeps chosen from the data: {chosen}")
    for label, r in runs.items():
        print(f"  {label}: {r['substeps']} substeps, burn-in {r['burn_in_s']:g} s, fit {r['wall_s']:.1f} s")
        print("    fitted: " + ", ".join(f"{k} = {v:.6g}" for k, v in r["params"].items()))
        print(f"    training RMSE after the first period {r['train']:.3g} m (noise 8e-6 m)"
              + (f"; start transient found: {r['start_transients']}" if r["start_transients"] else ""))
        for k, v in r["tests"].items():
            met = "meets" if v < TARGETS_M[k] else "misses"
            print(f"    {k}: {v:.3g} m from the true-parameter simulation ({met} the target {TARGETS_M[k]:g} m; "
                  f"{runs['baseline']['tests'][k] / v:.2f}x better than the baseline)")
    best = runs["burn_in_16_substeps"]
    figures = {}
    newmark = {name: (uv, newmark_output(uv)) for name, (uv, _) in tests.items()}
    _, against_newmark = _scores(fits["burn_in_16_substeps"], u, y, newmark)
    uv, ref = tests["uval_multisine"]
    converged = float(np.sqrt(np.mean((newmark_output(uv, 10 * FACTOR) - ref) ** 2)))
    figures["references_multisine_apart_at_150khz_m"] = converged
    print("  the reference: Newmark's average acceleration at 15 kHz (the data set's rate; it names no integrator; "
          f"at 150 kHz it is within {converged:.2g} m of this simulator's on the multisine test)")
    for name in TARGETS_M:
        gap = float(np.sqrt(np.mean((newmark[name][1] - tests[name][1]) ** 2)))
        print(f"    {name}: the best fit is {against_newmark[name]:.3g} m from it (against {best['tests'][name]:.3g} m "
              f"from this simulator's); the two true-parameter outputs differ by {gap:.3g} m")
        key = name.removeprefix("uval_")
        figures.update({f"test_{key}_vs_newmark_m": against_newmark[name], f"references_{key}_apart_m": gap})
    if args.realizations > 0:
        t2 = time.perf_counter()
        fl = floor(u, y, tests, burn_in_s, args.realizations)
        print(f"  the floor: {args.realizations} records of the true parameters with fresh noise of the data's "
              f"spectrum (AR({NOISE_AR_ORDER}) of the residual: std {fl['noise_std_m']:.3g} m, lag-1 correlation "
              f"{fl['noise_lag1_correlation']:.2f}), each fitted as the best run ({time.perf_counter() - t2:.0f} s)")
        for name, errs in fl["tests"].items():
            e, real = np.array(errs), best["tests"][name]
            print(f"    {name}: median {np.median(e):.3g} m, range {e[0]:.3g} to {e[-1]:.3g} m; under the target "
                  f"{TARGETS_M[name]:g} m in {int(np.sum(e < TARGETS_M[name]))} of {e.size}; the real record's "
                  f"fit ({real:.3g} m) is above {int(np.sum(e < real))} of them")
            key = name.removeprefix("uval_")
            figures.update({f"floor_{key}_median_m": float(np.median(e)), f"floor_{key}_min_m": float(e[0]),
                            f"floor_{key}_max_m": float(e[-1]),
                            f"floor_{key}_under_target_count": int(np.sum(e < TARGETS_M[name]))})
        figures["floor_realizations_count"] = args.realizations
    print(f"  best published test RMSE against the noisy-free true output: {BEST_PUBLISHED_M:g} m")
    print(json.dumps({
        "test_multisine_vs_true_m": best["tests"]["uval_multisine"],
        "test_sinesweep_vs_true_m": best["tests"]["uval_sinesweep"],
        "target_multisine_m": TARGETS_M["uval_multisine"], "target_sinesweep_m": TARGETS_M["uval_sinesweep"],
        "baseline_test_multisine_m": runs["baseline"]["tests"]["uval_multisine"],
        "baseline_test_sinesweep_m": runs["baseline"]["tests"]["uval_sinesweep"],
        "burn_in_only_test_multisine_m": runs["burn_in"]["tests"]["uval_multisine"],
        "improvement_over_baseline_multisine_x": runs["baseline"]["tests"]["uval_multisine"]
        / best["tests"]["uval_multisine"],
        "train_rmse_after_first_period_m": best["train"], "fit_wall_s": best["wall_s"],
        "substeps_only_test_multisine_m": runs["16_substeps"]["tests"]["uval_multisine"],
        "baseline_fit_wall_s": runs["baseline"]["wall_s"], "substeps_chosen": chosen, "burn_in_s": burn_in_s,
        **figures}))


if __name__ == "__main__":
    main()
