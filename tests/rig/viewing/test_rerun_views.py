"""Rerun recordings of runs and replays, read back with rerun's own reader; PNG figures of logs."""

from __future__ import annotations

import json
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
import rerun.chunk as rrc

from sas_rig.rig.emulator.launch import default_sigint
from sas_rig.rig.cli import main
from sas_rig.rig.recording.reader import _read_stream, read_log

RERUN = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))


def entity_rows(rrd: Path) -> dict[str, int]:
    counts: dict[str, int] = {}
    for chunk in rrc.RrdReader(rrd).stream():
        if not chunk.is_static:
            counts[chunk.entity_path] = counts.get(chunk.entity_path, 0) + chunk.num_rows
    return counts


def scalars(rrd: Path, entity: str) -> tuple[np.ndarray, np.ndarray]:
    t, v = [], []
    for chunk in rrc.RrdReader(rrd).stream():
        if chunk.entity_path == entity and not chunk.is_static:
            rb = chunk.to_record_batch()
            t.extend(rb.column("time").cast(pa.int64()).to_pylist())
            v.extend(x[0] for x in rb.column("Scalars:scalars").to_pylist())
    order = np.argsort(t)
    return np.array(t)[order] * 1e-9, np.array(v)[order]


@pytest.fixture(scope="module")
def run_log(tmp_path_factory):
    folder = tmp_path_factory.mktemp("logs")
    rrd = folder / "live.rrd"
    assert main(["run", "--log-dir", str(folder), "--duration", "1.5", "--schedule", "step:0@0,1@0.5",
                 "--view", f"save={rrd}"]) == 0
    return next(folder.glob("*.mcap")), rrd


def test_run_view_saves_every_tick_with_the_logged_values(run_log):
    log_path, rrd = run_log
    log = read_log(log_path)
    rows = entity_rows(rrd)
    for entity in ("/angle/theta_deg", "/torque/damper_nm", "/loop/lateness_us", "/hysteresis/torque_vs_velocity"):
        assert rows[entity] == log.ticks, entity
    assert rows["/current/commanded_a"] == log.ticks + 1  # and the closing 0 A
    assert rows["/events"] == len(log.events)
    n = log.ticks
    t, theta = scalars(rrd, "/angle/theta_deg")
    np.testing.assert_allclose(t, log.state["t_s"][:n], atol=1e-9)
    np.testing.assert_allclose(theta, np.degrees(log.state["theta_rad"][:n]), rtol=1e-12)
    _, cur = scalars(rrd, "/current/commanded_a")
    assert cur[0] == 0.0 and cur[-2] == 1.0 and cur[-1] == 0.0


def test_fast_and_stream_readers_agree(run_log):
    log_path, _ = run_log
    fast, slow = read_log(log_path), _read_stream(log_path)
    assert not fast.truncated and not slow.truncated
    for key in ("tick", "theta_rad", "current_cmd_a", "damper_torque_nm", "flags", "seq"):
        np.testing.assert_array_equal(fast.state[key], slow.state[key])
    np.testing.assert_allclose(fast.state["lateness_us"], slow.state["lateness_us"], atol=1e-3)
    np.testing.assert_allclose(fast.state["device_time_s"], slow.state["device_time_s"], rtol=0, atol=1e-9)
    assert fast.events == slow.events


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_live_view_streams_to_a_headless_rerun_server(tmp_path, sigint_reaches_children):
    port = _free_port()
    saved = tmp_path / "received.rrd"
    server = subprocess.Popen([RERUN, "--bind", "127.0.0.1", "--port", str(port), "--save", str(saved)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, preexec_fn=default_sigint)
    try:
        deadline = time.monotonic() + 60  # generous: the viewer binary starts slowly on a loaded machine
        while time.monotonic() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.1)
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        code = main(["run", "--log-dir", str(tmp_path), "--duration", "0.5", "--view", f"connect={url}"])
        assert code == 0
        time.sleep(1.0)
    finally:
        server.send_signal(signal.SIGINT)
        server.communicate(timeout=60)  # reaped, and its stderr pipe closed
    rows = entity_rows(saved)
    assert rows["/angle/theta_deg"] == 501


def test_replay_side_by_side_and_resimulated(run_log, tmp_path, capsys):
    log_path, _ = run_log
    second = tmp_path / "second.mcap"
    shutil.copy(log_path, second)
    both = tmp_path / "both.rrd"
    assert main(["replay", str(log_path), str(second), "--speed", "max", "-o", str(both)]) == 0
    rows = entity_rows(both)
    ticks = read_log(log_path).ticks
    prefixed = [e for e in rows if e.endswith("/angle/theta_deg")]
    assert len(prefixed) == 2 and all(rows[e] == ticks for e in prefixed)
    # re-simulated through the model it was made with: the residual is encoder quantisation only
    same = tmp_path / "same.rrd"
    assert main(["replay", str(log_path), "--speed", "max", "-o", str(same), "--resimulate"]) == 0
    _, resid = scalars(same, "/residual/theta_deg")
    assert resid.size == ticks and np.max(np.abs(resid)) < 360 / 4096
    # ... and through the Dahl model: the replay shows what that simulation gets wrong
    other = tmp_path / "dahl.rrd"
    assert main(["replay", str(log_path), "--speed", "max", "-o", str(other), "--resimulate",
                 "--plant", "dahl"]) == 0
    _, resid_dahl = scalars(other, "/residual/theta_deg")
    assert np.sqrt(np.mean(resid_dahl**2)) > 10 * np.sqrt(np.mean(resid**2))
    assert "RMS residual" in capsys.readouterr().out


def test_replay_at_recorded_speed_takes_the_recorded_time(run_log, tmp_path):
    log_path, _ = run_log
    t0 = time.monotonic()
    assert main(["replay", str(log_path), "--speed", "3", "-o", str(tmp_path / "x.rrd")]) == 0
    assert 0.4 < time.monotonic() - t0 < 3.0  # 1.5 s of log at 3x


def test_a_truncated_log_replays_what_is_readable(run_log, tmp_path, capsys):
    log_path, _ = run_log
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(log_path.read_bytes()[: log_path.stat().st_size // 2])
    out = tmp_path / "cut.rrd"
    assert main(["replay", str(cut), "--speed", "max", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "truncated" in text
    n = entity_rows(out)["/angle/theta_deg"]
    assert 0 < n < read_log(log_path).ticks


def test_replay_rejects_bad_speed_and_non_mcap_files(tmp_path, capsys):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    assert main(["replay", str(junk), "--speed", "max", "-o", str(tmp_path / "j.rrd")]) == 4
    assert "not an MCAP file" in capsys.readouterr().err
    assert main(["replay", str(junk), "--speed", "-2"]) == 3


def test_plot_writes_the_figures(run_log, tmp_path, capsys):
    import matplotlib.image as mpimg

    log_path, _ = run_log
    assert main(["plot", str(log_path), "--out-dir", str(tmp_path), "--resimulate", "--json"]) == 0
    written = json.loads(capsys.readouterr().out)
    for key in ("traces", "hysteresis", "residuals"):
        img = mpimg.imread(written[key])
        assert img.shape[0] > 300 and img.shape[1] > 500
        assert img.std() > 0.01  # not a blank canvas
    assert written["residual_rmse_deg"] < 0.05
