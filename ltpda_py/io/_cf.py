"""CF conventions of the files: UDUNITS-safe unit strings and CF time coordinates.

The unit spelling (:func:`cf_units_string`, why UDUNITS-2 needs it) is
:mod:`ltpda_py.core.cf_units`, shared with ``to_xarray``; the exact astropy string is stored
beside it in ``ltpda_units``, which :func:`~ltpda_py.load` prefers. The time coordinate is
below.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from ..core.cf_units import cf_units_string
from ..core.epoch import canonical_epoch

__all__ = ["cf_units_string", "cf_time_attrs", "cf_epoch", "write_time_index", "TIME_CHUNK"]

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
