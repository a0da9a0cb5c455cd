"""Files a computation reads, noted where the library reads them (layer-neutral hook).

:func:`note_input` is called by the library's readers (``lp.load``, ``lp.read_ltpda``) with the
path of each file they read. Inside :func:`recording_inputs` the paths are collected; a higher
layer (``ltpda_py.exec``'s run cache) uses them to tie a kept pipeline run to the contents of
the files it read, so that a replaced input file is a different run. Outside such a block
nothing is collected. Files read by other means (``np.load``, ``open``) are not seen.
"""

from __future__ import annotations

import contextvars
import hashlib
import os
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["file_sha256", "note_input", "recording_inputs"]

_RECORD: contextvars.ContextVar[list[str] | None] = contextvars.ContextVar("ltpda_inputs", default=None)


def note_input(path: str | os.PathLike[str]) -> None:
    """Note that ``path`` was read (a no-op outside :func:`recording_inputs`)."""
    seen = _RECORD.get()
    if seen is not None:
        full = os.path.realpath(os.fspath(path))
        if full not in seen:
            seen.append(full)


@contextmanager
def recording_inputs() -> Iterator[list[str]]:
    """Collect the absolute paths of the files the library reads inside the block (in order)."""
    token = _RECORD.set([])
    try:
        yield _RECORD.get()  # type: ignore[misc]
    finally:
        _RECORD.reset(token)


def file_sha256(path: str | os.PathLike[str]) -> str:
    """SHA-256 (hex) of a file's bytes, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
