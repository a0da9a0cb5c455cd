"""Thread-count-independent parallel BLAS work for the simulation kernel (private).

A multi-threaded BLAS splits every product among its threads with a static partition and
waits for the slowest: on a shared machine, when another process holds one core, a
two-thread product stalls (issue 15 measured 0.05 s becoming 0.33 s). Its rounding also
depends on the partition, so the bits of a result depend on the thread count.

Here the BLAS is held at one thread (:mod:`threadpoolctl`) and the parallelism is ours:
the work is cut into tasks by a rule that depends only on the shapes (never on the number
of workers), and the tasks are taken from a shared queue by ``workers`` threads (numpy
releases the GIL inside BLAS). A worker on a busy core simply takes fewer tasks, and the
result is bit-identical for any number of workers. The number of workers is picked by
measurement, cached per problem shape (:class:`WorkerChoice`).
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Hashable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager

__all__ = ["WorkerChoice", "max_workers", "run_tasks", "single_threaded_blas"]

_controller = None
_pool: ThreadPoolExecutor | None = None
_lock = threading.Lock()


def max_workers() -> int:
    """Worker threads available: the CPUs this process may run on (at most 8)."""
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not on Linux
        n = os.cpu_count() or 1
    return max(1, min(n, 8))


_holders = 0
_limit = None


@contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Hold every loaded BLAS at one thread inside the block (process-wide; restored after).

    Re-entrant and safe across threads: the first caller sets the limit and the last one to
    leave restores the previous thread counts (nested, unsynchronised limits could
    otherwise restore in the wrong order and leave the BLAS at one thread).
    """
    global _controller, _holders, _limit
    with _lock:
        if _holders == 0:
            if _controller is None:
                from threadpoolctl import ThreadpoolController

                _controller = ThreadpoolController()
            _limit = _controller.limit(limits=1, user_api="blas")
        _holders += 1
    try:
        yield
    finally:
        with _lock:
            _holders -= 1
            if _holders == 0 and _limit is not None:
                _limit.restore_original_limits()
                _limit = None


def _executor() -> ThreadPoolExecutor:
    global _pool
    with _lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(max_workers=max_workers() - 1 or 1, thread_name_prefix="ltpda-ssm")
        return _pool


def run_tasks(tasks: Sequence[Callable[[], object]], workers: int) -> None:
    """Run every task once; ``workers`` threads (the caller is one) take them in order
    from a shared queue. Each task must write its own, disjoint output. The first
    exception of a task is raised after all workers stopped."""
    if workers <= 1 or len(tasks) <= 1:
        for task in tasks:
            task()
        return
    it = iter(tasks)
    take = threading.Lock()
    errors: list[BaseException] = []

    def worker() -> None:
        while not errors:
            with take:
                task = next(it, None)
            if task is None:
                return
            try:
                task()
            except BaseException as exc:  # re-raised in the caller
                errors.append(exc)

    helpers = [_executor().submit(worker) for _ in range(min(workers, len(tasks)) - 1)]
    worker()
    for h in helpers:
        h.result()
    if errors:
        raise errors[0]


class WorkerChoice:
    """Number of workers per problem shape, picked by measured wall time.

    Each shape (any hashable key) tries every candidate count once, then uses the fastest
    by its running mean time, and re-measures another count every ``explore`` calls so that a
    change of machine load is followed. The choice affects speed only, never the bits.
    """

    def __init__(self, explore: int = 8) -> None:
        self.explore = explore
        self._stats: dict[Hashable, dict[int, list[float]]] = {}
        self._calls: dict[Hashable, int] = {}
        self._lock = threading.Lock()

    def candidates(self) -> list[int]:
        top = max_workers()
        return [1] if top == 1 else [1, top]

    def pick(self, key: Hashable) -> int:
        with self._lock:
            stats = self._stats.setdefault(key, {})
            calls = self._calls[key] = self._calls.get(key, 0) + 1
            cands = self.candidates()
            untried = [w for w in cands if w not in stats]
            if untried:
                return untried[-1]
            best = min(cands, key=lambda w: stats[w][0])
            if calls % self.explore == 0:
                return next(w for w in cands if w != best)
            return best

    def record(self, key: Hashable, workers: int, seconds: float) -> None:
        with self._lock:
            entry = self._stats.setdefault(key, {}).get(workers)
            if entry is None:
                self._stats[key][workers] = [seconds, 1.0]
            else:  # running mean that forgets: the load changes
                entry[0] += (seconds - entry[0]) / min(entry[1] + 1.0, 4.0)
                entry[1] += 1.0

    @contextmanager
    def timed(self, key: Hashable, workers: int) -> Iterator[None]:
        t0 = time.perf_counter()
        yield
        self.record(key, workers, time.perf_counter() - t0)
