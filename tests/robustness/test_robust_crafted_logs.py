"""MCAP files built record by record (the project's schemas, topics, metadata and packed rows, with fields,
types, keys, JSON, attachments, time stamps and length fields mutated) through every command that reads a
run log: ``rig log info`` (text and JSON), ``rig recover`` (and ``log info`` of what it wrote), ``rig log
export``, the importer of ``rig fit``, ``rig plot`` and ``rig replay -o --speed max`` (#21).

Each runs in a child process (:mod:`cli_worker`, the interpreter kept between files) so that a crash is a
failure of its file and a hang is one too (a per-command timeout well above the normal tenth of a second).
Whatever the file, a command ends with exit 0 or a project error code and at most one line on stderr (one
line ``rig CMD: error: ...`` for an error; ``log info`` and ``log export`` of a cut log say so on stdout
with exit 4), never an internal error, and within bounded memory.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, note, settings

sys.path.insert(0, str(Path(__file__).parent))
from cli_worker import OUTPUT_CAP_BYTES, Worker
from crafted_mcap import crafted_logs

TIMEOUT_S = 20.0
PEAK_RSS_BYTES = 1536 << 20
#: Exit codes a reader may end with: success, a bad option (3), a bad input file (4), a simulation that
#: diverged (5), storage (7). Never 1 (an internal error) or a signal.
PROJECT_CODES = {0, 3, 4, 5, 7}
#: Hypothesis warns when it prints a failing example of over 200 kB, and a warning is an error here: that
#: would replace the failure it reports (the file is named by ``note`` instead).
pytestmark = pytest.mark.filterwarnings("ignore:Generating overly large repr:hypothesis.errors.HypothesisWarning")
SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                                      HealthCheck.data_too_large])


@pytest.fixture(scope="module")
def worker():
    w = Worker()
    yield w
    w.stop()


@pytest.fixture(scope="module")
def kept(tmp_path_factory):
    """Where the file of a failing example is kept (named in the failure)."""
    return tmp_path_factory.mktemp("crafted")


def check(worker, folder: Path, argv: list[str]) -> dict:
    r = worker.run(argv, str(folder), TIMEOUT_S)
    err = [x for x in r["stderr"].splitlines() if x.strip()]
    what = f"{' '.join(argv)} -> exit {r['code']}, stderr {err[:5]}"
    for name in ("stdout", "stderr"):  # the worker sends back 8 MiB at most: more from a small file is a finding
        assert r[f"{name}_bytes"] <= OUTPUT_CAP_BYTES, f"{what}: {r[f'{name}_bytes']} bytes on {name}"
    assert r["code"] in PROJECT_CODES, what
    assert "internal error" not in r["stderr"] and "Traceback" not in r["stderr"], what
    for name in ("MemoryError", "OverflowError", "RecursionError"):  # not even as what cut a log short
        assert name not in r["stdout"] + r["stderr"], what + f"; stdout {r['stdout'][:300]}"
    if r["code"] == 0:
        assert not err, what
    else:  # one line: the error, or for log info and log export of a cut log (exit 4) that it is cut
        cut = r["code"] == 4 and argv[0] == "log" and "truncated" in (r["stdout"] + r["stderr"]).lower()
        assert len(err) == 1 and err[0].startswith("rig ") and ": error: " in err[0] or cut and len(err) <= 1, what
    assert r["peak_rss"] < PEAK_RSS_BYTES, f"{what}: peak resident memory {r['peak_rss'] / 2**20:.0f} MiB"
    return r


def _example(kept: Path, data: bytes) -> tuple[Path, Path]:
    folder = Path(tempfile.mkdtemp(dir=kept))
    path = folder / "crafted.mcap"
    path.write_bytes(data)
    note(f"file: {path} ({len(data)} bytes)")
    return folder, path


def _readers(worker, folder: Path, path: Path) -> bool:
    """The reading commands; True when the file reads as a run log (the heavy commands then have rows)."""
    info = check(worker, folder, ["log", "info", str(path), "--json"])
    check(worker, folder, ["log", "info", str(path)])
    check(worker, folder, ["log", "export", str(path), "-o", "ticks.csv", "--json"])
    check(worker, folder, ["@import", str(path)])
    rec = check(worker, folder, ["recover", str(path), "-o", "recovered.mcap", "--json"])
    if rec["code"] == 0:  # what recover writes is a log the readers take
        again = check(worker, folder, ["log", "info", "recovered.mcap", "--json"])
        assert again["code"] in (0, 4), again
    return info["code"] in (0, 4) and bool(info["stdout"].strip())


@settings(max_examples=150, **SETTINGS)
@given(data=crafted_logs(mutations=3))
def test_a_crafted_file_is_read_or_refused_in_one_line(worker, kept, data):
    folder, path = _example(kept, data)
    _readers(worker, folder, path)
    shutil.rmtree(folder)


@settings(max_examples=30, **SETTINGS)
@given(data=crafted_logs(mutations=2))
def test_a_crafted_file_is_plotted_and_replayed_or_refused_in_one_line(worker, kept, data):
    folder, path = _example(kept, data)
    info = check(worker, folder, ["log", "info", str(path), "--json"])
    check(worker, folder, ["plot", str(path), "--out-dir", "figs"])
    r = check(worker, folder, ["replay", str(path), "-o", "view.rrd", "--speed", "max"])
    if r["code"] == 0 and info["code"] in (0, 4) and info["stdout"].strip():  # the ticks log info counted
        ticks = json.loads(info["stdout"])["ticks"]
        assert f"rig replay: {ticks} ticks from 1 log(s)" in r["stdout"], r["stdout"]
    shutil.rmtree(folder)
