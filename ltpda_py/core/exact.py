"""Exact conversion of numeric input to the library's dtypes, or a refusal.

The data of every object are float64 or complex128. Most numeric dtypes convert exactly
(bool, integers up to 32 bits, float16/32, complex64). Two kinds can lose digits on the
way: 64-bit integers beyond 2**53 and numpy's extended precision (``longdouble``,
``clongdouble``). :func:`to_float64` converts them when every value survives the round
trip, and otherwise raises a :class:`~ltpda_py.core.errors.ShapeError` that names the
argument. A number is never rounded silently.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import ShapeError

__all__ = ["to_float64", "exact_scalar", "is_extended", "may_round", "check_listed_integers"]


def is_extended(dtype: np.dtype) -> bool:
    """True for numpy's extended precision (``longdouble``, ``clongdouble``)."""
    return dtype.kind in "fc" and dtype.itemsize > (8 if dtype.kind == "f" else 16)


def may_round(dtype: np.dtype) -> bool:
    """True for the dtypes whose conversion to float64/complex128 may round (64-bit integers,
    extended precision): the values of these need :func:`to_float64`'s check."""
    if dtype.kind in "iu":
        return dtype.itemsize >= 8
    return is_extended(dtype)


_lossy = may_round


def to_float64(arr: np.ndarray, argument: str) -> np.ndarray:
    """``arr`` as float64 (complex128 if complex), exactly, or ShapeError naming ``argument``.

    Returns ``arr`` itself when it already has the target dtype.
    """
    target = np.complex128 if arr.dtype.kind == "c" else np.float64
    if arr.dtype == target:
        return arr
    out = arr.astype(target)
    if _lossy(arr.dtype):
        ok = True
        if arr.dtype.kind in "iu" and out.size:  # a float beyond the integer range has no exact way back
            lo, hi = (0.0, 2.0**64) if arr.dtype.kind == "u" else (-(2.0**63), 2.0**63)
            ok = bool(out.min() >= lo and out.max() < hi)
        if ok:
            with np.errstate(invalid="ignore", over="ignore"):
                ok = np.array_equal(out.astype(arr.dtype), arr, equal_nan=arr.dtype.kind in "fc")
        if not ok:
            raise ShapeError(f"{argument}: values of dtype {arr.dtype} that float64 cannot hold exactly "
                             "(integers beyond 2**53, or extended precision); they would be rounded: "
                             "convert them yourself (e.g. .astype(float)) if the rounding is intended")
    return out


def check_listed_integers(value: Any, arr: np.ndarray, argument: str) -> None:
    """ShapeError naming ``argument`` if the list or tuple ``value``, which numpy turned into the
    float array ``arr``, holds an integer that float64 cannot hold (``[2**60 + 1, 0.5]``: numpy
    rounds it to 2**60 without a word, where an all-integer list gives int64, which
    :func:`to_float64` checks). Arrays and all-integer lists never reach the scan."""
    if not isinstance(value, (list, tuple)) or arr.dtype.kind not in "fc":
        return
    with np.errstate(invalid="ignore"):
        if not np.any(np.abs(arr) >= float(_EXACT)):  # no such integer below 2**53 in magnitude
            return
    stack = [value]
    while stack:
        for v in stack.pop():
            if isinstance(v, (list, tuple)):
                stack.append(v)
            elif isinstance(v, (int, np.integer)) and not isinstance(v, bool) and not -_EXACT <= v <= _EXACT:
                if float(v) != int(v):
                    raise ShapeError(f"{argument}: the integer {int(v)} in the list cannot be held exactly by "
                                     "float64 (beside non-integers numpy would round it without a word); "
                                     "give it as a float yourself if the rounding is intended")


_EXACT = 2**53


def exact_scalar(value: np.generic, argument: str) -> Any:
    """A numpy scalar as a Python int, float or complex, exactly (ShapeError if that rounds);
    anything else (the element of a 0-d object array) is returned as it is."""
    if not isinstance(value, np.generic):
        return value
    if is_extended(value.dtype):
        return to_float64(np.asarray(value), argument).item()
    return value.item()
