"""Benchmark: ``rig sweep`` closed-loop studies - simulations per second through the compiled closed loop,
against the open-loop ``simulate_batch`` of the same rows and the tick-by-tick Python loop, serially and on
1 and 2 local Dask workers; and the cost of one task.

1. A Monte Carlo study of 2,000 closed-loop simulations of 10 s: skyhook, damping:4, restoring and
   scheduled on two drum torques over 250 plants drawn from a fit's uncertainty, in tasks of 250 rows.
   a. serially (this process, no Dask, the kernel on every core);
   b. baseline, in the same run: the open-loop ``simulate_batch`` of the same 2,000 rows (the same plants,
      torques and 10 s, a constant 0.5 A), in calls of 250 rows as a task would make them, every core;
   c. the tick-by-tick Python loop (the path of user-written laws) on 40 of the rows (10 per law);
   d. on a LocalCluster of 1 and of 2 worker processes (one thread each), the fastest of 3 studies on each;
      the tables of a and d must be identical. The workers' CPU time over the wall time (cores they got) and
      the machine's busy cores (/proc/stat) are printed beside: on a machine whose other work leaves one core
      free, two workers cannot run faster than one, however their tasks are cut.
2. Overhead per task: 40 tasks of one 0.05 s open-loop simulation each on one worker, against the same rows
   run here one at a time with one kernel thread: (cluster wall - local wall) / tasks.

The machine's 2 cores may be shared with other work (the load average is printed before and after): the
figures are what this machine gave in this run, not a law.
Run:  python benchmarks/sweep.py          (about a minute)
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import tempfile
import time
from pathlib import Path

from distributed import Client, LocalCluster

from sas_rig.models.excitation import parse_profile
from sas_rig.models.plant import SASPlant
from sas_rig.models.simulation import simulate_batch
from sas_rig.rig.sweep import plan
from sas_rig.rig.sweep import simulate as sim
from sas_rig.rig.sweep.spec import load_spec
from sas_rig.rig.sweep.study import run_study
from sas_rig.rig.sweep.table import tables_equal

STUDY = """
[study]
seed = 7
settle_s = 3.0
rows_per_task = 250
[plant]
model = "{fit}"
[uncertainty]
draws = 250
[sensor]
noise_deg = 0.02
[excitation]
torque = ["sine:2,1.66", "drum:6,1.66,2"]
durations_s = [10.0]
[[law]]
spec = "skyhook"
[[law]]
spec = "damping:4"
[[law]]
spec = "restoring"
[[law]]
spec = "scheduled"
"""

TINY = """
[study]
settle_s = 0.0
rows_per_task = 1
[plant]
model = "bouc-wen"
[excitation]
torque = ["sine:2,1.66"]
durations_s = [0.05]
[[law]]
spec = "schedule"
schedules = [{schedules}]
"""


def fit_file(folder: Path) -> Path:
    """A parameter file with the paper's plant and a fit's uncertainty (5 % standard errors, correlated)."""
    plant = SASPlant.paper_bouc_wen()
    names = ["k1_nm_per_rad", "damper.c1", "damper.alpha1", "damper.alpha2"]
    values = plant.to_vector(names)
    corr = [[1, 0.3, 0.1, 0], [0.3, 1, -0.5, 0.2], [0.1, -0.5, 1, 0.4], [0, 0.2, 0.4, 1]]
    fit = {"params": dict(zip(names, values.tolist())), "stderr": dict(zip(names, (0.05 * values).tolist())),
           "correlation": {"names": names, "matrix": corr}}
    path = folder / "fitted.json"
    path.write_text(json.dumps({"format": "sas_rig.params/v1", "level": "system", "model": "bouc-wen",
                                "plant": dataclasses.asdict(plant), "fit": fit}))
    return path


def warm_rows(rows):
    """One row per law (each law built, the kernels loaded) for the warm-up, kept short."""
    return [dataclasses.replace(r, duration_s=3.5) for r in {r.law + r.schedule: r for r in rows}.values()]


def busy_cores() -> tuple[float, float]:
    """(CPU seconds of the whole machine that were not idle, wall seconds) so far, from /proc/stat."""
    with open("/proc/stat") as f:
        ticks = [float(v) for v in f.readline().split()[1:]]
    hz = os.sysconf("SC_CLK_TCK")
    return (sum(ticks) - ticks[3] - ticks[4]) / hz, time.monotonic()


#: Studies per cluster; the fastest is kept. One study lasts 1-2 s, and on this shared machine two runs in a
#: row gave 1.84x and 1.30x for the same code: the other load moves a single run by more than the effect.
REPEATS = 3


def on_cluster(spec, workers: int):
    """(study result, cluster start seconds, cores the workers used, cores the whole machine used) of the
    fastest of :data:`REPEATS` studies: the workers' CPU time over the wall time tells whether they got their
    cores."""
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR)
    client = Client(cluster)
    started = time.perf_counter() - t0
    try:
        ctx, rows = plan.build(spec)  # warm-up: imports, the kernels and each law once in every worker
        client.run(sim.run_task, ctx, warm_rows(rows), 1)
        best = None
        for _ in range(REPEATS):
            cpu0, m0 = sum(client.run(time.process_time).values()), busy_cores()
            res = run_study(spec, client=client)
            cpu1, m1 = sum(client.run(time.process_time).values()), busy_cores()
            run = (res, started, (cpu1 - cpu0) / res.seconds, (m1[0] - m0[0]) / (m1[1] - m0[1]))
            best = run if best is None or res.seconds < best[0].seconds else best
        return best
    finally:
        client.close()
        cluster.close()


def open_loop_baseline(ctx, rows, per_call: int) -> float:
    """Seconds for simulate_batch of ``rows``' plants and torques at a constant 0.5 A, ``per_call`` rows a call."""
    n = int(round(rows[0].duration_s / ctx.dt_s)) + 1
    groups: dict[str, list] = {}
    for r in rows:
        groups.setdefault(r.torque, []).append(sim._plant(ctx, r))
    simulate_batch(groups[rows[0].torque][:2], n_samples=n, dt_s=ctx.dt_s, current_a=0.5,
                   torque_in_nm=parse_profile(rows[0].torque), x0=ctx.plant.initial_state(0.0))  # warm
    t0 = time.perf_counter()
    for torque, plants in groups.items():
        for k in range(0, len(plants), per_call):
            simulate_batch(plants[k:k + per_call], n_samples=n, dt_s=ctx.dt_s, current_a=0.5,
                           torque_in_nm=parse_profile(torque), x0=ctx.plant.initial_state(0.0))
    return time.perf_counter() - t0


def python_loop(ctx, rows) -> float:
    """Seconds for ``rows`` tick by tick in Python (the path of laws without a compiled step)."""
    t0 = time.perf_counter()
    for r in rows:
        sim._closed_loop(ctx, r, sim._plant(ctx, r))
    return time.perf_counter() - t0


def main() -> None:
    figures: dict[str, float] = {}
    load0 = os.getloadavg()
    folder = Path(tempfile.mkdtemp(prefix="sweep_bench_"))
    (folder / "study.toml").write_text(STUDY.format(fit=fit_file(folder)))
    spec = load_spec(folder / "study.toml")

    ctx, rows = plan.build(spec)
    sim.run_task(ctx, warm_rows(rows))  # warm-up, as the workers get
    serial = run_study(spec)
    n = len(serial.rows)
    open_s = open_loop_baseline(ctx, rows, spec.study.rows_per_task)
    sample = [r for law in dict.fromkeys(r.law for r in rows) for r in [x for x in rows if x.law == law][:10]]
    py_s = python_loop(ctx, sample)
    one, start1, cores1, machine1 = on_cluster(spec, 1)
    two, start2, cores2, machine2 = on_cluster(spec, 2)
    same = tables_equal(serial.table, one.table) and tables_equal(serial.table, two.table)
    ok = serial.table["status"].count("ok")
    figures["closed_loop_serial_sims_per_s"] = serial.sims_per_s
    figures["open_loop_batch_sims_per_s"] = n / open_s
    figures["closed_over_open_loop_time_ratio"] = serial.seconds / open_s
    figures["python_loop_sims_per_s"] = len(sample) / py_s
    figures["compiled_over_python_speedup_ratio"] = serial.sims_per_s / figures["python_loop_sims_per_s"]
    figures["workers1_sims_per_s"] = one.sims_per_s
    figures["workers2_sims_per_s"] = two.sims_per_s
    figures["scaling_2_over_1_ratio"] = two.sims_per_s / one.sims_per_s
    figures["workers1_cores_used"] = cores1
    figures["workers2_cores_used"] = cores2
    figures["workers2_sims_per_core_s_over_workers1_ratio"] = (two.sims_per_s / cores2) / (one.sims_per_s / cores1)
    figures["machine_busy_cores_during_workers2"] = machine2
    figures["cluster_start_1_worker_s"] = start1
    figures["cluster_start_2_workers_s"] = start2
    print(f"1. study: {n} closed-loop simulations of 10 s (4 laws, 2 drum torques, 250 drawn plants; {ok} ok), "
          f"{serial.tasks} tasks of {spec.study.rows_per_task}")
    print(f"   a. serial, compiled (no Dask)  {serial.seconds:6.2f} s  {serial.sims_per_s:7.1f} simulations/s")
    print(f"   b. open-loop simulate_batch    {open_s:6.2f} s  {n / open_s:7.1f} simulations/s  "
          f"(closed loop takes {serial.seconds / open_s:.2f}x its time)")
    print(f"   c. Python tick by tick ({len(sample)} rows) {py_s:6.2f} s  {len(sample) / py_s:7.1f} simulations/s  "
          f"(compiled: {figures['compiled_over_python_speedup_ratio']:.0f}x)")
    print(f"   d. 1 worker                    {one.seconds:6.2f} s  {one.sims_per_s:7.1f} simulations/s  "
          f"(cluster start {start1:.1f} s; the worker used {cores1:.2f} cores)")
    print(f"      2 workers                   {two.seconds:6.2f} s  {two.sims_per_s:7.1f} simulations/s  "
          f"(cluster start {start2:.1f} s; the workers used {cores2:.2f} cores, the machine {machine2:.2f} "
          f"of {os.cpu_count()})")
    print(f"      scaling 2 / 1 workers: {figures['scaling_2_over_1_ratio']:.2f}x "
          f"(per core the workers used: {figures['workers2_sims_per_core_s_over_workers1_ratio']:.2f}x); "
          f"tables identical: {same}")

    schedules = ", ".join(f'"const:{k / 100:g}"' for k in range(40))
    (folder / "tiny.toml").write_text(TINY.format(schedules=schedules))
    tiny = load_spec(folder / "tiny.toml")
    ctx, rows = plan.build(tiny)
    sim.run_task(ctx, rows[:1], 1)  # warm
    t0 = time.perf_counter()
    for r in rows:  # the same work in this process, one row at a time, one kernel thread (as on a worker)
        sim.run_task(ctx, [r], 1)
    base = time.perf_counter() - t0
    on1 = on_cluster(tiny, 1)[0]
    per_task = (on1.seconds - base) / on1.tasks
    figures["overhead_per_task_ms"] = 1e3 * per_task
    print(f"2. {on1.tasks} tasks of one 0.05 s simulation: here {1e3 * base:.0f} ms, 1 worker "
          f"{1e3 * on1.seconds:.0f} ms: overhead {1e3 * per_task:.1f} ms per task")
    load1 = os.getloadavg()
    figures["load_average_1min_before"] = load0[0]
    figures["load_average_1min_after"] = load1[0]
    figures["tables_identical_bool"] = float(same)
    print(f"load average (1 min) {load0[0]:.2f} before, {load1[0]:.2f} after, on {os.cpu_count()} cores")
    print(json.dumps({k: round(v, 4) if math.isfinite(v) else None for k, v in figures.items()}))


if __name__ == "__main__":
    main()
