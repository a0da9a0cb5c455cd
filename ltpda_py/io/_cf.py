"""CF conventions of the files: UDUNITS-safe unit strings and CF time coordinates.

UDUNITS-2 (the unit library of netCDF tools, cf_units, CDO, NCO...) reads astropy's unit strings
wrongly in places: it has no rational powers, and astropy's ``Hz(1/2)`` is read as
``Hz * (1/2)``, so ``m / (Hz(1/2) s2)`` silently becomes ``0.5 m.s-1``... Its grammar
(UDUNITS-2 manual, "Unit syntax") allows only integer exponents. The ``units`` attribute is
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

The exact astropy string is stored beside it in ``ltpda_units``, which :func:`~ltpda_py.load`
prefers.
"""

from __future__ import annotations

from fractions import Fraction
from functools import lru_cache
from typing import Any

import astropy.units as u
import numpy as np

from ..core.epoch import canonical_epoch
from ..core.units import DIMENSIONLESS

__all__ = ["cf_units_string", "cf_time_attrs", "cf_epoch", "write_time_index", "TIME_CHUNK"]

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


def cf_epoch(epoch: str) -> str:
    """An ISO 8601 epoch as a CF/UDUNITS reference time (UTC, ``YYYY-MM-DD hh:mm:ss[.f]``),
    with every digit of the epoch down to the nanosecond (xarray decodes them exactly; a
    ``datetime`` would keep only microseconds)."""
    return canonical_epoch(epoch).removesuffix("Z").replace("T", " ")


def cf_time_attrs(fs: float, t0: float, epoch: str | None, n: int) -> tuple[np.ndarray, dict[str, Any]]:
    """The CF time coordinate of a series: sample index with ``scale_factor``/``add_offset``.

    Stored as the integer sample index ``k`` (it compresses to almost nothing) with
    ``scale_factor = 1 / fs`` and ``add_offset = t0``, so that a CF reader (xarray, netCDF
    tools) decodes ``t = t0 + k * (1 / fs)`` in s, with ``units = "seconds since <epoch>"`` when
    the series has an absolute epoch and ``units = "s"`` (relative time) when it has none.
    The index returned is the array itself below :data:`TIME_CHUNK` samples and a zero-stride
    stand-in of the right shape above (:func:`write_time_index` writes it from the length).
    """
    dtype = np.int32 if n < 2**31 else np.int64
    # a long index is written by write_time_index() from its length alone: no array is made
    index = np.arange(n, dtype=dtype) if n < TIME_CHUNK else np.broadcast_to(np.zeros((), dtype), (n,))
    attrs: dict[str, Any] = {
        "standard_name": "time", "long_name": "time", "axis": "T",
        "units": f"seconds since {cf_epoch(epoch)}" if epoch else "s",
        "scale_factor": np.float64(1.0 / fs), "add_offset": np.float64(t0),
        "comment": "t = t0 + k / fs; the series' exact fs and t0 are the group attributes",
    }
    if epoch:
        # the epoch is an ISO 8601 (proleptic Gregorian) instant; CF's "standard" calendar is
        # Julian before 1582-10-15, so an early epoch would be read about 10 days off
        attrs["calendar"] = "proleptic_gregorian"
    return index, attrs


#: Chunk length of the time coordinate (2**16 samples: the low two bytes of the index repeat
#: in every chunk, so every chunk's compressed stream shares one prefix).
TIME_CHUNK = 1 << 16


def write_time_index(dset: Any, n: int) -> None:
    """Fill an int32 dataset (chunks of :data:`TIME_CHUNK`, filters shuffle + deflate) with 0..n-1.

    Deflating 4 bytes per sample would cost more than writing the data itself, but the byte
    planes of a shuffled chunk of ``k = c * 2**16 + j`` are ``j & 255``, ``j >> 8`` (the same
    in every chunk) and two constant runs (``c & 255``, ``c >> 8``). Each chunk's zlib stream
    is assembled from pieces computed once: the deflate blocks of the common planes, ended by
    a full flush (byte-aligned, no reference to earlier bytes follows), the deflate blocks of
    a run of 2**16 equal bytes (also independent, full flush; one table entry per value), an empty
    final block and the stream's Adler-32, computed in closed form for the runs. The result
    is a standard shuffle + deflate chunk (any zlib inflates it; the tests check that it
    inflates to the shuffled index), written with HDF5's direct chunk write.
    """
    head, adler = _common_planes()
    for c in range((n + TIME_CHUNK - 1) // TIME_CHUNK):
        lo, hi = c & 0xFF, (c >> 8) & 0xFF
        check = _adler32_run(_adler32_run(adler, lo, TIME_CHUNK), hi, TIME_CHUNK)
        chunk = head + _run(lo) + _run(hi) + _FINAL_EMPTY_BLOCK + check.to_bytes(4, "big")
        dset.id.write_direct_chunk((c * TIME_CHUNK,), chunk)


# a final deflate block with fixed codes and no data: BFINAL = 1, BTYPE = 01, end-of-block
_FINAL_EMPTY_BLOCK = b"\x03\x00"
_ADLER_MOD = 65521


@lru_cache(maxsize=1)
def _common_planes() -> tuple[bytes, int]:
    """zlib header and deflate blocks of the planes every chunk shares, and their Adler-32."""
    import zlib

    j = np.arange(TIME_CHUNK, dtype=np.uint32)
    common = np.concatenate([(j & 0xFF).astype(np.uint8), (j >> 8).astype(np.uint8)]).tobytes()
    return b"\x78\x01" + _raw_deflate(common), zlib.adler32(common)


@lru_cache(maxsize=256)
def _run(value: int) -> bytes:
    """Deflate blocks of a run of TIME_CHUNK bytes equal to ``value`` (a constant table)."""
    return _raw_deflate(bytes([value]) * TIME_CHUNK)


def _raw_deflate(data: bytes) -> bytes:
    """Raw deflate blocks of ``data`` (level 1), none final, ending byte-aligned (full flush)."""
    import zlib

    z = zlib.compressobj(1, zlib.DEFLATED, -15)
    return z.compress(data) + z.flush(zlib.Z_FULL_FLUSH)


def _adler32_run(adler: int, value: int, count: int) -> int:
    """Adler-32 after ``count`` more bytes equal to ``value`` (RFC 1950), in closed form."""
    a, b = adler & 0xFFFF, adler >> 16
    b = (b + count * a + value * count * (count + 1) // 2) % _ADLER_MOD
    a = (a + count * value) % _ADLER_MOD
    return (b << 16) | a
