"""The bad-input table (#21 item 3): hundreds of bad inputs over every subcommand, each one line on stderr,
its exit code and nothing written or changed.

Flags (every numeric flag of every command with values that are not numbers, not finite, beyond the float
range, with digit separators, or outside the flag's range), schedules, fault specs, configuration files,
parameter files, tables, .mat and MCAP files of other programs, outputs that are links, devices, folders or
inputs, inputs that are devices, fifos or folders, and missing folders. The cases are generated where that is
natural (a flag by a value) and listed where each is its own story. ``rig`` runs in this process through
``sas_rig.rig.cli.main`` (fd-level capture, so a write past ``sys.stderr`` counts as a line too); the few inputs that
could block a reader (a fifo) run as a child process with a timeout. tests/robustness/test_robust_bad_inputs.py
holds the first 122 cases; this table adds the rest.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sas_rig.rig.cli import main

EXIT = {"usage": 2, "config": 3, "input": 4, "exists": 6, "storage": 7, "viewer": 8, "cluster": 9}
LOG = "{log}"


# ------------------------------------------------------------------------------------------------ the world
def _mcap(path: Path, *, profile: str = "", topics=(("/imu", "json", b'{"ax": 1.0}'),), messages: int = 5) -> None:
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile=profile, library="another program")
        for topic, encoding, data in topics:
            sid = w.register_schema(name=topic.strip("/") or "x", encoding="jsonschema" if encoding == "json" else
                                    encoding, data=b"{}")
            cid = w.register_channel(topic=topic, message_encoding=encoding, schema_id=sid)
            for k in range(messages):
                w.add_message(cid, log_time=k, publish_time=k, data=data)
        w.finish()


def _tables(d: Path) -> None:
    t = np.arange(0.0, 0.5, 1e-3)
    theta = 0.05 * np.cos(10 * t)

    def csv(name, header, *cols, fmt="%.9g"):
        np.savetxt(d / name, np.column_stack(cols), delimiter=",", header=header, comments="", fmt=fmt)

    csv("drive.csv", "t,torque_in,current", t, np.sin(t), 0.5 + 0 * t)
    csv("drive_no_t.csv", "torque_in,current", np.sin(t), 0.5 + 0 * t)
    csv("drive_no_current.csv", "t,torque_in", t, np.sin(t))
    csv("drive_no_torque.csv", "t,current", t, 0.5 + 0 * t)
    csv("angle_no_t.csv", "theta,current", theta, 0.5 + 0 * t)
    csv("angle_no_current.csv", "t,theta", t, theta)
    texts = {
        "empty.csv": "", "blank.csv": "\n\n  \n", "header_only.csv": "t,theta,current\n",
        "text_cell.csv": "t,theta,current\n0,0.1,0.5\n0.001,abc,0.5\n0.002,0.1,0.5\n",
        "nan_cell.csv": "t,theta,current\n0,0.1,0.5\n0.001,nan,0.5\n0.002,0.1,0.5\n",
        "inf_cell.csv": "t,theta,current\n0,0.1,0.5\n0.001,inf,0.5\n0.002,0.1,0.5\n",
        "big_cell.csv": "t,theta,current\n0,0.1,0.5\n0.001,1e400,0.5\n0.002,0.1,0.5\n",
        "backwards.csv": "t,theta,current\n0,0.1,0.5\n0.002,0.1,0.5\n0.001,0.1,0.5\n",
        "repeated_t.csv": "t,theta,current\n0,0.1,0.5\n0,0.1,0.5\n0.001,0.1,0.5\n",
        "one_row.csv": "t,theta,current\n0,0.1,0.5\n",
        "ragged.csv": "t,theta,current\n0,0.1,0.5\n0.001,0.1\n0.002,0.1,0.5,7\n",
        "long_field.csv": "t,theta,current\n0,0.1,0.5\n0.001," + "1" * 5000 + ",0.5\n",
        "dup_columns.csv": "t,theta,theta,current\n0,0.1,0.1,0.5\n0.001,0.1,0.1,0.5\n",
        "no_theta.csv": "t,angle_x,current\n0,0.1,0.5\n0.001,0.1,0.5\n0.002,0.1,0.5\n",
        "separators.csv": "t,theta,current\n0,0_1,0.5\n0.001,0_1,0.5\n0.002,0_1,0.5\n",
        "huge_current.csv": "t,theta,current\n0,0.1,5000\n0.001,0.1,5000\n0.002,0.1,5000\n",
        "data.xlsx": "not a table format we read", "noext": "t,theta\n0,1\n",
        "latin1.csv": None,
    }
    for name, text in texts.items():
        if text is not None:
            (d / name).write_text(text)
    (d / "latin1.csv").write_bytes("t,θ,current\n0,0.1,0.5\n".encode("utf-16"))
    (d / "binary.csv").write_bytes(bytes(range(256)) * 8)
    # .mat files: another program's variables, an HDF5 (v7.3) file, text and nothing under a .mat name
    from scipy.io import savemat

    savemat(d / "other_program.mat", {"frames": np.zeros((3, 4, 5)), "label": "camera"})
    savemat(d / "struct.mat", {"s": {"a": np.arange(3), "b": "x"}})
    savemat(d / "short_signals.mat", {"theta": np.array([0.1]), "current": np.array([0.5])})
    (d / "v73.mat").write_bytes(b"MATLAB 7.3 MAT-file".ljust(128, b" ") + b"\x89HDF\r\n\x1a\n" + bytes(512))
    (d / "text.mat").write_text("t,theta\n0,1\n")
    (d / "empty.mat").write_bytes(b"")


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """A folder with a real run log and bad files of every kind; built once."""
    return build_world(tmp_path_factory.mktemp("table"))


def build_world(d: Path) -> tuple[Path, Path]:
    from sas_rig.models.plant import SASPlant

    assert main(["run", "--duration", "0.3", "--log-dir", str(d / "logs"), "--name", "w"]) == 0
    log = next((d / "logs").glob("*.mcap"))
    _tables(d)
    _mcap(d / "imu.mcap")
    _mcap(d / "ros2.mcap", profile="ros2", topics=(("/tf", "cdr", b"\x00\x01\x00\x00" * 8),))
    _mcap(d / "no_channels.mcap", topics=())
    _mcap(d / "protobuf_state.mcap", topics=(("/sas/state", "protobuf", b"\x08\x01\x10\x02"),))
    _mcap(d / "state_not_json.mcap", topics=(("/sas/state", "json", b"\xff not json"),))
    (d / "junk.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 40)
    (d / "text.mcap").write_text("t,theta\n0,1\n")
    (d / "a_folder").mkdir()
    (d / "a_file").write_text("not a folder")
    (d / "existing.csv").write_text("someone's table\n")
    (d / "existing.json").write_text("{}")
    (d / "existing.rrd").write_bytes(b"an rrd")
    os.symlink(d / "existing.csv", d / "link_to_existing.csv")
    os.symlink(log, d / "link_to_log.mcap")
    os.symlink(d / "existing.rrd", d / "link.rrd")
    os.link(log, d / "hardlink_to_log.mcap")
    os.mkfifo(d / "fifo.mcap")
    for suffix in (".csv", ".json", ".mcap", ".rrd"):
        (d / f"out_folder{suffix}").mkdir()
        os.symlink(d / f"nowhere{suffix}", d / f"dangling{suffix}")
        if suffix != ".mcap":
            os.mkfifo(d / f"fifo{suffix}")
    os.symlink(d / "existing.json", d / "link_to_existing.json")
    os.symlink(d / "imu.mcap", d / "link_to_existing.mcap")
    good = dataclasses.asdict(SASPlant.paper_bouc_wen())
    params = {"format": "sas_rig.params/v1", "level": "system", "model": "bouc-wen", "plant": good}

    def with_(**changes):
        return json.dumps({**params, **changes})

    files = {
        "p_level.json": with_(level="bench"), "p_no_format.json": json.dumps({"plant": good}),
        "p_format_int.json": with_(format=1), "p_plant_list.json": with_(plant=[1, 2]),
        "p_delay_nan.json": with_(actuator_delay_s="NaN").replace('"NaN"', "NaN"),
        "p_delay_big.json": with_(actuator_delay_s=99), "p_model.json": with_(model="warp"),
        "p_damper_str.json": with_(plant={**good, "damper": "bouc-wen"}),
        "p_j_zero.json": with_(plant={**good, "J_kgm2": 0}),
        "p_j_big.json": with_(plant={**good, "J_kgm2": 1e400}).replace("Infinity", "1e400"),
        "p_empty.json": "", "p_trailing.json": with_() + " extra", "p_bom_utf16.json": None,
        "p_dup_key.json": '{"format": "sas_rig.params/v1", "format": "sas_rig.params/v2"}',
        # older element-level files (a damper table, no bench_model): what the converter refuses
        "p_old_unknown.json": json.dumps({"format": "sas_rig.params/v1", "level": "element", "model": "dahl",
                                          "damper": {"rho": 10, "k_wa": 0.6, "k_wb": 2.8, "k_x": 0.15, "warp": 1}}),
        "p_old_loop.json": json.dumps({"format": "sas_rig.params/v1", "level": "element", "model": "bouc-wen",
                                       "damper": good["damper"]}),
        "p_old_text.json": json.dumps({"format": "sas_rig.params/v1", "level": "element", "model": "dahl",
                                       "damper": {"rho": "ten", "k_wa": 0.6, "k_wb": 2.8, "k_x": 0.15}}),
        "c_empty_table.toml": "[run]\n", "c_dup.toml": "[run]\nduration = 1\nduration = 2\n",
        "c_rate_nan.toml": "[run]\nrate = nan\n", "c_dur_neg.toml": "[run]\nduration = -1\n",
        "c_dur_str.toml": '[run]\nduration = "1"\n', "c_sched_bad.toml": '[run]\nschedule = "step:1@nan"\n',
        "c_backend.toml": '[run]\nbackend = "warp"\n', "c_noise_big.toml": "[sim]\nnoise_deg = 1e9\n",
        "c_theta_inf.toml": "[sim]\ntheta0_deg = inf\n", "c_seed_float.toml": "[sim]\nseed = 1.5\n",
        "c_seed_big.toml": "[sim]\nseed = 99999999999\n", "c_baud_str.toml": '[serial]\nbaud = "fast"\n',
        "c_array.toml": "[run]\nduration = [1, 2]\n", "c_nested.toml": "[run.inner]\nx = 1\n",
        "c_watchdog.toml": "[emulator]\nwatchdog_ms = -5\n", "c_limit.toml": "[safety]\ntheta_limit_rad = 9\n",
        "c_stale.toml": "[safety]\nstale_periods = 0\n", "c_date.toml": "[run]\nduration = 1979-05-27\n",
        "sched_text.csv": "t,current\n0,abc\n", "sched_big.csv": "t,current\n0,50\n0.1,50\n",
        "sched_nan.csv": "t,current\n0,nan\n0.1,0.5\n", "sched_back.csv": "t,current\n0,0.1\n0.2,0.1\n0.1,0.1\n",
        "spec_empty.toml": "", "spec_bad.toml": "[study\n", "spec_no_law.toml": '[plant]\nmodel = "bouc-wen"\n',
        "spec_law.toml": 'plant = {model = "bouc-wen"}\nexcitation = {torque = ["sine:2,1.66"], durations_s = [0.3]}\n'
                         'law = [{spec = "warp"}]\n',
        "spec_dur.toml": 'plant = {model = "bouc-wen"}\nexcitation = {torque = ["sine:2,1.66"], durations_s = [-1]}\n'
                         'law = [{spec = "schedule", schedules = ["const:0"]}]\n',
        "spec_torque.toml": 'plant = {model = "bouc-wen"}\nexcitation = {torque = ["sine:x"], durations_s = [0.3]}\n'
                            'law = [{spec = "schedule", schedules = ["const:0"]}]\n',
        "spec_plant.toml": 'plant = {model = "warp"}\nexcitation = {torque = ["sine:2,1.66"], durations_s = [0.3]}\n'
                           'law = [{spec = "schedule", schedules = ["const:0"]}]\n',
        "spec.toml": 'study = {seed = 1, settle_s = 0.1, rows_per_task = 2}\nplant = {model = "bouc-wen"}\n'
                     'excitation = {torque = ["sine:2,1.66"], durations_s = [0.3]}\n'
                     'law = [{spec = "schedule", schedules = ["const:0", "const:1"]}]\n',
        "manifest_bad.toml": "[[test]]\nfile = 5\n", "manifest_missing.toml": '[[test]]\nfile = "nowhere.csv"\n',
        "manifest_empty.toml": "", "manifest_syntax.toml": "[[test]\n",
    }
    for name, text in files.items():
        if text is not None:
            (d / name).write_text(text)
    (d / "p_bom_utf16.json").write_bytes(with_().encode("utf-16"))
    return d, log


def _snapshot(root: Path) -> dict[str, str]:
    out = {}
    for p in root.rglob("*"):
        if p.is_symlink():
            out[str(p.relative_to(root))] = "-> " + os.readlink(p)
        elif p.is_file():
            out[str(p.relative_to(root))] = hashlib.sha256(p.read_bytes()).hexdigest()
        elif p.is_dir():
            out[str(p.relative_to(root)) + "/"] = "dir"
    return out


# ------------------------------------------------------------------------------------------------ the cases
@dataclasses.dataclass(frozen=True)
class Case:
    name: str
    argv: tuple[str, ...]
    kind: str
    words: str
    child: bool = False  # run as a child process (an input that could block a reader)


CASES: list[Case] = []


def case(argv, kind, words, name=None, child=False):
    CASES.append(Case(name or " ".join(a if len(a) < 28 else a[:25] + "..." for a in argv), tuple(argv), kind, words,
                      child))


#: Where each numeric flag is checked: the command line it joins (inputs that exist, an output that does not).
RUN = ["run", "--duration", "0.05", "--log-dir", "lx"]
SERIAL = ["run", "--backend", "serial", "--emulate", "--duration", "0.05", "--log-dir", "lx"]
CAN = ["run", "--backend", "can", "--emulate", "--duration", "0.05", "--log-dir", "lx"]
EMULATE = ["emulate", "--serial", "--run-for", "0.1"]
FLOAT_FLAGS = [
    *[(RUN, f) for f in ("--duration", "--rate", "--i-max-a", "--theta-limit-deg", "--theta0-deg", "--noise-deg",
                         "--amp-lag-ms", "--amp-limit-a")],
    *[(SERIAL, f) for f in ("--timeout-ms", "--handshake-ms")],
    *[([f for f in EMULATE if f not in ("--run-for", "0.1")], f) for f in ("--run-for",)],
    *[(EMULATE, f) for f in ("--rate", "--watchdog-ms", "--theta0-deg", "--noise-deg", "--amp-lag-ms",
                             "--amp-limit-a")],
    (["log", "export", LOG, "-o", "x.csv"], "--from"), (["log", "export", LOG, "-o", "x.csv"], "--to"),
    (["replay", LOG, "-o", "x.rrd"], "--from"), (["replay", LOG, "-o", "x.rrd"], "--to"),
    (["plot", LOG, "--out-dir", "figx"], "--from"), (["plot", LOG, "--out-dir", "figx"], "--to"),
    *[([cmd, "angle_no_t.csv", *extra], "--rate") for cmd, extra in (("fit", ["-o", "fx.json", "--json"]),
                                                                        ("compare", ["--plant", "bouc-wen", "--json"]))],
    *[([cmd, "angle_no_current.csv", *extra], "--current-a") for cmd, extra in (("fit", ["-o", "fx.json", "--json"]),
                                                                                 ("compare", ["--plant", "bouc-wen", "--json"]))],
    *[([cmd, LOG, *extra], "--noise-deg") for cmd, extra in (("fit", ["-o", "fx.json", "--json"]), ("diagnose", ["-o", "dx.json", "--json"]),
                                                             ("compare", ["--plant", "bouc-wen", "--json"]))],
    (["simulate", "--plant", "bouc-wen", "--input", "drive_no_t.csv", "-o", "sx.csv"], "--rate"),
    (["simulate", "--plant", "bouc-wen", "--input", "drive_no_current.csv", "-o", "sx.csv"], "--current-a"),
    (["simulate", "--plant", "bouc-wen", "--input", "drive_no_torque.csv", "-o", "sx.csv"], "--torque-in"),
    (["simulate", "--plant", "bouc-wen", "--input", "drive.csv", "-o", "sx.csv"], "--theta0-deg"),
    (["experiment", "resonance", "--no-plot"], "--torque-nm"), (["experiment", "drop", "--no-plot"], "--theta0-deg"),
    (["experiment", "static", "--no-plot"], "--amplitude-deg"),
    *[(["experiment", "controllers", "--no-plot"], f) for f in ("--road-rms-nm", "--road-revolution-s", "--noise-deg")],
]
#: Values that are no float the flag can mean: exit 3 (the flag's own check) or 2 (not a number at all).
FLOAT_VALUES = [("nan", "config"), ("inf", "config"), ("-inf", "config"), ("1e400", "config"), ("0_5", "usage"),
                ("", "usage"), ("ten", "usage"), ("1,5", "usage")]
def _word(flag: str) -> str:
    """What a message about ``flag`` names, whatever its phrasing (--watchdog-ms: "watchdog_ms = nan")."""
    return flag.lstrip("-").split("-")[0]


def _given(flag: str, value: str) -> list[str]:
    """``--flag value``, or ``--flag=value`` for a value that argparse would take for an option (-inf)."""
    return [f"{flag}={value}"] if value.startswith("-") else [flag, value]


for base, flag in FLOAT_FLAGS:
    for value, kind in FLOAT_VALUES:
        case([*base, *_given(flag, value)], kind, "invalid float value" if kind == "usage" else _word(flag))

INT_FLAGS = [(RUN, "--encoder-counts"), (RUN, "--seed"), (SERIAL, "--baud"), (CAN, "--bitrate"),
             (EMULATE, "--encoder-counts"), (EMULATE, "--seed"), (["fit", LOG, "-o", "fx.json", "--json"], "--encoder-counts"),
             (["fit", LOG, "-o", "fx.json", "--json"], "--substeps"), (["compare", LOG, "--plant", "bouc-wen", "--resid", "--json"], "--lags"),
             (["compare", LOG, "--plant", "bouc-wen", "--json"], "--substeps"),
             (["simulate", "--plant", "bouc-wen", "--input", "drive.csv", "-o", "sx.csv"], "--substeps"),
             (["experiment", "controllers", "--no-plot"], "--road-seed"),
             (["sweep", "spec.toml", "--no-plot", "-o", "swx.csv"], "--workers"),
             (["sweep", "spec.toml", "--serial", "--no-plot", "-o", "swx.csv"], "--rows-per-task")]
INT_VALUES = ["nan", "1.5", "1e3", "0x10", "", "1_0", "ten"]
for base, flag in INT_FLAGS:
    for value in INT_VALUES:
        case([*base, flag, value], "usage", "invalid int value")
    case([*base, *_given(flag, "-1")], "config", _word(flag))

#: Numbers of the right type outside each flag's range.
RANGE = [
    (RUN, "--duration", ["-1", "0", "86401", "1e300"]), (RUN, "--rate", ["99", "2001", "-1000", "0"]),
    (RUN, "--i-max-a", ["-0.1", "10.5"]), (RUN, "--theta-limit-deg", ["-5", "181"]),
    (RUN, "--theta0-deg", ["91", "-91"]), (RUN, "--noise-deg", ["-0.1", "1e9"]), (RUN, "--amp-lag-ms", ["-1"]),
    (RUN, "--amp-limit-a", ["-1", "0"]), (RUN, "--encoder-counts", ["0", "3", "99999999"]),
    (RUN, "--seed", ["4294967296"]), (SERIAL, "--timeout-ms", ["-1", "0"]), (SERIAL, "--baud", ["0", "-9600"]),
    (CAN, "--bitrate", ["0"]), (EMULATE, "--rate", ["0", "-1", "1e9"]), (EMULATE, "--watchdog-ms", ["-1"]),
    (EMULATE, "--encoder-counts", ["0"]), (["replay", LOG, "-o", "x.rrd"], "--speed",
                                          ["0", "-1", "1e-300", "1e-4", "2e6", "inf", "nan", "fast", "", "0_5"]),
    (["log", "export", LOG, "-o", "x.csv"], "--from", ["-5", "999"]),
    (["plot", LOG, "--out-dir", "figx"], "--to", ["-5", "999"]), (["replay", LOG, "-o", "x.rrd"], "--from", ["999"]),
    (["compare", LOG, "--plant", "bouc-wen", "--resid", "--json"], "--lags", ["0"]),
    (["simulate", "--plant", "bouc-wen", "--input", "drive.csv", "-o", "sx.csv"], "--substeps", ["0", "100000"]),
    (["simulate", "--plant", "bouc-wen", "--input", "drive.csv", "-o", "sx.csv"], "--theta0-deg", ["91"]),
    (["experiment", "drop", "--no-plot"], "--theta0-deg", ["91", "-91"]),
    (["experiment", "resonance", "--no-plot"], "--torque-nm", ["0", "-1", "1e5"]),
    (["experiment", "static", "--no-plot"], "--amplitude-deg", ["0", "91"]),
    (["experiment", "controllers", "--no-plot"], "--noise-deg", ["2"]),
    (["experiment", "controllers", "--no-plot"], "--road-rms-nm", ["0", "101"]),
    (["sweep", "spec.toml", "--no-plot", "-o", "swx.csv"], "--workers", ["0"]),
    (["sweep", "spec.toml", "--serial", "--no-plot", "-o", "swx.csv"], "--rows-per-task", ["0"]),
]
for base, flag, values in RANGE:
    for value in values:
        case([*base, *_given(flag, value)], "config", _word(flag))
case(["compare", LOG, "--plant", "bouc-wen", "--resid", "--json", "--lags", "100000"], "input", "give fewer --lags")

# schedules and controllers (rig run), fault specs (run --emulate and emulate), drum torques
for spec in ["", ":", "const", "const:", "const:x", "const:1e400", "const:-inf", "const:1;2", "step:", "step:1",
             "step:1@", "step:@1", "step:0@1,1@0", "ramp:0,1", "ramp:0,1,-1", "sine:1", "sine:0,1,-2",
             "prbs:0,1,0", "prbs:0,1,0.05,-3", "chirp:0,1,1", "sched.csv", "sched_text.csv", "sched_big.csv",
             "sched_nan.csv", "sched_back.csv", "imu.mcap", "junk.mcap", "missing.mcap", "a_folder"]:
    case(["run", "--duration", "0.05", "--log-dir", "lx", "--schedule", spec], "config", "",
         name=f"run --schedule {spec!r}")
for spec in ["", "pid:", "damping:", "damping:x", "damping:nan", "damping:-1", "skyhook:1,2,3,4,5",
             "restoring:inf", "schedule:1"]:
    case(["run", "--duration", "0.05", "--log-dir", "lx", "--controller", spec], "config", "",
         name=f"run --controller {spec!r}")
for spec in ["drop", "drop=", "=0.1", "drop=-0.1", "corrupt=1.5", "corrupt=nan", "stall=-1:1",
             "stall=1:-1", "disconnect=nan", "disconnect=-1", "stuck=-1", "seed=-1", "seed=x", "drop=0.1=0.2",
             "drop=1e400", "warp=1", "drop=0.1;corrupt=0.1"]:
    case([*EMULATE, "--faults", spec], "config", "", name=f"emulate --faults {spec!r}")
    case([*SERIAL, "--faults", spec], "config", "", name=f"run --emulate --faults {spec!r}")
for spec in ["", "sine:", "sine:1", "sine:x,1", "sine:1,nan", "chirp:1,1,2", "drum:1,1,0", "drum:1,1,101",
             "wobble:1", "none:1"]:
    case([*RUN, "--torque", spec], "config", "torque", name=f"run --torque {spec!r}")
for spec in ["", "x", "theta", "theta=", "=t", "theta=angle", "theta=angle:furlongs"]:
    case(["fit", "drive.csv", "--columns", spec, "-o", "fx.json", "--json"], "input", "", name=f"fit --columns {spec!r}")
for value in ["-1", "nan", "inf", "1e9"]:
    case(["fit", "drive.csv", "--burn-in", value, "-o", "fx.json", "--json"], "config", "--burn-in",
         name=f"fit --burn-in {value}")

# configuration and parameter files
for name in ["c_dup.toml", "c_rate_nan.toml", "c_dur_neg.toml", "c_dur_str.toml",
             "c_sched_bad.toml", "c_backend.toml", "c_noise_big.toml", "c_theta_inf.toml", "c_seed_float.toml",
             "c_seed_big.toml", "c_baud_str.toml", "c_array.toml", "c_nested.toml", "c_watchdog.toml",
             "c_limit.toml", "c_stale.toml", "c_date.toml", "a_folder", "missing.toml", "/dev/null", "fifo.csv"]:
    case(["run", "--config", name, "--log-dir", "lx"], "config", "", name=f"run --config {name}")
for name in ["p_level.json", "p_format_int.json", "p_plant_list.json", "p_delay_nan.json",
             "p_delay_big.json", "p_model.json", "p_damper_str.json", "p_j_zero.json", "p_j_big.json", "p_empty.json",
             "p_trailing.json", "p_bom_utf16.json", "p_dup_key.json", "a_folder", "/dev/null", "imu.mcap"]:
    case([*RUN, "--plant", name], "config", "", name=f"run --plant {name}")
    case(["simulate", "--plant", name, "--input", "drive.csv", "-o", "sx.csv"], "config", "",
         name=f"simulate --plant {name}")
for name in ["p_level.json", "p_format_int.json", "p_plant_list.json", "p_model.json", "p_empty.json",
             "p_trailing.json", "p_bom_utf16.json", "p_dup_key.json", "p_old_unknown.json", "p_old_loop.json",
             "p_old_text.json", "a_folder", "/dev/null", "imu.mcap", "missing.json"]:
    case(["params", "upgrade", name, "-o", "px.json"], "config", "", name=f"params upgrade {name}")
for name in ["spec_empty.toml", "spec_bad.toml", "spec_no_law.toml", "spec_law.toml", "spec_dur.toml",
             "spec_torque.toml", "spec_plant.toml", "missing.toml", "a_folder"]:
    case(["sweep", name, "--serial", "--no-plot", "-o", "swx.csv"], "config", "", name=f"sweep {name}")
for name in ["manifest_bad.toml", "manifest_missing.toml", "manifest_empty.toml", "manifest_syntax.toml"]:
    case(["fit", "--tests", name, "-o", "fx.json", "--json"], "input", "", name=f"fit --tests {name}")

# tables, .mat and MCAP files of other programs, as the inputs of fit, compare, simulate
TABLES = ["empty.csv", "blank.csv", "header_only.csv", "text_cell.csv", "nan_cell.csv", "inf_cell.csv",
          "big_cell.csv", "backwards.csv", "repeated_t.csv", "one_row.csv", "ragged.csv", "long_field.csv",
          "dup_columns.csv", "no_theta.csv", "separators.csv", "huge_current.csv", "data.xlsx", "noext",
          "latin1.csv", "binary.csv", "other_program.mat", "struct.mat", "short_signals.mat", "v73.mat", "text.mat",
          "empty.mat", "imu.mcap", "ros2.mcap", "no_channels.mcap", "protobuf_state.mcap", "state_not_json.mcap",
          "junk.mcap", "text.mcap", "missing.csv", "a_folder", "/dev/null"]
for name in TABLES:
    case(["fit", name, "-o", "fx.json", "--json"], "input", "", name=f"fit {name}")
for name in TABLES[:26] + ["missing.csv", "a_folder", "/dev/null"]:
    case(["simulate", "--plant", "bouc-wen", "--input", name, "-o", "sx.csv"], "input", "", name=f"simulate {name}")
for name in ["imu.mcap", "ros2.mcap", "no_channels.mcap", "protobuf_state.mcap", "state_not_json.mcap", "text.mcap",
             "binary.csv"]:
    case(["compare", name, "--plant", "bouc-wen", "--json"], "input", "", name=f"compare {name}")
    for argv in (["log", "info", name], ["log", "export", name, "-o", "x.csv"], ["recover", name, "-o", "r.mcap"],
                 ["plot", name, "--out-dir", "figx"], ["replay", name, "-o", "x.rrd"]):
        case(argv, "input", "", name=f"{' '.join(argv[:2])} {name}")
for argv in (["log", "info", "/dev/null"], ["log", "info", "/dev/zero"], ["log", "info", "a_folder"],
             ["recover", "/dev/zero"], ["plot", "/dev/zero"], ["replay", "/dev/zero", "-o", "x.rrd"],
             ["log", "export", "/dev/zero", "-o", "x.csv"]):
    case(argv, "config", "no such file")

# outputs: links, devices, folders, fifos, inputs, missing folders (nothing is replaced, not even with --force;
# nothing is created outside the world: no case names a folder the test could create)
OUTPUTS = [(["log", "export", LOG, "-o"], ".csv", True, False), (["recover", LOG, "-o"], ".mcap", False, False),
           (["simulate", "--plant", "bouc-wen", "--input", "drive.csv", "-o"], ".csv", True, True),
           (["fit", LOG, "--json", "-o"], ".json", False, True),
           (["sweep", "spec.toml", "--serial", "--no-plot", "-o"], ".csv", True, True)]
for base, suffix, checks_format, creates_folders in OUTPUTS:
    outs = [(f"link_to_existing{suffix}", "exists"), (f"dangling{suffix}", "exists"), (f"out_folder{suffix}", "exists"),
            (f"fifo{suffix}", "exists"), (f"a_file/x{suffix}", "storage"), (f"/proc/x{suffix}", "storage")]
    outs += [(dev, "config" if checks_format else "exists") for dev in ("/dev/null", "/dev/full", "a_folder")]
    if checks_format:
        outs.append(("link_to_log.mcap", "config"))
    else:
        outs += [("hardlink_to_log.mcap", "exists"), ("link_to_log.mcap", "exists")]
    if not creates_folders:
        outs.append((f"missing_dir/x{suffix}", "storage"))
    for out, kind in outs:
        case([*base, out, "--force"], kind, "", name=f"{base[0]} -o {out} --force")
for out, kind in (("link.rrd", "exists"), ("a_folder/../existing.rrd", "exists"), ("a_file/x.rrd", "storage"),
                  ("missing_dir/x.rrd", "storage"), ("fifo.rrd", "exists"), ("out_folder.rrd", "exists")):
    case(["replay", LOG, "-o", out] + (["--force"] if out in ("link.rrd", "fifo.rrd") else []), kind, "",
         name=f"replay -o {out}")
for argv, kind in ((["run", "--duration", "0.05", "--view", "save=link.rrd", "--force"], "exists"),
                   (["run", "--duration", "0.05", "--view", "save=a_folder"], "config"),
                   (["run", "--duration", "0.05", "--log-dir", "link_to_existing.csv"], "storage"),
                   (["run", "--duration", "0.05", "--log-dir", "/dev/full"], "storage"),
                   (["plot", LOG, "--out-dir", "/dev/null"], "exists"),
                   (["plot", LOG, "--out-dir", "link_to_log.mcap"], "exists"),
                   (["experiment", "drop", "--out-dir", "/proc/x"], "storage"),
                   (["compare", LOG, "--plant", "bouc-wen", "--out", "link_to_existing.csv", "--force"], "config"),
                   (["compare", LOG, "--plant", "bouc-wen", "--out", "existing.rrd"], "config"),
                   (["sweep", "spec.toml", "--serial", "-o", "swx.csv", "--out-dir", "a_file"], "exists")):
    case(argv, kind, "")
for argv in (["fit", "fifo.csv", "-o", "fx.json"], ["simulate", "--plant", "bouc-wen", "--input", "fifo.csv", "-o",
                                                     "sx.csv"],
             ["log", "info", "fifo.mcap"], ["recover", "fifo.mcap"], ["run", "--schedule", "fifo.csv", "--log-dir", "lx"]):
    case(argv, "input" if argv[0] in ("fit", "simulate") else "config", "", name=f"{' '.join(argv[:2])} (a fifo)",
         child=True)
# usage: unknown commands and options, missing values, conflicting options
for argv in (["warp"], ["run", "--warp"], ["run", "--duration"], ["log"], ["log", "warp"], ["replay"],
             ["replay", LOG, "-o", "x.rrd", "--connect", "rerun+http://127.0.0.1:1/proxy"],
             ["recover"], ["plot"], ["simulate"], ["experiment"], ["experiment", "warp"], ["sweep"],
             ["emulate", "--serial", "--can", "x"], ["fit", LOG, "--level", "galaxy"], ["compare", LOG, "--resid", "x"],
             ["run", "--backend", "warp"], ["run", "--clock", "sundial"], ["run", "--compensator", "warp"],
             ["fit", LOG, "--model", "warp"], ["simulate", "--interp", "cubic"]):
    case(argv, "usage", "error:")
case(["fit", "--json"], "config", "no tests")


@pytest.mark.parametrize("c", CASES, ids=[c.name for c in CASES])
def test_a_bad_input_is_one_line_its_exit_code_and_nothing_written(world, c, capfd, monkeypatch):
    root, log = world
    monkeypatch.chdir(root)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    argv = [a.replace(LOG, str(log)) for a in c.argv]
    before = _snapshot(root)
    if c.child:
        out = subprocess.run([sys.executable, "-m", "sas_rig.rig.cli", *argv], cwd=root, capture_output=True, text=True,
                             timeout=60, stdin=subprocess.DEVNULL)
        code, err = out.returncode, out.stderr
    else:
        code = main(argv)
        err = capfd.readouterr().err
    lines = [x for x in err.splitlines() if x.strip()]
    assert code == EXIT[c.kind], err
    assert len(lines) == 1, err
    assert c.words.lower() in lines[0].lower(), err
    assert "Traceback" not in err and "internal error" not in err
    after = _snapshot(root)
    assert after == before, {k: (before.get(k), after.get(k)) for k in set(before) | set(after)
                             if before.get(k) != after.get(k)}


def test_the_table_holds_at_least_300_cases_over_every_subcommand():
    from sas_rig.rig.cli import COMMANDS

    assert len(CASES) >= 300
    assert {c.argv[0] for c in CASES} >= set(COMMANDS)
    assert len({c.name for c in CASES}) == len(CASES), "case names repeat"
