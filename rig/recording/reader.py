"""Reading run logs back: metadata, the state rows as numpy columns, events; truncated files too.

A log whose recorder was killed has no summary section. The stream reader walks the records from the start
and stops cleanly at the cut, so everything up to the last complete chunk is read either way; ``truncated``
then says the file needs ``rig recover`` to be indexed again.

A log changed after it was written is *damaged*, not cut: a chunk whose CRC or compression fails, or a
packed-row attachment whose CRC fails (the mcap library writes that CRC but does not check it on reading),
is an error naming the record and the byte, never rows read as if they were the run's. An MCAP file of
another program (no ``/sas/state`` channel, another writer) is named as such.
"""

from __future__ import annotations

import json
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from control.errors import ConfigError
from models.errors import InputDataError
from rig.recording import log_format as lf


@dataclass
class RunLog:
    """A run log as arrays: ``state[name]`` is one column of ``/sas/state`` (NaN for null; a field that an
    older log does not have, such as ``device_time_s`` before it was added, is there all NaN)."""

    path: Path
    metadata: dict[str, dict[str, str]]
    state: dict[str, np.ndarray]
    events: list[dict]
    counts: dict[str, int]
    truncated: bool = False
    problem: str | None = None
    schemas: dict[int, Schema] = field(default_factory=dict, repr=False)

    @property
    def closed(self) -> bool:
        """True when the last state row is the closing row (0 A after the stop, no sample)."""
        flags = self.state.get("flags")
        return bool(flags is not None and flags.size and flags[-1] & lf.FINAL_FLAG)

    @property
    def ticks(self) -> int:
        """Ticks of the loop in the log (the closing row is not a tick)."""
        n = int(self.state["tick"].size) if "tick" in self.state else 0
        return n - 1 if self.closed else n

    @property
    def duration_s(self) -> float:
        t = self.state.get("t_s")
        n = self.ticks
        return float(t[n - 1] - t[0]) if t is not None and n else 0.0


#: The error text of :func:`iter_records` for a record that is there but wrong (not a cut).
DAMAGED = "damaged: "


def iter_records(path: Path):
    """Yield (record, None) for each record, then (None, error text) if the file ends in the middle; the text
    starts with :data:`DAMAGED` when a complete chunk fails its CRC or its decompression."""
    from mcap.stream_reader import CRCValidationError

    with open(path, "rb") as f:
        reader = StreamReader(f, skip_magic=False, validate_crcs=True)
        try:
            for record in reader.records:
                yield record, None
        except CRCValidationError as exc:
            yield None, f"{DAMAGED}{exc} (the record ending near byte {f.tell()})"
        except Exception as exc:  # noqa: BLE001 - a cut file ends with whatever the parser hits
            text = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
            if any(k in type(exc).__module__ + type(exc).__name__ for k in ("zstd", "Zstd", "lz4", "LZ4")):
                text = f"{DAMAGED}a chunk does not decompress ({text}; the record ending near byte {f.tell()})"
            yield None, text


def chunk_damage(path: Path) -> str | None:
    """Why a chunk of the complete file ``path`` is damaged (its CRC or its decompression fails), or None.
    The indexed reader takes the rows from the attachment, so without this a damaged chunk would go
    unnoticed (every chunk is decompressed once: about 6 ms per MB of log)."""
    from mcap.records import Chunk
    from mcap.stream_reader import get_chunk_data_stream

    with open(path, "rb") as f:
        records = enumerate(StreamReader(f, skip_magic=False, emit_chunks=True).records)
        while True:
            try:
                k, record = next(records)
            except StopIteration:
                return None
            except Exception as exc:  # noqa: BLE001 - a record the parser cannot read (a changed length, text)
                return f"the record ending near byte {f.tell()} cannot be read ({type(exc).__name__}: {exc})"
            if not isinstance(record, Chunk):
                continue
            try:
                get_chunk_data_stream(record, validate_crc=True)
            except Exception as exc:  # noqa: BLE001 - a CRC mismatch or whatever the decompressor raises
                return f"the chunk at record {k} (ending near byte {f.tell()}) fails: {type(exc).__name__}: {exc}"


def check_attachment_crc(f, index) -> str | None:
    """Why the attachment at ``index`` (an AttachmentIndex) is damaged, or None: its stored CRC (over the
    record's fields, as the writer computed it) against the bytes in the file; a stored 0 means none."""
    f.seek(index.offset)
    raw = f.read(index.length)
    if len(raw) != index.length or len(raw) < 13:
        return f"attachment {index.name!r} at byte {index.offset}: the file ends inside it"
    (stored,) = struct.unpack("<I", raw[-4:])
    actual = zlib.crc32(raw[9:-4])
    if stored and stored != actual:
        return (f"attachment {index.name!r} at byte {index.offset} fails its CRC (stored 0x{stored:08x}, the bytes "
                f"give 0x{actual:08x})")
    return None


def read_log(path: Path | str) -> RunLog:
    """Read a run log; raises InputDataError naming the file when it is not an MCAP run log at all.

    A complete log loads through its index: rows from the packed-row attachments (one numpy call),
    events and configuration from metadata. A truncated one is walked record by record up to the cut.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{str(path)!r}: no such file")
    fast = _read_indexed(path)
    return fast if fast is not None else _read_stream(path)


def _read_indexed(path: Path) -> RunLog | None:
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None or not summary.attachment_indexes:
                return None
            for index in summary.attachment_indexes:
                if index.name.startswith(lf.ROWS_ATTACHMENT_STEM) and (why := check_attachment_crc(f, index)):
                    raise InputDataError(f"{str(path)!r}: damaged: {why}; the file was changed after it was "
                                         f"written (a cut log is recovered with rig recover, a damaged one cannot be)")
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            if "events" not in metadata:
                return None
            blocks = sorted(((a.name.rpartition("/")[2], lf.rows_layout(a.name), a.data)
                             for a in reader.iter_attachments() if a.name.startswith(lf.ROWS_ATTACHMENT_STEM)),
                            key=lambda b: b[0])  # by first tick (the name's last part)
            counts = {c.topic: summary.statistics.channel_message_counts.get(c.id, 0)
                      for c in summary.channels.values()} if summary.statistics else {}
    except InputDataError:
        raise
    except Exception:  # noqa: BLE001 - anything odd: the slow path reads what it can and says why
        return None
    state = _packed_columns(blocks)
    if state is None:
        return None
    why = chunk_damage(path)
    if why is not None:
        raise InputDataError(f"{str(path)!r}: damaged: {why}; the file was changed after it was written (a cut log "
                             f"is recovered with rig recover, a damaged one cannot be)")
    state["lateness_us"] = state.pop("lateness_s") * 1e6
    state["compute_us"] = state.pop("compute_s") * 1e6
    events = json.loads(metadata.pop("events")["json"])
    return RunLog(path, metadata, state, events, counts, truncated=False)


def _packed_columns(blocks: list[tuple[str, tuple[str, ...] | None, bytes]]) -> dict[str, np.ndarray] | None:
    """The row columns of the packed-row attachments ``(first tick, layout, data)``, in order: every field of
    today's rows, NaN where a block's layout (an older log's) lacks it. None when a block has a layout this
    version does not know or a size that is not whole rows: the stream path then reads the JSON messages."""
    from itertools import groupby

    parts: dict[str, list[np.ndarray]] = {name: [] for name in lf.ROW_NAMES}
    for layout, group in groupby(blocks, key=lambda b: b[1]):
        if layout is None:
            return None
        dtype = np.dtype(lf.layout_dtype(layout))
        data = b"".join(d for _, _, d in group)
        if len(data) % dtype.itemsize:
            return None
        rows = np.frombuffer(data, dtype=dtype)
        for name, cols in parts.items():
            cols.append(rows[name] if name in layout else np.full(rows.size, np.nan))
    state = {}
    for name, cols in parts.items():  # the integer fields are in every layout
        col = cols[0] if len(cols) == 1 else np.concatenate(cols) if cols else np.array([], dtype=float)
        state[name] = col.astype(np.int64 if name in ("tick", "flags", "seq") else float)
    return state


def _read_stream(path: Path) -> RunLog:
    metadata: dict[str, dict[str, str]] = {}
    channels: dict[int, Channel] = {}
    schemas: dict[int, Schema] = {}
    rows: dict[str, list] = {name: [] for name, _, _ in lf.STATE_FIELDS}
    events: list[dict] = []
    counts: dict[str, int] = {}
    problem = None
    footer_seen = False
    n_records = 0
    for record, error in iter_records(path):
        if error is not None and error.startswith(DAMAGED):
            raise InputDataError(f"{str(path)!r}: {error}; the file was changed after it was written (a cut log is "
                                 f"recovered with rig recover, a damaged one cannot be)")
        if error is not None:
            problem = error
            break
        n_records += 1
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Metadata):
            metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Message):
            topic = channels[record.channel_id].topic if record.channel_id in channels else "?"
            counts[topic] = counts.get(topic, 0) + 1
            if topic == lf.STATE_TOPIC:
                msg = _json_message(path, topic, counts[topic], record.data)
                for name in rows:
                    v = msg.get(name)
                    if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
                        raise InputDataError(f"{str(path)!r}: {topic} message {counts[topic]}: field {name!r} is "
                                             f"{v!r}, not a number; not a sas-rig run log")
                    rows[name].append(v)
            elif topic == lf.EVENT_TOPIC:
                events.append(_json_message(path, topic, counts[topic], record.data))
        elif isinstance(record, Footer):
            footer_seen = True
    metadata.pop("events", None)  # the complete list is only there when the file is complete
    if n_records == 0:
        raise InputDataError(f"{str(path)!r}: not an MCAP file ({problem or 'empty'})")
    topics = sorted({c.topic for c in channels.values()})
    if lf.STATE_TOPIC not in topics and "run" not in metadata and (channels or footer_seen):
        raise InputDataError(f"{str(path)!r}: an MCAP file of another program (topics: {', '.join(topics) or 'none'}; "
                             f"a run log has {lf.STATE_TOPIC}); not a sas-rig run log")
    state = {name: np.array([np.nan if v is None else v for v in vals], dtype=float) for name, vals in rows.items()}
    for name in ("tick", "flags", "seq"):
        state[name] = state[name].astype(np.int64) if state[name].size else state[name].astype(np.int64)
    return RunLog(path, metadata, state, events, counts, truncated=not footer_seen or problem is not None,
                  problem=problem, schemas=schemas)


def _json_message(path: Path, topic: str, number: int, data: bytes) -> dict:
    try:
        msg = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise InputDataError(f"{str(path)!r}: {topic} message {number} is not JSON; not a sas-rig run log") from None
    if not isinstance(msg, dict):
        raise InputDataError(f"{str(path)!r}: {topic} message {number} is a JSON {type(msg).__name__}, not an "
                             f"object; not a sas-rig run log")
    return msg
