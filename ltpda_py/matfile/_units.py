"""LTPDA ``unit`` objects to astropy units, exactly or not at all.

An LTPDA ``unit`` holds three parallel arrays: ``strs`` (base unit names from LTPDA's
``unit.supportedUnits``), ``exps`` (their exponents, possibly fractional) and ``vals`` (their
SI prefixes). The conversion

1. maps each base name through :data:`BASE_UNITS` to the astropy unit with the same definition;
   a name without an exact astropy twin (``arb``, ``Index``, ``sccm``, LTPDA's ambiguous ``e``)
   is refused, never dropped;
2. reads the prefix: LTPDA 2.x stored the multiplier as a double (``1``, ``1e-3``), LTPDA 3.x an
   ``int8`` power of ten; either must be one of the SI prefixes (yocto ... yotta, with centi,
   deci, deca and hecto);
3. turns a floating exponent into a :class:`~fractions.Fraction` only when that fraction is
   *exactly* the stored double (``-0.5`` -> ``-1/2``), so ``Hz^-1/2`` stays exact;
4. multiplies the factors and checks that the result survives the project's canonical string
   round trip (so it saves and loads unchanged).

An empty unit (no ``strs``) is dimensionless.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import astropy.units as u
import numpy as np

from ..core.errors import UnitError
from ..core.units import DIMENSIONLESS, parse_unit, unit_str

__all__ = ["BASE_UNITS", "PREFIXES", "ltpda_unit"]

#: LTPDA base unit name -> astropy unit name (same physical definition).
BASE_UNITS: dict[str, str] = {
    "m": "m", "kg": "kg", "s": "s", "A": "A", "K": "K", "mol": "mol", "cd": "cd",
    "rad": "rad", "deg": "deg", "sr": "sr", "Hz": "Hz", "N": "N", "Pa": "Pa", "J": "J", "W": "W",
    "C": "C", "V": "V", "F": "F", "Ohm": "Ohm", "S": "S", "Wb": "Wb", "T": "T", "H": "H",
    "degC": "deg_C", "Bq": "Bq", "eV": "eV", "amu": "u", "bar": "bar", "l": "l", "L": "l",
    "ly": "lyr", "au": "AU", "AU": "AU", "pc": "pc", "min": "min", "h": "h", "d": "d", "D": "d",
    "Count": "ct", "cycles": "cycle", "g": "g",
}

#: SI prefix power of ten -> astropy prefix.
PREFIXES: dict[int, str] = {
    -24: "y", -21: "z", -18: "a", -15: "f", -12: "p", -9: "n", -6: "u", -3: "m", -2: "c", -1: "d",
    0: "", 1: "da", 2: "h", 3: "k", 6: "M", 9: "G", 12: "T", 15: "P", 18: "E", 21: "Z", 24: "Y",
}

_REFUSED = {
    "arb": "arbitrary units have no physical definition",
    "Index": "an index is not a physical unit",
    "sccm": "standard cubic centimetres per minute has no exact astropy unit",
    "e": "LTPDA's 'e' is ambiguous (elementary charge or Euler's number)",
}


def _strings(strs: Any) -> list[str]:
    if isinstance(strs, str):
        return [strs] if strs else []
    arr = np.asarray(strs, dtype=object).ravel(order="F")
    out = []
    for item in arr:
        text = item if isinstance(item, str) else "".join(np.asarray(item).ravel().tolist())
        out.append(str(text))
    return out


def _prefix_power(val: Any, where: str) -> int:
    if isinstance(val, (np.integer, int)) and not isinstance(val, bool):
        power = int(val)  # LTPDA 3.x: int8 power of ten
    else:
        mult = float(val)  # LTPDA 2.x: the multiplier itself
        if not (np.isfinite(mult) and mult > 0):
            raise UnitError(f"{where}: prefix multiplier {mult!r} is not a positive number")
        power = round(np.log10(mult))
        if 10.0**power != mult and float(f"1e{power}") != mult:
            raise UnitError(f"{where}: prefix multiplier {mult!r} is not a power of ten")
    if power not in PREFIXES:
        raise UnitError(f"{where}: 1e{power} is not an SI prefix")
    return power


def _exponent(value: float, where: str) -> Fraction | int:
    if not np.isfinite(value):
        raise UnitError(f"{where}: exponent {value!r} is not finite")
    frac = Fraction(value).limit_denominator(1000)
    if float(frac) != value:
        raise UnitError(f"{where}: exponent {value!r} is not an exact small fraction")
    return int(frac) if frac.denominator == 1 else frac


def ltpda_unit(props: dict[str, Any] | None, where: str = "unit") -> u.UnitBase:
    """The astropy unit equal to an LTPDA ``unit`` (its decoded properties).

    Parameters
    ----------
    props
        ``{"strs": ..., "exps": ..., "vals": ...}`` as decoded from the MAT-file, or None
        (dimensionless).
    where
        What is being converted, for error messages (file, object and field).

    Raises
    ------
    UnitError
        A base unit, prefix or exponent without an exact astropy equivalent.
    """
    if props is None:
        return DIMENSIONLESS
    strs = _strings(props.get("strs", []))
    exps = np.asarray(props.get("exps", []), dtype=np.float64).ravel(order="F")
    vals_raw = np.asarray(props.get("vals", [])).ravel(order="F")
    if not strs:
        return DIMENSIONLESS
    if len(exps) != len(strs) or len(vals_raw) != len(strs):
        raise UnitError(f"{where}: unit has {len(strs)} names but {len(exps)} exponents and "
                        f"{len(vals_raw)} prefixes")
    result: u.UnitBase = DIMENSIONLESS
    for name, exp, val in zip(strs, exps, vals_raw):
        if name == "":
            continue
        if name in _REFUSED:
            raise UnitError(f"{where}: LTPDA unit {name!r} is refused ({_REFUSED[name]})")
        base = BASE_UNITS.get(name)
        if base is None:
            raise UnitError(f"{where}: LTPDA unit {name!r} is not known (known: {', '.join(sorted(BASE_UNITS))})")
        power = _prefix_power(val.item() if hasattr(val, "item") else val, f"{where} [{name}]")
        factor = _prefixed(PREFIXES[power], base, power, f"{where} [{name}]")
        result = result * factor ** _exponent(float(exp), f"{where} [{name}]")
    if result == DIMENSIONLESS:
        return DIMENSIONLESS
    text = unit_str(result)
    if parse_unit(text) != result:
        raise UnitError(f"{where}: unit {text!r} does not survive a string round trip")
    return result


def _prefixed(prefix: str, base: str, power: int, where: str) -> u.UnitBase:
    if not prefix:
        return u.Unit(base)
    try:
        unit = u.Unit(prefix + base, parse_strict="raise")
    except ValueError:
        unit = None
    ref = u.Unit(base)
    if unit is None or unit.decompose().scale != (u.Unit(f"1e{power}") * ref).decompose().scale:
        raise UnitError(f"{where}: astropy has no unit {prefix + base!r} equal to 1e{power} {base}")
    return unit
