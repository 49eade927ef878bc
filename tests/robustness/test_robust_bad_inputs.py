"""Bad inputs for every subcommand that writes or validates: one line on stderr, the expected exit code,
no traceback, and no existing file changed (a log, a figure, an .rrd, the config itself).

Each case runs the real ``rig`` entry point in this process (``main(argv)``), in a folder that holds a
real run log, a finished .rrd, figures and bad files of many kinds; a few also run as a child process, so
that the interpreter's own output (a traceback at exit) is seen as a user would see it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from sas_rig.rig.cli import main

EXIT = {"usage": 2, "config": 3, "input": 4, "exists": 6, "storage": 7, "viewer": 8, "port": 11}


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """A folder with a real log, an .rrd, figures and bad files; built once (runs take a second)."""
    from sas_rig.models.plant import SASPlant

    d = tmp_path_factory.mktemp("world")
    cwd = os.getcwd()
    os.chdir(d)
    try:
        assert main(["run", "--duration", "0.3", "--log-dir", "logs", "--view", "save=view.rrd"]) == 0
    finally:
        os.chdir(cwd)
    log = next((d / "logs").glob("*.mcap"))
    (d / "figs").mkdir()
    for name in (f"{log.stem}_traces.png", "static.png"):  # figures someone made before
        (d / "figs" / name).write_bytes(b"\x89PNG a figure")
    (d / "existing.rrd").write_bytes(b"an rrd someone cares about")
    (d / "a_file").write_text("not a folder")
    (d / "junk.mcap").write_bytes(b"not an mcap file at all")
    (d / "empty.mcap").write_bytes(b"")
    (d / "table.csv").write_text("t,theta,current\n0,0.01,0\n")
    (d / "binary.mcap").write_bytes(bytes(range(255, -1, -1)))
    good = dataclasses.asdict(SASPlant.paper_bouc_wen())

    def plant(**changes):
        p = json.loads(json.dumps(good))
        for path, value in changes.items():
            node = p
            *head, last = path.split("__")
            for k in head:
                node = node[k]
            if value is KeyError:
                del node[last]
            else:
                node[last] = value
        return json.dumps(p)

    files = {
        "list.json": "[1, 2, 3]", "null.json": "null", "deep.json": "[" * 50000 + "]" * 50000,
        "text.json": '"a plant"', "neg_c1.json": plant(damper__c1=-5), "no_beta.json": plant(damper__beta=KeyError),
        "str_beta.json": plant(damper__beta="873"), "bool_k1.json": plant(k1_nm_per_rad=True),
        "nan_j.json": plant(J_kgm2=float("nan")).replace("NaN", "NaN"), "extra.json": plant(damper__zeta=1.0),
        "neg_k1.json": plant(k1_nm_per_rad=-109.0), "bad_ext.json": plant(extensions={"warp_drive": 1.0}),
        "params_list.json": "[]", "params_wrong_format.json": '{"format": "something/v9"}',
        "params_neg_delay.json": json.dumps({"format": "sas_rig.params/v1", "level": "system", "plant": good,
                                             "actuator_delay_s": -1}),
        "params_missing_plant.json": json.dumps({"format": "sas_rig.params/v1", "level": "system"}),
        "cfg_schedule_int.toml": "[run]\nschedule = 5\n", "cfg_duration_bool.toml": "[run]\nduration = true\n",
        "cfg_sundial.toml": '[run]\nclock = "sundial"\n', "cfg_emulator_key.toml": "[emulator]\nwatchdog = 5\n",
        "cfg_can_key.toml": "[can]\nbaud = 5\n", "cfg_table.toml": "[bogus]\nx = 1\n",
        "cfg_not_table.toml": "run = 5\n", "cfg_bad.toml": "[run\n", "cfg_seed.toml": "[sim]\nseed = -1\n",
        "cfg_rate_str.toml": '[run]\nrate = "fast"\n', "cfg_safety.toml": "[safety]\ni_max_a = 50\n",
        "cfg_faults.toml": '[emulator]\nfaults = "stuck=1"\n', "cfg_huge.toml": "[sim]\nnoise_deg = 1e400\n",
        "cfg_enc_float.toml": "[sim]\nencoder_counts = 4096.0\n",
    }
    for name, text in files.items():
        (d / name).write_text(text)
    (d / "binary.json").write_bytes(bytes(range(256)) * 4)
    (d / "binary.toml").write_bytes(b"\xff\xfe\x00[run]\x00\x81")
    (d / "folder.toml").mkdir()
    return d, log


def _snapshot(root: Path) -> dict[str, str]:
    out = {}
    for p in root.rglob("*"):
        if p.is_file():
            out[str(p.relative_to(root))] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


L = "{log}"
CASES = [
    # rig run: options, flags that cannot apply, views, log folders, plant files, config files
    (["run", "--rate", "5000"], "config", "--rate 5000.0: expected 100 to 2000 Hz"),
    (["run", "--duration", "0"], "config", "--duration 0.0"),
    (["run", "--duration", "nan"], "config", "--duration nan"),
    (["run", "--duration", "soon"], "usage", "invalid float value"),
    (["run", "--seed", "-1"], "config", "--seed -1: expected 0 to 4294967295"),
    (["run", "--encoder-counts", "0"], "config", "--encoder-counts 0"),
    (["run", "--noise-deg", "-1"], "config", "--noise-deg -1.0"),
    (["run", "--amp-limit-a", "0"], "config", "--amp-limit-a 0.0"),
    (["run", "--theta0-deg", "inf"], "config", "--theta0-deg inf"),
    (["run", "--i-max-a", "50"], "config", "i_max_a = 50.0"),
    (["run", "--theta-limit-deg", "0"], "config", "--theta-limit-deg 0.0: expected more than 0"),
    (["run", "--backend", "serial", "--port", "/dev/null", "--baud", "0"], "config", "--baud 0"),
    (["run", "--backend", "can", "--bitrate", "-1"], "config", "--bitrate -1"),
    (["run", "--backend", "can", "--emulate", "--timeout-ms", "0"], "config", "--timeout-ms 0.0"),
    (["run", "--backend", "can", "--interface", "nosuchbus"], "config", "--interface 'nosuchbus': expected a python-can"),
    (["run", "--faults", "stuck=1"], "config", "--faults needs --emulate"),
    (["run", "--backend", "serial", "--port", "/dev/null", "--faults", "drop=0.1"], "config", "--faults needs"),
    (["run", "--backend", "serial", "--emulate", "--faults", "drop=2"], "config", "drop_fraction = 2.0"),
    (["run", "--backend", "serial", "--emulate", "--faults", "explode=1"], "config", "fault spec item"),
    (["run", "--backend", "serial", "--emulate", "--port", "/dev/ttyX"], "config", "--port with --emulate"),
    (["run", "--port", "/dev/ttyX"], "config", "--port is a serial backend option"),
    (["run", "--interface", "virtual"], "config", "--interface is a can backend option"),
    (["run", "--backend", "serial", "--port", "/dev/null", "--theta0-deg", "3"], "config", "--theta0-deg sets"),
    (["run", "--timeout-ms", "50"], "config", "--timeout-ms is a serial and can"),
    (["run", "--backend", "serial", "--port", "/dev/nonexistent-sas"], "port", "no such port"),
    (["run", "--view", "garbage"], "config", "--view 'garbage'"),
    (["run", "--view", "save="], "config", "give a file"),
    (["run", "--view", "save=x.mcap"], "config", "ends in .rrd"),
    (["run", "--view", "save=/nonexistent/x.rrd"], "storage", "no folder '/nonexistent'"),
    (["run", "--view", "save=existing.rrd"], "exists", "exists; use --force"),
    (["run", "--view", "save=view.rrd"], "exists", "exists; use --force"),
    (["run", "--view", "connect=rerun+http://127.0.0.1:1/proxy"], "viewer", "no Rerun viewer"),
    (["run", "--view", "connect=http://x"], "config", "expected a URL"),
    (["run", "--view", "spawn=127.0.0.1:99999"], "config", "port '99999'"),
    (["run", "--force"], "config", "--force replaces"),
    (["run", "--log-dir", "/proc"], "storage", "takes no new files"),
    (["run", "--log-dir", "/dev/null"], "storage", "not a folder"),
    (["run", "--log-dir", "a_file"], "storage", "not a folder"),
    (["run", "--log-dir", "a_file/sub"], "storage", "a part of the path is not a folder"),
    (["run", "--name", "../../etc"], "config", "--name"),
    (["run", "--schedule", "wobble:1"], "config", "schedule 'wobble:1'"),
    (["run", "--controller", "wobble"], "config", "--controller 'wobble'"),
    (["run", "--compensator-plant", "list.json", "--controller", "damping:3"], "config",
     "compensator plant 'list.json': expected a JSON object, got [1, 2, 3]"),
    (["run", "--plant", "nothing"], "config", "plant 'nothing'"),
    (["run", "--plant", "missing.json"], "config", "no such file"),
    (["run", "--plant", "list.json"], "config", "expected a JSON object, got [1, 2, 3]"),
    (["run", "--plant", "null.json"], "config", "got null"),
    (["run", "--plant", "text.json"], "config", 'got "a plant"'),
    (["run", "--plant", "deep.json"], "config", "nested too deeply"),
    (["run", "--plant", "binary.json"], "config", "not a text file"),
    (["run", "--plant", "neg_c1.json"], "config", "c1 = -5.0"),
    (["run", "--plant", "no_beta.json"], "config", "missing 'beta' (no default is assumed)"),
    (["run", "--plant", "str_beta.json"], "config", 'beta = "873"'),
    (["run", "--plant", "bool_k1.json"], "config", "k1_nm_per_rad = true"),
    (["run", "--plant", "nan_j.json"], "config", "J_kgm2 = nan: expected a finite number"),
    (["run", "--plant", "extra.json"], "config", "unknown field 'zeta'"),
    (["run", "--plant", "neg_k1.json"], "config", "stiffness must be positive"),
    (["run", "--plant", "bad_ext.json"], "config", "unknown field 'warp_drive'"),
    (["run", "--torque", "wobble:1"], "config", "wobble"),
    (["run", "--config", "missing.toml"], "config", "no such file"),
    (["run", "--config", "folder.toml"], "config", "is a folder"),
    (["run", "--config", "binary.toml"], "config", "not a text file"),
    (["run", "--config", "cfg_bad.toml"], "config", "not valid TOML"),
    (["run", "--config", "cfg_table.toml"], "config", "unknown table [bogus]"),
    (["run", "--config", "cfg_not_table.toml"], "config", "must be a table"),
    (["run", "--config", "cfg_schedule_int.toml"], "config", "schedule = 5: expected a string"),
    (["run", "--config", "cfg_duration_bool.toml"], "config", "duration = true: expected a number"),
    (["run", "--config", "cfg_sundial.toml"], "config", "clock = 'sundial': expected wall or virtual"),
    (["run", "--config", "cfg_emulator_key.toml"], "config", "unknown option 'watchdog'"),
    (["run", "--config", "cfg_can_key.toml"], "config", "config [can]: unknown option 'baud'"),
    (["run", "--config", "cfg_seed.toml"], "config", "config [sim]: seed = -1"),
    (["run", "--config", "cfg_rate_str.toml"], "config", "rate = 'fast'"),
    (["run", "--config", "cfg_safety.toml"], "config", "i_max_a = 50"),
    (["run", "--config", "cfg_faults.toml"], "config", "faults needs --emulate"),
    (["run", "--config", "cfg_huge.toml"], "config", "noise_deg = inf"),
    (["run", "--config", "cfg_enc_float.toml"], "config", "encoder_counts = 4096.0: expected an integer"),
    # rig replay: never over its own input, never over an existing file, no viewer
    (["replay", L, "-o", L], "exists", "is also an input"),
    (["replay", L, "-o", L, "--force"], "exists", "is also an input"),
    (["replay", L, "-o", "existing.rrd"], "exists", "exists; use --force"),
    (["replay", L, "-o", "/nonexistent/x.rrd"], "storage", "no folder"),
    (["replay", L, "-o", "out.txt"], "config", "ends in .rrd"),
    (["replay", L, "--connect", "rerun+http://127.0.0.1:1/proxy"], "viewer", "no Rerun viewer"),
    (["replay", "junk.mcap", "-o", "j.rrd"], "input", "not an MCAP file"),
    (["replay", "empty.mcap", "-o", "j.rrd"], "input", "not an MCAP file"),
    (["replay", "missing.mcap", "-o", "j.rrd"], "config", "no such file"),
    (["replay", L, "--speed", "-1", "-o", "j.rrd"], "config", "--speed"),
    (["replay", L, "--speed", "fast", "-o", "j.rrd"], "config", "--speed"),
    # rig plot and rig experiment: figure folders and files
    (["plot", L, "--out-dir", "a_file"], "exists", "exists and is not a folder"),
    (["plot", L, "--out-dir", "figs"], "exists", "exists; use --force"),
    (["plot", L, "--out-dir", "/proc/figs"], "storage", "cannot write"),
    (["plot", "junk.mcap", "--out-dir", "figs2"], "input", "not an MCAP file"),
    (["plot", "missing.mcap"], "config", "no such file"),
    (["experiment", "drop", "--out-dir", "a_file"], "exists", "exists and is not a folder"),
    (["experiment", "static", "--out-dir", "figs"], "exists", "exists; use --force"),
    (["experiment", "drop", "--theta0-deg", "nan", "--no-plot"], "config", "--theta0-deg nan"),
    (["experiment", "resonance", "--torque-nm", "-1", "--no-plot"], "config", "--torque-nm -1.0"),
    # rig recover
    (["recover", L, "-o", L, "--force"], "exists", "is also an input"),
    (["recover", L, "-o", "existing.rrd"], "exists", "exists; use --force"),
    (["recover", "missing.mcap"], "config", "no such file"),
    # rig log
    (["log", "info", "missing.mcap"], "config", "no such file"),
    (["log", "info", "junk.mcap"], "input", "not an MCAP file"),
    (["log", "info", "empty.mcap"], "input", "not an MCAP file"),
    (["log", "info", "table.csv"], "input", "not an MCAP file: it is text (its first line: 't,theta,current')"),
    (["plot", "table.csv"], "input", "a table of measured tests goes to rig fit"),
    (["log", "info", "binary.mcap"], "input", "not an MCAP file (InvalidMagic"),
    (["log", "info", "folder.toml"], "config", "no such file"),
    # rig emulate (every option is checked before a pty is made)
    (["emulate", "--serial", "--rate", "0"], "config", "--rate 0.0"),
    (["emulate", "--serial", "--watchdog-ms", "0"], "config", "watchdog_ms = 0.0"),
    (["emulate", "--serial", "--faults", "drop=2"], "config", "drop_fraction = 2.0"),
    (["emulate", "--serial", "--faults", "stuck=nan"], "config", "'stuck=nan': 'nan' is not a finite number"),
    (["emulate", "--serial", "--seed", "-1"], "config", "--seed -1"),
    (["emulate", "--serial", "--run-for", "-1"], "config", "--run-for -1.0"),
    (["emulate", "--serial", "--interface", "pcan"], "config", "--interface goes with --can"),
    (["emulate", "--can", "x", "--interface", "nosuchbus"], "config", "interface = 'nosuchbus'"),
    (["emulate", "--serial", "--config", "cfg_emulator_key.toml"], "config", "unknown option 'watchdog'"),
    (["emulate"], "usage", "one of the arguments --serial --can is required"),
    # rig simulate reads parameter files through sas_rig.rig.params_file.read_params
    (["simulate", "--plant", "params_list.json", "--input", "x.csv", "-o", "p.csv"], "config", "expected a JSON object"),
    (["simulate", "--plant", "binary.json", "--input", "x.csv", "-o", "p.csv"], "config", "not a text file"),
    (["simulate", "--plant", "deep.json", "--input", "x.csv", "-o", "p.csv"], "config", "nested too deeply"),
    (["simulate", "--plant", "params_wrong_format.json", "--input", "x.csv", "-o", "p.csv"], "config", "format"),
    (["simulate", "--plant", "params_neg_delay.json", "--input", "x.csv", "-o", "p.csv"], "config",
     "actuator_delay_s = -1"),
    (["simulate", "--plant", "params_missing_plant.json", "--input", "x.csv", "-o", "p.csv"], "config",
     "not a plant description"),
]


def _id(case):
    argv, _, _ = case
    return " ".join(a if len(a) < 24 else a[:21] + "..." for a in argv)


@pytest.mark.parametrize("argv, kind, message", CASES, ids=[_id(c) for c in CASES])
def test_a_bad_input_gives_one_line_its_exit_code_and_changes_nothing(world, argv, kind, message, capsys,
                                                                       monkeypatch):
    root, log = world
    monkeypatch.chdir(root)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    before = _snapshot(root)
    logs_before = set((root / "logs").glob("*.mcap"))
    code = main([a.replace(L, str(log)) for a in argv])
    err = capsys.readouterr().err
    lines = [x for x in err.splitlines() if x.strip()]
    assert code == EXIT[kind], err
    assert len(lines) == 1, err
    assert message in lines[0], err
    assert "Traceback" not in err and "internal error" not in err
    after = _snapshot(root)
    changed = [k for k in before if after.get(k) != before[k]]
    assert not changed, f"changed or removed: {changed}"
    assert set((root / "logs").glob("*.mcap")) == logs_before  # a run that never started leaves no log
    for new in set(after) - set(before):  # nothing half-written either
        assert not new.endswith((".mcap", ".rrd", ".png")), new


def test_a_view_that_needs_a_display_is_refused_before_the_run(world, capsys, monkeypatch):
    root, _ = world
    monkeypatch.chdir(root)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    logs_before = set((root / "logs").glob("*.mcap"))
    assert main(["run", "--view", "--log-dir", "logs"]) == EXIT["viewer"]
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "needs a display" in err
    assert set((root / "logs").glob("*.mcap")) == logs_before


@pytest.mark.parametrize("argv", [
    ["run", "--plant", "deep.json"],
    ["replay", "{log}", "-o", "{log}", "--force"],
], ids=["deep-json", "replay-over-input"])
def test_as_a_child_process_too_no_traceback_reaches_the_terminal(world, argv):
    root, log = world
    out = subprocess.run([sys.executable, "-m", "sas_rig.rig.cli", *[a.replace("{log}", str(log)) for a in argv]],
                         cwd=root, capture_output=True, text=True, timeout=60)
    assert out.returncode in (3, 6, 7), out.stderr
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr, out.stderr
