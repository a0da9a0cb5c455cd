"""Epochs: the absolute UTC time of ``t = 0`` of a time series, in one canonical spelling.

1. Input: an ISO 8601 string (``"2016-03-01"``, ``"2016-03-01T12:00:00.25Z"``,
   ``"2016-03-01 13:00:00+01:00"``), a :class:`datetime.datetime`, a :class:`numpy.datetime64`
   or an :class:`astropy.time.Time` scalar. A string or datetime without a zone is taken as
   UTC (the documented meaning of ``epoch``); an offset is converted to UTC.
2. Validation: the calendar date and the clock time must exist; precision beyond one
   nanosecond and the leap-second label ``:60`` are refused (the latter cannot be told apart
   from the next minute by the POSIX-style clocks of numpy and Python); anything else
   (numbers, ``"not a date"``) is refused with an error naming the argument.
3. Output: ``YYYY-MM-DDTHH:MM:SS[.fffffffff]Z`` with the fraction's trailing zeros removed,
   so the same instant always has the same spelling, the same history id, and compares equal.
"""

from __future__ import annotations

import datetime as _dt
import re
from functools import lru_cache
from typing import Any

import numpy as np

from .errors import ShapeError

__all__ = ["epoch_arg", "canonical_epoch", "datetime64_ns", "epoch_ns", "epoch_from_ns", "same_epoch"]

_ISO = re.compile(
    r"^(\d{4})-(\d{2})-(\d{2})"
    r"(?:[T ](\d{2}):(\d{2})(?::(\d{2})(?:[.,](\d+))?)?)?"
    r"(Z|[+-]\d{2}(?::?\d{2})?)?$"
)
_UNIX = _dt.datetime(1970, 1, 1, tzinfo=_dt.UTC)


def _fail(argument: str, value: Any, why: str) -> ShapeError:
    return ShapeError(f"{argument}: expected an ISO 8601 UTC date-time such as '2016-03-01T00:00:00Z' "
                      f"(or a datetime, numpy.datetime64, astropy Time), got {value!r}: {why}")


@lru_cache(maxsize=1024)
def _parse(text: str, argument: str) -> tuple[int, str]:
    m = _ISO.match(text.strip())
    if m is None:
        raise _fail(argument, text, "not an ISO 8601 date-time")
    year, month, day, hh, mm, ss, frac, zone = m.groups()
    if ss == "60":
        raise _fail(argument, text, "a leap-second label (:60) cannot be represented; use the next second and t0")
    frac = frac or ""
    if len(frac) > 9 and frac[9:].strip("0"):
        raise _fail(argument, text, "precision below one nanosecond is not supported")
    try:
        when = _dt.datetime(int(year), int(month), int(day), int(hh or 0), int(mm or 0), int(ss or 0),
                            tzinfo=_dt.UTC)
    except ValueError as exc:
        raise _fail(argument, text, str(exc)) from None
    ns = _seconds_ns(when) + int((frac[:9] or "0").ljust(9, "0"))
    if zone and zone != "Z":
        sign = -1 if zone[0] == "-" else 1
        digits = zone[1:].replace(":", "")
        offset_min = int(digits[:2]) * 60 + (int(digits[2:]) if len(digits) > 2 else 0)
        if offset_min >= 24 * 60:
            raise _fail(argument, text, "the zone offset must be below 24 h")
        ns -= sign * offset_min * 60 * 10**9
    return ns, _format(ns)


def _seconds_ns(when: _dt.datetime) -> int:
    delta = when - _UNIX
    return (delta.days * 86400 + delta.seconds) * 10**9 + delta.microseconds * 1000


def _format(ns: int) -> str:
    sec, frac = divmod(ns, 10**9)
    when = _UNIX + _dt.timedelta(seconds=sec)
    text = when.strftime("%Y-%m-%dT%H:%M:%S")
    if when.year < 1000:
        text = f"{when.year:04d}" + text[text.index("-"):]
    if frac:
        text += "." + f"{frac:09d}".rstrip("0")
    return text + "Z"


#: nanoseconds per step of each datetime64 unit coarser than 1 ns (years and months vary)
_NS_PER = {"W": 7 * 86400 * 10**9, "D": 86400 * 10**9, "h": 3600 * 10**9, "m": 60 * 10**9, "s": 10**9,
           "ms": 10**6, "us": 10**3, "ns": 1}
#: steps per nanosecond of the finer units
_PER_NS = {"ps": 10**3, "fs": 10**6, "as": 10**9}


def _datetime64_scalar_ns(value: np.datetime64, argument: str) -> int:
    """Exact integer nanoseconds since 1970 of one datetime64 of any unit (Python integers,
    so dates outside numpy's nanosecond range, 1678-2262, are not wrapped around)."""
    unit, count = np.datetime_data(value.dtype)
    if unit in ("Y", "M"):  # calendar steps: numpy's own conversion to days is exact
        value, unit, count = value.astype("datetime64[D]"), "D", 1
    steps = int(value.astype(np.int64)) * count
    if unit in _NS_PER:
        return steps * _NS_PER[unit]
    if unit in _PER_NS:
        ns, rest = divmod(steps, _PER_NS[unit])
        if rest:
            raise _fail(argument, value, "precision below one nanosecond is not supported")
        return ns
    raise _fail(argument, value, f"a datetime64 without a time unit ({unit})")


def datetime64_ns(values: np.ndarray, argument: str) -> np.ndarray:
    """``values`` (datetime64 of any unit, no NaT) as int64 nanoseconds since 1970, exactly,
    or :class:`ShapeError` naming ``argument`` where nanosecond integers cannot hold them
    (numpy's ``astype("datetime64[ns]")`` wraps dates outside 1678-2262 around silently, and
    truncates finer units)."""
    unit, count = np.datetime_data(values.dtype)
    if unit in ("Y", "M"):  # calendar steps: numpy's own conversion to days is exact
        values = values.astype("datetime64[D]")
        unit, count = "D", 1
    steps = values.astype(np.int64)
    if unit in _PER_NS:
        per = _PER_NS[unit] // count if _PER_NS[unit] % count == 0 else 0
        if not per or np.any(steps % per):
            raise ShapeError(f"{argument}: times with precision below one nanosecond are not supported")
        return steps // per
    if unit not in _NS_PER:
        raise ShapeError(f"{argument}: a datetime64 without a time unit ({unit})")
    step = _NS_PER[unit] * count
    limit = (2**63 - 1) // step
    if steps.size and (steps.min() < -limit or steps.max() > limit):
        raise ShapeError(f"{argument}: times from {values.min()} to {values.max()} are outside what integer "
                         f"nanoseconds since 1970 can hold (1677-09-21 to 2262-04-11)")
    return steps * step


def epoch_ns(value: Any, argument: str = "epoch") -> int:
    """The epoch as integer nanoseconds since 1970-01-01T00:00:00Z (POSIX scale, no leap seconds)."""
    return _parse(canonical_epoch(value, argument), argument)[0]


def epoch_from_ns(ns: int) -> str:
    """Canonical epoch string of integer nanoseconds since 1970-01-01T00:00:00Z."""
    return _format(int(ns))


def canonical_epoch(value: Any, argument: str = "epoch") -> str:
    """The canonical spelling of an epoch (see the module docstring).

    Raises
    ------
    ShapeError
        Naming ``argument``, if ``value`` is not a valid UTC date-time.
    """
    if isinstance(value, str):
        return _parse(value, argument)[1]
    if isinstance(value, _dt.datetime):
        if value != value:  # pandas.NaT is a datetime that equals nothing
            raise _fail(argument, value, "NaT is not a time")
        when = value if value.tzinfo is None else value.astimezone(_dt.UTC).replace(tzinfo=None)
        # a pandas Timestamp also carries the nanoseconds below its microseconds
        extra = getattr(value, "nanosecond", 0)
        return _format(_seconds_ns(when.replace(tzinfo=_dt.UTC)) + (extra if isinstance(extra, int) else 0))
    if isinstance(value, np.datetime64):
        if np.isnat(value):
            raise _fail(argument, value, "NaT is not a time")
        ns = _datetime64_scalar_ns(value, argument)
        try:
            return _format(ns)
        except (OverflowError, ValueError) as exc:  # beyond the years 1-9999 of the canonical spelling
            raise _fail(argument, value, f"outside the years 1-9999 ({exc})") from None
    if type(value).__name__ == "Time" and hasattr(value, "isscalar") and hasattr(value, "scale"):
        if not value.isscalar:
            raise _fail(argument, value, "expected a single time, not an array")
        try:
            t = value.utc.copy()
        except Exception as exc:  # astropy's scale errors ("local" has no UTC)
            raise _fail(argument, value, f"its scale {value.scale!r} has no UTC equivalent ({exc})") from None
        t.precision = 9
        return _parse(t.isot, argument)[1]
    raise _fail(argument, value, f"{type(value).__name__} is not a date-time")


def epoch_arg(value: Any) -> str | None:
    """Normaliser for ``epoch=``: None stays None, anything else becomes its canonical string."""
    if value is None:
        return None
    return canonical_epoch(value, "epoch")


def same_epoch(a: str | None, b: str | None) -> bool:
    """True when two stored epochs name the same instant (older, non-canonical spellings too)."""
    if a == b:
        return True
    if a is None or b is None:
        return False
    try:
        return epoch_ns(a) == epoch_ns(b)
    except ShapeError:
        return False
