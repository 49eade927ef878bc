"""Benchmark: ``rig sweep`` on Dask - simulations per second serially and on 1 and 2 local workers, the
scaling ratio, and the cost of one task.

1. A robustness study (the shape of docs/sweeps/robustness.toml, smaller): passive 0 A / 1 A (open loop,
   simulate_batch), skyhook, damping:4 and restoring (closed loop, tick by tick) on two drum torques, 10 s
   each, over 16 plants drawn from a fit's uncertainty: 160 simulations in tasks of 4.
   Run serially (this process, no Dask), then on a LocalCluster of 1 and of 2 worker processes (one thread
   each); the three tables must be identical.
2. Overhead per task: 40 tasks of one 0.05 s open-loop simulation each on one worker, against the same rows
   run here one at a time with one kernel thread: (cluster wall - local wall) / tasks. Cluster start-up is
   timed apart.

The machine's 2 cores may be shared with other work: the ratio is what this machine gave, not a law.
Run:  python benchmarks/sweep.py          (about a minute)
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import tempfile
import time
from pathlib import Path

from distributed import Client, LocalCluster

from models.plant import SASPlant
from rig.sweep import plan
from rig.sweep.simulate import run_task
from rig.sweep.spec import load_spec
from rig.sweep.study import run_study
from rig.sweep.table import tables_equal

STUDY = """
[study]
seed = 7
settle_s = 3.0
rows_per_task = 4
[plant]
model = "{fit}"
[uncertainty]
draws = 16
[sensor]
noise_deg = 0.02
[excitation]
torque = ["sine:2,1.66", "drum:6,1.66,2"]
durations_s = [10.0]
[[law]]
spec = "schedule"
schedules = ["const:0", "const:1"]
[[law]]
spec = "skyhook"
[[law]]
spec = "damping:4"
[[law]]
spec = "restoring"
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


def on_cluster(spec, workers: int):
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    client = Client(cluster)
    started = time.perf_counter() - t0
    try:
        ctx, rows = plan.build(spec)  # warm-up: imports, the kernel and each law once in every worker
        warm = list({r.law + r.schedule: r for r in rows}.values())
        client.run(run_task, ctx, warm, 1)
        return run_study(spec, client=client), started
    finally:
        client.close()
        cluster.close()


def main() -> None:
    figures: dict[str, float] = {}
    folder = Path(tempfile.mkdtemp(prefix="sweep_bench_"))
    (folder / "study.toml").write_text(STUDY.format(fit=fit_file(folder)))
    spec = load_spec(folder / "study.toml")

    ctx, rows = plan.build(spec)
    run_task(ctx, list({r.law + r.schedule: r for r in rows}.values()))  # warm-up, as the workers get
    serial = run_study(spec)
    figures["serial_sims_per_s"] = serial.sims_per_s
    one, start1 = on_cluster(spec, 1)
    two, start2 = on_cluster(spec, 2)
    same = tables_equal(serial.table, one.table) and tables_equal(serial.table, two.table)
    figures["workers1_sims_per_s"] = one.sims_per_s
    figures["workers2_sims_per_s"] = two.sims_per_s
    figures["scaling_2_over_1_ratio"] = two.sims_per_s / one.sims_per_s
    figures["cluster_start_1_worker_s"] = start1
    figures["cluster_start_2_workers_s"] = start2
    n = len(serial.rows)
    print(f"1. study: {n} simulations of 10 s (2 of the 5 laws open loop, 3 closed loop), {serial.tasks} tasks of 4")
    print(f"   serial (no Dask)   {serial.seconds:6.2f} s  {serial.sims_per_s:6.2f} simulations/s")
    print(f"   1 worker           {one.seconds:6.2f} s  {one.sims_per_s:6.2f} simulations/s  (cluster start {start1:.1f} s)")
    print(f"   2 workers          {two.seconds:6.2f} s  {two.sims_per_s:6.2f} simulations/s  (cluster start {start2:.1f} s)")
    print(f"   scaling 2 / 1 workers: {figures['scaling_2_over_1_ratio']:.2f}x; tables identical: {same}")

    schedules = ", ".join(f'"const:{k / 100:g}"' for k in range(40))
    (folder / "tiny.toml").write_text(TINY.format(schedules=schedules))
    tiny = load_spec(folder / "tiny.toml")
    ctx, rows = plan.build(tiny)
    run_task(ctx, rows[:1], 1)  # warm
    t0 = time.perf_counter()
    for r in rows:  # the same work in this process, one row at a time, one kernel thread (as on a worker)
        run_task(ctx, [r], 1)
    base = time.perf_counter() - t0
    on1, _ = on_cluster(tiny, 1)
    per_task = (on1.seconds - base) / on1.tasks
    figures["overhead_per_task_ms"] = 1e3 * per_task
    print(f"2. {on1.tasks} tasks of one 0.05 s simulation: here {1e3 * base:.0f} ms, 1 worker "
          f"{1e3 * on1.seconds:.0f} ms: overhead {1e3 * per_task:.1f} ms per task")
    figures["tables_identical_bool"] = float(same)
    print(json.dumps({k: round(v, 4) if math.isfinite(v) else None for k, v in figures.items()}))


if __name__ == "__main__":
    main()
