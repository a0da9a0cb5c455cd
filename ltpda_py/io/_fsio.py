"""The file-system side of saving: atomic replace, permissions, symlinks, stale temporaries.

:func:`write_atomic` puts a complete file image on disk under a temporary name
``.<name>.XXXXXXXX.tmp`` in the target's folder and renames it over the target (for a target
name too long for that, within 14 bytes of the folder's ``NAME_MAX``, the temporary name keeps
the name's start and a digest of the whole name instead: ``.<start>~<16 hex>.XXXXXXXX.tmp``). Only Python
file I/O touches the disk, so a full disk or a file-size limit is an ordinary
:class:`~ltpda_py.core.errors.FileWriteError` (the HDF5 library never sees the failure, which
would leave it in a state that crashes the process at its next garbage collection), and the
previous file stays as it was.

* Permissions: the new file gets ``0o666 & ~umask``, like any file a program creates.
* Symlinks: saving to a symlink writes through to the file it points to (the link stays); a
  link chain that loops is refused.
* Folders: missing parent folders of the target are created (as ``mkdir -p``).
* Stale temporaries: a write killed mid-way leaves its temporary file behind. The next save to
  the same target removes such files: only names of exactly that pattern for that target,
  only regular files, and only those no live writer holds (each writer keeps an exclusive
  ``flock`` on its temporary file until it is renamed).
* Speed (Linux, large writes only; neither changes a byte of the file): the blocks of each
  write of at least 1 MiB are reserved first with ``fallocate(FALLOC_FL_KEEP_SIZE)``, one
  extent instead of page-by-page allocation (on ext4 it also spares the rename its forced
  allocation); and a replaced file of at least 1 MiB is released on a background thread: it
  is held open across the rename and closed there, so the kernel frees its blocks and pages
  off the caller's path. Measured on ext4 for 80 MB (docs/performance.md): 52 ms to 21 ms.
  A file system without ``fallocate`` simply writes as before.
"""

from __future__ import annotations

import errno
import hashlib
import os
import re
import stat
import tempfile
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..core.errors import FileWriteError

__all__ = ["resolve_target", "atomic_file", "write_atomic", "stale_temporaries", "current_umask"]


def resolve_target(path: Path) -> Path:
    """The file a save to ``path`` replaces: ``path`` itself, or the end of its symlink chain
    (which may not exist yet). A chain that loops is refused: there is no file to write
    through to, and replacing the link would break the promise that a link stays a link."""
    try:
        is_link = path.is_symlink()
    except OSError as exc:  # e.g. ENAMETOOLONG: a name longer than the file system takes
        raise FileWriteError(f"path: cannot write {path} ({exc.strerror or exc})") from None
    if is_link:
        try:
            return Path(os.path.realpath(path, strict=True))
        except FileNotFoundError:  # a dangling link: the save creates the file it points to
            return Path(os.path.realpath(path))
        except OSError as exc:  # ELOOP
            raise FileWriteError(f"path: {path} is a symbolic link that does not resolve to a file "
                                 f"({exc.strerror or exc})") from None
    return path


def current_umask() -> int:
    """The process umask, read without changing it where the system allows."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)  # pragma: no cover - non-Linux
    os.umask(mask)  # pragma: no cover
    return mask  # pragma: no cover


def _name_max(folder: Path) -> int:
    """The longest file name (bytes) the file system of ``folder`` takes (255 if unknown)."""
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError):
        return 255


def _temp_prefix(target: Path) -> str:
    """The start of the temporary names of saves to ``target``: ``.<name>.``, or, where that
    would leave no room for tempfile's 8 characters and ``.tmp`` within ``NAME_MAX``,
    ``.<start of name>~<16 hex of the name's SHA-256>.`` (still one prefix per target, so the
    stale temporaries of that target alone are found)."""
    name = target.name
    room = _name_max(target.parent) - 8 - len(".tmp")
    full = f".{name}."
    if len(os.fsencode(full)) <= room:
        return full
    digest = hashlib.sha256(os.fsencode(name)).hexdigest()[:16]
    budget = room - len(os.fsencode(f".~{digest}."))
    head = name
    while len(os.fsencode(head)) > budget:  # cut on a character boundary
        head = head[:-1]
    return f".{head}~{digest}."


def _temp_pattern(target: Path) -> re.Pattern[str]:
    # tempfile.mkstemp names: prefix + 8 characters of [a-z0-9_] + suffix
    return re.compile(rf"^{re.escape(_temp_prefix(target))}[a-z0-9_]{{8}}\.tmp$")


def stale_temporaries(target: Path) -> list[Path]:
    """Temporary files of interrupted saves to ``target`` (regular files no writer holds)."""
    import fcntl

    pattern = _temp_pattern(target)
    out: list[Path] = []
    try:
        entries = list(os.scandir(target.parent))
    except OSError:
        return out
    for entry in entries:
        if not pattern.match(entry.name):
            continue
        try:
            if not stat.S_ISREG(entry.stat(follow_symlinks=False).st_mode):
                continue
            fd = os.open(entry.path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            continue  # a live writer holds it
        finally:
            os.close(fd)
        out.append(Path(entry.path))
    return out


@contextmanager
def atomic_file(target: Path) -> Iterator[Callable[[int, Any], None]]:
    """Write ``target`` atomically: yields ``write_at(offset, buffer)``; renamed over it on exit.

    The temporary file ``.<name>.XXXXXXXX.tmp`` (:func:`_temp_prefix`) is created (and held with ``flock``) on entry,
    stale temporaries of the same target are removed, and on a normal exit the file gets the
    umask's permissions and replaces ``target``. On any error the temporary file is removed and
    ``target`` is unchanged. See the module docstring.

    Raises
    ------
    FileWriteError
        If the data cannot be written (disk full, file-size limit, permissions...); the
        previous file at ``target`` is unchanged and no temporary file is left.
    """
    import fcntl

    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=_temp_prefix(target), suffix=".tmp", dir=target.parent)
    except OSError as exc:
        raise FileWriteError(f"path: cannot create a file in {target.parent}: {exc.strerror or exc}") from None

    def write_at(offset: int, data: Any) -> None:
        os.lseek(fd, offset, os.SEEK_SET)
        view = memoryview(data).cast("B")
        _reserve(fd, offset, view.nbytes)
        while view.nbytes:
            written = os.write(fd, view)
            if written <= 0:  # pragma: no cover - os.write raises instead
                raise OSError(errno.EIO, "write returned no progress")
            view = view[written:]

    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        for old in stale_temporaries(target):
            if old.name != Path(tmp).name:
                old.unlink(missing_ok=True)
        yield write_at
        os.fchmod(fd, 0o666 & ~current_umask())
        old = _hold_replaced(target)
        try:
            os.replace(tmp, target)  # still locked: no cleaner can take it before the rename
        except BaseException:
            if old is not None:
                os.close(old)
            raise
        _release_later(old)
    except BaseException as exc:
        os.close(fd)
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            reason = exc.strerror or str(exc)
            raise FileWriteError(f"path: could not write {target} ({reason}); the previous file, "
                                 "if any, is unchanged") from None
        raise
    os.close(fd)


_LARGE = 1 << 20  # bytes; below this neither speed-up pays for its system call
_FALLOC_FL_KEEP_SIZE = 1  # linux/falloc.h: reserve blocks, leave the file size to the writes
_fallocate: Any = None  # ctypes libc.fallocate64, False where there is none


def _reserve(fd: int, offset: int, length: int) -> None:
    """Ask the file system to allocate ``[offset, offset + length)`` of ``fd`` in one go.

    Only a hint: any failure (no Linux, no libc symbol, a file system without ``fallocate``,
    a full disk, which the write then reports) is ignored. ``FALLOC_FL_KEEP_SIZE``: the file
    size is set by the writes alone, and unlike glibc's ``posix_fallocate`` nothing is
    emulated by writing zeros.
    """
    global _fallocate
    if length < _LARGE:
        return
    if _fallocate is None:
        _fallocate = False
        if os.uname().sysname == "Linux":
            try:
                import ctypes

                func = ctypes.CDLL(None, use_errno=True).fallocate64
                func.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int64, ctypes.c_int64]
                func.restype = ctypes.c_int
                _fallocate = func
            except (OSError, AttributeError):  # pragma: no cover - no such libc symbol
                pass
    if _fallocate:
        _fallocate(fd, _FALLOC_FL_KEEP_SIZE, offset, length)


def _hold_replaced(target: Path) -> int | None:
    """An open descriptor of the large regular file ``target`` is about to replace, or None."""
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(target, flags)
    except OSError:
        return None
    try:
        info = os.fstat(fd)
    except OSError:  # pragma: no cover - fstat of an open descriptor
        info = None
    if info is None or not stat.S_ISREG(info.st_mode) or info.st_size < _LARGE:
        os.close(fd)
        return None
    return fd


def _release_later(fd: int | None) -> None:
    """Close ``fd`` (the last reference to a replaced file) on a background thread."""
    if fd is not None:
        threading.Thread(target=os.close, args=(fd,), name="ltpda-release", daemon=True).start()


def write_atomic(target: Path, data: memoryview | bytes) -> None:
    """Write ``data`` to ``target`` atomically (:func:`atomic_file` with one buffer)."""
    with atomic_file(target) as write_at:
        write_at(0, data)
