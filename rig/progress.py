"""One status line on the terminal for long commands (fits, diagnoses), rewritten in place.

Only on a terminal: piped or captured output gets no carriage-return clutter, and ``--json`` output
stays a single JSON object.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

WIDTH = 72


class ProgressLine:
    """``say(msg)`` rewrites the line; ``clear()`` removes it before the result is printed."""

    def __init__(self, enabled: bool = True, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = enabled and getattr(self.stream, "isatty", lambda: False)()
        self._shown = False

    @property
    def say(self) -> Callable[[str], None] | None:
        return self._say if self.enabled else None

    def _say(self, msg: str) -> None:
        print(f"\r{msg[:WIDTH]:{WIDTH}s}", end="", file=self.stream, flush=True)
        self._shown = True

    def clear(self) -> None:
        if self._shown:
            print("\r" + " " * WIDTH + "\r", end="", file=self.stream, flush=True)
            self._shown = False
