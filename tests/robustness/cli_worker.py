"""A child process that runs ``rig`` commands in-process, one request at a time, for the fuzzers.

Importing the project takes a second, so a fuzzer that started ``rig`` once per command would spend its
time importing. This worker imports once and then serves requests (one JSON line each on stdin: ``argv``
and ``cwd``; ``argv[0] == "@import"`` calls the importer that ``rig fit`` uses on ``argv[1]``) and answers
each with one JSON line on its own descriptor: the exit code, what the command wrote on descriptors 1 and
2 (captured at the descriptor, so Rerun's or numba's own writes count too) and the peak resident memory.

It is a separate process so that a crash (a segfault in a native library) or a hang is seen by the fuzzer
as a failure of the input that caused it, not as a lost test run: :class:`Worker` restarts it, and a
request that does not answer within its timeout kills it. Its address space is capped
(``RLIMIT_AS``: what the warmed-up interpreter maps plus :data:`HEADROOM_BYTES`), so an allocation sized
from a length field in a file fails there as a MemoryError (an internal error) instead of taking the
machine's memory.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HEADROOM_BYTES = 2 << 30
#: What of a command's stdout and stderr is sent back; the answer also has their whole sizes, so a check never
#: judges a cut text (a crafted 170 kB metadata value once made ``log info --json`` longer than a 200 kB cap,
#: and the cut JSON read as the command's fault).
OUTPUT_CAP_BYTES = 8 << 20


def _vm_size() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmSize:"):
            return int(line.split()[1]) * 1024
    return 0


def _peak_rss() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
    return 0


def _import(path: str) -> int:
    from sas_rig.models.errors import RigError
    from sas_rig.rig.importing.measured import load_test

    try:
        load_test(Path(path))
    except RigError as exc:
        print(f"rig fit: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except Exception as exc:  # noqa: BLE001 - what sas_rig.rig.cli.main reports as an internal error
        print(f"rig fit: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    return 0


def _serve() -> None:
    import resource

    from sas_rig.rig.cli import main

    import matplotlib  # noqa: F401 - warm up what the commands load, before the address space is capped
    import rerun  # noqa: F401

    from sas_rig.rig.figures import run_plots  # noqa: F401
    from sas_rig.rig.viewing import dashboard  # noqa: F401

    limit = _vm_size() + HEADROOM_BYTES
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    answer = os.fdopen(os.dup(1), "w", buffering=1)
    for line in sys.stdin:
        request = json.loads(line)
        argv, cwd = request["argv"], request.get("cwd") or os.getcwd()
        os.chdir(cwd)
        with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
            sys.stdout.flush()
            sys.stderr.flush()
            saved = os.dup(1), os.dup(2)
            os.dup2(out.fileno(), 1)
            os.dup2(err.fileno(), 2)
            try:
                code = _import(argv[1]) if argv[0] == "@import" else main(list(argv))
            except SystemExit as exc:  # main returns codes; a stray exit is still reported
                code = exc.code if isinstance(exc.code, int) else 1
            except BaseException as exc:  # noqa: BLE001 - anything past main is the finding itself
                print(f"uncaught {type(exc).__name__}: {exc}", file=sys.stderr)
                code = 1
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                os.dup2(saved[0], 1)
                os.dup2(saved[1], 2)
                os.close(saved[0])
                os.close(saved[1])
            texts, sizes = [], []
            for f in (out, err):
                f.seek(0)
                texts.append(f.read(OUTPUT_CAP_BYTES).decode(errors="replace"))
                sizes.append(os.fstat(f.fileno()).st_size)
        answer.write(json.dumps({"code": code, "stdout": texts[0], "stderr": texts[1], "stdout_bytes": sizes[0],
                                 "stderr_bytes": sizes[1], "peak_rss": _peak_rss(),
                                 "threads": len(os.listdir("/proc/self/task"))}) + "\n")


class WorkerDied(AssertionError):
    """The worker was killed by a signal or exited while it ran a request."""


class WorkerHung(AssertionError):
    """A request took longer than its timeout (the worker is killed)."""


#: Threads after which the worker is started afresh: every Rerun recording stream leaves two threads
#: behind (rerun-sdk 0.47, after disconnect and garbage collection), harmless in a one-shot ``rig replay``
#: but not in a process that replays hundreds of files.
MAX_THREADS = 40


class Worker:
    """The parent's side: ``run(argv, cwd, timeout_s)`` -> the answer dict; restarts a dead worker."""

    def __init__(self, env: dict | None = None):
        self.env = dict(os.environ if env is None else env, MALLOC_ARENA_MAX="2")  # less address space per thread
        self.proc: subprocess.Popen | None = None

    def _start(self) -> None:
        self.proc = subprocess.Popen([sys.executable, __file__], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, env=self.env, start_new_session=True)
        self._warm = False

    def run(self, argv: list[str], cwd: str, timeout_s: float = 20.0) -> dict:
        if self.proc is None or self.proc.poll() is not None:
            self.stop()  # a worker that ended by itself: its pipes closed first
            self._start()
        proc = self.proc
        proc.stdin.write(json.dumps({"argv": argv, "cwd": cwd}) + "\n")
        proc.stdin.flush()
        deadline = time.monotonic() + timeout_s + 30.0 * (not getattr(self, "_warm", False))  # the first imports
        while True:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([proc.stdout], [], [], max(left, 0))
            if ready:
                line = proc.stdout.readline()
                break
            if left <= 0:
                self.stop()
                raise WorkerHung(f"{' '.join(argv)}: no answer within {timeout_s:g} s")
        if not line:
            rc = proc.wait()
            err = proc.stderr.read()[-2000:]
            self.stop()
            how = f"killed by {signal.Signals(-rc).name}" if rc < 0 else f"exited with {rc}"
            raise WorkerDied(f"{' '.join(argv)}: the worker {how}; its stderr: {err}")
        self._warm = True
        answer = json.loads(line)
        if answer["threads"] > MAX_THREADS:
            self.stop()
        return answer

    def stop(self) -> None:
        if self.proc is not None:
            if self.proc.poll() is None:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
            for pipe in (self.proc.stdin, self.proc.stdout, self.proc.stderr):
                try:
                    pipe.close()
                except OSError:  # a write the dead worker never read: nothing to flush it to
                    pass
        self.proc = None


if __name__ == "__main__":
    _serve()
