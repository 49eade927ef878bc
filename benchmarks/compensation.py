"""Benchmark: what inverse-hysteresis compensation buys on the simulated rig, and where.

1. Torque tracking. The arm is driven by a drum torque near resonance and a law asks for a viscous damper
   torque T_d = c omega. The compensators come from parameter files written as ``rig fit`` writes them (a
   system-level plant file and an element-level damper file), with every parameter 10 % off the plant's
   (alternately up and down), and are loaded the way ``rig run --compensator-plant FILE`` loads them. A
   semi-active damper can only give torques between its 0 A and 1 A values for the present state, so the
   error is measured against the request clipped to that band (from the true plant state):
   RMS(true damper torque - clip(T_d)) after the first 2 s. Compared in the same run:
   * the observer-based inverse (from the system-level file, and from the element-level file),
   * the static inverse that ignores hysteresis (h = h_sat sgn(v)),
   * no compensation: a current proportional to the request at the damper's sliding torque per ampere
     (it knows neither the 0 A torque nor the hysteresis state),
   * and, to separate the parameter error from what the observer can do, the observer with the plant's
     exact parameters,
   on three plants: the paper's Bouc-Wen plant, its Dahl plant, and a Bouc-Wen plant with a softer loop
   (gamma 60, beta 40, delta 80 1/rad: the same 0.8 N m friction level, but z needs 2.2 deg of travel to
   cross its loop instead of 0.57 deg). Beside each: the share of the time the true hysteresis state is
   inside its loop (|h| < 95 % of saturation), which is what decides whether knowing it can matter.
2. Vibration. RMS arm angle under resonant drum excitation (the last 10 s of 20 s) on the Bouc-Wen plant,
   through the loop itself (run_loop on the sim backend in virtual time), for the passive settings and
   every closed-loop law.

Run:  python benchmarks/compensation.py          (about 40 s)
"""

from __future__ import annotations

import dataclasses
import json
import math
import tempfile
from pathlib import Path

import numpy as np

from sas_rig.control.backend import SampleFlag
from sas_rig.control.clock import VirtualClock
from sas_rig.control.errors import ConfigError
from sas_rig.control.laws import TorqueTracking
from sas_rig.control.loop import run_loop
from sas_rig.control.pacing import Pacer
from sas_rig.control.supervisor import SafetyLimits, Supervisor
from sas_rig.models.elements import BoucWenDamper, DahlDamper
from sas_rig.models.plant import SASPlant
from sas_rig.rig.backends.sim import SimBackend, SimOptions
from sas_rig.rig.controllers import build_controller, load_compensator_model
from sas_rig.rig.element_params import element_payload
from sas_rig.rig.params_file import write_params
from sas_rig.rig.params_upgrade import old_damper_table_to_element

PERIOD = 1e-3
DURATION_S = 20.0
SETTLE_TICKS = 2000
C_TRACK = 3.0

SOFT = BoucWenDamper(c1=0.7, c2=1.5, alpha1=1.0, alpha2=1.0, gamma=60.0, beta=40.0, delta=80.0)


def detuned(d, frac: float = 0.10):
    """Every parameter 10 % off, alternately up and down (the Bouc-Wen exponent n kept)."""
    if isinstance(d, DahlDamper):
        return dataclasses.replace(d, rho=d.rho * (1 + frac), k_wa=d.k_wa * (1 - frac), k_wb=d.k_wb * (1 + frac),
                                   k_x=d.k_x * (1 - frac))
    return dataclasses.replace(d, c1=d.c1 * (1 + frac), c2=d.c2 * (1 - frac), alpha1=d.alpha1 * (1 + frac),
                               alpha2=d.alpha2 * (1 - frac), gamma=d.gamma * (1 + frac), beta=d.beta * (1 - frac),
                               delta=d.delta * (1 + frac))


class Proportional:
    """No inverse model: i = |T_d| / (the damper's sliding torque per ampere), for dissipative requests."""

    name = "none"

    def __init__(self, damper):
        self.per_amp = (damper.k_wb if isinstance(damper, DahlDamper) else damper.alpha2 * damper.z_max)

    def reset(self, theta_rad):
        pass

    def update(self, theta_rad):
        pass

    def current_for(self, torque_nm, omega_rad_s, i_max_a):
        if torque_nm * omega_rad_s <= 0:
            return 0.0
        return min(abs(torque_nm) / self.per_amp, i_max_a)


def run(controller, sim: SimOptions):
    """Run the loop on the sim backend; per tick: the row, the true torque, the feasible band, the state."""
    clock = VirtualClock()
    backend = SimBackend(sim, PERIOD, clock)
    rows, true_t, low, high, inside = [], [], [], [], []

    def publish(row):
        if row.flags & SampleFlag.FINAL:  # the closing 0 A row after the stop: no sample
            return
        rows.append(row)
        rig = backend.rig
        d = rig.plant.damper
        v, h = rig.x[1], rig.x[2]  # true state; the current just commanded holds over the next period
        true_t.append(float(d.torque(v, h, row.current_cmd_a)))
        t0, t1 = float(d.torque(v, h, 0.0)), float(d.torque(v, h, 1.0))
        low.append(min(t0, t1))
        high.append(max(t0, t1))
        h_sat = 1.0 if isinstance(d, DahlDamper) else d.z_max
        inside.append(abs(h) < 0.95 * h_sat)

    with backend:
        result = run_loop(backend, controller, Supervisor(SafetyLimits(theta_limit_rad=math.radians(30)), PERIOD),
                          Pacer(PERIOD, clock), DURATION_S, publish)
    assert result.reason.name == "COMPLETED", result.detail
    return rows, np.array(true_t), np.array(low), np.array(high), np.array(inside)


def tracking(sim: SimOptions, compensators: dict) -> dict:
    out = {}
    for name, comp in compensators.items():
        law = TorqueTracking(lambda t, w: C_TRACK * w, comp, 1.0, name=f"track {name}")
        rows, true_t, low, high, inside = run(law, sim)
        req = np.array([r.torque_request_nm for r in rows])
        sl = slice(SETTLE_TICKS, None)
        target = np.clip(req, low, high)[sl]
        out[name] = float(np.sqrt(np.mean((true_t[sl] - target) ** 2)))
        out[f"{name}_feasible"] = float(np.mean((req[sl] >= low[sl]) & (req[sl] <= high[sl])))
        out[f"{name}_inside_loop"] = float(np.mean(inside[sl]))
    return out


def files(folder: Path, key: str, plant: SASPlant) -> tuple[Path, Path | None, str]:
    """The detuned model as a system-level and an element-level parameter file (as rig fit writes them: the
    element level holds a bench model); no element file, and why, where a bench model cannot hold the damper."""
    model = dataclasses.replace(plant, damper=detuned(plant.damper))
    kind = "dahl" if isinstance(plant.damper, DahlDamper) else "bouc-wen"
    system = write_params(folder / f"{key}_system.json", level="system", model=kind,
                          payload={"plant": dataclasses.asdict(model)}, report={"note": "benchmark: 10 % off"})
    try:
        bench = old_damper_table_to_element(dataclasses.asdict(model.damper), f"the {key} damper")
    except ConfigError as exc:
        return system, None, str(exc)
    element = write_params(folder / f"{key}_element.json", level="element", model=bench.structure,
                           payload=element_payload(bench), report={"note": "benchmark: 10 % off"})
    return system, element, ""


def main() -> None:
    figures: dict[str, float] = {}
    folder = Path(tempfile.mkdtemp(prefix="compensation_bench_"))
    soft_plant = dataclasses.replace(SASPlant.paper_bouc_wen(), damper=SOFT)
    soft_file = folder / "soft_truth.json"
    soft_file.write_text(json.dumps({"plant": dataclasses.asdict(soft_plant)}))
    cases = (("bouc_wen", "bouc-wen", SASPlant.paper_bouc_wen(), "drum:10,1.66"),
             ("dahl", "dahl", SASPlant.paper_dahl(), "drum:6,1.66"),
             ("soft_bouc_wen", str(soft_file), soft_plant, "drum:10,1.66"))
    print(f"1. torque tracking, T_d = {C_TRACK:g} omega, compensator parameters 10 % off (from rig fit parameter "
          f"files), drum torque at resonance; RMS error against the feasible request [N m]")
    print(f"  {'plant':14s} {'observer':>9s} {'(element)':>9s} {'static':>9s} {'none':>9s} {'static/obs':>10s} "
          f"{'none/obs':>9s} | exact: {'observer':>8s} {'static':>8s} {'ratio':>6s} | {'feasible':>8s} {'h in loop':>9s}")
    written, no_element = {}, []
    for key, plant_spec, plant, torque in cases:
        system, element, why_not = files(folder, key, plant)
        written[key] = system
        kind = "dahl" if isinstance(plant.damper, DahlDamper) else "bouc-wen"
        sys_model = load_compensator_model(str(system))
        exact = load_compensator_model(plant_spec)
        comps = {"observer": sys_model.compensator(kind),
                 "static": sys_model.compensator("static"), "none": Proportional(sys_model.plant.damper),
                 "observer_exact": exact.compensator(kind), "static_exact": exact.compensator("static")}
        if element is not None:
            comps["observer_element"] = load_compensator_model(str(element)).compensator(kind)
        else:
            no_element.append(f"{key}: {why_not}")
        r = tracking(SimOptions(plant=plant_spec, theta0_deg=0.0, torque=torque), comps)
        for name in comps:
            figures[f"{key}_tracking_rms_nm_{name}"] = r[name]
        el = f"{r['observer_element']:9.4f}" if element is not None else f"{'n/a':>9s}"
        figures[f"{key}_static_over_observer_ratio"] = r["static"] / r["observer"]
        figures[f"{key}_none_over_observer_ratio"] = r["none"] / r["observer"]
        figures[f"{key}_exact_static_over_observer_ratio"] = r["static_exact"] / r["observer_exact"]
        figures[f"{key}_state_inside_loop_fraction"] = r["observer_inside_loop"]
        print(f"  {key:14s} {r['observer']:9.4f} {el} {r['static']:9.4f} {r['none']:9.4f} "
              f"{r['static'] / r['observer']:9.2f}x {r['none'] / r['observer']:8.2f}x |        "
              f"{r['observer_exact']:8.4f} {r['static_exact']:8.4f} {r['static_exact'] / r['observer_exact']:5.1f}x | "
              f"{100 * r['observer_feasible']:7.0f}% {100 * r['observer_inside_loop']:8.0f}%")

    for line in no_element:  # the element level holds a bench model, which needs a bounded Bouc-Wen loop
        print(f"  (element) n/a for {line}")
    print("2. RMS arm angle under resonant drum excitation (drum:10,1.66), Bouc-Wen plant, through the loop, "
          "last 10 s of 20 s")
    sim = SimOptions(theta0_deg=0.0, torque="drum:10,1.66")
    system = written["bouc_wen"]
    specs = {"0A": ("schedule", "const:0"), "1A": ("schedule", "const:1"), "skyhook": ("skyhook", "const:0"),
             "damping_8": ("damping:8", "const:0"), "restoring": ("restoring", "const:0"),
             "scheduled": ("scheduled", "const:0")}
    for name, (spec, schedule) in specs.items():
        law, _ = build_controller(spec, schedule=schedule, compensator="bouc-wen", compensator_plant=str(system),
                                  i_max_a=1.0)
        rows = run(law, sim)[0]
        th = np.array([r.theta_rad for r in rows])[-10000:]
        cur = np.array([r.current_cmd_a for r in rows])[-10000:]
        figures[f"rms_angle_deg_{name}"] = float(np.degrees(np.sqrt(np.mean((th - th.mean()) ** 2))))
        figures[f"mean_current_a_{name}"] = float(cur.mean())
    best = min(figures["rms_angle_deg_0A"], figures["rms_angle_deg_1A"])
    for name in specs:
        figures[f"rms_angle_{name}_over_best_passive_ratio"] = figures[f"rms_angle_deg_{name}"] / best
        print(f"  {name:12s} RMS angle {figures[f'rms_angle_deg_{name}']:.3f} deg "
              f"({figures[f'rms_angle_{name}_over_best_passive_ratio']:.2f} x the better passive setting), "
              f"mean current {figures[f'mean_current_a_{name}']:.2f} A")
    print(json.dumps({k: round(v, 5) for k, v in figures.items()}))


if __name__ == "__main__":
    main()
