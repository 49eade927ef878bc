"""One output rule (#21): with --force only a plain regular file is replaced, never what a link points to, a
file with another hard link, a device or a fifo; a failed write leaves nothing; of several commands writing one
new output one wins and the others exit 6."""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys

import numpy as np
import pytest

from sas_rig.models.plant import SASPlant
from sas_rig.rig.cli import main
from sas_rig.rig.errors import OutputExistsError, StorageError
from sas_rig.rig.outputs import check_new_file, write_new_file
from sas_rig.rig.params_file import write_params
from test_fit_cli import write_csv  # the same folder (prepend import mode)


@pytest.fixture
def sim_inputs(tmp_path):
    plant = write_params(tmp_path / "plant.json", level="system", model="bouc-wen",
                         payload={"plant": SASPlant.paper_bouc_wen()}, report={})
    t = np.arange(2001) * 1e-3
    drive = write_csv(tmp_path / "drive.csv", {"t": t, "torque_in": 2.0 * np.sin(2 * np.pi * 1.66 * t),
                                                "current": np.zeros(t.size)})
    return ["simulate", "--plant", str(plant), "--input", str(drive)]


def _lines(err: str) -> list[str]:
    return [x for x in err.splitlines() if x.strip()]


def test_force_never_writes_through_a_symbolic_link(tmp_path, sim_inputs, capsys):
    log = tmp_path / "L.mcap"
    log.write_bytes(b"a run log that must survive")
    (tmp_path / "a.csv").symlink_to(log)
    code = main([*sim_inputs, "-o", str(tmp_path / "a.csv"), "--force"])
    err = _lines(capsys.readouterr().err)
    assert code == OutputExistsError.exit_code and len(err) == 1 and "symbolic link" in err[0], err
    assert log.read_bytes() == b"a run log that must survive" and (tmp_path / "a.csv").is_symlink()


def test_force_never_replaces_a_file_with_another_hard_link(tmp_path, sim_inputs, capsys):
    log = tmp_path / "L.mcap"
    log.write_bytes(b"kept")
    os.link(log, tmp_path / "b.csv")
    assert main([*sim_inputs, "-o", str(tmp_path / "b.csv"), "--force"]) == OutputExistsError.exit_code
    assert "hard link" in capsys.readouterr().err
    assert log.read_bytes() == b"kept" and (tmp_path / "b.csv").read_bytes() == b"kept"


def test_force_never_replaces_a_fifo_or_a_device(tmp_path):
    os.mkfifo(tmp_path / "pipe.csv")
    with pytest.raises(OutputExistsError, match="is a fifo"):
        check_new_file(tmp_path / "pipe.csv", force=True)
    with pytest.raises(OutputExistsError, match="is a device"):
        check_new_file("/dev/null", force=True)


def test_force_replaces_a_plain_file_whole_and_an_input_never(tmp_path, sim_inputs, capsys):
    out = tmp_path / "c.csv"
    out.write_text("old")
    assert main([*sim_inputs, "-o", str(out), "--force"]) == 0
    assert out.read_text().startswith("t,") and len(out.read_text().splitlines()) == 2002
    drive = sim_inputs[-1]
    alias = tmp_path / "alias.csv"
    os.link(drive, alias)  # the input under another name: still the input
    assert main([*sim_inputs, "-o", str(alias), "--force"]) == OutputExistsError.exit_code
    assert "is also an input" in capsys.readouterr().err


def test_a_write_that_fails_leaves_no_file(tmp_path):
    def fill(tmp):
        tmp.write_text("half")
        raise OSError(28, "No space left on device")  # what a full disk raises, halfway through

    target = tmp_path / "full.csv"
    check_new_file(target)
    with pytest.raises(StorageError, match="No space left|disk"):
        write_new_file(target, fill, what="output file")
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_for_the_process_leaves_no_file(tmp_path, sim_inputs):
    # RLIMIT_FSIZE: every write beyond 4 kB fails with EFBIG, as a full disk fails it (SIGXFSZ ignored)
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

    out = tmp_path / "big.csv"
    r = subprocess.run([sys.executable, "-m", "sas_rig.rig.cli", *sim_inputs, "-o", str(out)], preexec_fn=limit,
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == StorageError.exit_code, r.stderr
    assert len(_lines(r.stderr)) == 1 and not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".big.csv")]


def test_ten_writers_of_one_new_output_one_wins_the_others_exit_6(tmp_path, sim_inputs):
    out = tmp_path / "same.csv"
    procs = [subprocess.Popen([sys.executable, "-m", "sas_rig.rig.cli", *sim_inputs, "-o", str(out)], cwd=tmp_path,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(10)]
    errs = [p.communicate(timeout=600)[1] for p in procs]  # communicate, not wait: it closes the pipes
    results = [(p.returncode, e) for p, e in zip(procs, errs)]
    codes = sorted(c for c, _ in results)
    assert codes.count(0) == 1 and codes.count(OutputExistsError.exit_code) == 9, results
    assert all(len(_lines(e)) == 1 for c, e in results if c)
    assert len(out.read_text().splitlines()) == 2002
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".same")] == []


@pytest.fixture(scope="module")
def a_log(tmp_path_factory):
    folder = tmp_path_factory.mktemp("logs")
    assert main(["run", "--backend", "sim", "--duration", "0.5", "--clock", "virtual", "--log-dir", str(folder)]) == 0
    return next(folder.glob("*.mcap"))


def test_replay_save_and_view_save_never_write_through_a_link(tmp_path, a_log, capsys):
    victim = tmp_path / "L.mcap"
    victim.write_bytes(a_log.read_bytes())
    (tmp_path / "a.rrd").symlink_to(victim)
    assert main(["replay", str(a_log), "-o", str(tmp_path / "a.rrd"), "--force"]) == OutputExistsError.exit_code
    assert "symbolic link" in capsys.readouterr().err
    assert main(["run", "--backend", "sim", "--duration", "0.2", "--clock", "virtual", "--log-dir",
                 str(tmp_path / "logs"), "--view", f"save={tmp_path / 'a.rrd'}", "--force"]) == \
        OutputExistsError.exit_code
    assert victim.read_bytes() == a_log.read_bytes()


def test_replay_save_on_a_full_disk_leaves_no_file(tmp_path, a_log):
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (2048, 2048))

    out = tmp_path / "replay.rrd"
    r = subprocess.run([sys.executable, "-m", "sas_rig.rig.cli", "replay", str(a_log), "-o", str(out)],
                       preexec_fn=limit, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == StorageError.exit_code, r.stderr
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".replay.rrd")]


def test_replay_save_into_a_missing_folder_is_refused(tmp_path, a_log, capsys):
    assert main(["replay", str(a_log), "-o", str(tmp_path / "nope" / "x.rrd")]) == StorageError.exit_code
    assert "no folder" in capsys.readouterr().err and not (tmp_path / "nope").exists()


@pytest.mark.parametrize("name", ["o.parquet", "o.txt", "o"])
def test_simulate_refuses_an_output_format_it_does_not_write(tmp_path, sim_inputs, capsys, name):
    assert main([*sim_inputs, "-o", str(tmp_path / name)]) == 3
    assert "writes CSV" in capsys.readouterr().err and not (tmp_path / name).exists()


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_an_output_gets_the_mode_the_umask_gives_a_new_file(tmp_path, umask, mode):
    # written through a temporary file (made 0600 whatever the umask), put in place as open() would make it
    before = os.umask(umask)
    try:
        out = write_new_file(tmp_path / "figure.png", lambda p: p.write_bytes(b"png"))
        plain = tmp_path / "plain.txt"
        plain.write_text("x")
    finally:
        os.umask(before)
    assert out.stat().st_mode & 0o777 == mode == plain.stat().st_mode & 0o777
