"""The MCAP writer's summary indexes kept as the bytes of their records, not as Python objects.

The mcap writer keeps one ChunkIndex object per chunk (about 320 bytes each) and one AttachmentIndex per
attachment until it writes the summary at the end: a recorder at 1 kHz (17,000 chunks an hour) grew by 8.5
MB per hour of run, 200 MB over a day. Their records take about 77 bytes each; kept as those bytes, an hour's
index is 1.3 MB, and the file is the same byte for byte.
"""

from __future__ import annotations

from mcap.data_stream import RecordBuilder


class PackedIndexes:
    """Stands in for the writer's list of index records: ``append`` keeps the record's bytes; iterating
    gives one object whose ``write`` puts them all into the summary, in order."""

    def __init__(self):
        self._data = bytearray()
        self._n = 0

    def append(self, index) -> None:
        builder = RecordBuilder()
        index.write(builder)
        self._data += builder.end()
        self._n += 1

    def __len__(self) -> int:
        return self._n

    def __iter__(self):
        if self._n:
            yield _Records(bytes(self._data))


class _Records:
    def __init__(self, data: bytes):
        self.data = data

    def write(self, builder: RecordBuilder) -> None:
        builder.write(self.data)


def pack_indexes(writer) -> bool:
    """Swap the writer's chunk and attachment index lists for packed ones (before anything is written);
    False when this mcap version keeps them elsewhere (the writer then works as it is, with more memory)."""
    names = ("_Writer__chunk_indices", "_Writer__attachment_indexes")
    if not all(isinstance(getattr(writer, n, None), list) and not getattr(writer, n) for n in names):
        return False
    for n in names:
        setattr(writer, n, PackedIndexes())
    return True
