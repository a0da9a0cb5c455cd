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

from typing import Any

import numpy as np

from ..core.errors import FileFormatError

__all__ = ["available", "checksum", "matches", "ALGORITHM"]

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


def checksum(arr: np.ndarray) -> str | None:
    """The storage checksum of ``arr`` (``"blake3:<hex>"``), or None without ``blake3``."""
    if _blake3 is None:
        return None
    raw = _bytes(arr)
    h = _blake3.blake3(f"{arr.dtype.str}|{arr.shape}|".encode(), max_threads=2 if raw.nbytes >= _THREADED else 1)
    h.update(raw)
    return f"{ALGORITHM}:{h.hexdigest()}"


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
