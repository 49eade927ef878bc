""".rrd files of ``rig replay -o``, written by this process from Rerun's encoded stream, not by
Rerun's file sink.

Rerun's file sink (``RecordingStream.save``) writes from a thread of its own. When a write fails (a full
disk, a file-size limit) that thread ends, and a flush that raced with its end waits its whole timeout; after
it every call that flushes the recording again (``disconnect``, and the recording's ``__del__`` when the
command ends) waits for ever. ``rig replay -o`` on a full disk hung so in 2 of 135 runs under load (py-spy:
the main thread in ``RecordingStream.__del__`` -> ``_disconnect_orphaned_recordings``), and twice in CI.

Here Rerun encodes into memory (``binary_stream``) and the bytes go to the file through Python's own writes:
a refused write is an ``OSError`` at that write, in the caller's thread, and nothing is left waiting. The
stream is read once, at the end: every read of a binary stream is a whole RRD stream with its own header and
footer, and Rerun's reader does not take several of them in one file. A replay holds its logs in memory
already, and their encoding is smaller than the logs (a run's live view, which may last for hours, keeps
Rerun's file sink: its process is bounded by the run's own wait for it).
"""

from __future__ import annotations

import os
from pathlib import Path

import rerun as rr


class RrdFile:
    """The encoded stream of ``rec``, for ``path`` (which the caller owns: its name and its end,
    :func:`sas_rig.rig.outputs.written_new_file`)."""

    def __init__(self, rec: rr.RecordingStream, path: Path | str):
        self.path = Path(path)
        self._stream = rec.binary_stream()
        self.bytes_written = 0

    def finish(self, timeout_s: float) -> None:
        """Wait (at most ``timeout_s``) for everything sent to be encoded and write it to the file, to the
        disk; raises the write's ``OSError`` or Rerun's timeout."""
        data = memoryview(self._stream.read(flush=True, flush_timeout_sec=timeout_s) or b"")
        fd = os.open(self.path, os.O_WRONLY | os.O_TRUNC | getattr(os, "O_CLOEXEC", 0))
        try:
            while data:
                n = os.write(fd, data)  # a short write: the rest again; a refused one raises (ENOSPC, EFBIG)
                data = data[n:]
                self.bytes_written += n
            os.fsync(fd)
        finally:
            os.close(fd)
