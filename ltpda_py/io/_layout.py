"""Shared layout rules of the file format: versions, group names, object hashes."""

from __future__ import annotations

import hashlib
import re
from typing import Any

from ..core.canonical import dumps

__all__ = ["FORMAT_VERSION", "READABLE_FORMATS", "ROOT", "MAX_DEPTH", "group_name", "legacy_group_name",
           "object_hash", "HASHED_ATTRS", "USERBLOCK", "userblock", "verify_userblock"]

#: Format written. 3: storage checksums (BLAKE3) of every stored array in ``data_checksums`` /
#: blob ``checksum`` attributes, contiguous arrays without fletcher32, user block 2 (CRC-32 of
#: everything but the large arrays' bytes). 2: CF unit spelling in ``units`` and astropy's in
#: ``ltpda_units``, CF time coordinate, injective group names, member hashes of collections.
FORMAT_VERSION = "3"
#: Formats read. 1: astropy unit strings in ``units``, group names with only "/" escaped.
READABLE_FORMATS = ("1", "2", "3")
ROOT = "data"
#: Deepest nesting of collections a file may have.
MAX_DEPTH = 64
BLOB_RE = re.compile(r'"\$blob":"([0-9a-f]+)"')
BLOB_VAR_RE = re.compile(r"^b[0-9a-f]{40}(_real|_imag)?$")


def group_name(name: str) -> str:
    """The HDF5 group name of a member name: injective percent-encoding.

    ``%`` becomes ``%25`` and ``/`` becomes ``%2F``, so ``a/b`` and ``a%2Fb`` get different
    groups; the names ``.`` and ``..`` (which HDF5 cannot hold) become ``%2E`` and ``%2E%2E``.
    """
    text = name.replace("%", "%25").replace("/", "%2F")
    return text.replace(".", "%2E") if text in (".", "..") else text


def legacy_group_name(name: str) -> str:  # format 1
    return name.replace("/", "%2F")


HASHED_ATTRS = ("ltpda_type", "name", "description", "units", "ltpda_units", "meta", "data_hashes", "dtypes",
                "complex_vars", "history_node", "history_selector", "members", "member_hashes")


def object_hash(attrs: dict[str, Any]) -> str:
    """Hash of everything that defines an object besides its arrays (whose hashes it includes)."""
    text = dumps({k: str(attrs[k]) for k in HASHED_ATTRS if k in attrs})
    return hashlib.sha256(text.encode()).hexdigest()[:40]




# ------------------------------------------------------------------------------------------
# user block: a whole-file checksum ahead of the HDF5 data
# ------------------------------------------------------------------------------------------
#: Size of the HDF5 user block that opens every format-2 file. HDF5 (and so h5py, netCDF-C,
#: xarray) skips it and finds the superblock at offset 512.
USERBLOCK = 512
_UB_MAGIC = b"ltpda_py userblock 1\n"


def userblock(image: memoryview) -> bytes:
    """The user block for a file image: magic, CRC-32 and length of the bytes after it.

    CRC-32 detects random corruption (bit rot, truncation, a torn copy) before the HDF5
    library parses the file; it is not a security hash (the content hashes are).
    """
    import zlib

    body = image[USERBLOCK:]
    text = _UB_MAGIC + f"crc32 {zlib.crc32(body):08x} {body.nbytes}\n".encode()
    return text + bytes(USERBLOCK - len(text))


def verify_userblock(path: Any) -> bool | None:
    """True if the file's checksum matches, False if it does not, None if it has no user block.

    Format 3 files have user block 2 (:func:`._image.verify_userblock2`), format 2 files
    user block 1: the CRC-32 and length of everything after it.
    """
    import os
    import zlib

    from ._image import MAGIC2, verify_userblock2

    with open(path, "rb") as fh:
        head = fh.read(USERBLOCK)
        if head.startswith(MAGIC2):
            return verify_userblock2(fh, head, os.fstat(fh.fileno()).st_size)
        if not head.startswith(_UB_MAGIC):
            return None
        try:
            _, crc_text, length_text = head[len(_UB_MAGIC):].split(b"\n", 1)[0].split(b" ")
            crc, length = int(crc_text, 16), int(length_text)
        except ValueError:
            return False
        crc_now, size = 0, 0
        while chunk := fh.read(1 << 24):
            crc_now = zlib.crc32(chunk, crc_now)
            size += len(chunk)
    return crc_now == crc and size == length
