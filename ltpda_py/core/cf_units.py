"""CF/UDUNITS-2 spelling of astropy units (for files and for ``to_xarray``).

UDUNITS-2 (the unit library of netCDF tools, cf_units, CDO, NCO...) reads astropy's unit strings
wrongly in places: it has no rational powers, and astropy's ``Hz(1/2)`` is read as
``Hz * (1/2)``, so ``m / (Hz(1/2) s2)`` silently becomes ``0.5 m.s-1``. Its grammar
(UDUNITS-2 manual, "Unit syntax") allows only integer exponents. A ``units`` attribute is
therefore written by :func:`cf_units_string`:

* dimensionless is ``"1"``;
* each factor is a symbol from a list of units whose UDUNITS-2 symbol is the same as
  astropy's (SI units, their SI prefixes, ``min``, ``h``, ``d``, ``degree``...), followed by its
  integer exponent (``m s-2``); any other astropy unit is written through its exact SI
  decomposition (``1e-26 kg s-2`` for ``Jy``); an astropy base unit UDUNITS-2 has no name for
  (``ct``, which UDUNITS-2 would read as *carat*; ``mag``, ``bit``...) is written
  ``astropy:ct``, which UDUNITS-2 and pint refuse;
* a rational exponent is written ``Hz^(-1/2)``: UDUNITS-2 cannot express it and *refuses* the
  string (a parse error, never a wrong unit), while pint (and cf_xarray's CF registry) reads it
  exactly.

The exact astropy string goes beside it in ``ltpda_units`` (:func:`unit_attrs`), which
:func:`~ltpda_py.load` and ``from_xarray`` prefer. Here in ``core`` because ``to_xarray``
(``core/series.py``) writes these attributes too; ``io/_cf.py`` uses them for the files.
"""

from __future__ import annotations

from fractions import Fraction
from functools import lru_cache
from typing import Any

import astropy.units as u

from .units import DIMENSIONLESS, unit_str

__all__ = ["cf_units_string", "unit_attrs"]

# astropy unit -> UDUNITS-2 symbol (same meaning, checked against cf_units in tests/io/test_cf.py)
_SAFE: dict[u.UnitBase, str] = {
    u.m: "m", u.s: "s", u.g: "g", u.kg: "kg", u.K: "K", u.A: "A", u.mol: "mol", u.cd: "cd",
    u.rad: "rad", u.sr: "sr", u.Hz: "Hz", u.N: "N", u.Pa: "Pa", u.J: "J", u.W: "W", u.C: "C",
    u.V: "V", u.F: "F", u.Ohm: "ohm", u.S: "S", u.Wb: "Wb", u.T: "T", u.H: "H", u.lm: "lm",
    u.lx: "lx", u.Bq: "Bq", u.Gy: "Gy", u.Sv: "Sv", u.kat: "kat", u.min: "min", u.h: "h",
    u.d: "d", u.deg: "degree", u.arcmin: "arcminute", u.arcsec: "arcsecond", u.l: "L",
    u.bar: "bar", u.deg_C: "degC",
}
# units that take SI prefixes in both libraries (prefix symbols below)
_PREFIXABLE = frozenset({"m", "s", "g", "K", "A", "mol", "rad", "Hz", "N", "Pa", "J", "W", "C", "V", "F",
                         "ohm", "S", "Wb", "T", "H", "L", "bar"})
_PREFIXES = {"Y": 1e24, "Z": 1e21, "E": 1e18, "P": 1e15, "T": 1e12, "G": 1e9, "M": 1e6, "k": 1e3,
             "h": 1e2, "da": 1e1, "d": 1e-1, "c": 1e-2, "m": 1e-3, "u": 1e-6, "n": 1e-9, "p": 1e-12,
             "f": 1e-15, "a": 1e-18, "z": 1e-21, "y": 1e-24}


def _exponent(power: Any) -> Fraction:
    frac = Fraction(power).limit_denominator(1000)
    if float(frac) != float(power):
        raise ValueError(f"unit power {power!r} is not a small rational number")
    return frac


def _symbol(base: u.UnitBase) -> tuple[float, list[tuple[str, Fraction]]]:
    """(scale, [(UDUNITS symbol, exponent)]) of one astropy base unit."""
    if base in _SAFE:
        return 1.0, [(_SAFE[base], Fraction(1))]
    if isinstance(base, u.PrefixUnit):
        rep = base.represents
        if len(rep.bases) == 1 and rep.powers[0] == 1 and rep.bases[0] in _SAFE:
            sym = _SAFE[rep.bases[0]]
            prefix = base.name[: len(base.name) - len(rep.bases[0].name)]
            if sym in _PREFIXABLE and _PREFIXES.get(prefix) == rep.scale:
                return 1.0, [(prefix + sym, Fraction(1))]
    dec = base.decompose()
    return float(dec.scale), [(_SAFE.get(b, f"astropy:{b.name}"), _exponent(p)) for b, p in zip(dec.bases, dec.powers)]


@lru_cache(maxsize=4096)
def cf_units_string(unit: u.UnitBase) -> str:
    """The CF/UDUNITS-2 spelling of an astropy unit (see the module docstring)."""
    if unit == DIMENSIONLESS:
        return "1"
    scale = float(getattr(unit, "scale", 1.0))
    bases = getattr(unit, "bases", [unit])
    powers = getattr(unit, "powers", [1])
    factors: dict[str, Fraction] = {}
    for base, power in zip(bases, powers):
        p = _exponent(power)
        s, syms = _symbol(base)
        scale *= s ** float(p)
        for sym, q in syms:
            factors[sym] = factors.get(sym, Fraction(0)) + p * q
    parts = []
    for sym, p in factors.items():
        if p == 0:
            continue
        if p.denominator == 1:
            parts.append(sym if p == 1 else f"{sym}{p.numerator}")
        else:
            parts.append(f"{sym}^({p.numerator}/{p.denominator})")
    text = " ".join(parts) or "1"
    if scale != 1.0:
        text = f"{scale!r} {text}" if parts else repr(scale)
    return text


def unit_attrs(unit: u.UnitBase) -> dict[str, str]:
    """``{"units": <CF spelling>, "ltpda_units": <astropy's exact string>}`` of ``unit``."""
    return {"units": cf_units_string(unit), "ltpda_units": unit_str(unit)}
