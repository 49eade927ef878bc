"""The same answer everywhere: a sweep on a LocalCluster of 2 worker processes gives the serial table, and
rig fit / rig diagnose --scheduler give the serial result. One cluster serves the whole module (its start-up
is the cost)."""

from __future__ import annotations

import pytest

from rig.cli import main
from rig.sweep.spec import load_spec
from rig.sweep.study import run_study
from rig.sweep.table import read_table, tables_equal as same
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

    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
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


def test_cluster_and_serial_tables_are_identical(client, spec_path):
    spec = load_spec(spec_path)
    serial = run_study(spec).table
    with distributed.get_task_stream(client) as ts:
        clustered = run_study(spec, client=client)
    assert clustered.tasks == 10 and clustered.workers == 2
    assert len({t["worker"] for t in ts.data if t["key"].startswith("rig-")}) == 2  # both workers took tasks
    assert same(serial, clustered.table)
    assert set(serial["status"]) == {"ok"} and len(serial["row"]) == 30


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
