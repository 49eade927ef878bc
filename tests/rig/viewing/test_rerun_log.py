"""Rerun's own log lines (its Rust core writes them, ANSI-coloured, to descriptor 2) go through logging: they
never show inside ``rig replay``'s error or become ``rig run``'s view problem (issue #20)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading

import pytest

from sas_rig.rig.cli import main


@pytest.fixture
def dead_viewer():
    """A port that accepts connections and closes them at once: a viewer that goes away."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(16)
    stop = threading.Event()

    def serve():
        s.settimeout(0.2)
        while not stop.is_set():
            try:
                c, _ = s.accept()
                c.close()
            except OSError:
                pass

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    yield f"rerun+http://127.0.0.1:{s.getsockname()[1]}/proxy"
    stop.set()
    t.join(2)
    s.close()


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory):
    folder = tmp_path_factory.mktemp("logs")
    assert main(["run", "--json", "--log-dir", str(folder), "--duration", "0.5"]) == 0
    return next(folder.glob("*.mcap"))


def _replay(log, url, **env):
    full = dict(os.environ, **env)
    full.pop("RIG_TRACEBACK", None)
    if not env:
        full.pop("RIG_RERUN_LOG", None)
    return subprocess.run([sys.executable, "-m", "sas_rig.rig.cli", "replay", str(log), "--speed", "max", "--connect", url],
                          capture_output=True, text=True, timeout=180, env=full)


def test_a_replay_to_a_viewer_that_goes_away_is_one_line_without_rerun_s_own(sim_log, dead_viewer):
    p = _replay(sim_log, dead_viewer)
    assert p.returncode == 8, p.stderr
    assert "\x1b[" not in p.stderr
    assert p.stderr.strip().splitlines() == [next(x for x in p.stderr.splitlines() if x.startswith("rig replay: error"))]


def test_rerun_s_lines_show_plain_through_logging_when_asked(sim_log, dead_viewer):
    p = _replay(sim_log, dead_viewer, RIG_RERUN_LOG="warning")
    assert p.returncode == 8
    assert "\x1b[" not in p.stderr
    lines = p.stderr.strip().splitlines()
    assert lines[-1].startswith("rig replay: error: the viewer did not take the replay")
    assert any(x.startswith("rerun: re_") for x in lines[:-1]), p.stderr


def test_the_run_s_view_problem_is_the_feed_s_own_line(tmp_path, dead_viewer, capsys):
    code = main(["run", "--json", "--duration", "0.3", "--log-dir", str(tmp_path), "--view", f"connect={dead_viewer}"])
    s = json.loads(capsys.readouterr().out)
    assert code == 0  # a failing view never stops the rig
    assert s["view_problem"] and "\x1b" not in s["view_problem"]
    assert s["view_problem"].startswith("the viewer did not take the data"), s["view_problem"]


def test_record_parses_a_coloured_line():
    import logging

    from sas_rig.rig.viewing.rust_log import record

    line = ("\x1b[2m2026-12-21T17:52:22.510450Z\x1b[0m \x1b[33m WARN\x1b[0m \x1b[2mre_grpc_client\x1b[0m\x1b[2m:\x1b[0m "
            "viewer slow, dropping")
    assert record(line) == (logging.WARNING, "re_grpc_client: viewer slow, dropping")


def test_replay_save_does_not_wait_for_recorded_speed(sim_log, tmp_path, monkeypatch):
    import sas_rig.rig.commands.replay as replay

    waits = []
    monkeypatch.setattr(replay.time, "sleep", waits.append)
    assert main(["replay", str(sim_log), "-o", str(tmp_path / "x.rrd")]) == 0
    assert waits == [] and (tmp_path / "x.rrd").stat().st_size > 0
    assert main(["replay", str(sim_log), "-o", str(tmp_path / "y.rrd"), "--speed", "5"]) == 0
    assert waits  # a speed given is still honoured
