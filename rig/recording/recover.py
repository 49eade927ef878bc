"""Rebuilding a readable, indexed MCAP file from a truncated one (a recorder killed mid-run)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from rig.recording.reader import iter_records


@dataclass(frozen=True)
class Recovery:
    source: Path
    output: Path
    messages: int
    metadata: int
    cut: str | None  # what stopped the reading of the source (None: the source was complete)


def recover(source: Path, output: Path) -> Recovery:
    """Copy every complete record of ``source`` into a new, finished file at ``output`` (never overwritten)."""
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    messages = metadata = 0
    cut = None
    with open(output, "xb") as f:
        writer = Writer(f, chunk_size=64 * 1024, compression=CompressionType.ZSTD)
        writer.start(profile="", library="sas-rig recover")
        for record, error in iter_records(source):
            if error is not None:
                cut = error
                break
            if isinstance(record, Schema):
                schema_ids[record.id] = writer.register_schema(record.name, record.encoding, record.data)
            elif isinstance(record, Channel):
                channel_ids[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schema_ids.get(record.schema_id, 0), dict(record.metadata))
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, dict(record.metadata))
                metadata += 1
            elif isinstance(record, Attachment):
                writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type,
                                      record.data)
            elif isinstance(record, Message) and record.channel_id in channel_ids:
                writer.add_message(channel_ids[record.channel_id], record.log_time, record.data, record.publish_time,
                                   record.sequence)
                messages += 1
        writer.finish()
    return Recovery(Path(source), Path(output), messages, metadata, cut)
