"""Deferred compilation: a kernel not in numba's cache yet runs its same-bits fallback meanwhile.

On a first run (empty numba cache) the compilation of the numba kernels is the largest single
cost of ``ltpda run`` (seconds per kernel, docs/performance.md).  Five of them have a path
that computes the same bits without them, and that path stays in the library (the tests compare
the two): the compiled shadow split quadrature (``lpf/_split_kernel.py``, fallback: the array
code ``_general_shadow_split``), the block fold of the exchange operators
(``lpf/exchange/_fold_kernel.py``, fallback: ``numpy.add.reduceat``), the classification of
the EH–EH pairs (``lpf/_vf_kernel.py:_classify``, fallback: the numpy tests
``_numpy_categories``, the same categories pair by pair), the fourth differences of the
face-grid view factors (``lpf/viewfactors/_grid_kernel.py``, fallback: ``np.diff`` four times
and ``np.clip``) and the fused arithmetic chains
(``core/_fuse_kernel.py``, fallback: the operators one by one with numpy; compiled in the
background only when a run asked for it).  They are declared in :data:`FALLBACKS`.

Inside :func:`deferring` (on in ``ltpda run`` and ``ltpda replay``) the call site of such a
kernel asks the gate :func:`ltpda_py.core.kernel_gate.use_compiled`, answered here by
:func:`use_compiled`:

* the kernel compiled in this process or present in numba's on-disk cache: True (call it);
* otherwise False: the call site takes its fallback (the same bits, more run time) and, the
  first time, **one background process** (``_compile_worker.py --background``, ``nice`` 19,
  its own process group so that a Ctrl-C of the run does not stop it; it outlives the run)
  is started that compiles every deferrable kernel not yet cached (those with
  ``together``, and the one asked for) into numba's ordinary
  cache.  Not a new session: with the kernel's autogroup scheduling
  (``/proc/sys/kernel/sched_autogroup_enabled``) a new session is a new scheduling group
  that gets as much CPU as the run's whole group whatever its ``nice`` (measured: the
  run's compilation got half a core); in the run's session ``nice`` 19 yields to the run.
  The run looks into the cache again at most once per second and switches to the kernel
  when it is there; the next run loads it.

Locks and failures: before it starts the background process the run takes an exclusive
``flock`` on one lock file per kernel (``<function>.ltpda-compile.lock`` in numba's cache
directory of the kernel) and hands the locked descriptor to the process, which releases it
when that kernel is done (a kernel whose lock another process holds is not handed: it is
being compiled already).  :func:`wait_background` waits on those locks.  numba writes its
cache entries to a temporary file renamed into place, so a killed process leaves no partial
entry.  A Python error in the background compilation is written beside the lock (``.err``,
removed by a later success); a process that exits without compiling a handed kernel gets
one written by the run.  A kernel with a ``.err`` is **not deferred again**: later runs
compile it in the process, as without deferral (delete the ``.err`` to retry).

``LTPDA_DEFER_COMPILE`` (read when :func:`deferring` is entered):

* ``auto`` (default, also when unset): deferred compilation as above inside
  :func:`deferring`; nothing changes outside it (library calls, notebooks);
* ``0``: off: every kernel compiles in the process at its first call (the test suite sets
  this, ``tests/conftest.py``, so that no test leaves a background process behind);
* ``fallback``: take the fallback of an uncached kernel but start no background process
  (the kernel is used only once something else, e.g. ``ltpda compile``, cached it).

Deferral needs POSIX file locks (``fcntl``); without them it is off.  Results never depend
on the mode: each fallback gives the same bits as its kernel (the test named in
:attr:`Fallback.proof`; ``tests/exec/test_deferred_compile.py`` compares whole runs).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ..core import kernel_gate
from ..core.progress import get_logger
from .precompile import _WORKER, GROUPS, Kernel, _dispatcher, is_cached, resolve

__all__ = ["FALLBACKS", "Fallback", "defer_mode", "deferring", "lock_path", "substitute_deferred",
           "use_compiled", "wait_background"]

log = get_logger("precompile")


@dataclass(frozen=True)
class Fallback:
    """The same-bits alternative path of a kernel, taken while the kernel is not compiled.

    Attributes
    ----------
    kernel : str
        ``module:function`` of the kernel (its specialisations are those of
        :data:`ltpda_py.exec.precompile.GROUPS`).
    uses : tuple of (module, function, signature)
        Kernels the fallback path itself calls (compiled in the run if not cached; cheaper).
    site : str
        Where the choice is made (the call site asks ``core.kernel_gate.use_compiled``).
    proof : str
        The test that asserts that the kernel and the fallback give the same bits.
    together : bool
        Compiled by the background process whenever it starts (True), or only when this kernel
        itself was deferred (False: a kernel that most runs never call, so that it does not take
        CPU time from a first run that does not need it).
    """

    kernel: str
    uses: tuple[tuple[str, str, str], ...]
    site: str
    proof: str
    together: bool = True


_EXCHANGE_PROOF = "tests/lpf/test_exchange.py::test_compiled_split_and_fold_equal_the_array_code"

#: Kernels that may be deferred (:func:`use_compiled`): each has a fallback path that gives
#: the same bits.  ``tests/exec/test_deferred_compile.py`` checks that ``uses`` is what the
#: fallback path compiles and that the named proofs exist.
FALLBACKS: dict[str, Fallback] = {f.kernel: f for f in (
    Fallback("ltpda_py.lpf._split_kernel:_split_shadow", (
        ("ltpda_py.lpf._vf_kernel", "_events",
         "(float64[:, ::1], float64[:, ::1], float64[:, ::1], float64[:, ::1], int64, int64, int64, float64, "
         "float64, float64[::1], float64[::1], float64[:, ::1], float64[:, ::1])"),
        ("ltpda_py.lpf._vf_kernel", "_shadowed",
         "(float64[:, ::1], float64[:, ::1], float64[:, ::1], int64, int64, int64, float64, float64, float64[::1], "
         "float64[::1], int64, float64[::1])")),
        "ltpda_py.lpf.viewfactors.grid_obstruction: the array code _general_shadow_split", _EXCHANGE_PROOF),
    Fallback("ltpda_py.lpf.exchange._fold_kernel:_fold", (),
             "ltpda_py.lpf.exchange.operators: numpy's add.reduceat", _EXCHANGE_PROOF),
    Fallback("ltpda_py.lpf._vf_kernel:_classify", (),
             "ltpda_py.lpf.viewfactors.grid_obstruction: the numpy tests _numpy_categories",
             "tests/lpf/test_viewfactors.py::test_numpy_categories_equal_the_classification_kernel"),
    Fallback("ltpda_py.lpf.viewfactors._grid_kernel:_accumulate", (),
             "ltpda_py.lpf.viewfactors.grids: np.diff four times (_diff4), the transposed add and np.clip",
             "tests/lpf/test_grid_kernel.py::test_kernel_equals_numpy_on_the_face_pairs_of_a_mesh"),
    Fallback("ltpda_py.core._fuse_kernel:_fused", (),
             "ltpda_py.core.fusion: the operators one by one with numpy (no fused chain)",
             "tests/core/test_fusion.py::test_fused_chains_equal_numpy_bit_for_bit", together=False),
)}

_RECHECK = 1.0  # s between two looks into the disk cache for a deferred kernel
_defer: dict = {"depth": 0, "background": True}
_state: dict[str, bool | float] = {}  # kernel -> True (use it) or the time of the next look
_handed: dict[str, subprocess.Popen] = {}  # kernel -> the background process this process gave it to
_state_lock = threading.RLock()

try:
    import fcntl as _fcntl

    _CAN_LOCK = True
except ImportError:  # not POSIX: no deferral, kernels compile at their first call
    _fcntl = None
    _CAN_LOCK = False


def defer_mode() -> str:
    """The value of ``LTPDA_DEFER_COMPILE``: ``auto`` (default), ``0`` or ``fallback``.

    Raises
    ------
    ValueError
        For any other value.
    """
    mode = os.environ.get("LTPDA_DEFER_COMPILE", "auto").strip().lower() or "auto"
    if mode not in ("auto", "0", "fallback"):
        raise ValueError(f"LTPDA_DEFER_COMPILE must be auto, 0 or fallback, got {mode!r}")
    return mode


@contextmanager
def deferring() -> Iterator[bool]:
    """Inside the block, a kernel of :data:`FALLBACKS` that is not compiled yet is deferred.

    Its call site then takes the same-bits fallback and one low-priority background process
    compiles the kernel into numba's cache (see :func:`use_compiled`).  Yields whether
    deferral is on (off with ``LTPDA_DEFER_COMPILE=0`` or without POSIX file locks).
    """
    mode = defer_mode()
    if mode == "0" or not _CAN_LOCK:
        yield False
        return
    with _state_lock:
        _defer["depth"] += 1
        _defer["background"] = mode != "fallback"
    try:
        with kernel_gate.gated(use_compiled):
            yield True
    finally:
        with _state_lock:
            _defer["depth"] -= 1


def _kernels_of(name: str) -> list[Kernel]:
    mod, fn = name.split(":")
    return [k for k in resolve(GROUPS) if (k.module, k.function) == (mod, fn)]


def substitute_deferred(kernels: Sequence[Kernel]) -> list[Kernel]:
    """``kernels`` with each deferred one replaced by the kernels its fallback calls.

    Used by :func:`ltpda_py.exec.precompile.start` (the kernels a pipeline declares): a
    deferred kernel is compiled by the background process, not by the run's workers.
    Outside :func:`deferring`, ``kernels`` unchanged.
    """
    if not _defer["depth"]:
        return list(kernels)
    out: dict[Kernel, None] = {}
    for k in kernels:
        if k.name not in FALLBACKS or use_compiled(k.name):
            out[k] = None
        else:
            out.update(dict.fromkeys(Kernel(m, f, s) for m, f, s in FALLBACKS[k.name].uses))
    return list(out)


def use_compiled(name: str) -> bool:
    """Whether the call site of kernel ``name`` (``module:function``) calls the kernel now.

    True outside :func:`deferring`, and inside it once the kernel is compiled in this process
    or in numba's disk cache, or when its background compilation failed before (``.err``:
    then numba compiles it in this process, as without deferral).  Otherwise False (the
    caller takes the fallback of :data:`FALLBACKS`, the same bits) and, the first time, one
    background process is started that compiles it and every ``together`` kernel not yet cached; the
    disk cache is looked at again at most once per second.  Thread-safe.

    Raises
    ------
    ValueError
        For a kernel without a declared fallback.
    """
    if not _defer["depth"] or _state.get(name) is True:
        return True
    if name not in FALLBACKS:
        raise ValueError(f"precompile: {name} has no declared fallback (FALLBACKS)")
    with _state_lock:
        st = _state.get(name)
        if st is True or (st is not None and time.monotonic() < st):
            return st is True
        kernels = _kernels_of(name)
        if all(is_cached(k) for k in kernels):
            _state[name] = True
            return True
        _note_lost(kernels)
        failed = [e for k in kernels if (e := _failure(k))]
        if failed:
            log.warning("background compilation of %s failed before (%s); compiling it in this process "
                        "(delete its .err beside %s to defer it again)", name, failed[0], lock_path(kernels[0]))
            _state[name] = True
            return True
        if any(_lock_or_none(k) is None for k in kernels):  # no writable cache directory: no deferral
            _state[name] = True
            return True
        _state[name] = time.monotonic() + _RECHECK
        if _defer["background"] and name not in _handed:
            others = [n for n, fb in FALLBACKS.items() if fb.together]
            todo = [k for n in dict.fromkeys([name, *others]) if n not in _handed
                    for k in _kernels_of(n) if not is_cached(k) and not _failure(k)]
            _start_background(todo)
        return False


def lock_path(k: Kernel) -> Path:
    """The lock file of a kernel's background compilation, in numba's cache directory of it.

    Raises
    ------
    OSError
        If that directory cannot be created.
    """
    path = Path(_dispatcher(k)._cache.cache_path)
    path.mkdir(parents=True, exist_ok=True)
    return path / f"{k.function}.ltpda-compile.lock"


def _lock_or_none(k: Kernel) -> Path | None:
    try:
        return lock_path(k)
    except (OSError, AttributeError):  # not writable, or no numba cache for it
        return None


def _failure(k: Kernel) -> str:
    """The error a background compilation of ``k`` recorded (beside its lock), or ''."""
    try:
        return lock_path(k).with_suffix(".err").read_text().strip()
    except (OSError, AttributeError):
        return ""


def _note_lost(kernels: Sequence[Kernel]) -> None:
    """Record a ``.err`` for a handed kernel whose background process exited without caching it."""
    for k in kernels:
        proc = _handed.get(k.name)
        if proc is None or proc.poll() is None or is_cached(k) or _failure(k):
            continue
        try:
            lock_path(k).with_suffix(".err").write_text(
                f"the background process (pid {proc.pid}) exited with status {proc.returncode} without caching it")
        except OSError:
            pass


def _start_background(todo: list[Kernel]) -> None:
    """Lock the kernels of ``todo`` (skipping those another process holds) and start one
    detached, low-priority process that compiles them into numba's cache."""
    items, fds = [], []
    try:
        for k in todo:
            path = lock_path(k)
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                _fcntl.flock(fd, _fcntl.LOCK_EX | _fcntl.LOCK_NB)
            except OSError:  # another process is compiling it
                os.close(fd)
                continue
            fds.append(fd)
            items.append([k.module, k.function, k.signature, fd, str(path)])
        if not items:
            return
        proc = subprocess.Popen([sys.executable, str(_WORKER), "--background", json.dumps(items)],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                pass_fds=fds, process_group=0)
    except OSError as exc:  # could not lock or start: the run still takes the fallbacks
        log.warning("could not start the background compilation: %s", exc)
        return
    finally:
        for fd in fds:  # the child holds the locks now (same open file descriptions)
            os.close(fd)
    for module, function, *_ in items:
        _handed[f"{module}:{function}"] = proc
    log.info("compiling %s in a background process (pid %d); this run takes their same-bits fallbacks",
             ", ".join(i[1] for i in items), proc.pid)


def wait_background(timeout: float | None = None) -> list[dict]:
    """Wait until no process compiles a kernel of :data:`FALLBACKS` in the background.

    Parameters
    ----------
    timeout : float, optional
        Seconds to wait in all (default: no limit).

    Returns
    -------
    list of dict
        Per kernel specialisation: ``kernel``, ``cached`` (in numba's disk cache now),
        ``error`` (the ``.err`` text, or ''), and the background's ``.log`` record if there
        is one (``seconds``, ``cpu`` of its compilation, ``process_cpu``, ``pid``, ``end``).

    Raises
    ------
    TimeoutError
        If a lock is still held after ``timeout`` seconds.
    """
    end = None if timeout is None else time.monotonic() + timeout
    out = []
    for name in FALLBACKS:
        for k in _kernels_of(name):
            path = _lock_or_none(k)
            if path is None:
                continue
            if _CAN_LOCK:
                fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
                try:
                    while True:
                        try:
                            _fcntl.flock(fd, _fcntl.LOCK_EX | _fcntl.LOCK_NB)
                            break
                        except OSError:
                            if end is not None and time.monotonic() > end:
                                raise TimeoutError(f"{k.name} is still compiled in the background") from None
                            time.sleep(0.05)
                finally:
                    os.close(fd)
            logf = path.with_suffix(".log")
            rec = json.loads(logf.read_text()) if logf.exists() else {}
            out.append({**rec, "kernel": k.name, "cached": is_cached(k), "error": _failure(k)})
    for proc in {id(p): p for p in _handed.values()}.values():
        proc.poll()  # reap a finished child of this process
    return out
