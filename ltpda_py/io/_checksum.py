"""Storage checksums of stored arrays (format 3): BLAKE3, with the SHA-256 content id as fallback.

Every array a file stores (each data variable of an object, each blob) carries a storage
checksum ``"blake3:<64 hex>"``: BLAKE3 over ``"<dtype.str>|<shape>|"`` and the array's bytes,
computed on two threads. BLAKE3 is a cryptographic hash (no flipped byte, truncation or
swap goes unnoticed) that runs at several times the speed of SHA-256 here (2 GB/s per core
against 0.6 GB/s), and :func:`ltpda_py.load` checks it instead of re-deriving the array's
SHA-256 content id. The content ids stay what they are (they feed the history node ids).

The ``blake3`` package is optional (extra ``fast``). Without it a writer stores no storage
checksum and a reader verifies every array by re-hashing its SHA-256 content id, as format 2
did: every file verifies on every machine, only slower. A checksum of an algorithm this
module does not know is refused (:class:`~ltpda_py.FileFormatError`).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from ..core.buffers import is_locked
from ..core.errors import FileFormatError

__all__ = ["available", "checksum", "remember", "matches", "later", "ALGORITHM"]

ALGORITHM = "blake3"

try:  # optional: see the module docstring
    import blake3 as _blake3
except ImportError:  # pragma: no cover - exercised by monkeypatching ``_blake3`` in the tests
    _blake3 = None

# below this size one thread is faster than handing the work to a second one
_THREADED = 1 << 20


def available() -> bool:
    """True if the ``blake3`` package can be used (checksums are written and checked)."""
    return _blake3 is not None


def _bytes(arr: np.ndarray) -> memoryview:
    data = arr if arr.flags.c_contiguous else np.ascontiguousarray(arr)
    return memoryview(data).cast("B") if data.size else memoryview(b"")


# checksums of read-only arrays (the arrays of analysis objects), by id, dropped with the array
_CACHE: dict[int, tuple[Any, str]] = {}


def checksum(arr: np.ndarray) -> str | None:
    """The storage checksum of ``arr`` (``"blake3:<hex>"``), or None without ``blake3``.

    Checksums of locked arrays (the arrays of analysis objects, which nobody can write:
    :mod:`ltpda_py.core.buffers`) are remembered, so saving an object a second time does not
    hash its arrays again.
    """
    if _blake3 is None:
        return None
    hit = _CACHE.get(id(arr))
    if hit is not None and hit[0]() is arr:
        return hit[1]
    raw = _bytes(arr)
    h = _blake3.blake3(f"{arr.dtype.str}|{arr.shape}|".encode(), max_threads=2 if raw.nbytes >= _THREADED else 1)
    h.update(raw)
    out = f"{ALGORITHM}:{h.hexdigest()}"
    remember(arr, out)
    return out


def remember(arr: np.ndarray, value: str) -> None:
    """Record ``value`` as the checksum of ``arr`` if nobody can write ``arr``."""
    if _blake3 is None or not is_locked(arr):
        return
    import weakref

    key = id(arr)
    try:
        ref = weakref.ref(arr, lambda _r, k=key: _CACHE.pop(k, None))
    except TypeError:  # pragma: no cover - ndarrays support weak references
        return
    _CACHE[key] = (ref, value)


def matches(arr: np.ndarray, stored: Any, where: str) -> bool | None:
    """Check ``arr`` against its stored checksum.

    Returns
    -------
    True or False when the checksum was checked; None when it cannot be (no checksum stored,
    or ``blake3`` is not installed): the caller then verifies the SHA-256 content id.

    Raises
    ------
    FileFormatError
        If the stored checksum is not text of the form ``"<algorithm>:<hex>"`` with a known
        algorithm.
    """
    if stored is None:
        return None
    if not isinstance(stored, str) or ":" not in stored:
        raise FileFormatError(f"{where}: storage checksum {str(stored)[:80]!r} is not '<algorithm>:<hex>'")
    algorithm = stored.split(":", 1)[0]
    if algorithm != ALGORITHM:
        raise FileFormatError(f"{where}: storage checksum of unknown algorithm {algorithm[:40]!r} "
                              f"(this version knows {ALGORITHM!r})")
    if _blake3 is None:
        return None
    return checksum(arr) == stored


_POOL: Any = None


def _drop_pool() -> None:  # a forked child has no worker thread: it makes its own pool
    global _POOL
    _POOL = None


os.register_at_fork(after_in_child=_drop_pool)


def later(func: Any, *args: Any, size: int = 0) -> Any:
    """A future of ``func(*args)``: on a worker thread when ``size`` (bytes) is at least 1 MiB.

    BLAKE3 and SHA-256 release the GIL on large buffers, so the checksums of large arrays are
    computed while the calling thread goes on with the HDF5 metadata. Small work runs at once.
    """
    global _POOL
    from concurrent.futures import Future, ThreadPoolExecutor

    if size < _THREADED:
        done: Future = Future()
        try:
            done.set_result(func(*args))
        except BaseException as exc:
            done.set_exception(exc)
        return done
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=1, thread_name_prefix="ltpda-checksum")
    return _POOL.submit(func, *args)
