"""Reading run logs back: metadata, the state rows as numpy columns, events; truncated files too.

A log whose recorder was killed has no summary section. The stream reader walks the records from the start
and stops cleanly at the cut, so everything up to the last complete chunk is read either way; ``truncated``
then says the file needs ``rig recover`` to be indexed again.
"""

from __future__ import annotations

import json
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


def iter_records(path: Path):
    """Yield (record, None) for each record, then (None, error text) if the file ends in the middle."""
    with open(path, "rb") as f:
        reader = StreamReader(f, skip_magic=False)
        try:
            for record in reader.records:
                yield record, None
        except Exception as exc:  # noqa: BLE001 - a cut file ends with whatever the parser hits
            yield None, f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__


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
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            if "events" not in metadata:
                return None
            blocks = sorted(((a.name.rpartition("/")[2], lf.rows_layout(a.name), a.data)
                             for a in reader.iter_attachments() if a.name.startswith(lf.ROWS_ATTACHMENT_STEM)),
                            key=lambda b: b[0])  # by first tick (the name's last part)
            counts = {c.topic: summary.statistics.channel_message_counts.get(c.id, 0)
                      for c in summary.channels.values()} if summary.statistics else {}
    except Exception:  # noqa: BLE001 - anything odd: the slow path reads what it can and says why
        return None
    state = _packed_columns(blocks)
    if state is None:
        return None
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
