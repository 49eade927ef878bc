"""Benchmark: time of a baseline fit and of a full diagnosis on the standard experiment at 1 kHz.

The data: the standard identification experiment (8 tests of 4 s at 1 kHz) generated from the paper's
Bouc-Wen plant with a few per cent of drift and a hidden Coulomb friction of 0.1 N m. Baseline in the
same run: one simulation of all eight tests (what every residual evaluation costs at least).

Run:  python benchmarks/identification.py
"""

from __future__ import annotations

import dataclasses
import json
import math
import time

from models import PlantExtensions, SASPlant
from models.elements import BoucWenDamper
from models.experiments.ident import generate, split, standard_experiment, with_drift
from models.identification.diagnose import diagnose
from models.identification.fit import DEFAULT_FREE, SystemFit
from models.identification.model import SystemModel, sensor_floor_rad, simulate_rows


def main() -> None:
    nominal = SystemModel(SASPlant.paper_bouc_wen())
    truth = with_drift(nominal, 1)
    truth = dataclasses.replace(truth, plant=dataclasses.replace(
        truth.plant, extensions=PlantExtensions(coulomb_friction_nm=0.1)))
    tests = generate(truth, standard_experiment(), seed=1)
    train, held = split(tests)
    floor = sensor_floor_rad(math.radians(0.02), 4096)
    simulate_rows([(nominal, t, t.theta_rad[0]) for t in tests], 2)  # compile and warm up
    t0 = time.perf_counter()
    for _ in range(20):
        simulate_rows([(nominal, t, t.theta_rad[0]) for t in tests], 2)
    one = (time.perf_counter() - t0) / 20
    t0 = time.perf_counter()
    fit = SystemFit(nominal, DEFAULT_FREE[BoucWenDamper]).fit(train)
    t_fit = time.perf_counter() - t0
    t0 = time.perf_counter()
    d = diagnose(train, held, nominal, floor)
    t_diag = time.perf_counter() - t0
    print("standard experiment: 8 tests x 4 s at 1 kHz (4 training, 4 held out)")
    print(f"  one simulation of all 8 tests: {1e3 * one:.1f} ms")
    print(f"  baseline fit (6 parameters + 4 initial angles): {t_fit:.2f} s, {fit.nfev_} evaluations, "
          f"training RMSE {fit.rmse_train_ / floor:.2f}x the sensor floor")
    print(f"  full diagnosis (8 candidates, greedy): {t_diag:.1f} s; found "
          f"{[f.effect for f in d.findings]}, held-out RMSE {d.extended['rmse_held_out'] / floor:.2f}x the floor")
    print(f"targets: fit < 2 s ({t_fit:.2f}), diagnosis < 20 s (issue #10; 27 s before the shared score test) ({t_diag:.1f})")
    print(json.dumps({"simulate_8_tests_ms": round(1e3 * one, 2), "baseline_fit_s": round(t_fit, 3),
                      "diagnosis_s": round(t_diag, 2), "fit_over_one_simulation": round(t_fit / one, 1)}))


if __name__ == "__main__":
    main()
