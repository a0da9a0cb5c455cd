"""Logging and progress bars for long work.

All messages go through the standard :mod:`logging` module under the logger ``ltpda_py`` (and
its children, ``ltpda_py.lpf``, ``ltpda_py.replay``...); the library adds no handler, so an
application or notebook decides what is shown (``logging.basicConfig(level=logging.INFO)``;
the ``ltpda`` command's ``-v``/``-q`` do this).

Progress bars (tqdm) are shown only when standard error is a terminal, and never when the user
turns them off: ``lp.core.progress.set_progress(False)``, the environment variable
``LTPDA_PROGRESS=0``, or ``ltpda -q``. ``set_progress(True)`` forces them on (e.g. in Jupyter,
where tqdm draws a widget-free text bar).
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Iterable, Iterator
from typing import Any, TypeVar

__all__ = ["get_logger", "progress", "set_progress", "progress_enabled"]

T = TypeVar("T")

_FORCED: bool | None = None


def get_logger(name: str = "") -> logging.Logger:
    """The library logger ``ltpda_py`` or its child ``ltpda_py.<name>``."""
    return logging.getLogger("ltpda_py" + (f".{name}" if name else ""))


def set_progress(enabled: bool | None) -> None:
    """Force progress bars on (True) or off (False); None restores the automatic choice."""
    global _FORCED
    _FORCED = enabled


def progress_enabled() -> bool:
    """Whether a progress bar would be drawn now (see the module docstring for the rules)."""
    if _FORCED is not None:
        return _FORCED
    if os.environ.get("LTPDA_PROGRESS", "").strip().lower() in ("0", "false", "no", "off"):
        return False
    stream = sys.stderr
    return bool(getattr(stream, "isatty", lambda: False)())


def progress(iterable: Iterable[T], *, total: int | None = None, desc: str = "", unit: str = "it",
             min_items: int = 2) -> Iterator[T]:
    """Iterate over ``iterable`` with a progress bar when :func:`progress_enabled`.

    Parameters
    ----------
    iterable : iterable
        The work items.
    total : int, optional
        Number of items (default ``len(iterable)`` where it has one).
    desc, unit : str
        Label and unit of the bar.
    min_items : int
        No bar for fewer items than this.
    """
    if total is None and hasattr(iterable, "__len__"):
        total = len(iterable)  # type: ignore[arg-type]
    if not progress_enabled() or (total is not None and total < min_items):
        yield from iterable
        return
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency; stay silent without it
        yield from iterable
        return
    bar: Any = tqdm(iterable, total=total, desc=desc, unit=unit, leave=False, file=sys.stderr)
    try:
        yield from bar
    finally:
        bar.close()
