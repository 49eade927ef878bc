"""Ctrl-C taken where the main thread can stop cleanly, not wherever it happens to be.

A KeyboardInterrupt raised asynchronously inside ``threading.Condition.wait``, between the moment the wait
releases its lock and the ``try`` that restores it (a window of CPython's own), leaves the lock released;
the ``with condition:`` around the wait then raises ``RuntimeError: cannot release un-acquired lock`` in
place of the interrupt. Every wait for a worker's result is such a wait (Dask's ``as_completed``,
``concurrent.futures``), and under load the window is hit: ``rig sweep`` once ended on Ctrl-C with an
internal error instead of "interrupted" (CI, test_sweep_ctrl_c).

Within :func:`ctrl_c_at_safe_points` the first Ctrl-C only sets a flag; the waiting code calls the
returned ``check()`` between short waits, which raises the KeyboardInterrupt there, with no lock held. A
second Ctrl-C raises at once, as before, for a wait that never comes back to its check. That costs two
``signal.signal`` calls and a generator, about 11 us a block: nothing for waits of seconds (forked fits,
Dask tasks), but a few per cent of a fit's many millisecond-long thread maps, which take the cheap way
instead: :func:`interrupt_behind` finds the KeyboardInterrupt behind the lock's error, to raise it again.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from contextlib import contextmanager
from typing import Any

#: How long one wait lasts before the flag is looked at again (the delay a Ctrl-C can take to act).
POLL_S = 0.05


def _no_check() -> None:
    return None


#: (handler, check) of the blocks in force, innermost last: a block inside another shares its flag
_ACTIVE: list[tuple[Callable, Callable[[], None]]] = []


@contextmanager
def ctrl_c_at_safe_points() -> Iterator[Callable[[], None]]:
    """Within the block, SIGINT is deferred to the returned ``check()``; the previous handler comes back at
    the end, and a Ctrl-C the block never checked is raised then.

    Only where Python's own handler is in place, on the main thread: elsewhere (a worker that ignores
    SIGINT, a caller with its own handler, another thread) nothing changes and ``check`` does nothing.
    Inside another such block (a command's whole run around a wait for tasks) the block gets the outer
    one's ``check``: the same flag, looked at in both places.
    """
    if threading.current_thread() is not threading.main_thread():
        yield _no_check
        return
    handler = signal.getsignal(signal.SIGINT)
    if _ACTIVE and handler is _ACTIVE[-1][0]:
        yield _ACTIVE[-1][1]
        return
    if handler is not signal.default_int_handler:
        yield _no_check
        return
    # a list, not an Event: setting an Event takes a lock the interrupted thread may hold. Each Ctrl-C
    # raises one KeyboardInterrupt at most: the one raised takes the flag down
    pending = [False]

    def on_sigint(signum, frame):
        if pending[0]:
            pending[0] = False
            raise KeyboardInterrupt
        pending[0] = True

    def check() -> None:
        if pending[0]:
            pending[0] = False
            raise KeyboardInterrupt

    signal.signal(signal.SIGINT, on_sigint)
    _ACTIVE.append((on_sigint, check))
    try:
        yield check
    finally:
        _ACTIVE.pop()
        signal.signal(signal.SIGINT, signal.default_int_handler)
    check()


def results_in_order(futures: Sequence[Future], check: Callable[[], None]) -> list[Any]:
    """The futures' results in their order, waiting in steps of :data:`POLL_S` and calling ``check``
    between them (a failed future raises its own error here)."""
    out = []
    for future in futures:
        while not future.done():
            check()
            wait([future], timeout=POLL_S, return_when=FIRST_COMPLETED)
        out.append(future.result())  # in order, as Executor.map: the first failure ends the wait
    check()
    return out


def interrupt_behind(exc: BaseException) -> KeyboardInterrupt | None:
    """The KeyboardInterrupt that ``exc`` was raised while handling (the lock's RuntimeError above), if any.

    >>> try:
    ...     try:
    ...         raise KeyboardInterrupt
    ...     except KeyboardInterrupt:
    ...         raise RuntimeError("cannot release un-acquired lock")
    ... except RuntimeError as e:
    ...     type(interrupt_behind(e)).__name__
    'KeyboardInterrupt'
    """
    seen = exc.__context__
    while seen is not None:
        if isinstance(seen, KeyboardInterrupt):
            return seen
        seen = seen.__context__
    return None
