"""Shared fixtures and options for the test suite."""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

import pytest

# The tests import the project as a user does, through the installed ``sas_rig`` namespace. ``python -m pytest``
# puts the repository root on sys.path, where the folders rig/, control/ and models/ would import under their
# bare names (and ``control`` would shadow python-control): take it off.
_REPO = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _REPO]

#: The shared data folder, beside the project root (never copied into the project).
SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def pytest_addoption(parser):
    parser.addoption("--hardware", action="store_true", default=False,
                     help="run tests that need the physical SAS rig")
    parser.addoption("--max-unmarked-seconds", type=float, default=None, metavar="N",
                     help="fail a test not marked slow whose call takes over N s (off by default, and not in CI: "
                          "the machine is shared and timing is noisy; a local check that keeps the quick run quick)")


#: Test modules whose checks depend on wall-clock timing or on real-time processes (QEMU, the emulated
#: bridge's own process, signals to process groups, live viewers, the wall-clock loop). The README's command runs
#: them in a step of their own, one after another with the machine to themselves: beside the CPU-bound tests,
#: even at idle priority, the emulated bridge's watchdog tripped on a late host (docs/guide/running.md, "On a
#: busy machine"). A new module of that kind belongs here.
WALL_CLOCK_MODULES = frozenset({
    "tests/control/test_loop.py", "tests/control/test_pacer.py", "tests/control/test_phase_lock.py",
    "tests/firmware/test_qemu_bridge.py",
    "tests/rig/backends/test_backend_conformance.py", "tests/rig/backends/test_can_watchdog.py",
    "tests/rig/backends/test_emulated_rig_start.py", "tests/rig/backends/test_end_to_end.py",
    "tests/rig/backends/test_extending_backend_doc.py",
    "tests/rig/backends/test_handshake_window.py", "tests/rig/backends/test_phase_lock_over_serial.py",
    "tests/rig/backends/test_realtime_faults.py", "tests/rig/backends/test_safety_over_serial.py",
    "tests/rig/recording/test_run_logs.py",
    "tests/rig/sweep/test_sweep_ctrl_c.py",
    "tests/rig/test_cli_run.py", "tests/rig/test_emulate_json.py", "tests/rig/test_first_hour.py",
    "tests/rig/test_measured_data_cli.py", "tests/rig/test_progress_ticking.py", "tests/rig/test_run_progress.py",
    "tests/rig/viewing/test_rerun_views.py",
    "tests/robustness/test_robust_faults_and_stale.py", "tests/robustness/test_robust_full_disk.py",
    "tests/robustness/test_robust_kill.py",
    "tests/robustness/test_robust_log_truth.py", "tests/robustness/test_robust_shutdown_signals.py",
    "tests/robustness/test_robust_viewer.py",
})

#: Test modules that check the parallel paths themselves (threads and forked workers on every core). Under
#: pytest-xdist each test worker otherwise keeps to one worker of its own (below).
EVERY_CORE_MODULES = frozenset({
    "tests/models/identification/test_diagnose_parallel.py", "tests/models/identification/test_forked_map.py",
    "tests/models/identification/test_parallel_refits.py",
})

_ROOT = Path(__file__).resolve().parents[1]


def pytest_collection_modifyitems(config, items):
    for item in items:
        where = Path(str(item.fspath)).resolve()
        if where.is_relative_to(_ROOT) and where.relative_to(_ROOT).as_posix() in WALL_CLOCK_MODULES:
            item.add_marker(pytest.mark.wallclock)
    if config.getoption("--hardware"):
        return
    skip = pytest.mark.skip(reason="needs the physical rig: enable with --hardware")
    for item in items:
        if "hardware" in item.keywords:
            item.add_marker(skip)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """With --max-unmarked-seconds N, a passing test that is not marked slow fails when its call (fixtures
    not counted: a module's shared setup would land on its first test) took over N s."""
    outcome = yield
    limit = item.config.getoption("--max-unmarked-seconds")
    if limit is None or call.when != "call" or item.get_closest_marker("slow") is not None:
        return
    report = outcome.get_result()
    if report.passed and call.duration > limit:
        report.outcome = "failed"
        report.longrepr = (f"{item.nodeid} took {call.duration:.2f} s, over --max-unmarked-seconds {limit:g}: "
                           f"make it quicker or mark it slow")


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Path of ../shared/data; skips the test with a clear reason when the folder is missing."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"shared data folder {SHARED_DATA} is missing (tests on measured data need it)")
    return SHARED_DATA


@pytest.fixture(autouse=True)
def _one_worker_per_test_worker(request):
    """Under pytest-xdist the test workers already fill the cores: a fit or a diagnosis inside one keeps to
    its own process and thread (the default of ``workers``), instead of forking as many more as there are
    cores. Explicit ``workers=N`` still runs N; the modules that test the parallel paths keep every core."""
    where = Path(str(request.node.fspath)).resolve()
    rel = where.relative_to(_ROOT).as_posix() if where.is_relative_to(_ROOT) else ""
    if not os.environ.get("PYTEST_XDIST_WORKER") or rel in EVERY_CORE_MODULES:
        yield
        return
    from sas_rig.models.identification.core.parallel import at_most

    with at_most(1):
        yield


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

    from sas_rig.rig.emulator.launch import default_sigint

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
