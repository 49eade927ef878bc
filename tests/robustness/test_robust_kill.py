"""Kill tests: the recorder, the emulator and the loop's process die, the disk fills, a Ctrl-C goes to the
whole process group. Every way out ends at 0 A with one line, its exit code and a readable log."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sas_rig.rig.emulator.launch import default_sigint
from sas_rig.rig.recording.reader import read_log


def children(pid: int) -> list[int]:
    try:
        return [int(x) for x in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:  # gone (FileNotFoundError), or dying while read (ProcessLookupError: ESRCH)
        return []


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:  # a short-lived child of the run ended between the listing and this read (seen under load)
        return ""


def end(proc: subprocess.Popen) -> None:
    """Kill the run if it still runs and close its pipes, also when the test failed before reading them."""
    proc.kill()
    for pipe in (proc.stdout, proc.stderr):
        if pipe is not None and not pipe.closed:
            pipe.close()
    proc.wait(10)


def child_running(parent: int, module: str, timeout_s: float = 20.0) -> int:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for pid in children(parent):
            if module in cmdline(pid):
                return pid
        time.sleep(0.02)
    raise AssertionError(f"no {module} child of {parent}")


def wait_for_ticks(log_dir: Path, min_bytes: int = 2500, timeout_s: float = 30.0) -> Path:
    """Until the loop runs and its rows reach the log."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        logs = list(log_dir.glob("*.mcap"))
        if logs and logs[0].stat().st_size >= min_bytes:
            return logs[0]
        time.sleep(0.05)
    raise AssertionError("the run did not start logging")


def start_run(log_dir: Path, *extra: str, new_session: bool = False) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "sas_rig.rig.cli", "run", "--json", "--clock", "wall", "--duration", "60",
                             "--realtime", "off", "--log-dir", str(log_dir), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=new_session,
                            preexec_fn=default_sigint)


def one_line(err: str) -> str:
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


@pytest.mark.slow
def test_a_killed_recorder_is_a_safety_stop_and_the_log_is_rebuilt_to_the_stop(tmp_path):
    proc = start_run(tmp_path, "--schedule", "const:1")
    try:
        recorder = child_running(proc.pid, "sas_rig.rig.recording.recorder")
        wait_for_ticks(tmp_path)
        time.sleep(0.5)
        os.kill(recorder, signal.SIGKILL)
        out, err = proc.communicate(timeout=30)
    finally:
        end(proc)
    s = json.loads(out)
    assert proc.returncode == 27 and s["stop_reason"] == "log_failed"
    line = one_line(err)
    assert "stopped at 0 A" in line and "killed (SIGKILL)" in line and "rebuilt" in line
    log = read_log(s["log"])
    assert not log.truncated and log.closed
    # every tick the loop ran is in the log (the rows the recorder never wrote came from the loop's process)
    assert log.ticks == s["ticks"] > 100
    ticks = log.state["tick"]
    assert list(ticks[:-1]) == sorted(set(ticks[:-1])) and ticks[-1] == ticks[-2] + 1
    assert log.state["current_cmd_a"][-2] == 1.0 and log.state["current_cmd_a"][-1] == 0.0
    assert log.events[-1]["kind"] == "fault" and log.events[-1]["detail"].startswith("log_failed")
    assert log.metadata["result"]["stop_reason"] == "log_failed"


def _can_mount_tmpfs() -> bool:
    if not shutil.which("unshare") or os.geteuid() != 0:
        return False
    probe = subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /mnt && umount /mnt"],
                           capture_output=True)
    return probe.returncode == 0


@pytest.mark.slow
@pytest.mark.skipif(not _can_mount_tmpfs(), reason="needs root and mount namespaces for a small tmpfs")
def test_a_full_disk_mid_run_is_a_safety_stop_with_one_line(tmp_path):
    # a 200 KiB file system in a private mount namespace: a virtual-time run fills it in a second or two
    disk, saved = tmp_path / "disk", tmp_path / "saved"
    disk.mkdir()
    saved.mkdir()
    script = (f"mount -t tmpfs -o size=200k tmpfs {disk} && "
              f"{sys.executable} -m sas_rig.rig.cli run --json --duration 3600 --noise-deg 0.05 --schedule prbs:0,1,0.01 "
              f"--log-dir {disk}; rc=$?; cp {disk}/*.mcap {saved}/ 2>/dev/null; exit $rc")
    out = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True, timeout=120)
    assert out.returncode == 27, out.stderr
    line = one_line(out.stderr)
    assert "stopped at 0 A" in line and "disk full" in line
    s = json.loads(out.stdout)
    assert s["stop_reason"] == "log_failed" and s["ticks"] > 1000
    # the file on the full disk is cut but readable up to the cut, and rig recover rebuilds it
    (cut,) = saved.glob("*.mcap")
    log = read_log(cut)
    assert log.ticks > 1000
    from sas_rig.rig.cli import main

    assert main(["recover", str(cut), "-o", str(tmp_path / "fixed.mcap")]) == 0
    assert read_log(tmp_path / "fixed.mcap").ticks == log.ticks


@pytest.mark.slow
def test_a_killed_emulator_ends_the_run_at_zero_current_with_a_sensor_timeout(tmp_path):
    proc = start_run(tmp_path, "--backend", "serial", "--emulate", "--schedule", "const:1")
    try:
        emulator = child_running(proc.pid, "emulate --serial")
        wait_for_ticks(tmp_path)
        os.kill(emulator, signal.SIGKILL)
        out, err = proc.communicate(timeout=30)
    finally:
        end(proc)
    s = json.loads(out)
    assert proc.returncode in (23, 26), err  # no sample in time, or the port went away
    assert "stopped at 0 A" in one_line(err)
    log = read_log(s["log"])
    assert log.closed and not log.truncated and log.state["current_cmd_a"][-1] == 0.0


@pytest.mark.slow
def test_the_emulator_outlives_no_host_it_stops_when_the_host_is_killed(tmp_path):
    proc = start_run(tmp_path, "--backend", "serial", "--emulate")
    try:
        emulator = child_running(proc.pid, "emulate --serial")
        wait_for_ticks(tmp_path)
        proc.kill()
        proc.wait(10)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and Path(f"/proc/{emulator}").exists() and \
                "emulate" in cmdline(emulator):
            time.sleep(0.05)
        assert "emulate" not in cmdline(emulator), "the emulator kept running after its host died"
    finally:
        proc.kill()
        proc.wait(10)
        proc.stdout.close()  # closed, not read: a child still running may hold the other ends
        proc.stderr.close()


@pytest.mark.slow
def test_ctrl_c_to_the_whole_process_group_reaches_the_host_only_and_its_zero_reaches_the_bridge(tmp_path, sigint_reaches_children):
    # the terminal sends SIGINT to every process of the foreground group: the run is its own group here
    # what is tested is the signal path, not sample freshness: a stale limit a loaded machine cannot trip
    config = tmp_path / "slack.toml"
    config.write_text("[safety]\nstale_periods = 1000\n")
    proc = start_run(tmp_path, "--backend", "serial", "--emulate", "--schedule", "const:1", "--config", str(config),
                     new_session=True)
    try:
        emulator = child_running(proc.pid, "emulate --serial")
        assert os.getsid(emulator) != os.getsid(proc.pid)  # the bridge is not in the terminal's session
        wait_for_ticks(tmp_path)
        time.sleep(0.3)
        os.killpg(os.getpgid(proc.pid), signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        end(proc)
    s = json.loads(out)
    assert proc.returncode == 130 and s["stop_reason"] == "interrupted"
    assert "stopped at 0 A" in one_line(err)
    bridge = s["link"]["emulator"]
    assert bridge["last_command_a"] == 0.0 and bridge["output_a"] == 0.0  # what the device last heard: 0 A
    assert bridge["host_messages"] > 100
    log = read_log(s["log"])
    assert log.state["current_cmd_a"][-2] == 1.0 and log.state["current_cmd_a"][-1] == 0.0


class _Held:
    """A transport whose receive can be held (returns nothing) until the bridge is told to stop: the bridge
    busy elsewhere, or not scheduled, while the host's last frames wait in the link."""

    def __init__(self, inner):
        self.inner, self.held, self.stop_event = inner, False, None

    def receive(self, timeout_s):
        if self.held and not self.stop_event.is_set():
            time.sleep(0.002)
            return []
        return self.inner.receive(timeout_s)

    def __getattr__(self, name):
        return getattr(self.inner, name)


@pytest.mark.parametrize("transport", ["serial", "can"])
def test_the_hosts_last_command_reaches_a_bridge_told_to_stop_before_it_read_it(transport):
    # rig run ends: the backend's close sends 0 A, then the emulator is stopped. If the bridge had not read
    # the 0 A yet, it must still take it, so that its last command is the host's 0 A and never the 1 A
    import can

    from sas_rig.rig.backends.can import CanBackend, CanOptions
    from sas_rig.rig.backends.serial import SerialBackend, SerialOptions
    from sas_rig.rig.backends.sim import SimOptions
    from sas_rig.rig.emulator.bridge import BridgeDevice
    from sas_rig.rig.emulator.can_link import CanBusTransport
    from sas_rig.rig.emulator.runner import EmulatorRunner
    from sas_rig.rig.emulator.serial_link import PtySerialTransport

    period = 1e-3
    if transport == "serial":
        inner = PtySerialTransport()
        backend = SerialBackend(SerialOptions(port=inner.path, timeout_ms=200), period)
    else:
        inner = CanBusTransport(can.Bus(interface="virtual", channel="robust-last-command"))
        backend = CanBackend(CanOptions(channel="robust-last-command", timeout_ms=200), period)
    link = _Held(inner)
    runner = EmulatorRunner(BridgeDevice(SimOptions().rig_config(period)), link, lockstep=False,
                            period_s=period)
    link.stop_event = runner._stop
    runner.start()
    backend.open()
    for _ in range(20):
        backend.read()
        backend.command(1.0)
    time.sleep(0.01)
    assert runner.device.current_cmd_a == 1.0
    link.held = True
    time.sleep(0.01)  # the bridge is now busy elsewhere
    backend.close()  # 0 A, waiting in the link
    time.sleep(0.01)
    runner.stop()  # told to stop before it read it
    assert runner.error is None
    assert runner.device.current_cmd_a == 0.0, "the bridge stopped with the 1 A before the host's 0 A"
