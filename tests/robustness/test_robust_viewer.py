"""The live viewer listens on 127.0.0.1 unless asked otherwise, and a view that fails is reported."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sas_rig.rig.viewing.viewer import parse_view, spawn_viewer, viewer_executable


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def listening_addresses(port: int) -> set[str]:
    """Local addresses with a TCP socket in LISTEN state on ``port`` (from /proc/net/tcp)."""
    out = set()
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        addr, p = local.split(":")
        if state == "0A" and int(p, 16) == port:
            out.add(socket.inet_ntoa(bytes.fromhex(addr)[::-1]))
    return out


@pytest.fixture
def headless_rerun(tmp_path):
    """The real rerun executable as ``spawn_viewer`` starts it, plus ``--serve-grpc``: the same server with
    our ``--bind`` and ``--port``, without a window (there is no display here)."""
    exe = viewer_executable()
    if exe is None:
        pytest.skip("rerun is not installed")
    wrapper = tmp_path / "rerun-headless"
    wrapper.write_text(f"#!/bin/sh\nexec {exe} --serve-grpc \"$@\"\n")
    wrapper.chmod(0o755)
    return str(wrapper)


@pytest.mark.parametrize("mode, expected", [("spawn", "127.0.0.1"), ("spawn=0.0.0.0:{port}", "0.0.0.0")],
                         ids=["default-loopback", "asked-for-all-interfaces"])
def test_a_spawned_viewer_listens_where_it_is_told_and_on_loopback_by_default(headless_rerun, mode, expected):
    port = _free_port()
    target = parse_view(mode.format(port=port))
    assert target.host == expected
    pid = spawn_viewer(target.host, port, executable=headless_rerun)
    try:
        assert pid is not None
        assert listening_addresses(port) == {expected}
    finally:
        os.killpg(pid, signal.SIGTERM)


def test_a_viewer_already_listening_is_reused(headless_rerun):
    port = _free_port()
    pid = spawn_viewer("127.0.0.1", port, executable=headless_rerun)
    try:
        assert spawn_viewer("127.0.0.1", port, executable=headless_rerun) is None
    finally:
        os.killpg(pid, signal.SIGTERM)


def test_a_viewer_that_cannot_start_is_one_clear_error(tmp_path):
    from sas_rig.rig.errors import ViewerError

    broken = tmp_path / "rerun-broken"
    broken.write_text("#!/bin/sh\necho 'Error: no display here' >&2\nexit 1\n")
    broken.chmod(0o755)
    with pytest.raises(ViewerError, match="exited at start .*no display here"):
        spawn_viewer("127.0.0.1", _free_port(), executable=str(broken), timeout_s=5)


@pytest.mark.slow
def test_a_view_that_dies_during_the_run_is_reported_and_the_run_goes_on(tmp_path):
    rrd = tmp_path / "live.rrd"
    proc = subprocess.Popen([sys.executable, "-m", "sas_rig.rig.cli", "run", "--clock", "wall", "--duration", "2.5",
                             "--realtime", "off", "--log-dir", str(tmp_path), "--view", f"save={rrd}", "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 20
        feed = None
        while feed is None and time.monotonic() < deadline:
            for pid in Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split():
                try:
                    if b"sas_rig.rig.viewing.feed" in Path(f"/proc/{pid}/cmdline").read_bytes():
                        feed = int(pid)
                except OSError:  # a short-lived child ended between the listing and this read
                    pass
            time.sleep(0.05)
        assert feed is not None
        while not rrd.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        os.kill(feed, signal.SIGKILL)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    s = json.loads(out)
    assert proc.returncode == 0 and s["stop_reason"] == "completed"  # a dead view never stops the rig
    assert "killed (SIGKILL)" in s["view_problem"]
    assert "Traceback" not in err
