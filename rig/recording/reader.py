"""Reading run logs back: metadata, the state rows as numpy columns, events; truncated files too.

A log whose recorder was killed has no summary section. The stream reader walks the records from the start
and stops cleanly at the cut, so everything up to the last complete chunk is read either way; ``truncated``
then says the file needs ``rig recover`` to be indexed again.

A log changed after it was written is *damaged*, not cut: a chunk whose CRC or compression fails, or a
packed-row attachment whose CRC fails (the mcap library writes that CRC but does not check it on reading),
is an error naming the record and the byte, never rows read as if they were the run's. An MCAP file of
another program (no ``/sas/state`` channel, another writer) is named as such.

A file built by hand is held to what a log can hold (:mod:`sas_rig.rig.recording.log_checks`: rows, events and
JSON texts, each refused in one line naming the record and field) and read within its own size
(:mod:`sas_rig.rig.recording.mcap_io`: no read, buffer or index walk sized by a field beyond the file).
"""

from __future__ import annotations

import codecs
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.records import Attachment, Channel, Footer, Message, Metadata, Schema

from sas_rig.control.errors import ConfigError
from sas_rig.models.errors import InputDataError
from sas_rig.rig.recording import log_checks as checks
from sas_rig.rig.recording import log_format as lf
from sas_rig.rig.recording import mcap_io
from sas_rig.rig.recording.mcap_io import BoundedFile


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
    starts with :data:`DAMAGED` when a complete chunk fails its CRC, its decompression or its records, or
    the data section fails its CRC. No read or buffer is sized beyond the file (:mod:`sas_rig.rig.recording.mcap_io`)."""
    from mcap.stream_reader import CRCValidationError

    with open(path, "rb") as raw:
        f = BoundedFile(raw)
        try:
            for record in mcap_io.records(f):
                yield record, None
        except (CRCValidationError, mcap_io.Damaged) as exc:
            yield None, f"{DAMAGED}{exc} (the record ending near byte {f.tell()})"
        except Exception as exc:  # noqa: BLE001 - a cut file ends with whatever the parser hits
            text = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
            yield None, text


def chunk_damage(path: Path) -> str | None:
    """Why a chunk of the complete file ``path`` is damaged (its CRC, its decompression or its records
    fail), or None. The indexed reader takes the rows from the attachment, so without this a damaged chunk
    would go unnoticed (every chunk is decompressed once: about 6 ms per MB of log)."""
    with open(path, "rb") as raw:
        f = BoundedFile(raw)
        chunks = enumerate(mcap_io.chunks(f), start=1)
        while True:
            try:
                k, chunk = next(chunks)
            except StopIteration:
                return None
            except Exception as exc:  # noqa: BLE001 - a record the parser cannot read (a changed length, text)
                return f"the record ending near byte {f.tell()} cannot be read ({type(exc).__name__}: {exc})"
            try:
                mcap_io.chunk_records(chunk)
            except mcap_io.Damaged as exc:
                return f"chunk {k} (ending near byte {f.tell()}) fails: {exc}"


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
    try:
        with open(path, "rb") as raw:
            f = BoundedFile(raw)
            summary = mcap_io.read_summary(f)
            if summary is None or not summary.attachment_indexes:
                return None
            row_indexes = [i for i in summary.attachment_indexes if i.name.startswith(lf.ROWS_ATTACHMENT_STEM)]
            if not (mcap_io.spans_fit(f, row_indexes) and mcap_io.spans_fit(f, summary.metadata_indexes)):
                return None  # indexes pointing outside the file or at one record twice: read the records in order
            for index in row_indexes:
                if why := check_attachment_crc(f, index):
                    raise InputDataError(f"{str(path)!r}: damaged: {why}; the file was changed after it was "
                                         f"written (a cut log is recovered with rig recover, a damaged one cannot be)")
            metadata = {}
            for index in summary.metadata_indexes:
                record = mcap_io.indexed_record(f, index, Metadata)
                if record is None:
                    return None
                metadata[record.name] = dict(record.metadata)
            if "events" not in metadata:
                return None
            blocks = []
            for index in row_indexes:
                a = mcap_io.indexed_record(f, index, Attachment)
                if a is None:
                    return None
                blocks.append((a.name.rpartition("/")[2], lf.rows_layout(a.name), a.data))
            blocks.sort(key=lambda b: b[0])  # by first tick (the name's last part)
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
    checks.check_state(path, state)
    checks.check_model(path, metadata)
    state["lateness_us"] = state.pop("lateness_s") * 1e6
    state["compute_us"] = state.pop("compute_s") * 1e6
    text = metadata.pop("events").get("json")
    if text is None:
        raise checks.not_a_log(path, "the events metadata record has no 'json' entry")
    events = checks.check_events(path, checks.json_value(path, "the events metadata record", text),
                                 "the events metadata record")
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
        state[name] = col.astype(np.int64 if name in checks.INTEGER_FIELDS else float)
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
                values = checks.state_message(path, f"{topic} message {counts[topic]}", record.data)
                for column, v in zip(rows.values(), values):
                    column.append(v)
            elif topic == lf.EVENT_TOPIC:
                events.append(checks.event_message(path, f"{topic} message {counts[topic]}", record.data))
        elif isinstance(record, Footer):
            footer_seen = True
    metadata.pop("events", None)  # the complete list is only there when the file is complete
    if n_records == 0:
        text = _text_head(path)
        if text is not None:
            raise InputDataError(f"{str(path)!r}: not an MCAP file: it is text (its first line: {text!r}). A run log "
                                 f"is a .mcap file that rig run writes; a table of measured tests goes to rig fit, "
                                 f"rig diagnose or rig compare")
        raise InputDataError(f"{str(path)!r}: not an MCAP file ({problem or 'empty'})")
    topics = sorted({c.topic for c in channels.values()})
    if lf.STATE_TOPIC not in topics and "run" not in metadata and (channels or footer_seen):
        raise InputDataError(f"{str(path)!r}: an MCAP file of another program (topics: {', '.join(topics) or 'none'}; "
                             f"a run log has {lf.STATE_TOPIC}); not a sas-rig run log")
    state = {name: np.array(vals, dtype=np.int64 if name in checks.INTEGER_FIELDS else float)
             for name, vals in rows.items()}
    checks.check_state(path, state)
    checks.check_model(path, metadata)
    return RunLog(path, metadata, state, events, counts, truncated=not footer_seen or problem is not None,
                  problem=problem, schemas=schemas)


def _text_head(path: Path, size: int = 256) -> str | None:
    """The first line of a file that is text (a CSV given where a run log belongs), or None."""
    try:
        with open(path, "rb") as f:
            head = f.read(size)
        text = codecs.getincrementaldecoder("utf-8")().decode(head, final=False)  # a cut last character is fine
    except (OSError, UnicodeDecodeError):
        return None
    line = text.splitlines()[0] if text.strip() else ""
    if not line or not line.isprintable():
        return None
    return line[:60]
