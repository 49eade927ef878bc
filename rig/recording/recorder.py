"""The recorder: a child process that turns the loop's packed rows into an MCAP file.

The loop's process only packs rows and writes them to a pipe (the child's stdin), in batches, without ever
blocking: JSON encoding and chunk compression would stall a 1 kHz loop by milliseconds through the GIL.
The child flushes an MCAP chunk at least every ``FLUSH_EVERY_S`` seconds, so a SIGKILL of either process
loses at most that much, and when the pipe closes (the loop finished, or its process died) it finishes
the file with its index and exits.

Run as ``python -m rig.recording.recorder OUT.mcap [--virtual-time]``.
"""

from __future__ import annotations

import json
import os
import select
import sys
import time
from pathlib import Path

from rig.recording import log_format as lf
from rig.recording.child_feed import ChildFeed, FeedError

FLUSH_EVERY_S = 0.5
CHUNK_BYTES = 64 * 1024  # small chunks: closing one costs about 2 ms instead of 25 ms for 1 MiB


class RecorderError(OSError):
    """The recorder process failed or went away."""


class RecorderClient(ChildFeed):
    """Starts the recorder for ``path`` and feeds it (lossless: a slow disk delays the log, never cuts it)."""

    def __init__(self, path: Path, *, virtual_time: bool, start_unix_ns: int):
        self.path = Path(path)
        cmd = [sys.executable, "-m", "rig.recording.recorder", str(self.path), "--start-ns", str(start_unix_ns)]
        if virtual_time:
            cmd.append("--virtual-time")
        super().__init__(cmd, what=f"recorder for {self.path}", lossy=False)

    def row(self, row) -> None:
        try:
            super().row(row)
        except FeedError:
            raise RecorderError(f"recorder for {self.path} died; the log is incomplete "
                                f"(try: rig recover {self.path})") from None

    def close(self, timeout_s: float = 30.0) -> int:
        rc = super().close(timeout_s)
        if rc != 0:
            raise RecorderError(f"recorder for {self.path} exited with {rc}: {self.stderr_text() or 'no message'}")
        return rc


# ---------------------------------------------------------------------------------- the child's side
def _records(stream_fd: int):
    """Yield (kind, payload) from the pipe; yields (None, None) about every 0.1 s while idle."""
    buf = bytearray()
    hdr = lf.RECORD_HEADER.size
    while True:
        ready, _, _ = select.select([stream_fd], [], [], 0.1)
        if not ready:
            yield None, None
            continue
        data = os.read(stream_fd, 1 << 16)
        if not data:  # the loop's process closed the pipe or died
            return
        buf += data
        while len(buf) >= hdr:
            kind, length = lf.RECORD_HEADER.unpack_from(buf)
            if len(buf) < hdr + length:
                break
            payload = bytes(buf[hdr:hdr + length])
            del buf[:hdr + length]
            yield kind, payload
            if kind == lf.REC_FINISH:
                return


def record(path: Path, stream_fd: int, *, virtual_time: bool, start_ns: int) -> int:
    """Write the MCAP file at ``path`` from the records on ``stream_fd``; returns the message count."""
    from mcap.writer import CompressionType, Writer

    # Never overwrite: the file must not exist yet ("x" mode).
    with open(path, "xb") as f:
        writer = Writer(f, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        writer.start(profile=lf.PROFILE, library=f"sas-rig log format v{lf.LOG_FORMAT_VERSION}")
        state_schema = writer.register_schema("sas_rig.State", "jsonschema", json.dumps(lf.STATE_SCHEMA).encode())
        event_schema = writer.register_schema("sas_rig.Event", "jsonschema", json.dumps(lf.EVENT_SCHEMA).encode())
        state = writer.register_channel(lf.STATE_TOPIC, "json", state_schema)
        events = writer.register_channel(lf.EVENT_TOPIC, "json", event_schema)
        base_ns = 0 if virtual_time else start_ns
        count = 0
        last_flush = time.monotonic()
        packed = bytearray()  # rows since the last attachment
        all_events: list[dict] = []

        def attach_rows():
            if packed:
                first_tick = lf.ROW.unpack_from(packed)[0]
                t_ns = base_ns + round(lf.ROW.unpack_from(packed)[1] * 1e9)
                writer.add_attachment(t_ns, t_ns, f"{lf.ROWS_ATTACHMENT_PREFIX}{first_tick:010d}", lf.ROWS_MEDIA_TYPE,
                                      bytes(packed))
                packed.clear()

        try:
            for kind, payload in _records(stream_fd):
                if kind == lf.REC_ROWS:
                    packed += payload
                    if len(packed) >= lf.ROWS_PER_ATTACHMENT * lf.ROW.size:
                        attach_rows()
                    for values in lf.ROW.iter_unpack(payload):
                        t_ns = base_ns + round(values[1] * 1e9)
                        writer.add_message(state, log_time=t_ns, data=lf.row_to_json(values), publish_time=t_ns,
                                           sequence=values[0] & 0xFFFFFFFF)
                        count += 1
                elif kind == lf.REC_EVENT:
                    ev = json.loads(payload)
                    all_events.append(ev)
                    t_ns = base_ns + round(ev["t_s"] * 1e9)
                    writer.add_message(events, log_time=t_ns, data=payload, publish_time=t_ns)
                    count += 1
                elif kind == lf.REC_METADATA:
                    md = json.loads(payload)
                    writer.add_metadata(md["name"], {k: str(v) for k, v in md["data"].items()})
                if time.monotonic() - last_flush >= FLUSH_EVERY_S:
                    writer.flush()  # close the open chunk: a SIGKILL now loses at most this much
                    f.flush()
                    last_flush = time.monotonic()
        finally:
            attach_rows()
            # all events again in one metadata record, so a reader need not scan the chunks for them
            writer.add_metadata("events", {"json": json.dumps(all_events)})
            writer.finish()
    return count


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m rig.recording.recorder")
    ap.add_argument("path", type=Path)
    ap.add_argument("--virtual-time", action="store_true")
    ap.add_argument("--start-ns", type=int, default=0)
    args = ap.parse_args(argv)
    try:
        record(args.path, sys.stdin.fileno(), virtual_time=args.virtual_time, start_ns=args.start_ns)
    except FileExistsError:
        print(f"{args.path}: exists; a log is never overwritten", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
