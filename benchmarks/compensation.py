"""Benchmark: what inverse-hysteresis compensation buys on the simulated rig.

1. Torque tracking. The arm is driven by a drum torque near resonance and a law asks for a viscous damper
   torque T_d = c omega. The compensators' parameters are 10 % off the plant's (alternately up and down).
   A semi-active damper can only give torques between its 0 A and 1 A values for the present state, so the
   error is measured against the request clipped to that band (computed from the true plant state):
   RMS(true damper torque - clip(T_d)), after the first 2 s. Compared in the same run: the observer-based
   compensator and the static inverse that ignores hysteresis (h = h_sat sgn(v)), for the paper's
   Bouc-Wen plant and for its Dahl plant.
2. Vibration. RMS arm angle under resonant drum excitation (the last 10 s of 20 s) for 0 A, 1 A, on-off
   skyhook and compensated continuous damping, on the Bouc-Wen plant.

Run:  python benchmarks/compensation.py          (about 10 s)
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np

from control.clock import VirtualClock
from control.compensation import BoucWenCompensator, DahlCompensator, StaticCompensator
from control.laws import ContinuousDamping, OnOffSkyhook
from control.loop import run_loop
from control.pacing import Pacer
from control.schedules import Constant, ScheduleController
from control.supervisor import SafetyLimits, Supervisor
from models.elements import BoucWenDamper, DahlDamper
from rig.backends.sim import SimBackend, SimOptions

PERIOD = 1e-3
DURATION_S = 20.0
SETTLE_TICKS = 2000


def detuned(d, frac: float = 0.10):
    """Every parameter 10 % off, alternately up and down (the Bouc-Wen exponent n kept)."""
    if isinstance(d, DahlDamper):
        return dataclasses.replace(d, rho=d.rho * (1 + frac), k_wa=d.k_wa * (1 - frac), k_wb=d.k_wb * (1 + frac),
                                   k_x=d.k_x * (1 - frac))
    return dataclasses.replace(d, c1=d.c1 * (1 + frac), c2=d.c2 * (1 - frac), alpha1=d.alpha1 * (1 + frac),
                               alpha2=d.alpha2 * (1 - frac), gamma=d.gamma * (1 + frac), beta=d.beta * (1 - frac),
                               delta=d.delta * (1 + frac))


def run(controller, sim: SimOptions):
    """Run the loop on the sim backend; per tick: the row, the true torque, and the feasible band."""
    clock = VirtualClock()
    backend = SimBackend(sim, PERIOD, clock)
    rows, true_t, low, high = [], [], [], []

    def publish(row):
        rows.append(row)
        rig = backend.rig
        d = rig.plant.damper
        v, h = rig.x[1], rig.x[2]  # true state; the current just commanded holds over the next period
        true_t.append(float(d.torque(v, h, row.current_cmd_a)))
        t0, t1 = float(d.torque(v, h, 0.0)), float(d.torque(v, h, 1.0))
        low.append(min(t0, t1))
        high.append(max(t0, t1))

    with backend:
        result = run_loop(backend, controller, Supervisor(SafetyLimits(theta_limit_rad=math.radians(30)), PERIOD),
                          Pacer(PERIOD, clock), DURATION_S, publish)
    assert result.reason.name == "COMPLETED", result.detail
    return rows, np.array(true_t), np.array(low), np.array(high)


def tracking(plant: str, truth, observer_cls, c: float, torque: str) -> dict:
    sim = SimOptions(plant=plant, theta0_deg=0.0, torque=torque)
    model = detuned(truth)
    out = {}
    for name, comp in (("observer", observer_cls(model)), ("static", StaticCompensator(model))):
        rows, true_t, low, high = run(ContinuousDamping(c, comp), sim)
        req = np.array([r.torque_request_nm for r in rows])
        sl = slice(SETTLE_TICKS, None)
        target = np.clip(req, low, high)[sl]
        out[name] = float(np.sqrt(np.mean((true_t[sl] - target) ** 2)))
        out[f"{name}_feasible_fraction"] = float(np.mean((req[sl] >= low[sl]) & (req[sl] <= high[sl])))
    return out


def main() -> None:
    figures: dict[str, float] = {}
    print("1. torque tracking, T_d = 3 omega, compensator parameters 10 % off, drum torque at resonance")
    cases = (("bouc-wen", BoucWenDamper.paper(), BoucWenCompensator, "drum:10,1.66"),
             ("dahl", DahlDamper.paper(), DahlCompensator, "drum:6,1.66"))
    for plant, truth, cls, torque in cases:
        r = tracking(plant, truth, cls, 3.0, torque)
        ratio = r["static"] / r["observer"]
        key = plant.replace("-", "_")
        figures[f"{key}_tracking_rms_nm_observer"] = r["observer"]
        figures[f"{key}_tracking_rms_nm_static"] = r["static"]
        figures[f"{key}_static_over_observer_ratio"] = ratio
        print(f"  {plant:9s} plant ({torque}): observer {r['observer']:.4f} N m, static inverse {r['static']:.4f} N m"
              f" -> {ratio:.2f}x; request feasible {100 * r['observer_feasible_fraction']:.0f} % of the time")

    print("2. RMS arm angle under resonant drum excitation (drum:10,1.66), Bouc-Wen plant, last 10 s of 20 s")
    sim = SimOptions(theta0_deg=0.0, torque="drum:10,1.66")
    model = detuned(BoucWenDamper.paper())
    laws = {
        "0A": ScheduleController(Constant(0.0)),
        "1A": ScheduleController(Constant(1.0)),
        "skyhook_onoff": OnOffSkyhook(1.0, 0.0),
        "damping_compensated": ContinuousDamping(8.0, BoucWenCompensator(model)),
    }
    for name, law in laws.items():
        rows, _, _, _ = run(law, sim)
        th = np.array([r.theta_rad for r in rows])[-10000:]
        cur = np.array([r.current_cmd_a for r in rows])[-10000:]
        figures[f"rms_angle_deg_{name}"] = float(np.degrees(np.sqrt(np.mean((th - th.mean()) ** 2))))
        figures[f"mean_current_a_{name}"] = float(cur.mean())
        print(f"  {name:20s} RMS angle {figures[f'rms_angle_deg_{name}']:.3f} deg, "
              f"mean current {figures[f'mean_current_a_{name}']:.2f} A")
    print(json.dumps({k: round(v, 5) for k, v in figures.items()}))


if __name__ == "__main__":
    main()
