"""The machine-local caches of ltpda_py, for ``ltpda cache``: where they are, what they hold,
and clearing them.

Two caches can grow on a user's disk without being asked for by name:

* ``operators``: the verified store of the exchange operators of the force gains
  (:mod:`ltpda_py.lpf.exchange.operator_cache`; ``$LTPDA_OPERATOR_CACHE``, default
  ``~/.cache/ltpda_py/operators``, bounded by ``LTPDA_OPERATOR_CACHE_BYTES``, default 4 GiB;
  about 460 MB for the default mesh);
* ``fused``: the generated kernels of fused arithmetic chains and numba's compiled code of
  them (:mod:`ltpda_py.core._fuse_codegen`; ``$LTPDA_FUSION_CACHE``, default
  ``~/.cache/ltpda_py/fused``; kilobytes per chain shape).

Clearing costs only time: an operator-store entry is assembled again when it is next needed
(seconds), a chain kernel is compiled again from its second chain on.  Clearing is safe while
other processes run: they read entries they verify and write by atomic rename; a lock file of
the store is removed only when no process holds it.  numba's own cache of the library's kernels
(a few MB beside the sources, or ``NUMBA_CACHE_DIR``) and the result caches of ``--cache DIR``
(folders the user names) are not managed here.
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from ..core import _fuse_codegen
from ..lpf.exchange import operator_cache

__all__ = ["CACHES", "CacheReport", "clear", "report"]

#: The caches ``ltpda cache`` knows, by name.
CACHES = ("operators", "fused")


@dataclass(frozen=True)
class CacheReport:
    """What one cache holds.

    Attributes
    ----------
    name : str
        One of :data:`CACHES`.
    folder : Path or None
        Its folder (None: switched off by its environment variable).
    files : int
        Files it holds (entries, sources, compiled code, locks).
    nbytes : int
        Their total size, bytes.
    limit : int or None
        Size bound, bytes (None: unbounded).
    what : str
        What it holds, in words.
    """

    name: str
    folder: Path | None
    files: int
    nbytes: int
    limit: int | None
    what: str


def _check(name: str) -> None:
    if name not in CACHES:
        raise ValueError(f"cache: expected one of {', '.join(CACHES)}, got {name!r}")


def _numba_folder_of(folder: Path) -> Path | None:
    """Where numba keeps the compiled code of modules in ``folder`` when ``NUMBA_CACHE_DIR``
    is set (else beside them, in ``__pycache__``)."""
    base = os.environ.get("NUMBA_CACHE_DIR")
    if not base:
        return None
    try:
        from numba.core.caching import _CacheLocator

        return Path(base) / _CacheLocator.get_suitable_cache_subpath(str(folder / "chain.py"))
    except Exception:  # numba's private layout changed: only the in-tree files are found
        return None


def _files(name: str, folder: Path) -> Iterator[Path]:
    """The files of a cache in its folder (nothing else there is touched)."""
    if name == "operators":
        for pattern in ("*.ops", "*.lock", ".*.tmp", "*.tmp"):
            yield from folder.glob(pattern)
        return
    yield from folder.glob("chain_*.py")
    yield from folder.glob(".chain_*.tmp")
    for code in (folder / "__pycache__", _numba_folder_of(folder)):
        if code is not None:
            yield from code.glob("chain_*.nb[ic]")
            yield from code.glob("chain_*.pyc")


def _folder(name: str) -> Path | None:
    return operator_cache.cache_dir() if name == "operators" else _fuse_codegen.cache_dir()


def _existing(name: str) -> tuple[Path | None, bool]:
    """The cache's folder (None: switched off) and whether it exists; checks ``name``."""
    _check(name)
    folder = _folder(name)
    return folder, folder is not None and folder.is_dir()


def report(name: str) -> CacheReport:
    """What the cache ``name`` holds now.

    Raises
    ------
    ValueError
        If ``name`` is not one of :data:`CACHES`.
    """
    folder, exists = _existing(name)
    files = nbytes = 0
    if exists:
        for path in set(_files(name, folder)):
            try:
                nbytes += path.stat().st_size
                files += 1
            except OSError:  # removed meanwhile
                continue
    if name == "operators":
        return CacheReport(name, folder, files, nbytes, operator_cache.max_bytes(),
                           "exchange operators of the force gains (LTPDA_OPERATOR_CACHE)")
    return CacheReport(name, folder, files, nbytes, None,
                       "kernels of fused arithmetic chains (LTPDA_FUSION_CACHE)")


def _unlink_lock(path: Path) -> bool:
    """Remove a lock file only if no process holds it."""
    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return False
    try:
        path.unlink()
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


def clear(name: str) -> tuple[int, int]:
    """Remove what the cache ``name`` holds; returns ``(files, bytes)`` removed (a ``name``
    not in :data:`CACHES` raises ValueError, as for :func:`report`)."""
    folder, exists = _existing(name)
    if not exists:
        return 0, 0
    files = nbytes = 0
    for path in set(_files(name, folder)):
        try:
            size = path.stat().st_size
            if path.suffix == ".lock":
                if not _unlink_lock(path):
                    continue
            else:
                path.unlink()
        except OSError:  # removed meanwhile, or not ours to remove
            continue
        files += 1
        nbytes += size
    return files, nbytes
