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

Then the reference: the data set was "integrated at 15 kHz" by an integrator it does not name, and its test
outputs (held back) come from the same one. Two candidates solve the same equations: this simulator converged
(RK4, 20 substeps) and Newmark's average acceleration at 15 kHz (noel_schoukens_newmark.py, written from the
data set's README). They differ by 1.3e-7 m, under the noise (8e-6 m), but the training record tells them
apart: its residual against the converged output is regressed on the difference of the two (both whitened by
the noise's AR model), giving how much of Newmark's 15 kHz error signature the data carries (0 converged, 1
Newmark at 15 kHz, about 0.25 at 30 kHz) with its standard error. The tests are scored against the reference
the data picks, and against the other beside it.

Then the floor: what any fit of this record can reach, whatever its settings. The same fit (16 substeps, the
burn-in) is run on records made with the chosen reference's true output and fresh noise of the benchmark's own
spectrum (an AR model of the true-parameter residual on the training data), several realizations, each scored
against that reference; their test errors are the spread that the noise alone leaves, and the real record's
fit is placed in it.

Figures: training RMSE after the first period (the data's noise is 8e-6 m), the predictions for both test inputs
against the true output the data picks (the data set holds its test outputs back), against the targets (multisine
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


#: Samples left out of every residual: the record's start transient (its first 2.7 s) and as much again
TRANSIENT_SAMPLES = 2 * 2048
#: The two integrations of the benchmark's equations that can be behind its true outputs
#: Noisy records made by each candidate integration, to check that the signature tells them apart
SIGNATURE_CHECK_DRAWS = 30
REFERENCES = {"converged": "this simulator converged (RK4, 20 substeps a sample)",
              "newmark_15khz": "Newmark's average acceleration at the data set's 15 kHz"}


def _fit(start, train: SystemTest, substeps: int, burn_in_s: float):
    return SystemFit(start, default_free(type(start.plant.damper), [train]), substeps=substeps,
                     torque_interp="bandlimited", burn_in_s=burn_in_s).fit([train])


def _converged(u: np.ndarray) -> np.ndarray:
    return simulate(SASPlant.noel_schoukens_benchmark(), n_samples=u.size, dt_s=1 / 750, torque_in_nm=u,
                    torque_interp="bandlimited", substeps=20).theta_rad


def true_outputs(u: np.ndarray) -> dict[str, np.ndarray]:
    """The true parameters' displacement [m] for force ``u``, by each candidate integration."""
    return {"converged": _converged(u), "newmark_15khz": newmark_output(u)}


def integrator_signature(u: np.ndarray, y: np.ndarray, outputs: dict[str, np.ndarray]) -> dict:
    """How much of Newmark's 15 kHz error signature (its output minus the converged one) the record ``y``
    carries: its residual against the converged output regressed on that difference, both whitened by the
    noise's AR model. The coefficient is 0 for data made by a converged integrator, 1 for Newmark at 15 kHz;
    the candidate whose expected coefficient lies fewest standard errors away is chosen."""
    conv, nm = outputs["converged"][TRANSIENT_SAMPLES:], outputs["newmark_15khz"][TRANSIENT_SAMPLES:]
    residual = y[TRANSIENT_SAMPLES:] - conv
    a, sigma = noise_model(residual)

    def white(x):  # the AR filter's own start is dropped
        return scipy.signal.lfilter(a, [1.0], x)[a.size:]

    signature = white(nm - conv)
    norm = float(signature @ signature)
    coefficient = float(white(residual) @ signature) / norm
    se = sigma / math.sqrt(norm)
    # a finer Newmark, for scale: its error is about a quarter of the 15 kHz one (second order)
    finer = newmark_output(u, 2 * FACTOR)[TRANSIENT_SAMPLES:]
    expected = {"converged": 0.0, "newmark_15khz": 1.0,
                "newmark_30khz": float(white(finer - conv) @ signature) / norm}
    sigmas = {k: (coefficient - e) / se for k, e in expected.items()}
    # the method checked: records made by each candidate with fresh noise of the data's spectrum
    rng = np.random.default_rng(7)
    made = {"converged": conv, "newmark_15khz": nm, "newmark_30khz": finer}
    checked = {}
    for k, truth in made.items():
        draws = [float(white(truth + coloured_noise(a, sigma, truth.size, rng) - conv) @ signature) / norm
                 for _ in range(SIGNATURE_CHECK_DRAWS)]
        checked[k] = (float(np.mean(draws)), float(np.std(draws)))
    return {"coefficient": coefficient, "standard_error": se, "expected": expected, "sigmas": sigmas,
            "checked": checked, "chosen": min(REFERENCES, key=lambda k: abs(sigmas[k]))}


def _rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2))) if np.all(np.isfinite(a)) else float("inf")


def _scores(fit, u, y, tests: dict) -> tuple[float, dict]:
    """(training RMSE after the first period, {reference: {test: prediction RMSE}})."""
    plant, substeps = fit.model_.plant, fit.substeps
    tr = simulate(plant, n_samples=u.size, dt_s=1 / 750, torque_in_nm=u, torque_interp="bandlimited", substeps=substeps)
    train = _rmse(tr.theta_rad[8192:], y[8192:])
    out: dict = {}
    for name, (uv, refs) in tests.items():
        a = simulate(plant, n_samples=uv.size, dt_s=1 / 750, torque_in_nm=uv, torque_interp="bandlimited",
                     substeps=substeps, check=False).theta_rad
        for ref, truth in refs.items():
            out.setdefault(ref, {})[name] = _rmse(a, truth)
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


def floor(u: np.ndarray, y: np.ndarray, truth: np.ndarray, tests: dict, reference: str, burn_in_s: float,
          realizations: int) -> dict:
    """The best fit's test errors on records of the true output ``truth`` (by ``reference``) with fresh noise
    of the data's spectrum, scored against the same reference."""
    resid = (y - truth)[TRANSIENT_SAMPLES:]  # past the start transient: every later block of 2,048 sits at the noise
    a, sigma = noise_model(resid)
    rng = np.random.default_rng(2026)
    runs = []
    for k in range(realizations):
        noise = coloured_noise(a, sigma, u.size, rng)
        rec = SystemTest(f"synthetic{k}", np.arange(u.size) / 750, truth + noise, np.zeros(u.size), torque_in_nm=u)
        start, _ = find_start("bouc-wen", [rec], torque_interp="bandlimited")
        fit = _fit(start, rec, 16, burn_in_s)
        runs.append(_scores(fit, u, rec.theta_rad, tests)[1][reference])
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
    train_truth = true_outputs(u)
    sig = integrator_signature(u, y, train_truth)
    ref, other = sig["chosen"], next(k for k in REFERENCES if k != sig["chosen"])
    tests = {}
    for name in TARGETS_M:
        uv = scipy.io.loadmat(DATA / f"{name}.mat")[name].ravel()
        tests[name] = (uv, true_outputs(uv))
    t0 = time.perf_counter()
    start, how = find_start("bouc-wen", [train], torque_interp="bandlimited")
    start_s = time.perf_counter() - t0
    chosen = choose_substeps(start, [train], torque_interp="bandlimited")
    runs = {}
    burn_in_s = 0.0
    for label, substeps, burn in (("baseline", chosen, 0.0), ("16_substeps", 16, 0.0), ("burn_in", chosen, None),
                                  ("burn_in_16_substeps", 16, None)):
        burn = burn_in_s if burn is None else burn
        t1 = time.perf_counter()
        fit = _fit(start, train, substeps, burn)
        if label == "baseline":  # the burn-in rig fit's warning names, rounded up as it prints it
            burn_in_s = math.ceil(max(s.burn_in_s for s in fit.start_transients()) * 10) / 10
        wall = time.perf_counter() - t1
        tr, out = _scores(fit, u, y, tests)
        runs[label] = {"substeps": substeps, "burn_in_s": burn, "train": tr, "tests": out, "wall_s": wall,
                       "params": fit.report().params,
                       "start_transients": [(s.test, round(s.seconds, 3), round(s.ratio, 2), round(s.burn_in_s, 3))
                                            for s in fit.start_transients()]}
    print("Noel-Schoukens benchmark, fit from the default start")
    print("  which integration made the data (its test outputs come from the same one): the training residual "
          f"against the converged output carries {sig['coefficient']:.2f} +- {sig['standard_error']:.2f} of "
          "Newmark's 15 kHz error signature")
    for k, e in sig["expected"].items():
        m, sd = sig["checked"][k]
        print(f"    {k} would give {e:.2f} (its own noisy records: {m:.2f} +- {sd:.2f} over {SIGNATURE_CHECK_DRAWS}): "
              f"the data is {abs(sig['sigmas'][k]):.1f} standard errors from it")
    print(f"    scored against: {REFERENCES[ref]} (and, beside it, {REFERENCES[other]})")
    print(f"  start: {how} ({start_s:.1f} s); substeps chosen from the data: {chosen}")
    for label, r in runs.items():
        print(f"  {label}: {r['substeps']} substeps, burn-in {r['burn_in_s']:g} s, fit {r['wall_s']:.1f} s")
        print("    fitted: " + ", ".join(f"{k} = {v:.6g}" for k, v in r["params"].items()))
        print(f"    training RMSE after the first period {r['train']:.3g} m (noise 8e-6 m)"
              + (f"; start transient found: {r['start_transients']}" if r["start_transients"] else ""))
        for k, v in r["tests"][ref].items():
            met = "meets" if v < TARGETS_M[k] else "misses"
            print(f"    {k}: {v:.3g} m from the true output ({met} the target {TARGETS_M[k]:g} m; "
                  f"{runs['baseline']['tests'][ref][k] / v:.2f}x better than the baseline); "
                  f"{r['tests'][other][k]:.3g} m from the {other} one")
    best = runs["burn_in_16_substeps"]
    figures = {}
    uv, refs = tests["uval_multisine"]
    figures["references_multisine_apart_at_150khz_m"] = _rmse(newmark_output(uv, 10 * FACTOR), refs["converged"])
    for name in TARGETS_M:
        key = name.removeprefix("uval_")
        figures[f"references_{key}_apart_m"] = _rmse(tests[name][1]["newmark_15khz"], tests[name][1]["converged"])
        figures[f"test_{key}_vs_{other}_m"] = best["tests"][other][name]
    print(f"  the two true outputs differ by {figures['references_multisine_apart_m']:.3g} m (multisine) and "
          f"{figures['references_sinesweep_apart_m']:.3g} m (sweep); Newmark at 150 kHz is within "
          f"{figures['references_multisine_apart_at_150khz_m']:.2g} m of the converged one")
    if args.realizations > 0:
        t2 = time.perf_counter()
        fl = floor(u, y, train_truth[ref], tests, ref, burn_in_s, args.realizations)
        print(f"  the floor: {args.realizations} records of the {ref} true output with fresh noise of the data's "
              f"spectrum (AR({NOISE_AR_ORDER}) of the residual: std {fl['noise_std_m']:.3g} m, lag-1 correlation "
              f"{fl['noise_lag1_correlation']:.2f}), each fitted as the best run ({time.perf_counter() - t2:.0f} s)")
        for name, errs in fl["tests"].items():
            e, real = np.array(errs), best["tests"][ref][name]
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
        "reference": ref, "signature_coefficient": sig["coefficient"], "signature_standard_error": sig["standard_error"],
        "signature_sigmas_from_converged": sig["sigmas"]["converged"],
        "signature_sigmas_from_newmark_15khz": sig["sigmas"]["newmark_15khz"],
        **{f"signature_check_{k}_mean": m for k, (m, _) in sig["checked"].items()},
        **{f"signature_check_{k}_std": sd for k, (_, sd) in sig["checked"].items()},
        "test_multisine_vs_true_m": best["tests"][ref]["uval_multisine"],
        "test_sinesweep_vs_true_m": best["tests"][ref]["uval_sinesweep"],
        "target_multisine_m": TARGETS_M["uval_multisine"], "target_sinesweep_m": TARGETS_M["uval_sinesweep"],
        "baseline_test_multisine_m": runs["baseline"]["tests"][ref]["uval_multisine"],
        "baseline_test_sinesweep_m": runs["baseline"]["tests"][ref]["uval_sinesweep"],
        "burn_in_only_test_multisine_m": runs["burn_in"]["tests"][ref]["uval_multisine"],
        "improvement_over_baseline_multisine_x": runs["baseline"]["tests"][ref]["uval_multisine"]
        / best["tests"][ref]["uval_multisine"],
        "train_rmse_after_first_period_m": best["train"], "fit_wall_s": best["wall_s"],
        "substeps_only_test_multisine_m": runs["16_substeps"]["tests"][ref]["uval_multisine"],
        "baseline_fit_wall_s": runs["baseline"]["wall_s"], "substeps_chosen": chosen, "burn_in_s": burn_in_s,
        **figures}))


if __name__ == "__main__":
    main()
