"""Argument normalisers used by operations (applied before parameters are recorded)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import ShapeError
from .units import parse_unit, unit_str

__all__ = ["units_arg", "positive_float", "finite_float", "seed_arg", "name_arg"]


def units_arg(value: Any) -> str:
    """Units as their canonical string (``"K"``, ``"m / s2"``, ``""``)."""
    return unit_str(parse_unit(value))


def _float(value: Any, what: str) -> float:
    # np.timedelta64 is a numpy integer type, but its number depends on its unit: not a number here
    if (isinstance(value, (bool, np.timedelta64, np.datetime64))
            or not isinstance(value, (int, float, np.integer, np.floating))):
        raise ShapeError(f"expected a real number for {what}, got {value!r}")
    try:
        return float(value)
    except OverflowError:
        raise ShapeError(f"{what}: {value!r} is too large for a float") from None


def positive_float(argument: str):
    """Normaliser: a finite float > 0 whose reciprocal is finite too (not below about 5.6e-309,
    where ``1 / x`` overflows: a rate ``fs`` would give infinite times), named ``argument`` in
    errors."""

    def check(value: Any) -> float:
        x = _float(value, argument)
        if not (math.isfinite(x) and x > 0):
            raise ShapeError(f"{argument}: expected a finite number > 0, got {value!r}")
        if not math.isfinite(1.0 / x):
            raise ShapeError(f"{argument}: {value!r} is too small: its reciprocal overflows float64 (inf); "
                             "expected a finite number > 0 whose reciprocal is finite (>= about 5.6e-309)")
        return x

    return check


def finite_float(argument: str):
    """Normaliser: a finite float, named ``argument`` in errors."""

    def check(value: Any) -> float:
        x = _float(value, argument)
        if not math.isfinite(x):
            raise ShapeError(f"{argument}: expected a finite number, got {value!r}")
        return x

    return check


_SEEDS_DRAWN = 0


def seeds_drawn() -> int:
    """How many seeds :func:`seed_arg` has drawn from OS entropy in this process (a run that
    draws one is not repeatable from its settings, so the result cache does not keep it)."""
    return _SEEDS_DRAWN


def seed_arg(value: Any) -> int:
    """A seed: given ints are kept; ``None`` draws 128 bits of OS entropy (recorded)."""
    if value is None:
        global _SEEDS_DRAWN
        _SEEDS_DRAWN += 1
        return int(np.random.SeedSequence().entropy)
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ShapeError(f"seed: expected a non-negative integer or None, got {value!r}")
    return int(value)


def name_arg(value: Any) -> str:
    """A name: a string (``None`` becomes ``""``) that a file can store.

    Refused: NUL characters and lone surrogates (not storable as UTF-8 text), and the names
    ``"."`` and ``".."`` (reserved path components in HDF5 and file systems).
    """
    if value is None:
        return ""
    if not isinstance(value, str):
        raise ShapeError(f"name: expected a string, got {type(value).__name__}")
    if "\x00" in value:
        raise ShapeError("name: must not contain NUL characters")
    try:
        value.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise ShapeError(f"name: {value!r} is not valid Unicode text ({exc.reason} at position {exc.start}); "
                         "files store names as UTF-8") from None
    if value in (".", ".."):
        raise ShapeError(f"name: {value!r} is reserved (a path component); choose another name")
    return value


def choice(argument: str, choices: tuple[str, ...]):
    """Normaliser that accepts only one of ``choices`` (refused with a ShapeError naming ``argument``)."""

    def check(value: Any) -> str:
        if value not in choices:
            raise ShapeError(f"{argument}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
        return value

    return check
