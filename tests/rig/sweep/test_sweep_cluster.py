"""The same answer everywhere: a sweep on a LocalCluster of 2 worker processes gives the serial table, and
rig fit / rig diagnose --scheduler give the serial result. One cluster serves the whole module (its start-up
is the cost)."""

from __future__ import annotations

import pytest

from sas_rig.rig.cli import main
from sas_rig.rig.sweep.spec import load_spec
from sas_rig.rig.sweep.study import run_study
from sas_rig.rig.sweep.table import read_table, tables_equal as same
from sweep_files import fit_file

distributed = pytest.importorskip("distributed")

SPEC = """
[study]
seed = 11
settle_s = 0.5
rows_per_task = 3

[plant]
model = "{fit}"

[uncertainty]
draws = 3
params = ["damper.c1", "k1_nm_per_rad"]

[sensor]
noise_deg = 0.05

[excitation]
torque = ["sine:2,1.66", "drum:6,1.66"]
durations_s = [1.5]

[[law]]
spec = "schedule"
schedules = ["const:0", "prbs:0,1,0.05,3"]

[[law]]
spec = "skyhook"

[[law]]
spec = "damping:{{gain}}"
gains = [2, 6]
"""


@pytest.fixture(scope="module")
def client():
    import logging

    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                       silence_logs=logging.ERROR)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture
def spec_path(tmp_path):
    path = tmp_path / "mc.toml"
    path.write_text(SPEC.format(fit=fit_file(tmp_path)))
    return path


@pytest.mark.slow
def test_cluster_and_serial_tables_are_identical(client, spec_path):
    spec = load_spec(spec_path)
    serial = run_study(spec).table
    with distributed.get_task_stream(client) as ts:
        clustered = run_study(spec, client=client)
    assert clustered.tasks == 10 and clustered.workers == 2
    assert len({t["worker"] for t in ts.data if t["key"].startswith("rig-")}) == 2  # both workers took tasks
    assert same(serial, clustered.table)
    assert set(serial["status"]) == {"ok"} and len(serial["row"]) == 30


@pytest.mark.slow
def test_a_study_run_again_on_the_same_client_gives_the_same_table(client, spec_path):
    """As in a notebook: one study after another on one cluster. Scattered by its content, the second call's
    context once took the first call's key, whose release then reached the scheduler after the scatter: every
    task of every other call failed with "lost dependencies" (100 of 200 calls of map_tasks in a row)."""
    spec = load_spec(spec_path)
    first = run_study(spec, client=client).table
    for _ in range(5):
        assert same(first, run_study(spec, client=client).table)


def test_cli_on_a_scheduler_writes_the_serial_table(client, spec_path, tmp_path, capsys):
    import json

    assert main(["sweep", str(spec_path), "--serial", "-o", str(tmp_path / "s.csv"), "--no-plot", "--json"]) == 0
    capsys.readouterr()
    assert main(["sweep", str(spec_path), "--scheduler", client.scheduler.address, "--rows-per-task", "4",
                 "-o", str(tmp_path / "c.parquet"), "--json"]) == 0
    out = capsys.readouterr()
    summary = json.loads(out.out)  # stdout is the one JSON object
    assert summary["workers"] == 2 and summary["tasks"] == 8 and len(summary["figures"]) == 4
    assert all((tmp_path / f"c_{m}.png").stat().st_size > 5000 for m in ("rms_angle_deg", "mean_current_a"))
    assert same(read_table(tmp_path / "s.csv"), read_table(tmp_path / "c.parquet"))


def test_an_unreachable_scheduler_is_one_line(spec_path, tmp_path, capsys):
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code = main(["sweep", str(spec_path), "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout-s", "1", "--no-plot",
                 "-o", str(tmp_path / "x.csv")])
    err = capsys.readouterr().err
    assert code == 9 and err.count("\n") == 1 and "cannot reach the Dask scheduler" in err
    assert not (tmp_path / "x.csv").exists()


# ---------------------------------------------------------------- rig fit / rig diagnose --scheduler

def write_tests(folder, duration_s: float):
    """Three short tests of the standard experiment from a drifted plant (CSV, angle in degrees)."""
    import csv

    import numpy as np

    from sas_rig.models import SASPlant
    from sas_rig.models.experiments.ident import generate, standard_experiment, with_drift
    from sas_rig.models.identification.system.model import SystemModel

    names = ("drop_5deg_1A", "step_5deg_0to1A_at_0.15s", "drop_3deg_0.5A")
    specs = [s for s in standard_experiment(duration_s) if s.name in names]
    paths = {}
    for t in generate(with_drift(SystemModel(SASPlant.paper_bouc_wen()), 5), specs, seed=5):
        paths[t.name] = folder / f"{t.name}.csv"
        with open(paths[t.name], "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t", "angle_deg", "I"])
            w.writerows([repr(float(v)) for v in row] for row in zip(t.t_s, np.degrees(t.theta_rad), t.current_a))
    return [str(paths[n]) for n in names[:2]], [str(paths[names[2]])]


@pytest.fixture(scope="module")
def serial_fit(tmp_path_factory):
    """rig fit on two training files and one held out, serially, with its parameter file."""
    import json

    folder = tmp_path_factory.mktemp("fit")
    train, held = write_tests(folder, 2.0)
    args = ["fit", *train, "--held-out", *held, "--columns", "theta=angle_deg:deg,current=I", "--json"]
    out = folder / "fitted.json"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main([*args, "-o", str(out)]) == 0
    return args, json.loads(buf.getvalue()), out


def test_fit_on_a_scheduler_gives_the_serial_result(client, serial_fit, capsys):
    import json

    args, serial, _ = serial_fit
    assert main([*args, "--scheduler", client.scheduler.address]) == 0
    remote = json.loads(capsys.readouterr().out)
    assert remote == {k: v for k, v in serial.items() if k != "output"}  # every number, the split, the grids


def test_fit_writes_its_full_correlation_matrix(serial_fit):
    import json

    import numpy as np

    from sas_rig.rig.params_file import read_params
    from sas_rig.rig.plants import load_plant

    _, result, path = serial_fit
    c = json.loads(path.read_text())["fit"]["correlation"]
    assert c["names"] == list(result["params"])
    r = np.array(c["matrix"], dtype=float)
    assert r.shape == (len(c["names"]),) * 2 and np.all(np.isfinite(r))
    assert np.allclose(r, r.T, atol=1e-12) and np.allclose(np.diag(r), 1.0, atol=1e-9)
    assert np.linalg.eigvalsh(r).min() > -1e-9  # a correlation matrix: positive semi-definite
    for a, b, v in result["largest_correlations"]:  # the strongest pairs the report lists are its entries
        assert r[c["names"].index(a), c["names"].index(b)] == pytest.approx(v, abs=1e-12)
    # the file still reads where parameter files are read (the key is an addition)
    read_params(path)
    load_plant(str(path))


def test_a_sweep_draws_plants_from_a_real_fit(serial_fit, tmp_path):
    import numpy as np

    from sas_rig.rig.sweep import plan

    _, result, path = serial_fit
    spec = tmp_path / "mc.toml"
    spec.write_text(SPEC.replace("{fit}", str(path)).replace("{{gain}}", "{gain}")
                    .replace('params = ["damper.c1", "k1_nm_per_rad"]', "").replace("draws = 3", "draws = 2000"))
    ctx, rows = plan.build(load_spec(spec))
    assert ctx.param_names == tuple(result["params"])
    x = np.array([r.params for r in rows if r.law == "skyhook" and r.torque == "sine:2,1.66"])
    se = np.array([result["stderr"][n] for n in ctx.param_names])
    assert np.all(np.abs(x.std(axis=0) / se - 1) < 4.5 / np.sqrt(2 * len(x)))


@pytest.mark.slow
def test_diagnose_on_a_scheduler_gives_the_serial_result(client, tmp_path, capsys):
    import json

    train, held = write_tests(tmp_path, 1.0)
    args = ["diagnose", *train, "--held-out", *held, "--columns", "theta=angle_deg:deg,current=I", "--json"]
    assert main(args) == 0
    serial = json.loads(capsys.readouterr().out)
    assert main([*args, "--scheduler", client.scheduler.address]) == 0
    assert json.loads(capsys.readouterr().out) == serial


def test_two_sweeps_at_once_each_take_a_free_port():
    # a LocalCluster's dashboard_address=None still binds 8787: a second sweep beside the first printed Dask's
    # "Port 8787 is already in use" warning (an error under this suite's filterwarnings)
    from sas_rig.rig.sweep.cluster import dask_client

    with dask_client(workers=1) as a, dask_client(workers=1) as b:
        links = {a.dashboard_link, b.dashboard_link}
    assert len(links) == 2 and not any(":8787/" in link for link in links), links
