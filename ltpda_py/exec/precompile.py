"""Ahead-of-time compilation of the numba kernels, in parallel worker processes.

numba compiles a kernel the first time it is called and keeps the machine code in its on-disk
cache (``cache=True``).  Compilation is Python-side type inference and LLVM work holding the
GIL of one process, so a process that meets its kernels one after the other compiles them
serially on one core.  This module compiles a *group* of kernels (the exact specialisations
the library calls, listed in :data:`GROUPS`) in worker processes, one per CPU: the workers
import only the kernel modules (numpy + numba, not the whole package) and write numba's
ordinary cache, from which the calling process then loads the kernels (≈ 0.1 s each).

Three uses:

* ``ltpda compile [GROUP ...]`` compiles ahead of time (and reports the seconds per kernel);
* a pipeline that declares ``KERNELS = ("lpf.gains", ...)`` gets its kernels compiled by
  :func:`start` when it is run (``ltpda run``): the workers compile while the pipeline
  starts; the calling process waits for a kernel only when it first calls it
  (:meth:`Precompile.guard`).  With a filled cache nothing is started;
* *deferred compilation* (:mod:`ltpda_py.exec.deferred`, on in ``ltpda run`` and ``ltpda
  replay``; ``LTPDA_DEFER_COMPILE``): a kernel with a declared same-bits fallback that is not
  in numba's cache yet is not compiled in the run at all; one low-priority background process
  compiles it into numba's cache while the run takes the fallback (the same bits).

Which cache: numba's own, unchanged (``__pycache__`` beside the source, or ``NUMBA_CACHE_DIR``).
What invalidates it (numba 0.68): the content of the kernel's source file (a hash), the
directory of the source (the cache lives beside it, or under a path-derived directory of
``NUMBA_CACHE_DIR``), the numba and Python versions, and the CPU (the index key holds the
LLVM target triple, CPU name and features).  A fresh clone at another path, or another
machine, therefore compiles again; a cache cannot be shipped portably (see
``docs/performance.md``).  Compilation never changes a result: a kernel loaded from the cache
is the same machine code as one compiled in-process.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from ..core.progress import get_logger

__all__ = ["GROUPS", "Kernel", "Precompile", "compile_groups", "format_signature", "is_cached", "parse_signature",
           "pending", "parallel_pays_off", "precompiled", "resolve", "start"]

#: Kernel groups: (module, function, signature) of each specialisation that library code
#: calls, and a relative compile cost (seconds measured on a quiet machine) used to balance the
#: workers.  Signatures are evaluated in the namespace of ``numba.types`` (``ro(t)`` = the
#: read-only array ``t``).  ``tests/exec/test_precompile.py`` checks that these are exactly
#: the specialisations the library's callers compile.
GROUPS: dict[str, tuple[tuple[str, str, str, float], ...]] = {
    "lpf.gains": (
        ("ltpda_py.lpf._vf_kernel", "_classify",
         "(int64[::1], int64, float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], float64, "
         "int64, float64, int64, int64, int64, int64, int8[::1])", 1.6),
        ("ltpda_py.lpf._split_kernel", "_split_shadow",
         "(int64[::1], int64, float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], int64, int64, "
         "int64, int64, float64, float64, float64, int64, int64, int64, float64[::1], float64[::1], boolean, "
         "float64[::1])",
         4.0),
        ("ltpda_py.lpf.exchange._fold_kernel", "_fold",
         "(float64[:, ::1], int64[::1], int64[::1], int64[::1], float64[:, ::1], int64[::1], int64[::1], "
         "UniTuple(float64[:, ::1], 7))", 0.6),
        ("ltpda_py.lpf.viewfactors._grid_kernel", "_accumulate",
         "(float64[:, ::1], int64[:, ::1], int64[:, ::1], float64, boolean, boolean, boolean, boolean, "
         "float64[::1], float64[:, ::1])", 0.7),
    ),
    "dsp.lpsd": (
        ("ltpda_py.dsp._lpsd_numba", "_products",
         "(ro(float64[::1]), ro(int64[::1]), ro(float64[::1]), ro(float64[::1]), float64[:, ::1])", 1.0),
        ("ltpda_py.dsp._lpsd_numba", "_kaiser_half", "(int64, float64, float64, float64, float64[::1])", 1.0),
        ("ltpda_py.dsp._lpsd_numba", "_relvar", "(ro(float64[::1]), ro(float64[::1]), ro(int64[::1]))", 0.8),
        ("ltpda_py.dsp._lpsd_numba", "_rows", "(ro(float64[::1]), float64, int64, boolean, float64[:, ::1])", 0.8),
    ),
    "core.fusion": (
        ("ltpda_py.core._fuse_kernel", "_fused",
         "(ro(float64[::1]), int64[::1], int64[::1], float64[::1], int64[::1], ro(float64[::1]), ro(float64[::1]), "
         "ro(float64[::1]), ro(float64[::1]), float64[::1])", 3.5),
    ),
    "lpf.montecarlo": (
        ("ltpda_py.lpf._mc_kernel", "trace_facets",
         "(float64[:, ::1], float64[:, ::1], int64[::1], float64[::1], bool[::1], int64, int64[::1], int64[::1], "
         "uint64[:, ::1], float64[::1], float64, float64, float64, int64)", 4.0),
    ),
}


_WORKER = Path(__file__).with_name("_compile_worker.py")
_TIMEOUT = 900.0  # s; a worker still compiling then is killed and the caller compiles lazily
log = get_logger("precompile")


@dataclass(frozen=True)
class Kernel:
    """One specialisation of one compiled function."""

    module: str
    function: str
    signature: str
    cost: float = 1.0

    @property
    def name(self) -> str:
        return f"{self.module}:{self.function}"


def resolve(groups: Iterable[str]) -> list[Kernel]:
    """The kernels of the named groups (in order, without duplicates).

    Raises
    ------
    ValueError
        For an unknown group name (the message lists the known ones).
    """
    out: dict[tuple[str, str, str], Kernel] = {}
    for g in groups:
        if g not in GROUPS:
            raise ValueError(f"precompile: unknown kernel group {g!r}; known groups: {', '.join(GROUPS)}")
        for mod, fn, sig, cost in GROUPS[g]:
            out.setdefault((mod, fn, sig), Kernel(mod, fn, sig, cost))
    return list(out.values())


def parse_signature(text: str) -> tuple:
    """The numba argument types of a signature string of :data:`GROUPS`."""
    from numba.core import types

    ns = {k: v for k, v in vars(types).items() if not k.startswith("_")}
    ns["ro"] = lambda t: t.copy(readonly=True)
    sig = eval(text, {"__builtins__": {}}, ns)  # constant strings of this module
    return sig if isinstance(sig, tuple) else (sig,)


def format_signature(args: Sequence) -> str:
    """The signature string (as in :data:`GROUPS`) of a tuple of numba argument types.

    Raises
    ------
    TypeError
        For a type this notation cannot write (only scalars, aligned C or A arrays and
        uniform tuples of them).
    """
    from numba.core import types

    def one(t) -> str:
        if isinstance(t, types.Array) and t.aligned and t.layout in "CA":
            dims = [":"] * t.ndim
            if t.layout == "C":
                dims[-1] = "::1"
            a = f"{t.dtype}[{', '.join(dims)}]"
            return a if t.mutable else f"ro({a})"
        if isinstance(t, (types.Integer, types.Float, types.Boolean)):
            return "boolean" if isinstance(t, types.Boolean) else str(t)
        if isinstance(t, types.UniTuple):
            return f"UniTuple({one(t.dtype)}, {t.count})"
        raise TypeError(f"precompile: cannot write the numba type {t!r} as a signature string")

    parts = [one(t) for t in args]
    text = ", ".join(parts)
    return f"({text},)" if len(parts) == 1 else f"({text})"


def _dispatcher(k: Kernel):
    import importlib

    return getattr(importlib.import_module(k.module), k.function)


def is_cached(k: Kernel) -> bool:
    """True if the kernel is compiled in this process or present in numba's on-disk cache.

    Reads numba's cache index (private API of ``numba.core.caching``); if that is not
    possible the kernel counts as not cached (a worker then finds it in the cache cheaply).
    """
    disp = _dispatcher(k)
    sig = parse_signature(k.signature)
    if sig in disp.overloads:
        return True
    try:
        cache = disp._cache
        key = cache._index_key(sig, disp.targetctx.codegen())
        data = cache._cache_file._load_index().get(key)
        # numba writes the index entry before the data file: an entry counts only with its data
        # (written to a temporary file and renamed, so a present file is complete)
        return data is not None and os.path.exists(os.path.join(cache.cache_path, data))
    except Exception:  # any change in numba's private cache layout
        return False


def pending(kernels: Sequence[Kernel]) -> list[Kernel]:
    """The kernels that would have to be compiled (neither loaded nor in the disk cache)."""
    return [k for k in kernels if not is_cached(k)]


def _buckets(kernels: Sequence[Kernel], workers: int) -> list[list[Kernel]]:
    """Longest-processing-time partition of the kernels over ``workers`` processes."""
    buckets: list[list[Kernel]] = [[] for _ in range(max(1, min(workers, len(kernels))))]
    loads = [0.0] * len(buckets)
    for k in sorted(kernels, key=lambda k: -k.cost):
        i = loads.index(min(loads))
        buckets[i].append(k)
        loads[i] += k.cost
    return [b for b in buckets if b]


def default_workers() -> int:
    """One worker per CPU this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not on Linux
        return max(1, os.cpu_count() or 1)


@dataclass
class Precompile:
    """Worker processes compiling kernels into numba's cache (see :func:`start`)."""

    kernels: list[Kernel]
    procs: list[tuple[list[Kernel], subprocess.Popen]] = field(default_factory=list)
    results: list[dict] = field(default_factory=list)
    waited: float = 0.0
    worker_cpu: float = 0.0
    started: float = field(default_factory=time.perf_counter)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def _finish(self, proc: subprocess.Popen, bucket: list[Kernel]) -> None:
        t = time.perf_counter()
        try:
            out, err = proc.communicate(timeout=_TIMEOUT)
        except subprocess.TimeoutExpired:  # never block a run on a stuck worker: compile lazily
            proc.kill()
            out, err = proc.communicate()
            err = f"worker timed out after {_TIMEOUT:.0f} s"
        self.waited += time.perf_counter() - t
        if proc.returncode != 0:  # the caller then compiles lazily, as without precompilation
            tail = (err or "").strip().splitlines()[-1:] or ["no output"]
            self.results.extend({"kernel": k.name, "error": tail[0]} for k in bucket)
            return
        for line in out.splitlines():
            if line.startswith("{"):
                rec = json.loads(line)
                if "process_cpu" in rec:
                    self.worker_cpu += rec["process_cpu"]
                else:
                    self.results.append(rec)

    def wait(self, kernel: Kernel | None = None) -> None:
        """Wait for the worker compiling ``kernel`` (for all workers if None); thread-safe."""
        with self._lock:  # the kernels are called from several threads
            for bucket, proc in self.procs:
                if proc.returncode is None and (kernel is None or kernel in bucket):
                    self._finish(proc, bucket)

    @contextmanager
    def guard(self) -> Iterator[Precompile]:
        """Inside the block, a first call of a pending kernel waits for its worker.

        The dispatcher's ``compile`` (public numba API, called on a missing specialisation)
        is wrapped on the instance: it waits for the worker, then numba's own ``compile``
        finds the kernel in the disk cache.  Restored on exit, after all workers finished.
        """
        wrapped = []
        for k in self.kernels:
            disp = _dispatcher(k)
            if "compile" in vars(disp):
                continue
            orig = disp.compile

            def compile_after_worker(sig, _orig=orig, _k=k):
                self.wait(_k)
                return _orig(sig)

            disp.compile = compile_after_worker
            wrapped.append(disp)
        try:
            yield self
        finally:
            for disp in wrapped:
                del disp.compile
            self.wait()

    def summary(self) -> str:
        """One line: kernels compiled, worker seconds, seconds the caller waited."""
        done = [r for r in self.results if "seconds" in r]
        errors = [r for r in self.results if "error" in r]
        txt = f"{len(done)} kernels ready in this process, {sum(r['seconds'] for r in done):.2f} s of compilation"
        if self.procs:
            txt = (f"{len(done)} kernels ready in {len(self.procs)} worker processes, "
                   f"{sum(r['seconds'] for r in done):.2f} s of compilation; waited {self.waited:.2f} s; "
                   f"worker CPU {self.worker_cpu:.2f} s")
        return txt + (f"; {len(errors)} failed ({errors[0]['error']})" if errors else "")


def parallel_pays_off() -> bool:
    """Whether :func:`start` starts workers: ``LTPDA_PRECOMPILE`` = ``1`` (always), ``0``
    (never: numba compiles lazily), unset or ``auto``: only when a CPU is idle.

    A worker pays ≈ 1.2 s of CPU before its first kernel (importing numba, initialising its
    typing and code generation), about one kernel's compilation.  With idle CPUs the workers
    shorten the wait; on a busy machine they only take CPU from the run (measured: 1.7× longer
    wait than lazy compilation at load 17 on 2 CPUs; docs/performance.md).
    """
    mode = os.environ.get("LTPDA_PRECOMPILE", "auto").strip().lower()
    if mode in ("0", "1"):
        return mode == "1"
    if mode != "auto":
        raise ValueError(f"LTPDA_PRECOMPILE must be 0, 1 or auto, got {mode!r}")
    try:
        load = os.getloadavg()[0]  # includes this process
    except OSError:  # not available: do not guess
        return False
    cpus = default_workers()
    return cpus > 1 and load <= cpus - 1


def start(groups: Iterable[str], workers: int | None = None) -> Precompile:
    """Start compiling the pending kernels of ``groups`` in worker processes; returns at once.

    Nothing is started when every kernel is already cached, or when workers would not pay
    off (:func:`parallel_pays_off`).  ``workers`` defaults to the number of CPUs.  Use
    :meth:`Precompile.guard` around the work that calls the kernels.
    """
    from .deferred import substitute_deferred  # same layer; deferred imports this module

    # inside deferring(): a deferred kernel compiles in the background, its fallback's kernels here
    kernels = substitute_deferred(resolve(groups))
    if not parallel_pays_off():
        return Precompile([])
    return _launch(pending(kernels), workers or default_workers())


def _launch(todo: list[Kernel], workers: int) -> Precompile:
    job = Precompile(todo)
    env = dict(os.environ)
    for bucket in _buckets(todo, workers):
        spec = json.dumps([[k.module, k.function, k.signature] for k in bucket])
        proc = subprocess.Popen([sys.executable, str(_WORKER), spec], env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        job.procs.append((bucket, proc))
    return job


@contextmanager
def precompiled(groups: Iterable[str], workers: int | None = None) -> Iterator[Precompile]:
    """Compile the pending kernels of ``groups`` in worker processes while the block runs.

    A first call of one of those kernels inside the block waits for its worker
    (:meth:`Precompile.guard`); with every kernel cached, nothing is started.
    """
    job = start(groups, workers)
    if not job.procs:
        yield job
        return
    with job.guard():
        yield job
    log.info("compiled kernels: %s", job.summary())


def compile_groups(groups: Iterable[str], workers: int | None = None) -> Precompile:
    """Compile the pending kernels of ``groups`` now (``ltpda compile``) and wait for them.

    In ``workers`` processes (default: one per CPU); with one, in this process (no worker
    start-up cost).
    """
    todo = pending(resolve(groups))
    workers = workers or default_workers()
    if workers > 1:
        job = _launch(todo, workers)
        job.wait()
        return job
    job = Precompile(todo)
    for k in todo:
        t, c = time.perf_counter(), time.process_time()
        _dispatcher(k).compile(parse_signature(k.signature))
        job.results.append({"kernel": k.name, "seconds": time.perf_counter() - t,
                            "cpu": time.process_time() - c, "cached": False})
    return job
