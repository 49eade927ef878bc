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

from rig.errors import OutputExistsError, StorageError, storage_error, why
from rig.recording import log_format as lf
from rig.recording.child_feed import ChildFeed, FeedError

FLUSH_EVERY_S = 0.5
CHUNK_BYTES = 64 * 1024  # small chunks: closing one costs about 2 ms instead of 25 ms for 1 MiB


class RecorderError(StorageError):
    """The recorder process failed or went away: the run log is cut (exit code 27, as the stop reason)."""

    exit_code = 27


#: Batches of rows the loop's process keeps, so that a log whose recorder died can be completed (5 s).
KEEP_BATCHES = 100


class RecorderClient(ChildFeed):
    """Starts the recorder for ``path`` and feeds it (lossless: a slow disk delays the log, never cuts it).

    The file is created here, exclusively (an existing file is never touched), and handed to the recorder
    as an open descriptor, so a folder that cannot be written fails at once, in this process, with one line.
    Pass ``fd`` when the caller created the file itself.
    """

    def __init__(self, path: Path, *, virtual_time: bool, start_unix_ns: int, fd: int | None = None):
        self.path = Path(path)
        if fd is None:
            try:
                fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o644)
            except FileExistsError:
                raise OutputExistsError(f"log {str(self.path)!r} exists; a log is never overwritten") from None
            except OSError as exc:
                raise storage_error(exc, f"log {str(self.path)!r}") from None
        cmd = [sys.executable, "-m", "rig.recording.recorder", str(self.path), "--fd", str(fd),
               "--start-ns", str(start_unix_ns)]
        if virtual_time:
            cmd.append("--virtual-time")
        try:
            super().__init__(cmd, what=f"recorder for {self.path}", lossy=False, pass_fds=(fd,),
                             keep_batches=KEEP_BATCHES)
        finally:
            os.close(fd)  # the recorder has its own copy

    def row(self, row) -> None:
        try:
            super().row(row)
        except FeedError:
            raise RecorderError(f"the recorder for {self.path} died") from None

    def event(self, t_s: float, kind: str, detail: str) -> None:
        try:
            super().event(t_s, kind, detail)
        except FeedError:
            raise RecorderError(f"the recorder for {self.path} died") from None

    def metadata(self, name: str, data: dict) -> None:
        try:
            super().metadata(name, data)
        except FeedError:
            raise RecorderError(f"the recorder for {self.path} died") from None

    def close(self, timeout_s: float = 30.0) -> int:
        """Finish the log; raises RecorderError (one line: why) when the recorder did not finish it."""
        try:
            rc = super().close(timeout_s)
        except FeedError as exc:
            raise RecorderError(str(exc)) from None
        if rc < 0:
            import signal

            raise RecorderError(f"the recorder for {self.path} was killed ({signal.Signals(-rc).name})")
        if rc != 0:
            text = self.stderr_text().splitlines()
            raise RecorderError(f"{text[-1] if text else f'the recorder for {self.path} exited with {rc}'}")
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


def record(path: Path, stream_fd: int, *, virtual_time: bool, start_ns: int, out_fd: int | None = None) -> int:
    """Write the MCAP file at ``path`` (or to the open ``out_fd``) from the records on ``stream_fd``; returns
    the number of state rows. A log that got no row at all (the run never started) is removed."""
    from mcap.writer import CompressionType, Writer

    # Never overwrite: a file opened here must not exist yet ("x" mode).
    f = os.fdopen(out_fd, "wb") if out_fd is not None else open(path, "xb")
    with f:
        writer = Writer(f, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        writer.start(profile=lf.PROFILE, library=f"sas-rig log format v{lf.LOG_FORMAT_VERSION}")
        state_schema = writer.register_schema("sas_rig.State", "jsonschema", json.dumps(lf.STATE_SCHEMA).encode())
        event_schema = writer.register_schema("sas_rig.Event", "jsonschema", json.dumps(lf.EVENT_SCHEMA).encode())
        state = writer.register_channel(lf.STATE_TOPIC, "json", state_schema)
        events = writer.register_channel(lf.EVENT_TOPIC, "json", event_schema)
        base_ns = 0 if virtual_time else start_ns  # until the timebase (the first tick's UTC) arrives
        rows = 0
        last_flush = time.monotonic()
        packed = bytearray()  # rows since the last attachment
        all_events: list[dict] = []
        final: tuple | None = None  # the closing row waits for the stop event, whose reason it carries
        failed = False

        def attach_rows():
            if packed:
                first = dict(zip(lf.ROW_NAMES, lf.ROW.unpack_from(packed)))
                first_tick, t_ns = first["tick"], base_ns + round(first["t_s"] * 1e9)
                writer.add_attachment(t_ns, t_ns, f"{lf.ROWS_ATTACHMENT_PREFIX}{first_tick:010d}", lf.ROWS_MEDIA_TYPE,
                                      bytes(packed))
                packed.clear()

        def write_row(values, stop_reason=None):
            t_ns = lf.row_log_time_ns(values, base_ns)
            writer.add_message(state, log_time=t_ns, data=lf.row_to_json(values, stop_reason), publish_time=t_ns,
                               sequence=values[0] & 0xFFFFFFFF)

        try:
            for kind, payload in _records(stream_fd):
                if kind == lf.REC_ROWS:
                    packed += payload
                    if len(packed) >= lf.ROWS_PER_ATTACHMENT * lf.ROW.size:
                        attach_rows()
                    for values in lf.ROW.iter_unpack(payload):
                        rows += 1
                        if values[lf.FLAGS_AT] & lf.FINAL_FLAG:
                            final = values
                        else:
                            write_row(values)
                elif kind == lf.REC_EVENT:
                    ev = json.loads(payload)
                    all_events.append(ev)
                    if final is not None and ev.get("kind") in ("stop", "fault"):
                        write_row(final, str(ev.get("detail", "")).partition(":")[0])
                        final = None
                    t_ns = base_ns + round(ev["t_s"] * 1e9)
                    writer.add_message(events, log_time=t_ns, data=payload, publish_time=t_ns)
                elif kind == lf.REC_METADATA:
                    md = json.loads(payload)
                    if md["name"] == lf.TIMEBASE_METADATA and not virtual_time:
                        base_ns = int(md["data"]["first_tick_unix_ns"])
                    writer.add_metadata(md["name"], {k: str(v) for k, v in md["data"].items()})
                if time.monotonic() - last_flush >= FLUSH_EVERY_S:
                    writer.flush()  # close the open chunk: a SIGKILL now loses at most this much
                    f.flush()
                    last_flush = time.monotonic()
        except OSError:
            failed = True
            raise
        finally:
            if not failed:  # after a write error (a full disk) the file cannot be finished: leave it cut
                if final is not None:
                    write_row(final)
                attach_rows()
                # all events again in one metadata record, so a reader need not scan the chunks for them
                writer.add_metadata("events", {"json": json.dumps(all_events)})
                writer.finish()
    if rows == 0:  # the run never started: no log rather than an empty one for later globs to trip over
        try:
            os.unlink(path)
        except OSError:
            pass
    return rows


def main(argv: list[str] | None = None) -> int:
    """The recorder process. Errors end in one line on stderr, which the loop's process reports."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m rig.recording.recorder")
    ap.add_argument("path", type=Path)
    ap.add_argument("--fd", type=int, default=None, help="write to this open descriptor (the file at path)")
    ap.add_argument("--virtual-time", action="store_true")
    ap.add_argument("--start-ns", type=int, default=0)
    args = ap.parse_args(argv)
    try:
        record(args.path, sys.stdin.fileno(), virtual_time=args.virtual_time, start_ns=args.start_ns,
               out_fd=args.fd)
    except FileExistsError:
        print(f"log {args.path}: exists; a log is never overwritten", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"cannot write the run log {args.path}: {why(exc)}", file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
