"""A Dask client: a LocalCluster of worker processes on this machine, or an existing scheduler.

Used by ``rig sweep`` and by ``rig fit`` / ``rig diagnose --scheduler``. Dask is imported only here, inside
the functions, so that the commands' ``--help`` stays light.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence

from sas_rig.models.errors import RigError


class ClusterError(RigError, ConnectionError):
    """The Dask scheduler cannot be reached, or the local cluster does not start."""

    exit_code = 9


def check_address(address: str) -> str:
    """``--scheduler`` must be a scheduler address such as tcp://HOST:PORT (checked before any work)."""
    from sas_rig.control.errors import ConfigError

    scheme, sep, rest = address.partition("://")
    if not sep or scheme not in ("tcp", "tls", "ucx", "inproc", "ws", "wss") or not rest:
        raise ConfigError(f"--scheduler {address!r}: expected a scheduler address such as tcp://HOST:8786")
    return address


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int = 2, timeout_s: float = 20.0) -> Iterator:
    """A ``distributed.Client``: on ``scheduler`` if given, else on a LocalCluster of ``workers`` processes
    with one thread each (the kernel's own threads are capped per task, so the cores are not oversubscribed).
    The cluster we started is closed on every exit path."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(check_address(scheduler), timeout=f"{timeout_s}s")
        except (OSError, TimeoutError) as exc:
            raise ClusterError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({type(exc).__name__}: "
                               f"{str(exc).splitlines()[0] if str(exc) else 'no reply'})") from None
        try:
            yield client
        finally:
            client.close()
        return
    import shutil
    import tempfile

    import dask

    # the scheduler's and workers' scratch space (spilled data, locks) in a folder of this run's own, removed
    # at the end: by default each leaves a dask-scratch-space folder in the temporary folder for good
    scratch = tempfile.mkdtemp(prefix="rig-dask-")
    try:
        try:
            # Ctrl-C reaches the workers too, but this process closes them: they never take it (see worker_signals)
            with _ctrl_c_held(), dask.config.set({"temporary-directory": scratch}):
                # a free port for the scheduler's HTTP server (None still takes 8787: two sweeps at once
                # printed Dask's "Port 8787 is already in use" warning)
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=logging.ERROR,
                                       preload=["sas_rig.rig.sweep.worker_signals"], local_directory=scratch)
        except (OSError, TimeoutError) as exc:
            raise ClusterError(f"cannot start a local Dask cluster of {workers} workers: {exc}") from None
        try:
            client = Client(cluster)
            try:
                yield client
            finally:
                client.close()
        finally:
            cluster.close()
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


@contextlib.contextmanager
def _ctrl_c_held() -> Iterator[None]:
    """SIGINT ignored while the worker processes start: they inherit an ignored signal through fork and exec
    (a handler or a blocked mask they would not), so a Ctrl-C in those seconds cannot kill one half-started
    with a traceback. That Ctrl-C is lost (press it again once the progress line shows); later ones reach
    this process, which closes the workers."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def worker_count(client) -> int:
    """Workers the scheduler knows now."""
    return len(client.scheduler_info().get("workers", {}))


def map_tasks(fn: Callable, items: Sequence, *, client=None, shared=None,
              progress: Callable[[int, int], None] | None = None) -> list:
    """``[fn(shared, item) for item in items]``, each call one Dask task when ``client`` is given (``shared``
    sent to the workers once), in order of ``items`` whatever order the tasks finish in. A task that fails
    raises its own error here (a project error keeps its one line and exit code)."""
    from sas_rig.models.interrupts import POLL_S, ctrl_c_at_safe_points

    n = len(items)
    if client is None:
        out = []
        with ctrl_c_at_safe_points() as check:
            for k, item in enumerate(items):
                check()
                out.append(fn(shared, item))
                if progress:
                    progress(k + 1, n)
        return out
    import time
    import uuid

    from distributed import as_completed

    # A key of its own per call (hash=False), and one object whatever its type (in a list: a dict would be
    # scattered as keys named by its own keys). Scattered by content, the same ``shared`` as the call before
    # got that call's key, whose release (when its future went) could reach the scheduler after this scatter:
    # every task then failed with "lost dependencies" (every other call, one study after another).
    shared_f = client.scatter([shared], broadcast=True, hash=False)[0] if shared is not None else None
    run = uuid.uuid4().hex  # keys unique per call: a key the scheduler still holds would return its old result
    futures = [client.submit(fn, shared_f, item, key=f"rig-{k}-{run}", pure=False) for k, item in enumerate(items)]
    index = {f.key: k for k, f in enumerate(futures)}
    out = [None] * n
    done = 0
    try:
        # never blocked in as_completed's condition wait when Ctrl-C comes (see models.interrupts)
        with ctrl_c_at_safe_points() as check:
            finished = as_completed(futures)
            while done < n:
                check()
                batch = finished.next_batch(block=False)
                if not batch:
                    time.sleep(POLL_S)
                for f in batch:
                    out[index[f.key]] = f.result()
                    done += 1
                    if progress:
                        progress(done, n)
    finally:
        client.cancel(futures)
    return out
