"""Units: parsing, canonical strings and cached arithmetic on astropy units.

Every analysis object carries an :class:`astropy.units.UnitBase`. Parsing and combining
astropy units costs tens of microseconds, so the handful of operations the core needs are
cached here: a pipeline uses few distinct units, and each combination is computed once.

Exact rational powers are kept exact: ``parse_unit("Hz(-1/2)")`` or ``Hz**-0.5`` both give
the unit astropy writes as ``1 / Hz(1/2)``.
"""

from __future__ import annotations

from fractions import Fraction
from functools import lru_cache

import astropy.units as u
from astropy.units.function.core import FunctionUnitBase

from .errors import UnitError

__all__ = [
    "DIMENSIONLESS",
    "parse_unit",
    "unit_str",
    "unit_mul",
    "unit_div",
    "unit_pow",
    "conversion_factor",
    "refuse_function_unit",
]

DIMENSIONLESS = u.dimensionless_unscaled


def refuse_function_unit(unit: object, argument: str) -> None:
    """Raise :class:`UnitError` if ``unit`` is an astropy *function* unit (``dex(K)``,
    ``dB(mW)``, ``ABmag``): its values are logarithms of the physical quantity, so no factor
    converts them, and arithmetic on them is not that of the quantity. (The plain ``dex``,
    ``dB`` and ``mag`` are ordinary units: they convert into each other by factors.)"""
    if isinstance(unit, FunctionUnitBase):
        raise UnitError(f"{argument}: [{unit}] is a logarithmic (function) unit, whose values are not "
                        "proportional to the quantity; ltpda_py neither stores nor converts such values: "
                        "convert them to a linear unit first (for a Quantity q: q.physical)")


@lru_cache(maxsize=4096)
def _parse_str(text: str) -> u.UnitBase:
    if text.strip() in ("", "1", "dimensionless"):
        return DIMENSIONLESS
    try:
        unit = u.Unit(text, parse_strict="raise")
    except ValueError as exc:
        raise UnitError(f"cannot parse unit {text!r}: {exc}") from None
    refuse_function_unit(unit, f"unit {text!r}")
    return unit


def parse_unit(value: str | u.UnitBase | None, argument: str = "units") -> u.UnitBase:
    """Return the astropy unit for ``value``.

    Parameters
    ----------
    value
        A unit string (``"K"``, ``"m s-2"``, ``"Hz(-1/2)"``), an astropy unit, or ``None``
        for dimensionless.
    argument
        Name of the argument being parsed, used in error messages.

    Raises
    ------
    UnitError
        If the value is not a unit.
    """
    if value is None:
        return DIMENSIONLESS
    if isinstance(value, u.UnitBase):
        return value
    refuse_function_unit(value, argument)
    if isinstance(value, str):
        try:
            return _parse_str(value)
        except UnitError as exc:
            raise UnitError(f"{argument}: {exc}") from None
    raise UnitError(f"{argument}: expected a unit string or astropy unit, got {type(value).__name__}")


@lru_cache(maxsize=4096)
def unit_str(unit: u.UnitBase) -> str:
    """Canonical string of a unit (astropy generic format; ``""`` when dimensionless), exact:
    it parses back to the same unit. astropy prints a scale to 6 digits (``3.14159 W`` for
    ``π W``), so a scale that does not survive that is written in full (``repr`` of the float:
    ``3.141592653589793 W``)."""
    if unit == DIMENSIONLESS:
        return ""
    text = unit.to_string()
    scale = getattr(unit, "scale", 1.0)
    if scale == 1.0 or _same_unit(_parse_str(text), unit):
        return text
    bare = u.CompositeUnit(1.0, unit.bases, unit.powers).to_string()
    return repr(float(scale)) if bare in ("", "dimensionless") else f"{float(scale)!r} {bare}"


def _same_unit(a: u.UnitBase, b: u.UnitBase) -> bool:
    """The same scale (exactly), bases and powers."""
    return (getattr(a, "scale", 1.0) == getattr(b, "scale", 1.0) and list(getattr(a, "bases", [a])) ==
            list(getattr(b, "bases", [b])) and list(getattr(a, "powers", [1])) == list(getattr(b, "powers", [1])))


@lru_cache(maxsize=4096)
def unit_mul(a: u.UnitBase, b: u.UnitBase) -> u.UnitBase:
    """Product of two units."""
    return _simplify(a * b)


@lru_cache(maxsize=4096)
def unit_div(a: u.UnitBase, b: u.UnitBase) -> u.UnitBase:
    """Quotient of two units."""
    return _simplify(a / b)


@lru_cache(maxsize=4096)
def unit_pow(a: u.UnitBase, p: Fraction | float | int) -> u.UnitBase:
    """``a`` to the power ``p``; floats with a small-denominator fraction stay exact."""
    if isinstance(p, float):
        frac = Fraction(p).limit_denominator(100)
        if float(frac) == p:
            p = frac
    return _simplify(a**p)


@lru_cache(maxsize=4096)
def conversion_factor(src: u.UnitBase, dst: u.UnitBase) -> float:
    """Factor converting values in ``src`` to values in ``dst``.

    Raises
    ------
    UnitError
        If the units are not convertible, or one is a logarithmic (function) unit.
    """
    refuse_function_unit(src, "units")
    refuse_function_unit(dst, "units")
    try:
        return float(src.to(dst))
    except u.UnitConversionError:
        raise UnitError(f"cannot convert [{unit_str(src) or '1'}] to [{unit_str(dst) or '1'}]") from None


def _simplify(unit: u.UnitBase) -> u.UnitBase:
    """Return a dimensionless result as the plain dimensionless unit."""
    if unit.physical_type == "dimensionless":
        scale = unit.decompose().scale
        if scale == 1.0:
            return DIMENSIONLESS
    return unit
