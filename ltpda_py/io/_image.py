"""The file image of a save (format 3): HDF5 metadata in memory, large arrays written in place.

:func:`ltpda_py.io.save` lets HDF5 write into a :class:`SparseImage`, a file object that keeps
what HDF5 writes (metadata, small arrays, the compressed time coordinate: kilobytes) and
nothing else. Each large array (:data:`RAW_MIN` bytes or more) is a contiguous dataset whose
space HDF5 allocates without writing it (allocation early, fill never); its bytes go from the
numpy array straight to the file (while their checksums are computed), so a save copies the
data once, as a plain HDF5 write does, and never holds a second image of them in memory;
:func:`segments` gives the bytes around them.

The user block (the first :func:`userblock_size` bytes, which HDF5 and every netCDF reader
skip) vouches for the file before HDF5 parses it::

    ltpda_py userblock 2
    crc32 <8 hex> <length of the file after the user block> <user block size>
    raw <k>
    <offset> <length>        (k lines: the byte ranges of the large arrays)

The CRC-32 covers everything except those ranges (and the first two lines): the user block
from ``raw`` on and every byte HDF5 parses. The ranges themselves are covered by the arrays'
storage checksums (:mod:`._checksum`), which the loader checks after reading them, so no byte
is checked twice and a flipped byte in a large array is reported with the object's name.
"""

from __future__ import annotations

import bisect
import io
import zlib
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["SparseImage", "RAW_MIN", "userblock_size", "segments", "verify_userblock2", "MAGIC2"]

#: Arrays of at least this many bytes are written in place (listed in the user block).
RAW_MIN = 1 << 20
MAGIC2 = b"ltpda_py userblock 2\n"
_CRC_LINE = 48  # "crc32 <8 hex> <length> <user block size>\n", padded


class SparseImage(io.RawIOBase):
    """A writable, seekable file object that keeps only the pieces written to it.

    HDF5 (through h5py's file-object driver) writes metadata at scattered offsets and, for
    the large arrays, only allocates their space; reading back an unwritten byte gives zero.
    """

    #: page size of the read index: reads cost O(bytes read / page), not O(pieces written)
    PAGE = 4096

    def __init__(self) -> None:
        super().__init__()
        self._pos = 0
        self.size = 0
        self.pieces: list[tuple[int, bytes]] = []  # in write order: what segments() lays out
        self._pages: dict[int, bytearray] = {}  # the same bytes by page, for reads

    def readable(self) -> bool:
        return True

    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def seek(self, offset: int, whence: int = 0) -> int:
        base = (0, self._pos, self.size)[whence]
        self._pos = base + offset
        return self._pos

    def tell(self) -> int:
        return self._pos

    def write(self, data: Any) -> int:
        chunk = bytes(data)
        self.pieces.append((self._pos, chunk))
        page, pos, done = self.PAGE, self._pos, 0
        while done < len(chunk):  # later writes overwrite earlier ones, as in a file
            k, off = divmod(pos + done, page)
            take = min(page - off, len(chunk) - done)
            buf = self._pages.get(k)
            if buf is None:
                buf = self._pages[k] = bytearray(page)
            buf[off : off + take] = chunk[done : done + take]
            done += take
        self._pos += len(chunk)
        if chunk:  # as a file: an empty write past the end does not extend it
            self.size = max(self.size, self._pos)
        return len(chunk)

    def readinto(self, buffer: Any) -> int:
        view = memoryview(buffer).cast("B")
        n = max(0, min(view.nbytes, self.size - self._pos))
        page, done = self.PAGE, 0
        while done < n:  # unwritten bytes read as zero
            k, off = divmod(self._pos + done, page)
            take = min(page - off, n - done)
            buf = self._pages.get(k)
            view[done : done + take] = buf[off : off + take] if buf is not None else bytes(take)
            done += take
        self._pos += n
        return n

    def truncate(self, size: int | None = None) -> int:
        self.size = self._pos if size is None else int(size)
        self.pieces = [(s, c[: max(0, self.size - s)]) for s, c in self.pieces if s < self.size]
        page = self.PAGE
        last, cut = divmod(self.size, page)
        self._pages = {k: b for k, b in self._pages.items() if k <= last}
        if last in self._pages:
            self._pages[last][cut:] = bytes(page - cut)
        return self.size

    def flush(self) -> None:
        pass


def userblock_size(n_raw: int) -> int:
    """The smallest HDF5 user block (a power of two, at least 512) for ``n_raw`` ranges."""
    need = len(MAGIC2) + _CRC_LINE + 24 + n_raw * 42
    size = 512
    while size < need:
        size *= 2
    return size


def segments(image: SparseImage, raws: Sequence[tuple[int, np.ndarray]], ub: int) -> list[tuple[int, bytearray]]:
    """The rest of the file around the large arrays: ``(offset, bytes)`` of each gap between them.

    ``raws`` are ``(offset, array)`` of the large arrays as HDF5 allocated them (the caller
    writes their bytes); the first gap starts with the user block, filled in here. Raises
    ValueError if HDF5 wrote into an array's range or ranges overlap (never seen; the caller
    treats it as an internal error).
    """
    raws = sorted(raws, key=lambda r: r[0])
    bounds = [(off, off + arr.nbytes) for off, arr in raws]
    starts = [0, *[b for _, b in bounds]]
    ends = [*[a for a, _ in bounds], image.size]
    if any(e < s for s, e in zip(starts, ends)) or (bounds and bounds[0][0] < ub):
        raise ValueError("large arrays overlap or lie outside the file")
    gaps = [bytearray(e - s) for s, e in zip(starts, ends)]
    for start, chunk in image.pieces:
        i = bisect.bisect_right(starts, start) - 1
        if start + len(chunk) > ends[i]:
            raise ValueError(f"HDF5 wrote bytes {start}..{start + len(chunk)} inside a large array's range")
        gaps[i][start - starts[i] : start - starts[i] + len(chunk)] = chunk
    head = _userblock_text(bounds, ub)
    crc = zlib.crc32(head[len(MAGIC2) + _CRC_LINE :])
    crc = zlib.crc32(memoryview(gaps[0])[ub:], crc)
    for gap in gaps[1:]:
        crc = zlib.crc32(gap, crc)
    line = f"crc32 {crc:08x} {image.size - ub} {ub}".encode().ljust(_CRC_LINE - 1) + b"\n"
    gaps[0][:ub] = head[: len(MAGIC2)] + line + head[len(MAGIC2) + _CRC_LINE :]
    return list(zip(starts, gaps))


def _userblock_text(bounds: list[tuple[int, int]], ub: int) -> bytes:
    body = f"raw {len(bounds)}\n" + "".join(f"{a} {b - a}\n" for a, b in bounds)
    text = MAGIC2 + bytes(_CRC_LINE) + body.encode()
    if len(text) > ub:  # pragma: no cover - userblock_size() sized it
        raise ValueError("user block too small")
    return text + bytes(ub - len(text))


def verify_userblock2(fh: Any, head: bytes, file_size: int) -> bool:
    """Check a format-3 user block (``fh`` open for reading, ``head`` its first 512 bytes).

    True if the CRC-32 of the user block's range list and of every byte outside the listed
    ranges matches and the file has the recorded length; False otherwise (any parse failure
    included).
    """
    try:
        line = head[len(MAGIC2) : len(MAGIC2) + _CRC_LINE].decode("ascii").split()
        if len(line) != 4 or line[0] != "crc32":
            return False
        crc, length, ub = int(line[1], 16), int(line[2]), int(line[3])
        if ub < 512 or ub & (ub - 1) or ub > 1 << 24 or ub + length != file_size:
            return False
        fh.seek(0)
        block = fh.read(ub)
        body = block[len(MAGIC2) + _CRC_LINE :]
        lines = body.split(b"\n")
        count = int(lines[0].split(b" ")[1]) if lines[0].startswith(b"raw ") else -1
        if count < 0 or count > len(lines) - 1:
            return False
        ranges = [tuple(int(v) for v in lines[1 + i].split(b" ")) for i in range(count)]
    except (ValueError, IndexError, UnicodeError):
        return False
    pos, now = ub, zlib.crc32(body)
    for item in ranges:
        if len(item) != 2 or item[0] < pos or item[1] < 0 or item[0] + item[1] > file_size:
            return False
        now = _crc_span(fh, pos, item[0], now)
        pos = item[0] + item[1]
    now = _crc_span(fh, pos, file_size, now)
    return now == crc


def _crc_span(fh: Any, start: int, end: int, crc: int) -> int:
    fh.seek(start)
    left = end - start
    while left > 0:
        chunk = fh.read(min(left, 1 << 24))
        if not chunk:
            return crc ^ 1  # shorter than recorded: cannot match
        crc = zlib.crc32(chunk, crc)
        left -= len(chunk)
    return crc
