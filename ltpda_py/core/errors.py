"""Exceptions of ltpda_py.

Every error names the argument, object or node at fault and what was expected. They derive
from the built-in exception a Python user would expect (``ValueError``, ``TypeError``,
``KeyError``) so generic handlers keep working.
"""

from __future__ import annotations

__all__ = [
    "LtpdaError",
    "UnitError",
    "ShapeError",
    "HistoryError",
    "TamperError",
    "ReplayError",
    "UnknownOperationError",
    "FileFormatError",
    "FileInUseError",
    "UnsupportedError",
    "FileWriteError",
    "NotAnArrayError",
    "PipelineError",
]


class LtpdaError(Exception):
    """Base class of every ltpda_py error."""


class UnitError(LtpdaError, ValueError):
    """Units that cannot be parsed, combined or converted."""


class ShapeError(LtpdaError, ValueError):
    """Arrays of the wrong shape, dtype or content (e.g. NaN where finite data is needed)."""


class HistoryError(LtpdaError, ValueError):
    """A value that cannot be recorded in a history node (e.g. a callable parameter)."""


class TamperError(LtpdaError, ValueError):
    """Stored content whose hash does not match: edited data, parameters or graph."""


class ReplayError(LtpdaError, RuntimeError):
    """Replay produced an output that differs from the stored one."""


class UnknownOperationError(LtpdaError, KeyError):
    """An operation name or version this installation does not provide."""

    def __str__(self) -> str:  # KeyError quotes its message; keep it readable
        return str(self.args[0]) if self.args else ""


class FileFormatError(LtpdaError, OSError):
    """A file that is not a readable ltpda_py netCDF file (corrupt, truncated, foreign)."""


class FileInUseError(LtpdaError, OSError):
    """Saving over a file that another handle holds open."""


class UnsupportedError(LtpdaError, TypeError):
    """A numpy function or conversion that analysis objects do not support (use ``.y``)."""


class NotAnArrayError(LtpdaError, AttributeError):
    """An array attribute (``shape``, ``ndim``, ``dtype``, ``size``) asked of an analysis object,
    which is not an array: for example by xarray wrapping ``da + ts`` (read the data with ``.y``
    or ``.value``; convert a DataArray with ``lp.TimeSeries.from_xarray``). An AttributeError, so
    ``hasattr(ts, "shape")`` is False as before."""


class FileWriteError(LtpdaError, OSError):
    """A file that could not be written (disk full, size limit, permissions); nothing replaced."""


class PipelineError(LtpdaError, RuntimeError):
    """A pipeline that cannot be run: unreadable, no ``run()``, raised, or returned non-objects."""
