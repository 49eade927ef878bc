"""Run independent, CPU-bound jobs of a diagnosis on every core: worker processes forked at the call.

A diagnosis refits a shortlist of candidates per round; each refit is a whole nested fit (seconds) that
shares nothing with the others, so processes, not threads (the fits spend much of their time in Python).
The workers are forked where the jobs are known: they inherit the jobs, the tests and the compiled
kernels from the parent's memory, so nothing is pickled on the way out and nothing is compiled again;
only each job's result is pickled back. Where fork does not exist, or with one worker, the jobs run here,
in order, and give the same results (each job is deterministic and independent of the others).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from typing import Any

#: The jobs of the running :func:`forked_map`, read by the forked workers (set only around the fork).
_JOBS: tuple[Callable[[], Any], ...] = ()


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _run(k: int):
    return _JOBS[k]()


def forked_map(jobs: Sequence[Callable[[], Any]], workers: int | None = None) -> list:
    """The results of ``jobs`` (callables without arguments), in order, on up to ``workers`` processes.

    >>> forked_map([lambda: 1 + 1, lambda: "two"], workers=2)
    [2, 'two']
    """
    global _JOBS
    jobs = tuple(jobs)
    n = min(default_workers() if workers is None else int(workers), len(jobs))
    if n <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        return [job() for job in jobs]
    _JOBS = jobs
    try:
        with multiprocessing.get_context("fork").Pool(n) as pool:
            # one job at a time per worker, in order: the shortlist's fits differ in length by a few times
            return pool.map(_run, range(len(jobs)), chunksize=1)
    finally:
        _JOBS = ()
