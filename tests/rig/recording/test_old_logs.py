"""Logs written before ``device_time_s`` was added still read: every reader gives the field as NaN.

The fixture generator below writes a log as the recorder wrote it then (log format v1, packed-row layout
1): the JSON schema and messages without ``device_time_s``, the 84-byte packed rows in
``sas_rig.rows/v1/`` attachments. It is written from the old field list with the mcap writer, not from
``sas_rig.rig.recording.log_format``, so that it stays the old format whatever the current one becomes.
"""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

from sas_rig.rig.cli import main
from sas_rig.rig.recording.reader import _read_stream, read_log
from sas_rig.rig.recording.recover import recover

PERIOD = 1e-3
#: The /sas/state row before device_time_s: (row name, JSON name, packed kind, nullable), in order.
V1_ROW = (("tick", "tick", "I", False), ("t_s", "t_s", "d", False), ("theta_rad", "theta_rad", "d", True),
          ("omega_est_rad_s", "omega_est_rad_s", "d", True), ("current_cmd_a", "current_cmd_a", "d", False),
          ("current_meas_a", "current_meas_a", "d", True), ("torque_request_nm", "torque_request_nm", "d", True),
          ("damper_torque_nm", "damper_torque_nm", "d", True), ("lateness_s", "lateness_us", "d", True),
          ("compute_s", "compute_us", "d", True), ("flags", "flags", "I", False), ("seq", "seq", "I", False))
V1_PACKED = struct.Struct("<" + "".join(kind for _, _, kind, _ in V1_ROW))
V1_STATE_SCHEMA = {
    "$id": "sas_rig.State/v1", "title": "sas_rig.State", "description": "One control tick of the SAS rig loop",
    "type": "object",
    "properties": {**{j: {"type": (["number", "null"] if null else "number") if kind == "d" else "integer"}
                      for _, j, kind, null in V1_ROW}, "stop_reason": {"type": "string"}},
    "required": [j for _, j, _, _ in V1_ROW],
}
V1_EVENT_SCHEMA = {"$id": "sas_rig.Event/v1", "title": "sas_rig.Event", "type": "object",
                   "properties": {"t_s": {"type": "number"}, "kind": {"type": "string"}, "detail": {"type": "string"}},
                   "required": ["t_s", "kind", "detail"]}


def v1_rows(n_ticks: int) -> list[tuple]:
    """A drop from 5 deg, 0 A then 1 A from the middle, and the closing row (as a v1 sim run logged them)."""
    nan, rows = math.nan, []
    for k in range(n_ticks):
        t = k * PERIOD
        cmd = 1.0 if k >= n_ticks // 2 else 0.0
        theta = math.radians(5.0) * math.cos(2 * math.pi * 1.66 * t) * math.exp(-2.0 * t)
        rows.append((k, t, theta, -0.1 * math.sin(10 * t), cmd, cmd, nan, 0.3 * math.sin(10 * t), 0.0, 0.0,
                     16 if cmd else 0, k))
    rows.append((n_ticks, n_ticks * PERIOD, nan, nan, 0.0, nan, nan, nan, nan, nan, 1024, n_ticks - 1))
    return rows


def _json(values: tuple, stop_reason: str | None = None) -> bytes:
    msg = {}
    for (name, json_name, kind, _), v in zip(V1_ROW, values):
        if kind == "I":
            msg[json_name] = v
        else:
            v = round(v * 1e6, 3) if name in ("lateness_s", "compute_s") else round(v, 9) if name == "t_s" else v
            msg[json_name] = v if math.isfinite(v) else None
    if stop_reason is not None:
        msg["stop_reason"] = stop_reason
    return json.dumps(msg, separators=(",", ":")).encode()


def write_v1_log(path: Path, n_ticks: int = 300, *, indexed: bool = True) -> list[tuple]:
    """Write a v1 log at ``path``; returns its rows. ``indexed`` False leaves out the row attachments and the
    ``events`` record (a salvaged log), so that readers take the stream path."""
    rows = v1_rows(n_ticks)
    events = [{"t_s": 0.0, "kind": "start", "detail": "sim backend, schedule step, 1000 Hz, virtual clock"},
              {"t_s": rows[-1][1], "kind": "stop", "detail": "completed"}]
    with open(path, "xb") as f:
        w = Writer(f, chunk_size=4096, compression=CompressionType.ZSTD)
        w.start(profile="", library="sas-rig log format v1")
        state = w.register_channel("/sas/state", "json",
                                   w.register_schema("sas_rig.State", "jsonschema", json.dumps(V1_STATE_SCHEMA).encode()))
        event = w.register_channel("/sas/events", "json",
                                   w.register_schema("sas_rig.Event", "jsonschema", json.dumps(V1_EVENT_SCHEMA).encode()))
        w.add_metadata("run", {"log_format_version": "1", "backend": "sim", "emulated": "False",
                               "controller": "schedule step:0@0,1@0.15", "duration_s": str(n_ticks * PERIOD),
                               "rate_hz": "1000.0", "clock": "virtual", "name": "old"})
        w.add_metadata("model", {"sim_options": json.dumps({"plant": "bouc-wen", "theta0_deg": 5.0, "torque": "none"})})
        w.add_metadata("backend", {"name": "sim", "options": "{}"})
        w.add_message(event, 0, json.dumps(events[0]).encode(), 0)
        for values in rows:
            t_ns = round(values[1] * 1e9)
            w.add_message(state, t_ns, _json(values, "completed" if values[10] & 1024 else None), t_ns,
                          sequence=values[0])
        t_ns = round(events[1]["t_s"] * 1e9)
        w.add_message(event, t_ns, json.dumps(events[1]).encode(), t_ns)
        if indexed:
            w.add_attachment(0, 0, "sas_rig.rows/v1/0000000000", "application/x-sas-rig-rows",
                             b"".join(V1_PACKED.pack(*v) for v in rows))
        w.add_metadata("result", {"stop_reason": "completed", "detail": "completed", "ticks": str(n_ticks)})
        if indexed:
            w.add_metadata("events", {"json": json.dumps(events)})
        w.finish()
    return rows


def _column(rows, name):
    return np.array([r[[n for n, *_ in V1_ROW].index(name)] for r in rows], dtype=float)


@pytest.fixture
def old_log(tmp_path) -> tuple[Path, list[tuple]]:
    path = tmp_path / "20250101T000000Z_sim_old.mcap"
    return path, write_v1_log(path)


def _check_old_state(log, rows) -> None:
    st = log.state
    assert log.ticks == len(rows) - 1 and log.closed
    assert st["device_time_s"].shape == st["tick"].shape and np.isnan(st["device_time_s"]).all()
    np.testing.assert_array_equal(st["tick"], _column(rows, "tick"))
    np.testing.assert_array_equal(st["seq"], _column(rows, "seq"))
    np.testing.assert_array_equal(st["flags"], _column(rows, "flags"))
    np.testing.assert_allclose(st["t_s"], _column(rows, "t_s"), atol=1e-9)
    np.testing.assert_array_equal(st["theta_rad"], _column(rows, "theta_rad"))  # NaN on the closing row too
    np.testing.assert_array_equal(st["current_cmd_a"], _column(rows, "current_cmd_a"))
    np.testing.assert_allclose(st["lateness_us"], _column(rows, "lateness_s") * 1e6)


def test_an_old_log_reads_through_its_packed_rows_with_no_device_time(old_log):
    path, rows = old_log
    log = read_log(path)
    assert not log.truncated
    assert log.counts["/sas/state"] == len(rows)
    _check_old_state(log, rows)


def test_an_old_log_reads_through_its_json_messages_with_no_device_time(old_log, tmp_path):
    path, rows = old_log
    _check_old_state(_read_stream(path), rows)
    salvaged = tmp_path / "salvaged.mcap"  # no attachments nor events record: read_log takes the stream path
    write_v1_log(salvaged, indexed=False)
    log = read_log(salvaged)
    assert not log.truncated and log.schemas  # the stream path (only it keeps the schemas)
    _check_old_state(log, rows)


def test_a_cut_old_log_and_its_recovered_copy_read_with_no_device_time(old_log, tmp_path):
    path, rows = old_log
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    log = read_log(cut)
    assert log.truncated and 10 < log.ticks < len(rows) - 1
    assert np.isnan(log.state["device_time_s"]).all() and log.state["device_time_s"].size == log.state["tick"].size
    fixed = tmp_path / "fixed.mcap"
    recover(path, fixed)  # a complete old file copied as it is: old attachments, old schema
    _check_old_state(read_log(fixed), rows)


def test_log_info_says_an_old_log_has_no_device_time_stamps(old_log, capsys):
    path, rows = old_log
    assert main(["log", "info", "--json", str(path)]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["ticks"] == len(rows) - 1 and s["closed_at_zero"]
    assert s["device_clock"] == {"stamped_rows": 0, "spacing_p50_us": None, "spacing_min_us": None,
                                 "spacing_max_us": None, "steps_back": 0}
    assert main(["log", "info", str(path)]) == 0
    assert "device clock: 0 stamped rows (a log from before device_time_s" in capsys.readouterr().out


def test_the_importer_loads_an_old_log(old_log):
    from sas_rig.rig.importing.run_logs import load_run_log

    path, rows = old_log
    test = load_run_log(path)
    n = len(rows) - 1  # the closing row is dropped
    np.testing.assert_allclose(test.t_s, _column(rows, "t_s")[:n], atol=1e-9)
    np.testing.assert_array_equal(test.theta_rad, _column(rows, "theta_rad")[:n])
    np.testing.assert_array_equal(test.current_a, _column(rows, "current_cmd_a")[:n])


@pytest.mark.slow
def test_plot_and_replay_take_an_old_log(old_log, tmp_path, capsys):
    path, rows = old_log
    assert main(["plot", str(path), "--out-dir", str(tmp_path / "figs"), "--json"]) == 0
    written = json.loads(capsys.readouterr().out)
    assert all(Path(written[k]).is_file() for k in ("traces", "hysteresis"))  # virtual time: no lateness
    rrd = tmp_path / "old.rrd"
    assert main(["replay", str(path), "--speed", "max", "-o", str(rrd)]) == 0
    assert f"{len(rows) - 1} ticks" in capsys.readouterr().out and rrd.stat().st_size > 0
