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
    """A run log as arrays: ``state[name]`` is one column of ``/sas/state`` (NaN for null)."""

    path: Path
    metadata: dict[str, dict[str, str]]
    state: dict[str, np.ndarray]
    events: list[dict]
    counts: dict[str, int]
    truncated: bool = False
    problem: str | None = None
    schemas: dict[int, Schema] = field(default_factory=dict, repr=False)

    @property
    def ticks(self) -> int:
        return int(self.state["tick"].size) if "tick" in self.state else 0

    @property
    def duration_s(self) -> float:
        t = self.state.get("t_s")
        return float(t[-1] - t[0]) if t is not None and t.size else 0.0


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
    """Read a run log; raises InputDataError naming the file when it is not an MCAP run log at all."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{str(path)!r}: no such file")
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
                msg = json.loads(record.data)
                for name in rows:
                    rows[name].append(msg.get(name))
            elif topic == lf.EVENT_TOPIC:
                events.append(json.loads(record.data))
        elif isinstance(record, Footer):
            footer_seen = True
    if n_records == 0:
        raise InputDataError(f"{str(path)!r}: not an MCAP file ({problem or 'empty'})")
    state = {name: np.array([np.nan if v is None else v for v in vals], dtype=float) for name, vals in rows.items()}
    for name in ("tick", "flags", "seq"):
        state[name] = state[name].astype(np.int64) if state[name].size else state[name].astype(np.int64)
    return RunLog(path, metadata, state, events, counts, truncated=not footer_seen or problem is not None,
                  problem=problem, schemas=schemas)
