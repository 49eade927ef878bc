"""``rig replay --json`` and the ``--from/--to`` window of replay and plot, read back with rerun's own reader."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
import rerun.chunk as rrc

from sas_rig.rig.cli import main
from sas_rig.rig.recording.reader import read_log


@pytest.fixture(scope="module")
def drop_log(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("logs")
    assert main(["run", "--log-dir", str(folder), "--duration", "1", "--schedule", "step:0@0,1@0.5"]) == 0
    return next(folder.glob("*.mcap"))


def _times(rrd: Path, entity: str) -> np.ndarray:
    t = []
    for chunk in rrc.RrdReader(rrd).stream():
        if chunk.entity_path == entity and not chunk.is_static:
            t.extend(chunk.to_record_batch().column("time").cast(pa.int64()).to_pylist())
    return np.sort(np.array(t)) * 1e-9


def _last_json(text: str) -> dict:
    return json.loads(text.strip().splitlines()[-1])


def test_replay_json_names_the_file_and_the_rrd_holds_the_window(drop_log, tmp_path, capsys):
    log = read_log(drop_log)
    t = log.state["t_s"]
    expected = t[(t >= 0.4) & (t <= 0.8)]
    assert main(["replay", str(drop_log), "-o", "out.rrd", "--speed", "max", "--from", "0.4", "--to", "0.8",
                 "--json", "--resimulate"]) == 0
    captured = capsys.readouterr()
    out = _last_json(captured.out)
    assert out["saved"] == "out.rrd" and out["target"] == "save" and out["logs"] == [str(drop_log)]
    assert out["ticks"] == out["rows"] == expected.size == 401
    assert out["window"] == {"from_s": 0.4, "to_s": 0.8}
    assert "RMS residual" in captured.err  # the text lines go to stderr: stdout is the JSON
    np.testing.assert_allclose(_times(tmp_path / "out.rrd", "/angle/theta_deg"), expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(_times(tmp_path / "out.rrd", "/events"), [0.5], atol=1e-9)  # the 1 A step only
    (sim,) = out["resimulated"]
    assert sim["log"] == str(drop_log) and 0 < sim["residual_rmse_deg"] < 360 / 4096  # quantisation only


def test_replay_json_of_the_whole_log(drop_log, tmp_path, capsys):
    assert main(["replay", str(drop_log), "-o", "all.rrd", "--json"]) == 0
    out = _last_json(capsys.readouterr().out)
    log = read_log(drop_log)
    assert out["ticks"] == log.ticks and out["rows"] == log.ticks + 1 and out["events"] == len(log.events)
    assert out["speed"] == "max" and out["resimulated"] == [] and out["window"] == {"from_s": None, "to_s": None}
    assert _times(tmp_path / "all.rrd", "/angle/theta_deg").size == log.ticks


def test_replay_refuses_a_window_outside_the_log(drop_log, tmp_path, capsys):
    assert main(["replay", str(drop_log), "-o", "x.rrd", "--from", "3"]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--from 3: outside" in err and "from 0 to 1 s" in err
    assert not (tmp_path / "x.rrd").exists()


def test_plot_of_a_window_names_its_figures_for_it(drop_log, tmp_path, capsys):
    assert main(["plot", str(drop_log), "--out-dir", "figs", "--from", "0.4", "--to", "0.8", "--json"]) == 0
    written = _last_json(capsys.readouterr().out)
    assert Path(written["traces"]).name == f"{drop_log.stem}_0.4s-0.8s_traces.png"
    assert all(Path(p).is_file() for k, p in written.items())
    assert main(["plot", str(drop_log), "--out-dir", "figs", "--from", "0.8", "--to", "0.4"]) == 3
    assert "--from 0.8 is not before --to 0.4" in capsys.readouterr().err
