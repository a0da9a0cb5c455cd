"""Argument checks shared by the ``dsp`` operations: Quantities and array-likes of numbers.

A parameter that is a frequency or a time may be given as an astropy Quantity: the normaliser
:func:`in_unit` converts it to Hz or s (with the factor the constructors use for ``fs`` and
``t0``, so ``10 * u.mHz`` is recorded as the same ``0.01`` as the plain number, and replays
exactly), and refuses units that do not convert with a :class:`~ltpda_py.UnitError`. Anything
else passes unchanged, so plain parameters record as before. :func:`real_values` turns an
array-like of real numbers into float64, exactly, and refuses everything that ``np.asarray(...,
dtype=float)`` would have converted with a loss (a Quantity's unit, a complex part, strings,
ragged lists, integers beyond 2**53) with an error that names the argument.
"""

from __future__ import annotations

import reprlib
from collections.abc import Callable
from typing import Any

import astropy.units as u
import numpy as np

from ..core.errors import ShapeError, UnitError
from ..core.exact import check_listed_integers, to_float64
from ..core.units import conversion_factor, refuse_function_unit, unit_str

__all__ = ["in_unit", "hz_arg", "real_values", "refuse_quantity"]


def in_unit(value: Any, unit: u.UnitBase, argument: str) -> Any:
    """``value`` in ``unit`` if it is a Quantity (a float, or a plain float64 array); else ``value``.

    Raises
    ------
    UnitError
        Naming ``argument``, if the Quantity's unit does not convert to ``unit`` (angular
        frequencies in rad/s do not convert to Hz: divide by 2π yourself), or is a
        logarithmic unit.
    """
    if not isinstance(value, u.Quantity):
        return value
    refuse_function_unit(value.unit, argument)
    try:
        factor = conversion_factor(value.unit, unit)
    except UnitError:
        raise UnitError(f"{argument}: expected a value in [{unit_str(unit)}], got a Quantity in "
                        f"[{unit_str(value.unit) or '1'}], which does not convert to it") from None
    values = np.asarray(value.value)
    if values.dtype.kind not in "iuf":
        raise ShapeError(f"{argument}: expected real values in [{unit_str(unit)}], got a Quantity of dtype "
                         f"{values.dtype}")
    values = to_float64(values, argument)
    out = values if factor == 1.0 else values * factor
    return float(out) if out.ndim == 0 else np.array(out, dtype=np.float64)


def hz_arg(argument: str) -> Callable[[Any], Any]:
    """Normaliser: a Quantity frequency converted to Hz (see :func:`in_unit`); other values pass."""
    return lambda value: in_unit(value, u.Hz, argument)


def refuse_quantity(value: Any, argument: str, expected: str, *, quantity_array: bool = False) -> None:
    """UnitError naming ``argument`` if ``value`` is a Quantity, or a list or tuple holding one
    (``quantity_array``: the argument takes one Quantity array, and the message says so)."""
    if isinstance(value, u.Quantity):
        raise UnitError(f"{argument}: got an astropy Quantity in [{unit_str(value.unit) or '1'}]; expected "
                        f"{expected}, given without a unit (convert it with q.to_value(unit))")
    if isinstance(value, (list, tuple)) and any(isinstance(v, u.Quantity) for v in value):
        alt = " or one Quantity array (e.g. [1.0, 2.0] * u.mHz)" if quantity_array else ""
        raise UnitError(f"{argument}: a list holding astropy Quantities; give {expected} as plain numbers{alt}")


def real_values(value: Any, argument: str, expected: str, *, quantity_array: bool = False) -> np.ndarray:
    """``value`` as a float64 array (any shape), exactly, or an error naming ``argument``.

    Raises
    ------
    UnitError
        If ``value`` is a Quantity, or a list or tuple holding one (its unit would be lost);
        ``quantity_array``: as :func:`refuse_quantity`.
    ShapeError
        If ``value`` is not an array-like of real numbers (complex, text, booleans, ragged
        lists, None, a masked array), or holds integers that float64 cannot hold exactly.
    """
    refuse_quantity(value, argument, expected, quantity_array=quantity_array)
    if isinstance(value, np.ma.MaskedArray):
        raise ShapeError(f"{argument}: masked arrays are not accepted (the mask would be lost); "
                         "use .filled(value) or .compressed() first")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        raise ShapeError(f"{argument}: expected {expected}, got {reprlib.repr(value)}") from None
    if arr.dtype.kind not in "iuf":
        what = "complex numbers" if arr.dtype.kind == "c" else f"dtype {arr.dtype}"
        raise ShapeError(f"{argument}: expected {expected} as real numbers, got {what}: {reprlib.repr(value)}")
    check_listed_integers(value, arr, argument)  # [2**60 + 1, 0.5]: numpy made it float64 already
    return to_float64(arr, argument)
