"""The crafted run logs of #21 item 1, one by one: each ran into an untyped exception, a hang or an
allocation sized by a field of the file; now every reading command refuses it in one line (exit 4) or
reads it, in bounded time (the worker's timeout) and memory (its capped address space, its peak RSS).

The fuzzer (test_robust_crafted_logs.py) finds such files; these keep the ones reported.
"""

from __future__ import annotations

import json
import math
import struct
import sys
from pathlib import Path

import pytest
from mcap.data_stream import RecordBuilder
from mcap.records import Chunk, DataEnd, Footer, Header
from mcap.writer import CompressionType, Writer

from sas_rig.rig.recording import log_format as lf

sys.path.insert(0, str(Path(__file__).parent))
from cli_worker import Worker
from crafted_mcap import _row_values, packed
from test_robust_crafted_logs import check

READERS = [["log", "info", "{f}", "--json"], ["log", "export", "{f}", "-o", "t.csv"], ["@import", "{f}"],
           ["plot", "{f}", "--out-dir", "figs"], ["replay", "{f}", "-o", "v.rrd", "--speed", "max"]]


@pytest.fixture(scope="module")
def worker():
    w = Worker()
    yield w
    w.stop()


def write_log(path: Path, *, rows=None, messages=None, events=None, event_messages=None, metadata=None,
              attachments=True, layout: int = 2, attachment_name: str | None = None) -> Path:
    """A run log as the recorder writes it (schemas, channels, rows as JSON messages and packed
    attachments, events as messages and as the ``events`` record), with any part replaced."""
    rows = [_row_values(k, 1e-3) for k in range(20)] if rows is None else rows
    events = [{"t_s": 0.0, "kind": "start", "detail": "sim"}, {"t_s": 0.02, "kind": "stop", "detail": "completed"}] \
        if events is None else events
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=1024, compression=CompressionType.ZSTD)
        w.start(profile="", library="sas-rig log format v1")
        state = w.register_channel(lf.STATE_TOPIC, "json",
                                   w.register_schema("sas_rig.State", "jsonschema", json.dumps(lf.STATE_SCHEMA).encode()))
        evc = w.register_channel(lf.EVENT_TOPIC, "json",
                                 w.register_schema("sas_rig.Event", "jsonschema", json.dumps(lf.EVENT_SCHEMA).encode()))
        w.add_metadata("run", {"log_format_version": "1", "backend": "sim"})
        for name, data in (metadata or {}).items():
            w.add_metadata(name, data)
        for k, data in enumerate(messages if messages is not None else [lf.row_to_json(r) for r in rows]):
            w.add_message(state, k * 10**6, data, k * 10**6, k)
        for data in (event_messages if event_messages is not None else [json.dumps(e).encode() for e in events]):
            w.add_message(evc, 0, data, 0)
        if attachments:
            w.add_attachment(0, 0, attachment_name or f"{lf.ROWS_ATTACHMENT_STEM}v{layout}/{0:010d}", lf.ROWS_MEDIA_TYPE,
                             packed(rows, layout) if attachments is True else attachments)
            if "events" not in (metadata or {}):
                w.add_metadata("events", {"json": json.dumps(events)})
        w.finish()
    return path


def run_all(worker, folder: Path, path: Path, code: int, words: str = "") -> None:
    for argv in READERS:
        r = check(worker, folder, [a.replace("{f}", str(path)) for a in argv])
        assert r["code"] == code, (argv, r)
        if code:
            assert words in r["stderr"], (argv, r["stderr"])


def test_a_written_log_reads_everywhere(worker, tmp_path):
    run_all(worker, tmp_path, write_log(tmp_path / "good.mcap"), 0)


def _json_row(k: int, **changes) -> bytes:
    text = lf.row_to_json(_row_values(k, 1e-3)).decode()
    for key, value in changes.items():
        msg = json.loads(text)
        msg[key] = "\x00"
        text = json.dumps(msg).replace('"\\u0000"', value)
    return text.encode()


STATE_CASES = [
    ("t_s 1e400", [_json_row(0), _json_row(1, t_s="1e400")], "field 't_s' is inf, not a finite number"),
    ("t_s goes back", [_json_row(1), _json_row(0)], "goes back"),
    ("t_s beyond a run", [_json_row(0), _json_row(1, t_s="1e300")], "expected a time from 0 to 1e+06 s"),
    ("tick 10**400", [_json_row(0, tick="1" + "0" * 400)], "field 'tick' is 1000"),
    ("tick a float", [_json_row(0, tick="1.5")], "field 'tick' is 1.5, not an integer"),
    ("theta a string", [_json_row(0, theta_rad='"0.1"')], "field 'theta_rad' is '0.1', not a finite number"),
    ("theta 1e300", [_json_row(0, theta_rad="1e300")], "beyond the 1e+12"),
    ("NaN literal", [_json_row(0, current_cmd_a="NaN")], "field 'current_cmd_a' is nan"),
    ("nested deep", [b"[" * 100_000 + b"]" * 100_000], "nested too deeply"),
    ("not JSON", [b"\xff\xfe not json"], "is not JSON"),
    ("an array", [b"[1, 2, 3]"], "is a JSON list, not an object"),
]


@pytest.mark.parametrize("name, messages, words", STATE_CASES, ids=[c[0] for c in STATE_CASES])
def test_a_state_message_no_loop_writes_is_refused_in_one_line(worker, tmp_path, name, messages, words):
    path = write_log(tmp_path / "crafted.mcap", messages=messages, attachments=False)
    run_all(worker, tmp_path, path, 4, words)


@pytest.mark.parametrize("field, value, words", [
    ("t_s", math.inf, "t_s = inf: expected a time from 0"),
    ("t_s", math.nan, "t_s = nan"),
    ("theta_rad", 1e308, "theta_rad = 1e+308: beyond"),
    ("lateness_s", -1e300, "lateness_s = -1e+300: beyond"),
])
def test_packed_rows_no_loop_writes_are_refused_in_one_line(worker, tmp_path, field, value, words):
    rows = [_row_values(k, 1e-3) for k in range(20)]
    at = lf.ROW_NAMES.index(field)
    rows[7] = (*rows[7][:at], value, *rows[7][at + 1:])
    run_all(worker, tmp_path, write_log(tmp_path / "crafted.mcap", rows=rows), 4, words)


def test_an_infinite_lateness_in_the_packed_rows_is_null_as_in_the_json(worker, tmp_path):
    rows = [_row_values(k, 1e-3) for k in range(20)]
    at = lf.ROW_NAMES.index("lateness_s")
    rows[3] = (*rows[3][:at], math.inf, *rows[3][at + 1:])
    run_all(worker, tmp_path, write_log(tmp_path / "crafted.mcap", rows=rows), 0)


METADATA_CASES = [
    ({"events": {"json": "not json"}}, None, "the events metadata record is not JSON"),
    ({"events": {"json": "[" * 50_000}}, None, "the events metadata record is"),
    ({"events": {"other": "[]"}}, None, "has no 'json' entry"),
    ({"events": {"json": "{}"}}, None, "a JSON dict, not a list of events"),
    ({"events": {"json": "[1.5]"}}, None, "event 1 is a JSON float, not an object"),
    ({"events": {"json": '[{"t_s": "0", "kind": "start", "detail": ""}]'}}, None, "t_s is '0', not a time"),
    ({"events": {"json": '[{"t_s": 0, "kind": 5, "detail": ""}]'}}, None, "kind is 5, not a string"),
    ({"events": {"json": '[{"t_s": 1e400, "kind": "x", "detail": ""}]'}}, None, "t_s is inf"),
    ({"model": {"sim_options": "[1]"}}, None, "sim_options' is a JSON list"),
    ({"model": {"sim_options": '{"torque": 5}'}}, None, "torque is 5, not a string"),
    ({"model": {"plant": "not json"}}, None, "'plant' is not JSON"),
]


@pytest.mark.parametrize("metadata, events, words", METADATA_CASES, ids=[c[2][:32] for c in METADATA_CASES])
def test_events_and_model_metadata_no_recorder_writes_are_refused(worker, tmp_path, metadata, events, words):
    run_all(worker, tmp_path, write_log(tmp_path / "crafted.mcap", metadata=metadata, events=events), 4, words)


@pytest.mark.parametrize("data, words", [
    (b"not json", "/sas/events message 1 is not JSON"),
    (b'{"t_s": 0.0, "kind": "start"}', "detail is None, not a string"),
    (b'{"t_s": null, "kind": "start", "detail": ""}', "t_s is None"),
    (b'"start"', "is a JSON str, not an object"),
], ids=["not-json", "no-detail", "null-time", "a-string"])
def test_event_messages_of_a_cut_log_are_checked_too(worker, tmp_path, data, words):
    path = write_log(tmp_path / "crafted.mcap", event_messages=[data], attachments=False)
    run_all(worker, tmp_path, path, 4, words)


@pytest.mark.parametrize("name", ["v²/0", "vx/0", "v9/0", "", "v2/", "v2/../../x"])
def test_a_rows_attachment_of_an_odd_name_is_left_to_the_messages(worker, tmp_path, name):
    path = write_log(tmp_path / "crafted.mcap", attachment_name=f"{lf.ROWS_ATTACHMENT_STEM}{name}")
    run_all(worker, tmp_path, path, 0)


@pytest.mark.parametrize("cut", [1, 3, 50], ids=lambda n: f"{n}-bytes-short")
def test_packed_rows_that_are_not_whole_rows_are_left_to_the_messages(worker, tmp_path, cut):
    path = write_log(tmp_path / "crafted.mcap", attachments=packed([_row_values(k, 1e-3) for k in range(20)], 2)[:-cut])
    run_all(worker, tmp_path, path, 0)


def test_a_gap_of_a_million_seconds_replays_without_a_slice_per_50_ms(worker, tmp_path):
    """Rows at 0 to 19 ms, then one at 1e6 s: at --speed 1e6 the wall clock waits one second; the slices
    step over the gap (2e7 empty slices before, minutes of work)."""
    rows = [_row_values(k, 1e-3) for k in range(20)] + [(*_row_values(20, 1e-3)[:1], 1e6, *_row_values(20, 1e-3)[2:])]
    path = write_log(tmp_path / "gap.mcap", rows=rows)
    r = check(worker, tmp_path, ["replay", str(path), "-o", "gap.rrd", "--speed", "1e6"])
    assert r["code"] == 0 and "21 ticks" in r["stdout"], r


def _file(*records) -> bytes:
    """An MCAP file of exactly ``records`` (mcap record objects or raw bytes), with header and footer."""
    out = bytearray(b"\x89MCAP0\r\n")
    for rec in (Header("", "crafted"), *records, DataEnd(0), Footer(0, 0, 0)):
        if isinstance(rec, bytes):
            out += rec
        else:
            b = RecordBuilder()
            rec.write(b)
            out += b.end()
    return bytes(out + b"\x89MCAP0\r\n")


def _zstd_declaring(size: int, content: bytes) -> bytes:
    """A zstd frame of ``content`` whose header declares ``size`` bytes (single segment, 8-byte size)."""
    import zstandard

    frame = zstandard.ZstdCompressor(write_checksum=False).compress(content)
    fhd = frame[4]
    single = fhd & 0x20
    dict_at = 5 + (0 if single else 1)  # after the window descriptor, which single-segment frames lack
    dict_size = (0, 1, 2, 4)[fhd & 3]
    size_size = {0: 1 if single else 0, 1: 2, 2: 4, 3: 8}[fhd >> 6]
    blocks_at = dict_at + dict_size + size_size
    out = (frame[:4] + bytes([0xE0 | (fhd & 0x1F)]) + frame[dict_at:dict_at + dict_size] + struct.pack("<Q", size)
           + frame[blocks_at:])
    assert zstandard.frame_content_size(out) == size
    return out


@pytest.mark.parametrize("chunk, words", [
    (Chunk(compression="zstd", data=_zstd_declaring(2**40, b"x" * 300), message_end_time=0, message_start_time=0,
           uncompressed_crc=0, uncompressed_size=300), "zstd frame declares 1099511627776 bytes"),
    (Chunk(compression="", data=b"\0" * 64, message_end_time=0, message_start_time=0, uncompressed_crc=0,
           uncompressed_size=2**40), "declares 1099511627776 bytes uncompressed"),
    (Chunk(compression="brotli", data=b"\0" * 64, message_end_time=0, message_start_time=0, uncompressed_crc=0,
           uncompressed_size=64), "compression 'brotli' is not one of"),
    (Chunk(compression="lz4", data=b"\0" * 64, message_end_time=0, message_start_time=0, uncompressed_crc=0,
           uncompressed_size=64), "does not decompress"),
], ids=["zstd-frame-size", "chunk-size", "unknown-compression", "not-lz4"])
def test_a_chunk_is_decompressed_only_within_what_it_declares(worker, tmp_path, chunk, words):
    path = tmp_path / "crafted.mcap"
    path.write_bytes(_file(chunk))
    for argv in (["log", "info", str(path)], ["recover", str(path), "-o", "r.mcap"]):
        r = check(worker, tmp_path, argv)
        assert r["code"] == 4 and "damaged" in r["stderr"] and words in r["stderr"], r


@pytest.mark.parametrize("field, value", [("record", 2**62), ("name", 2**32 - 1), ("data", 2**40), ("data", 2**63),
                                          ("data", 2**64 - 1)], ids=lambda v: str(v))
def test_a_length_field_is_never_an_allocation(worker, tmp_path, field, value):
    """The rows attachment's record length, name length or data length overwritten: every read stops at
    the end of the file, within the worker's capped memory."""
    from mcap.reader import make_reader

    path = write_log(tmp_path / "crafted.mcap")
    with open(path, "rb") as f:
        index = make_reader(f).get_summary().attachment_indexes[0]
    data = bytearray(path.read_bytes())
    name_at = index.offset + 1 + 8 + 8 + 8  # opcode, length, log time, create time
    at, size = {"record": (index.offset + 1, 8), "name": (name_at, 4),
                "data": (name_at + 4 + len(index.name) + 4 + len(index.media_type), 8)}[field]
    data[at:at + size] = value.to_bytes(size, "little")
    path.write_bytes(bytes(data))
    for argv in READERS + [["recover", "{f}", "-o", "r.mcap"]]:
        r = check(worker, tmp_path, [a.replace("{f}", str(path)) for a in argv])
        assert r["code"] in (0, 4), r


def test_a_bounded_file_reads_no_more_than_it_holds(tmp_path):
    from sas_rig.rig.recording.mcap_io import BoundedFile

    path = tmp_path / "small"
    path.write_bytes(b"0123456789")
    with open(path, "rb") as f:
        b = BoundedFile(f)
        b.seek(4)
        assert b.read(2**63) == b"456789" and b.read(2**40) == b"" and b.read(-1) == b""


def test_a_metadata_value_of_300_kb_comes_back_whole_in_log_info_json(worker, tmp_path):
    """A reader gives a long crafted value back whole and as valid JSON; the worker sends back what the
    command wrote, not its first 200 kB (a cut JSON once read as the command's fault)."""
    backend = "[" * 300_000
    path = write_log(tmp_path / "long.mcap", metadata={"run": {"log_format_version": "1", "backend": backend}})
    r = check(worker, tmp_path, ["log", "info", str(path), "--json"])
    assert r["code"] == 0 and r["stdout_bytes"] > 300_000, r["code"]
    assert json.loads(r["stdout"])["backend"] == backend
