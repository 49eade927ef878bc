"""rig fit, rig diagnose and rig simulate from files, end to end; bad files give named errors."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from sas_rig.models import PlantExtensions, SASPlant
from sas_rig.models.experiments.ident import generate, standard_experiment, with_drift
from sas_rig.models.identification.system.model import SystemModel
from sas_rig.rig.cli import main


def write_csv(path: Path, cols: dict) -> Path:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(list(cols))
        for row in zip(*cols.values()):
            w.writerow([repr(float(v)) for v in row])
    return path


@pytest.fixture(scope="module")
def rig_csvs(tmp_path_factory):
    """The standard experiment from a drifted plant, as CSV files with the angle in degrees."""
    folder = tmp_path_factory.mktemp("csv")
    truth = with_drift(SystemModel(SASPlant.paper_bouc_wen()), 5)
    tests = generate(truth, standard_experiment(), seed=5)
    train, held = [], []
    for t in tests:
        p = write_csv(folder / f"{t.name}.csv", {"t": t.t_s, "angle_deg": np.degrees(t.theta_rad), "I": t.current_a})
        (held if t.meta["held_out"] else train).append(p)
    return truth, train, held


def test_fit_from_csv_recovers_the_drifted_plant_and_loads_back(rig_csvs, tmp_path, capsys):
    truth, train, held = rig_csvs
    out = tmp_path / "fitted.json"
    code = main(["fit", *map(str, train), "--held-out", *map(str, held), "--columns",
                 "theta=angle_deg:deg,current=I", "-o", str(out), "--json"])
    assert code == 0
    r = json.loads(capsys.readouterr().out)
    d = truth.plant.damper
    assert r["params"]["k1_nm_per_rad"] == pytest.approx(truth.plant.k1_nm_per_rad, rel=0.01)
    assert r["params"]["damper.c1"] == pytest.approx(d.c1, rel=0.05)
    assert r["params"]["damper.alpha2"] == pytest.approx(d.alpha2, rel=0.05)
    assert r["identifiable"]["friction_1A_nm"] == pytest.approx(d.friction_level_nm(1.0), rel=0.02)
    assert all(v < 1.3 for v in r["rmse_held_out_over_floor"].values())
    assert r["stderr"]["damper.c1"] > 0 and r["largest_correlations"]
    # the parameter file drives the sim backend and the compensator
    assert main(["run", "--plant", str(out), "--log-dir", str(tmp_path), "--duration", "0.3", "--json"]) == 0
    capsys.readouterr()
    assert main(["run", "--controller", "damping:3", "--compensator-plant", str(out), "--log-dir", str(tmp_path),
                 "--duration", "0.3", "--json"]) == 0


@pytest.mark.slow
def test_diagnose_names_a_hidden_friction_in_logs_of_the_standard_experiment(tmp_path, capsys):
    # a plant file with dry friction drives the simulated rig; the nominal model does not know it
    plant = dataclasses.replace(SASPlant.paper_bouc_wen(), extensions=PlantExtensions(coulomb_friction_nm=0.12))
    pf = tmp_path / "truth.json"
    pf.write_text(json.dumps({"plant": dataclasses.asdict(plant)}))
    logs = tmp_path / "logs"
    assert main(["run", "--schedule", "ident", "--plant", str(pf), "--noise-deg", "0.02", "--name", "id",
                 "--log-dir", str(logs), "--json"]) == 0
    capsys.readouterr()
    report = tmp_path / "report"
    assert main(["diagnose", *map(str, sorted(logs.glob("*.mcap"))), "--json", "--report", str(report)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d) >= {"baseline", "findings", "extended", "untestable"}
    # the standard experiment's held-out drops (3 deg) lie inside its 5 deg drops' decay: no extrapolation warned
    assert "standard identification experiment" in d["split"]["policy"] and d["split"]["warnings"] == []
    assert [f["effect"] for f in d["findings"]] == ["coulomb_friction"]
    assert d["findings"][0]["params"]["extensions.coulomb_friction_nm"] == pytest.approx(0.12, rel=0.15)
    assert d["findings"][0]["rmse_after"] < d["findings"][0]["rmse_before"]
    assert (report / "diagnosis.md").read_text().count("coulomb_friction") >= 1
    assert (report / "residuals.png").stat().st_size > 10_000


@pytest.mark.parametrize("content, match", [
    ("t,angle\n0,0\n", "cannot tell the level from the columns t, angle"),
    ("t,theta,current\n" + "".join(f"{k * 1e-3},0,0\n" for k in range(20)).replace("0.005,0,0", "0.004,0,0"),
     "row 6: time 0.004 repeats 0.004"),
    ("t,theta,current\n" + "".join(f"{k * 1e-3},{'nan' if k == 12 else 0},0\n" for k in range(20)),
     "column 'theta', row 13"),
    ("t,theta,current\n" + "".join(f"{k * 1e-3},{5 if k else 0},0\n" for k in range(20)), "is the column in degrees"),
    ("t,theta,current\n0,0,abc\n", "'abc' is not a number"),
])
def test_bad_files_name_file_column_and_row(tmp_path, capsys, content, match):
    f = tmp_path / "bad.csv"
    f.write_text(content)
    code = main(["fit", str(f), "--held-out"])
    assert code == 4
    err = capsys.readouterr().err
    assert match in err and "bad.csv" in err and "Traceback" not in err


def test_simulate_writes_the_predicted_angle(tmp_path, capsys):
    t = np.arange(2001) * 1e-3
    inp = write_csv(tmp_path / "in.csv", {"t": t, "torque_in": 2 * np.sin(2 * np.pi * 1.66 * t)})
    out = tmp_path / "out.csv"
    # the paper's plant depends on the current: an input without it is refused, not taken as 0 A
    assert main(["simulate", "--plant", "bouc-wen", "--input", str(inp), "-o", str(out)]) == 4
    assert not out.exists()
    assert main(["simulate", "--plant", "bouc-wen", "--input", str(inp), "-o", str(out), "--current-a", "0"]) == 0
    rows = list(csv.DictReader(Path(out).read_text().splitlines()))
    assert len(rows) == 2001 and set(rows[0]) == {"t", "theta"}
    theta = np.array([float(r["theta"]) for r in rows])
    assert 0.5 < np.degrees(np.abs(theta).max()) < 20
    assert main(["simulate", "--plant", "bouc-wen", "--input", str(inp), "-o", str(out), "--current-a", "0"]) == 6  # never overwrites


def test_element_fit_on_the_utfsm_bench_data(shared_data, tmp_path, capsys):
    folder = shared_data / "mr-damper-utfsm"
    files = sorted(folder.glob("*.txt"))
    results = {}
    for model in ("bingham", "lugre"):
        out = tmp_path / f"{model}.json"
        assert main(["fit", *map(str, files), "--model", model, "--json", "-o", str(out)]) == 0
        results[model] = json.loads(capsys.readouterr().out)
    held = {m: np.sqrt(np.mean(np.square(list(r["nrmse_held_out"].values())))) for m, r in results.items()}
    assert len(results["lugre"]["nrmse_held_out"]) == 7  # other amplitudes, frequencies and a current
    assert held["lugre"] < 0.9 * held["bingham"]  # the hysteresis model beats the memoryless one
    assert held["lugre"] < 0.25
    # the element parameter file simulates new motion
    t = np.arange(1000) * 5e-3
    inp = write_csv(tmp_path / "motion.csv", {"t": t, "x": 0.01 * np.sin(2 * np.pi * t), "current": np.full(t.size, 0.5)})
    assert main(["simulate", "--plant", str(tmp_path / "lugre.json"), "--input", str(inp), "-o",
                 str(tmp_path / "force.csv")]) == 0
    force = np.array([float(r["force"]) for r in csv.DictReader(Path(tmp_path / "force.csv").read_text().splitlines())])
    assert 100 < np.abs(force).max() < 3000


@pytest.mark.slow
def test_element_diagnosis_on_the_utfsm_data_writes_its_report(shared_data, tmp_path, capsys):
    files = sorted((shared_data / "mr-damper-utfsm").glob("*.txt"))
    report = tmp_path / "report"
    ext = tmp_path / "bouc_wen_extended.json"
    assert main(["diagnose", *map(str, files), "--model", "bouc-wen", "--json", "--report", str(report),
                 "-o", str(ext)]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["level"] == "element" and len(d["held_out"]) == 7
    # this damper's velocity column is a backward difference of x (half a sample late) and the files were
    # smoothed over a tenth of each test's period: both are named, and the held-out error falls
    found = {f["effect"] for f in d["findings"]}
    assert found >= {"measurement_filter", "cycle_average"}, d["findings"]
    assert d["extended"]["nrmse_held_out_rms"] < 0.85 * d["baseline"]["nrmse_held_out_rms"]
    assert any(u["effect"] == "current_lag" for u in d["untestable"])  # constant current in every file
    md = (report / "diagnosis.md").read_text()
    assert "cycle_average" in md and "current_lag" in md
    assert (report / "element_residuals.png").stat().st_size > 20_000
    # the extended model is a parameter file that predicts the force of new motion
    t = np.arange(1000) * 5e-3
    inp = write_csv(tmp_path / "motion.csv", {"t": t, "x": 0.01 * np.sin(2 * np.pi * t), "current": np.full(t.size, 0.5)})
    assert main(["simulate", "--plant", str(ext), "--input", str(inp), "-o", str(tmp_path / "f.csv")]) == 0
    force = np.array([float(r["force"]) for r in csv.DictReader(Path(tmp_path / "f.csv").read_text().splitlines())])
    assert 100 < np.abs(force).max() < 3000
