"""The one status line of the long commands (fit, diagnose, run, simulate), rewritten in place on the terminal.

Only on a terminal: piped or captured output gets no carriage-return clutter, and ``--json`` output stays a
single JSON object. A caller that reports often (the control loop, every tick) asks for a rate limit
(``every_s``) and, when it must never wait for the terminal (a loop that commands current), for a
background writer: a terminal that stops reading (Ctrl-S, a hung ssh) then holds up only that writer.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

WIDTH = 72


class ProgressLine:
    """``say(msg)`` rewrites the line (at most once per ``every_s``); ``clear()`` removes it before the
    result is printed. As a context manager it clears on the way out, errors included.

    Parameters
    ----------
    enabled : bool
        False (``--json``) shows nothing; so does a stream that is not a terminal.
    every_s : float
        Least time between two lines shown (0: every message); messages in between are dropped.
    stream : text stream
        Where the line goes (standard error by default).
    background : bool
        Write from a helper thread, so that ``say`` never blocks on the terminal; a line not yet written
        when a newer one comes is replaced by it.
    lines_every_s : float or None
        When the stream is not a terminal (a log file, ``2>&1 | tee``), write whole lines instead, at most
        one per this many seconds: a command that works for minutes is never silent. None: nothing then.
    """

    def __init__(self, enabled: bool = True, *, every_s: float = 0.0, stream=None, background: bool = False,
                 clock: Callable[[], float] = time.monotonic, lines_every_s: float | None = None):
        self.stream = stream or sys.stderr
        tty = getattr(self.stream, "isatty", lambda: False)()
        self._plain = enabled and not tty and lines_every_s is not None  # whole lines, no carriage returns
        self.enabled = enabled and (tty or self._plain)
        self.every_s = lines_every_s if self._plain else every_s
        self._clock = clock
        self._last = -float("inf")
        self._shown = False
        self._writer = _Writer(self.stream) if self.enabled and background and not self._plain else None
        self._lock = threading.Lock()  # a ticking stage's thread says too

    @property
    def say(self) -> Callable[[str], None] | None:
        """The callback to hand to library code (``progress=``): None when nothing is shown, so that the
        caller does not even format its messages."""
        return self._say if self.enabled else None

    def due(self) -> bool:
        """True when a line would be shown now (lets a caller skip formatting one that would be dropped)."""
        return self.enabled and self._clock() - self._last >= self.every_s

    def _say(self, msg: str, *, now: bool = False) -> None:
        with self._lock:
            t = self._clock()
            if not now and t - self._last < self.every_s:
                return
            self._last = t
            if self._plain:
                print(msg, file=self.stream, flush=True)
                return
            self._shown = True  # before the write: a Ctrl-C inside it must still leave a line to clear
            self._write(f"\r{msg[:WIDTH]:{WIDTH}s}")

    @contextmanager
    def ticking(self, msg: str, every_s: float = 1.0) -> Iterator[None]:
        """Show ``msg`` now and, while the block runs, again with the seconds it has taken so far, once per
        ``every_s`` (off a terminal, at most once per ``lines_every_s``): a stage that reports nothing
        itself (one long computation, an import) still shows that it is alive.

        >>> import io
        >>> with ProgressLine(stream=io.StringIO()).ticking("simulating"):  # not a terminal: nothing
        ...     pass
        """
        if not self.enabled:
            yield
            return
        self._say(msg, now=True)
        start, stop = self._clock(), threading.Event()

        def beat() -> None:
            while not stop.wait(every_s):
                self._say(f"{msg}, {self._clock() - start:.0f} s", now=not self._plain)

        thread = threading.Thread(target=beat, name="progress-ticking", daemon=True)
        thread.start()
        try:
            yield
        finally:
            stop.set()
            thread.join()

    def clear(self) -> None:
        with self._lock:
            if self._shown:
                self._write("\r" + " " * WIDTH + "\r")
                self._shown = False
        if self._writer is not None:
            self._writer.close()

    def _write(self, text: str) -> None:
        if self._writer is not None:
            self._writer.put(text)
        else:
            print(text, end="", file=self.stream, flush=True)

    def __enter__(self) -> ProgressLine:
        return self

    def __exit__(self, *exc) -> None:
        self.clear()


class _Writer:
    """A thread that writes the newest pending text; the caller never waits for the terminal."""

    def __init__(self, stream):
        self._stream = stream
        self._pending: list[str] = []
        self._wake = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="progress-line", daemon=True)
        self._thread.start()

    def put(self, text: str) -> None:
        with self._wake:
            if text.startswith("\r" + " " * WIDTH):  # the clearing text must follow the line it clears
                self._pending.append(text)
            else:
                self._pending = [text]
            self._wake.notify()

    def close(self, timeout_s: float = 1.0) -> None:
        with self._wake:
            self._closed = True
            self._wake.notify()
        self._thread.join(timeout_s)

    def _run(self) -> None:
        while True:
            with self._wake:
                while not self._pending and not self._closed:
                    self._wake.wait()
                texts, self._pending = self._pending, []
                done = self._closed
            for text in texts:
                try:
                    self._stream.flush()
                    os.write(self._stream.fileno(), text.encode())
                except (OSError, ValueError):  # the terminal went away: nothing left to show
                    return
            if done:
                return
