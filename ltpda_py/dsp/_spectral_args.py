"""Argument normalisers of the spectral estimators: each checks one parameter and raises a
:class:`~ltpda_py.ShapeError` that names it."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..core.errors import ShapeError
from ._args import real_values
from .windows import canonical_name

__all__: list[str] = []


def _window_arg(value: Any) -> Any:
    """Window names to their canonical spelling ("Hann" -> "hanning"); arrays of real weights to
    float64 (complex samples, a Quantity and text are refused, naming ``window``)."""
    if isinstance(value, str):
        try:
            return canonical_name(value)
        except ValueError as exc:
            raise ShapeError(f"window: {exc}") from None
    if isinstance(value, (np.ndarray, list, tuple)):  # real weights; a Quantity or a complex part is refused
        return real_values(value, "window", "window samples (weights without a unit)")
    raise ShapeError(f"window: expected a window name or an array of samples, got {type(value).__name__}")


def _window_name(value: Any) -> str:
    if not isinstance(value, str):
        raise ShapeError(f"window: the LPSD estimators need a window name, got {type(value).__name__}")
    return _window_arg(value)


def _opt_int(argument: str, lo: int) -> Callable[[Any], int | None]:
    def check(value: Any) -> int | None:
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
            raise ShapeError(f"{argument}: expected an int >= {lo} or None, got {value!r}")
        return int(value)

    return check


def _int(argument: str, lo: int, hi: int | None = None) -> Callable[[Any], int]:
    def check(value: Any) -> int:
        if (isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo
                or (hi is not None and value > hi)):
            rng = f"in {lo}..{hi}" if hi is not None else f">= {lo}"
            raise ShapeError(f"{argument}: expected an int {rng}, got {value!r}")
        return int(value)

    return check


def _opt_float(argument: str) -> Callable[[Any], float | None]:
    def check(value: Any) -> float | None:
        if value is None:
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ShapeError(f"{argument}: expected a number or None, got {value!r}")
        x = float(value)
        if not np.isfinite(x):
            raise ShapeError(f"{argument}: expected a finite number, got {value!r}")
        return x

    return check


def _overlap_arg(argument: str) -> Callable[[Any], float | None]:
    base = _opt_float(argument)

    def check(value: Any) -> float | None:
        x = base(value)
        if x is not None and not 0.0 <= x < 1.0:
            raise ShapeError(f"{argument}: expected an overlap fraction in [0, 1), got {value!r}")
        return x

    return check


def _bool(argument: str) -> Callable[[Any], bool]:
    def check(value: Any) -> bool:
        if not isinstance(value, (bool, np.bool_)):
            raise ShapeError(f"{argument}: expected True or False, got {value!r}")
        return bool(value)

    return check


def _choice(argument: str, choices: tuple[str, ...]) -> Callable[[Any], str]:
    def check(value: Any) -> str:
        if value not in choices:
            raise ShapeError(f"{argument}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
        return value

    return check
