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
import subprocess
import sys
import time
from pathlib import Path

from rig.recording import log_format as lf

FLUSH_EVERY_S = 0.5
BATCH_ROWS = 50  # rows per pipe write: 20 writes per second at 1 kHz
CHUNK_BYTES = 64 * 1024  # small chunks: closing one costs about 2 ms instead of 25 ms for 1 MiB


class RecorderError(OSError):
    """The recorder process failed or went away."""


# ---------------------------------------------------------------------------------- the loop's side
class RecorderClient:
    """Feeds a recorder child process; lives in the loop's process and never blocks it.

    Bytes that the pipe does not take at once are kept and sent with the next batch (a slow disk delays
    the log, it never loses it, as long as memory lasts).
    """

    def __init__(self, path: Path, *, virtual_time: bool, start_unix_ns: int):
        self.path = Path(path)
        cmd = [sys.executable, "-m", "rig.recording.recorder", str(self.path), "--start-ns", str(start_unix_ns)]
        if virtual_time:
            cmd.append("--virtual-time")
        # Its own session: a Ctrl-C at the terminal reaches the loop (which stops at 0 A and closes the pipe),
        # not the recorder, which must stay to write the last rows and the index.
        self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
        self._fd = self._proc.stdin.fileno()
        os.set_blocking(self._fd, False)
        self._rows = bytearray()
        self._n_rows = 0
        self._backlog = bytearray()
        self.rows_sent = 0
        self.max_backlog_bytes = 0

    def metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record (written before the first message that follows)."""
        self._queue(lf.REC_METADATA, json.dumps({"name": name, "data": data}).encode())
        self._drain()

    def event(self, t_s: float, kind: str, detail: str) -> None:
        """An event on the events topic."""
        self._flush_rows()
        self._queue(lf.REC_EVENT, json.dumps({"t_s": t_s, "kind": kind, "detail": detail}).encode())
        self._drain()

    def row(self, row) -> None:
        """One tick (a :class:`control.loop.TickRow`); cheap: a struct pack, and a pipe write every batch."""
        self._rows += lf.ROW.pack(row.tick, row.t_s, row.theta_rad, row.omega_est_rad_s, row.current_cmd_a,
                                  row.current_meas_a, row.torque_request_nm, row.lateness_s, row.compute_s,
                                  row.flags, row.seq & 0xFFFFFFFF)
        self._n_rows += 1
        if self._n_rows >= BATCH_ROWS:
            self._flush_rows()
            self._drain()

    def close(self, timeout_s: float = 30.0) -> None:
        """Send what is left, tell the recorder to finish, and wait for a complete file."""
        self._flush_rows()
        self._queue(lf.REC_FINISH, b"")
        os.set_blocking(self._fd, True)
        try:
            if self._backlog:
                os.write(self._fd, bytes(self._backlog))
                self._backlog.clear()
            self._proc.stdin.close()
        except BrokenPipeError:
            pass
        try:
            rc = self._proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            raise RecorderError(f"recorder for {self.path} did not finish within {timeout_s:g} s") from None
        err = self._proc.stderr.read().decode(errors="replace").strip()
        if rc != 0:
            raise RecorderError(f"recorder for {self.path} exited with {rc}: {err or 'no message'}")

    # -------------------------------------------------------------- internals
    def _flush_rows(self) -> None:
        if self._n_rows:
            self._queue(lf.REC_ROWS, bytes(self._rows))
            self.rows_sent += self._n_rows
            self._rows.clear()
            self._n_rows = 0

    def _queue(self, kind: int, payload: bytes) -> None:
        self._backlog += lf.RECORD_HEADER.pack(kind, len(payload)) + payload

    def _drain(self) -> None:
        if not self._backlog:
            return
        try:
            n = os.write(self._fd, self._backlog)
        except BlockingIOError:
            n = 0
        except BrokenPipeError:
            raise RecorderError(f"recorder for {self.path} died; the log is incomplete "
                                f"(try: rig recover {self.path})") from None
        del self._backlog[:n]
        self.max_backlog_bytes = max(self.max_backlog_bytes, len(self._backlog))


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
        try:
            for kind, payload in _records(stream_fd):
                if kind == lf.REC_ROWS:
                    for values in lf.ROW.iter_unpack(payload):
                        t_ns = base_ns + round(values[1] * 1e9)
                        writer.add_message(state, log_time=t_ns, data=lf.row_to_json(values), publish_time=t_ns,
                                           sequence=values[0] & 0xFFFFFFFF)
                        count += 1
                elif kind == lf.REC_EVENT:
                    ev = json.loads(payload)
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
