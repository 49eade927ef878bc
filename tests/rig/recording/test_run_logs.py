"""Every run leaves an MCAP log: read back with the mcap reader, checked with ``rerun mcap``, recoverable."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

from sas_rig.rig.cli import main
from sas_rig.rig.recording.reader import read_log

RERUN = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))


def run_cli(capsys, *argv):
    code = main(["run", "--json", *argv])
    return code, json.loads(capsys.readouterr().out)


def rerun_check(path: Path) -> str:
    out = subprocess.run([RERUN, "mcap", "check", str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout


def messages(path: Path, topic: str):
    with open(path, "rb") as f:
        return [(m.log_time, m.data) for _, _, m in make_reader(f).iter_messages(topics=[topic])]


def test_a_run_writes_one_state_message_per_tick_and_its_configuration(capsys, tmp_path):
    code, s = run_cli(capsys, "--log-dir", str(tmp_path), "--name", "drop", "--duration", "1.0")
    log = Path(s["log"])
    assert code == 0 and log.parent == tmp_path
    assert log.name.endswith("_sim_drop.mcap") and log.name[:8].isdigit()
    with open(log, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic: c for c in summary.channels.values()}
        assert set(topics) == {"/sas/state", "/sas/events"}
        schema = summary.schemas[topics["/sas/state"].schema_id]
        assert schema.encoding == "jsonschema" and topics["/sas/state"].message_encoding == "json"
        assert json.loads(schema.data)["$id"] == "sas_rig.State/v1"
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert {"run", "backend", "model", "software", "host", "result"} <= set(meta)
    assert meta["run"]["controller"] == "schedule step:0@0,1@1" and meta["run"]["rate_hz"] == "1000.0"
    assert json.loads(meta["model"]["plant"])["damper"]["beta"] == 873.0
    state = messages(log, "/sas/state")
    assert len(state) == 1002 and s["ticks"] == 1001  # every tick, then the closing row
    first, last, closing = (json.loads(state[k][1]) for k in (0, -2, -1))
    assert first["theta_rad"] == pytest.approx(57 * 2 * 3.141592653589793 / 4096)  # 5 deg in encoder counts
    assert first["current_cmd_a"] == 0.0 and last["current_cmd_a"] == 1.0 and last["tick"] == 1000
    # the log says what happened last: 0 A at the next tick, no sample, and why
    assert closing["tick"] == 1001 and closing["t_s"] == pytest.approx(1.001) and closing["current_cmd_a"] == 0.0
    assert closing["theta_rad"] is None and closing["flags"] == 1024 and closing["stop_reason"] == "completed"
    events = [json.loads(d) for _, d in messages(log, "/sas/events")]
    assert [e["kind"] for e in events] == ["start", "controller", "controller", "stop"]
    assert events[2]["t_s"] == pytest.approx(1.0) and "1 A" in events[2]["detail"]
    assert events[-1]["t_s"] == pytest.approx(1.001)  # the stop event goes with the closing row
    assert "ok" in rerun_check(log)


def test_a_sim_run_logs_each_sample_s_device_time_its_virtual_sample_time(capsys, tmp_path):
    code, s = run_cli(capsys, "--backend", "sim", "--log-dir", str(tmp_path), "--duration", "0.5")
    assert code == 0
    log = Path(s["log"])
    *ticks, closing = (json.loads(d) for _, d in messages(log, "/sas/state"))
    assert len(ticks) == 501 and closing["flags"] == 1024 and closing["device_time_s"] is None
    for m in ticks:  # tick k's sample was taken at k periods of the sim's virtual time
        assert abs(m["device_time_s"] - m["tick"] * 1e-3) <= 1e-9, m
    st = read_log(log).state  # the packed rows say the same
    assert abs(st["device_time_s"][:-1] - st["tick"][:-1] * 1e-3).max() <= 1e-9
    assert math.isnan(st["device_time_s"][-1])
    assert main(["log", "info", "--json", str(log)]) == 0
    clock = json.loads(capsys.readouterr().out)["device_clock"]
    assert clock["stamped_rows"] == 501 and clock["steps_back"] == 0
    assert clock["spacing_min_us"] == clock["spacing_p50_us"] == clock["spacing_max_us"] == 1000.0
    assert "ok" in rerun_check(log)


def test_the_same_virtual_run_twice_gives_the_same_log_content(capsys, tmp_path):
    argv = ["--log-dir", str(tmp_path), "--duration", "0.5", "--schedule", "prbs:0,1,0.02,9", "--noise-deg", "0.02"]
    _, a = run_cli(capsys, *argv)
    _, b = run_cli(capsys, *argv)
    assert a["log"] != b["log"]  # never the same file
    for topic in ("/sas/state", "/sas/events"):
        assert messages(Path(a["log"]), topic) == messages(Path(b["log"]), topic)


def test_a_safety_stop_is_logged_as_a_fault(capsys, tmp_path):
    # released at 1 deg, driven at resonance with no current: the arm swings past the 3 deg limit
    code, s = run_cli(capsys, "--log-dir", str(tmp_path), "--theta-limit-deg", "3", "--theta0-deg", "1",
                      "--torque", "sine:3,1.66", "--schedule", "const:0")
    assert code == 20
    log = read_log(s["log"])
    assert log.events[-1]["kind"] == "fault" and "angle_limit" in log.events[-1]["detail"]
    assert not log.truncated and log.ticks == s["ticks"] > 10 and log.closed
    theta = log.state["theta_rad"][: log.ticks]
    assert abs(theta[-1]) <= 3 * 3.14159265 / 180 < abs(theta).max() * 1.2
    assert log.state["current_cmd_a"][-1] == 0.0 and log.state["tick"][-1] == log.state["tick"][-2] + 1
    (closing,) = [json.loads(d) for _, d in messages(Path(s["log"]), "/sas/state")][-1:]
    assert closing["stop_reason"] == "angle_limit"


def _children(pid: int) -> list[int]:
    try:
        return [int(x) for x in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:  # gone (FileNotFoundError), or dying while read (ProcessLookupError: ESRCH)
        return []


def _start_wall_run(tmp_path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "sas_rig.rig.cli", "run", "--clock", "wall", "--duration", "60",
                             "--log-dir", str(tmp_path), "--realtime", "off"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _wait_for_log(tmp_path, seconds=10.0) -> Path:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        logs = list(tmp_path.glob("*.mcap"))
        if logs and logs[0].stat().st_size > 0:
            return logs[0]
        time.sleep(0.05)
    raise AssertionError("no log appeared")


def _last_state_time_ns(path: Path) -> int:
    """Wall-clock time of the last state message (wall-clock runs log UTC nanoseconds)."""
    from sas_rig.rig.recording.reader import iter_records
    from mcap.records import Channel, Message

    state_ids, last = set(), 0
    for record, error in iter_records(path):
        if error is not None:
            break
        if isinstance(record, Channel) and record.topic == "/sas/state":
            state_ids.add(record.id)
        elif isinstance(record, Message) and record.channel_id in state_ids:
            last = max(last, record.log_time)
    return last


def _wait_for_rows(log: Path, seconds: float = 30.0) -> None:
    deadline = time.monotonic() + seconds
    while log.stat().st_size < 20_000 and time.monotonic() < deadline:
        time.sleep(0.05)  # until the loop runs and chunks reach the file


@pytest.mark.slow
def test_sigkill_of_the_loop_leaves_a_finished_log(tmp_path):
    proc = _start_wall_run(tmp_path)
    log = _wait_for_log(tmp_path)
    _wait_for_rows(log)
    time.sleep(1.0)
    killed_ns = time.time_ns()
    proc.kill()  # SIGKILL: no handler, no cleanup in the loop's process
    proc.wait(10)
    proc.stdout.close()  # not communicate(): the recorder, still finishing, holds the other ends
    proc.stderr.close()
    # the recorder sees the pipe close, finishes the file and exits by itself
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        run = read_log(log)
        if not run.truncated:
            break
        time.sleep(0.1)
    assert not run.truncated, run.problem
    assert run.duration_s > 0.5
    # what the loop sent before the kill is all there: at most a batch of rows (50 ms) is lost
    assert killed_ns - _last_state_time_ns(log) < 0.3e9
    rerun_check(log)


@pytest.mark.slow
def test_sigkill_of_loop_and_recorder_then_rig_recover(tmp_path, capsys):
    proc = _start_wall_run(tmp_path)
    log = _wait_for_log(tmp_path)
    _wait_for_rows(log)
    time.sleep(1.5)
    killed_ns = time.time_ns()
    recorder = _children(proc.pid)
    assert recorder, "recorder child not found"
    for pid in recorder:
        os.kill(pid, signal.SIGKILL)
    proc.kill()
    proc.communicate(timeout=10)  # both ends' holders are gone: reaped, and its pipes closed
    cut = read_log(log)
    assert cut.truncated
    assert main(["log", "info", str(log)]) == 4  # truncated: the input-data code, as with --json
    assert "rig recover" in capsys.readouterr().out
    assert main(["recover", str(log), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    fixed = Path(r["output"])
    assert not r["source_was_complete"]
    rerun_check(fixed)
    with open(fixed, "rb") as f:  # indexed again: the seeking reader and its summary work
        summary = make_reader(f).get_summary()
    n_state = next(summary.statistics.channel_message_counts[c.id] for c in summary.channels.values()
                   if c.topic == "/sas/state")
    # flushed at least every 0.5 s: the kill loses about a second at most
    assert killed_ns - _last_state_time_ns(fixed) < 1.0e9
    assert n_state > 500
    assert read_log(fixed).ticks == n_state


def test_the_loop_stops_at_zero_current_when_the_recorder_dies(tmp_path):
    from sas_rig.control.clock import WallClock
    from sas_rig.control.loop import run_loop
    from sas_rig.control.pacing import Pacer
    from sas_rig.control.schedules import ScheduleController, parse_schedule
    from sas_rig.control.supervisor import SafetyLimits, StopReason, Supervisor
    from sas_rig.rig.backends.sim import SimBackend, SimOptions
    from sas_rig.rig.recording.recorder import RecorderClient, RecorderError

    rec = RecorderClient(tmp_path / "x.mcap", virtual_time=False, start_unix_ns=time.time_ns())
    backend = SimBackend(SimOptions(), 1e-3, WallClock())
    commands = []
    orig = backend.command
    backend.command = lambda i: (commands.append(i), orig(i))[1]
    killed = []

    def publish(row):
        if row.tick >= 300 and not killed:  # at or after: a loaded machine may skip tick 300 itself
            rec._proc.kill()
            rec._proc.wait()
            killed.append(True)
        rec.row(row)

    try:
        with backend:
            result = run_loop(backend, ScheduleController(parse_schedule("const:1")),
                              Supervisor(SafetyLimits(), 1e-3), Pacer(1e-3, WallClock()), 5.0, publish=publish)
    finally:
        with pytest.raises(RecorderError, match="killed"):  # as the session does after any stop
            rec.close(timeout_s=10)  # (and the dead recorder's pipes are closed)
    assert result.reason is StopReason.LOG_FAILED and "recorder" in result.detail and "died" in result.detail
    assert commands[-1] == 0.0 and result.ticks < 1000, result
