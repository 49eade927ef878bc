"""Shared fixtures and options for the test suite."""

from __future__ import annotations

from pathlib import Path

import signal

import pytest

#: The shared data folder, beside the project root (never copied into the project).
SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def pytest_addoption(parser):
    parser.addoption("--hardware", action="store_true", default=False,
                     help="run tests that need the physical SAS rig")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--hardware"):
        return
    skip = pytest.mark.skip(reason="needs the physical rig: enable with --hardware")
    for item in items:
        if "hardware" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Path of ../shared/data; skips the test with a clear reason when the folder is missing."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"shared data folder {SHARED_DATA} is missing (tests on measured data need it)")
    return SHARED_DATA


@pytest.fixture(autouse=True)
def _run_in_a_temporary_folder(tmp_path, monkeypatch):
    """Commands that write ``logs/`` by default write it under the test's own temporary folder."""
    monkeypatch.chdir(tmp_path)


@pytest.fixture(scope="session")
def sigint_reaches_children() -> None:
    """Skip when a SIGINT sent to a child process does not stop it (seen when the test run itself was
    started in a way that leaves SIGINT blocked or ignored for its children): the tests that stop a
    viewer or a whole process group with Ctrl-C cannot test anything there."""
    import subprocess
    import sys

    from rig.emulator.launch import default_sigint

    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"], preexec_fn=default_sigint)
    try:
        import time

        time.sleep(0.5)  # let the child reach its sleep
        child.send_signal(signal.SIGINT)
        child.wait(10)
    except subprocess.TimeoutExpired:
        child.kill()
        child.wait()
        pytest.skip("SIGINT does not reach child processes in this environment")
