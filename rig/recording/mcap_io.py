"""MCAP records read with every length and size field held to the file: no allocation and no loop sized
by a number in the file beyond what the file holds.

The mcap library reads a length field and asks the file for that many bytes, and a Python file allocates
the whole request before it reads (a field of 2**40 is a MemoryError, 2**63 an OverflowError); a chunk is
decompressed into a buffer of the size it, or its zstd frame, declares; an index may point many times at
one large record. Here a :class:`BoundedFile` gives no read more than the bytes left in the file, a chunk
is decompressed only up to the size it declares and never beyond :data:`MAX_CHUNK_BYTES`, and records
read through the summary's indexes must lie inside the file, apart, and add up to no more than the file.
A chunk that is complete but fails (its CRC, its decompression, its records) raises :class:`Damaged`.
"""

from __future__ import annotations

import io
import os
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field, replace

from mcap.records import (AttachmentIndex, Channel, Chunk, ChunkIndex, Footer, MetadataIndex, Schema,
                          Statistics)
from mcap.stream_reader import StreamReader, breakup_chunk

#: The most a chunk may hold uncompressed (this project's chunks hold 64 KiB; other writers' a few MiB).
MAX_CHUNK_BYTES = 256 << 20
#: Footer record (opcode, length, summary start, summary offset start, CRC) and the closing magic.
_FOOTER_AND_MAGIC = 1 + 8 + 8 + 8 + 4 + 8


class Damaged(Exception):
    """A complete record that is wrong (not a file cut short): the text says which and why."""


class BoundedFile:
    """A binary file whose reads never ask for more than the bytes left in it (the mcap readers' stream)."""

    def __init__(self, f):
        self._f = f
        self.size = os.fstat(f.fileno()).st_size

    def read(self, n: int | None = -1) -> bytes:
        left = max(self.size - self._f.tell(), 0)
        return self._f.read(left if n is None or n < 0 else min(n, left))

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        return self._f.seek(offset, whence)

    def tell(self) -> int:
        return self._f.tell()

    def seekable(self) -> bool:
        return True


def chunk_records(chunk: Chunk) -> list:
    """The records inside ``chunk``, decompressed within the size it declares; raises :class:`Damaged`."""
    size = chunk.uncompressed_size
    if size > MAX_CHUNK_BYTES:
        raise Damaged(f"a chunk declares {size} bytes uncompressed, more than the {MAX_CHUNK_BYTES} bytes a chunk "
                      f"may hold here")
    try:
        data = _decompressed(chunk, size)
    except Damaged:
        raise
    except Exception as exc:  # noqa: BLE001 - whatever the decompressor raises on bytes that are not its frame
        raise Damaged(f"a chunk does not decompress ({type(exc).__name__}: {exc})") from None
    if len(data) != size:
        raise Damaged(f"a chunk decompresses to {len(data)} bytes but declares {size}")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise Damaged(f"a chunk fails its CRC (stored 0x{chunk.uncompressed_crc:08x}, its bytes give "
                      f"0x{zlib.crc32(data):08x})")
    try:
        return breakup_chunk(replace(chunk, compression="", data=data))
    except Exception as exc:  # noqa: BLE001 - a record inside the chunk that does not parse
        raise Damaged(f"a record inside a chunk cannot be read ({type(exc).__name__}: {exc})") from None


def _decompressed(chunk: Chunk, size: int) -> bytes:
    if chunk.compression == "":
        return chunk.data
    if chunk.compression == "zstd":
        import zstandard

        declared = zstandard.frame_content_size(chunk.data)
        if declared > size:  # -1: not declared, and then the output is capped at ``size``
            raise Damaged(f"a chunk's zstd frame declares {declared} bytes, the chunk {size}")
        return zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=size)
    if chunk.compression == "lz4":
        import lz4.frame

        d = lz4.frame.LZ4FrameDecompressor()
        data = d.decompress(chunk.data, max_length=size)
        if not d.eof:
            raise Damaged(f"a chunk's lz4 frame holds more than the {size} bytes the chunk declares, or ends early")
        return data
    raise Damaged(f"a chunk's compression {chunk.compression[:40]!r} is not one of zstd, lz4 or none")


def records(f: BoundedFile, *, validate_crcs: bool = True) -> Iterator:
    """Every record of the file from its start, chunks opened (:func:`chunk_records`). What the stream
    reader raises (the file ends inside a record, a field that does not parse) passes through; a complete
    chunk that fails raises :class:`Damaged`."""
    for record in StreamReader(f, skip_magic=False, emit_chunks=True, validate_crcs=validate_crcs).records:
        if isinstance(record, Chunk):
            yield from chunk_records(record)
        else:
            yield record


def chunks(f: BoundedFile) -> Iterator[Chunk]:
    """The top-level Chunk records of the file, unopened."""
    for record in StreamReader(f, skip_magic=False, emit_chunks=True).records:
        if isinstance(record, Chunk):
            yield record


@dataclass
class Summary:
    """What the summary section indexes (as the mcap library's Summary, read within the file's bounds)."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    statistics: Statistics | None = None
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    attachment_indexes: list[AttachmentIndex] = field(default_factory=list)
    metadata_indexes: list[MetadataIndex] = field(default_factory=list)


def read_summary(f: BoundedFile) -> Summary | None:
    """The summary section, or None when the file has none (or its footer is not there)."""
    if f.size < 8 + _FOOTER_AND_MAGIC:
        return None
    f.seek(f.size - _FOOTER_AND_MAGIC)
    footer = next(StreamReader(f, skip_magic=True, emit_chunks=True).records)
    if not isinstance(footer, Footer) or not 8 <= footer.summary_start < f.size:
        return None
    f.seek(footer.summary_start)
    summary = Summary()
    for record in StreamReader(f, skip_magic=True, emit_chunks=True).records:
        if isinstance(record, Schema):
            summary.schemas[record.id] = record
        elif isinstance(record, Channel):
            summary.channels[record.id] = record
        elif isinstance(record, Statistics):
            summary.statistics = record
        elif isinstance(record, ChunkIndex):
            summary.chunk_indexes.append(record)
        elif isinstance(record, AttachmentIndex):
            summary.attachment_indexes.append(record)
        elif isinstance(record, MetadataIndex):
            summary.metadata_indexes.append(record)
        elif isinstance(record, Footer):
            break
    return summary


def spans_fit(f: BoundedFile, indexes) -> bool:
    """True when the records that ``indexes`` (offset, length) point at lie inside the file and apart, so
    that reading them all reads no byte twice."""
    end = 8
    for offset, length in sorted((i.offset, i.length) for i in indexes):
        if offset < end or length < 9 or offset + length > f.size:
            return False
        end = offset + length
    return True


def indexed_record(f: BoundedFile, index, kind: type):
    """The record of type ``kind`` at ``index`` (an AttachmentIndex or MetadataIndex), or None when another
    record, or none, is there."""
    f.seek(index.offset)
    try:
        record = next(StreamReader(f, skip_magic=True, emit_chunks=True, record_size_limit=index.length).records)
    except StopIteration:
        return None
    return record if isinstance(record, kind) else None
