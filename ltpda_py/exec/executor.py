"""Executors: where independent pieces of work run — here, serially, or on a Dask cluster.

An executor runs plain functions defined in ltpda_py on picklable arguments (operation names,
canonical parameters, blob arrays, file paths); analysis objects travel between processes as
verified files of the result cache, never as pickles, and no code is taken from a file.

``SerialExecutor`` (the default) runs everything in this process, in order. ``DaskExecutor``
runs on a ``dask.distributed`` cluster: a ``LocalCluster`` of processes on this machine, or any
scheduler address (``tcp://host:8786``) whose workers share the cache folder's file system.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from ..core.errors import LtpdaError

__all__ = ["Executor", "SerialExecutor", "DaskExecutor", "blas_threads", "get_executor"]


class Executor:
    """Interface: ``map`` independent calls; ``submit`` a call that waits for others."""

    parallel = False

    def map(self, fn: Callable[..., Any], items: Sequence[Any]) -> list[Any]:
        """``[fn(item) for item in items]``, possibly in parallel; results in the order given."""
        raise NotImplementedError

    def submit(self, fn: Callable[..., Any], *args: Any, deps: Sequence[Any] = ()) -> Any:
        """Start ``fn(*args)`` once every handle in ``deps`` is done; returns a handle."""
        raise NotImplementedError

    def result(self, handle: Any) -> Any:
        """The value of a handle from :meth:`submit`."""
        raise NotImplementedError

    def close(self) -> None:
        """Release the executor's resources."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class SerialExecutor(Executor):
    """Runs every call at once, in this process (the default)."""

    def map(self, fn: Callable[..., Any], items: Sequence[Any]) -> list[Any]:
        return [fn(item) for item in items]

    def submit(self, fn: Callable[..., Any], *args: Any, deps: Sequence[Any] = ()) -> Any:
        return fn(*args)

    def result(self, handle: Any) -> Any:
        return handle

    def __repr__(self) -> str:
        return "<SerialExecutor>"


class DaskExecutor(Executor):
    """Runs calls on a ``dask.distributed`` cluster.

    Parameters
    ----------
    address : str, optional
        Scheduler address (``tcp://host:8786``). Default: start a ``LocalCluster``.
    n_workers : int
        Worker processes of the local cluster (default 2: one per core of this machine).
    threads_per_worker : int
        Threads per worker process (default 1: each worker runs one operation at a time).
    """

    parallel = True

    def __init__(self, address: str | None = None, n_workers: int = 2, threads_per_worker: int = 1) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:  # pragma: no cover - only without the extra
            raise LtpdaError("the Dask executor needs dask.distributed: pip install 'ltpda_py[dask]'") from None
        self._cluster = None
        if address is None:
            import dask

            # workers' BLAS use the driver's thread count (dask's default of 1 changes the bits
            # of BLAS-3 results, e.g. the matrix exponential of ssm.discretize, against serial
            # runs); OpenBLAS's idle threads sleep at once instead of spinning (2^4 cycles, not
            # 2^28: a spinning thread of one worker takes the core of the other; bits unchanged),
            # and the workers' sampling profiler is off (CPU that the members need)
            n = str(blas_threads() or 1)
            env = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}),
                   "OMP_NUM_THREADS": n, "OPENBLAS_NUM_THREADS": n, "MKL_NUM_THREADS": n,
                   "OPENBLAS_THREAD_TIMEOUT": "4"}
            with dask.config.set({"distributed.nanny.pre-spawn-environ": env,
                                  "distributed.worker.profile.enabled": False}):
                self._cluster = LocalCluster(n_workers=int(n_workers), threads_per_worker=int(threads_per_worker),
                                             processes=True, dashboard_address=None, silence_logs=40)
            self.client = Client(self._cluster)
        else:
            self.client = Client(address)
        self.address = self.client.scheduler.address
        # every worker imports ltpda_py now, while the caller prepares its work (as the calling
        # process already has): the first task on each worker does not wait for the import
        self._warm = [self.client.submit(_warm_worker, key=f"ltpda-warm-{w}", workers=[w], allow_other_workers=False,
                                         pure=False) for w in self.client.scheduler_info()["workers"]]

    def ready(self) -> None:
        """Wait until every worker that was up at start has imported ltpda_py."""
        self.client.gather(self._warm)

    def map(self, fn: Callable[..., Any], items: Sequence[Any]) -> list[Any]:
        futures = self.client.map(fn, list(items), pure=False)
        return self.client.gather(futures)

    def submit(self, fn: Callable[..., Any], *args: Any, deps: Sequence[Any] = ()) -> Any:
        return self.client.submit(_after, fn, args, list(deps), pure=False)

    def result(self, handle: Any) -> Any:
        return handle.result()

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()

    def __repr__(self) -> str:
        return f"<DaskExecutor {self.address}>"


def _warm_worker() -> None:
    """Worker task that does nothing: unpickling it by name imports ltpda_py and its executor
    modules on the worker, which is the point."""


def _after(fn: Callable[..., Any], args: tuple[Any, ...], deps: list[Any]) -> Any:
    """Run ``fn(*args)``; ``deps`` (already-computed values of other tasks) only order the work."""
    return fn(*args)


def blas_threads() -> int | None:
    """Threads of this process's BLAS (what workers must use to reproduce its bits)."""
    from threadpoolctl import threadpool_info

    counts = [i["num_threads"] for i in threadpool_info() if i.get("user_api") == "blas"]
    return max(counts) if counts else None


def get_executor(executor: Executor | str | None, scheduler: str | None = None) -> Executor:
    """An executor from a name (``"serial"``, ``"dask"``), an instance, or None (serial)."""
    if isinstance(executor, Executor):
        return executor
    if executor in (None, "serial"):
        return DaskExecutor(scheduler) if scheduler else SerialExecutor()
    if executor == "dask":
        return DaskExecutor(scheduler)
    raise ValueError(f"executor: expected 'serial', 'dask' or an Executor, got {executor!r}")
