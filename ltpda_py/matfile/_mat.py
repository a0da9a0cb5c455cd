"""Reading a MAT-file into decoded MCOS objects, and small accessors on what mat-io returns.

1. The file is read once into memory and hashed (SHA-256 of its bytes); every later step works
   on those bytes, so the hash describes exactly what was decoded.
2. The 128-byte header is checked before any decoding: a v7.3 file (HDF5) is refused, a file
   without the ``MATLAB 5.0 MAT-file`` text is refused as not a MAT-file LTPDA writes.
3. mat-io (:func:`matio.load_from_mat`) decodes the variables, MATLAB class objects (MCOS)
   included, into plain data: :class:`matio.utils.MatlabOpaque` (class name + property dict),
   numpy arrays, object arrays for cells. Nothing in a MAT-file is executed: function handles
   and MuPAD strings stay data, and this package never evaluates them.
4. Decoded files up to 32 MiB are cached by hash (eight entries), so fitting loops that rebuild
   a model from the same file do not decode it again.

mat-io's own exceptions (truncated or corrupt data) become :class:`FileFormatError` naming
the file.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import warnings
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import FileFormatError

__all__ = ["MatFile", "read_matfile", "file_sha256", "opaque", "objects", "text", "number", "is_empty",
           "props", "classname"]

_CACHE: OrderedDict[str, dict[str, Any]] = OrderedDict()
_CACHE_SIZE = 8
_CACHE_MAX_BYTES = 32 << 20  # larger files are decoded each time, not kept in memory


class MatFile:
    """A decoded MAT-file: its path, SHA-256 and variables (name -> decoded value)."""

    __slots__ = ("path", "sha256", "variables")

    def __init__(self, path: str, sha256: str, variables: dict[str, Any]) -> None:
        self.path = path
        self.sha256 = sha256
        self.variables = variables


def file_sha256(path: str | os.PathLike[str]) -> str:
    """SHA-256 (64 hex digits) of the bytes of ``path``."""
    return hashlib.sha256(_read_bytes(str(path))).hexdigest()


def _read_bytes(path: str) -> bytes:
    try:
        with open(path, "rb") as fh:
            return fh.read()
    except FileNotFoundError:
        raise FileFormatError(f"{path}: no such file") from None
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot be read ({exc})") from None


def _check_header(data: bytes, path: str) -> None:
    hdf5 = b"\x89HDF\r\n\x1a\n"
    if data[:8] == hdf5 or data[512:520] == hdf5 or b"MATLAB 7.3 MAT-file" in data[:128]:
        raise FileFormatError(
            f"{path}: a MATLAB v7.3 (HDF5) MAT-file; reading LTPDA objects from v7.3 files is not supported "
            "(no LTPDA-written v7.3 file was available to validate it). Re-save it in MATLAB with "
            "save(filename, 'objs', '-v7')")
    if len(data) < 128:
        raise FileFormatError(f"{path}: {len(data)} bytes, too short for a MAT-file header (128 bytes); truncated?")
    if not data[:116].startswith(b"MATLAB 5.0 MAT-file"):
        raise FileFormatError(f"{path}: not a MATLAB v5/v7 MAT-file (header does not start with "
                              "'MATLAB 5.0 MAT-file'); LTPDA writes v5/v7 MAT-files")


def read_matfile(path: str | os.PathLike[str], expect_sha256: str | None = None) -> MatFile:
    """Read, hash and decode a MAT-file.

    Parameters
    ----------
    path
        The MAT-file.
    expect_sha256
        If given, the file's SHA-256 must equal it (the file is the one imported before).

    Raises
    ------
    FileFormatError
        Missing, truncated, corrupt or v7.3 files; a hash that differs from ``expect_sha256``.
    """
    path = str(path)
    data = _read_bytes(path)
    sha = hashlib.sha256(data).hexdigest()
    if expect_sha256 is not None and sha != expect_sha256:
        raise FileFormatError(
            f"{path}: the file changed since it was imported (SHA-256 {sha[:16]}..., recorded "
            f"{expect_sha256[:16]}...); replay needs the original file")
    cached = _CACHE.get(sha)
    if cached is None:
        _check_header(data, path)
        cached = _decode(data, path)
        if len(data) <= _CACHE_MAX_BYTES:
            _CACHE[sha] = cached
            while len(_CACHE) > _CACHE_SIZE:
                _CACHE.popitem(last=False)
    else:
        _CACHE.move_to_end(sha)
    return MatFile(path, sha, cached)


def _decode(data: bytes, path: str) -> dict[str, Any]:
    try:
        import matio
    except ImportError:  # pragma: no cover - the extra is installed in CI
        raise ImportError("reading LTPDA MAT-files needs the optional 'ltpda' extra: pip install 'ltpda_py[ltpda]' "
                          "(mat-io)") from None
    # mat-io reads from a path: decode a private copy of exactly the bytes that were hashed
    fd, tmp = tempfile.mkstemp(suffix=".mat")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        out = _deep_call(matio.load_from_mat, tmp)
    except Exception as exc:
        raise FileFormatError(f"{path}: cannot be decoded as a MAT-file ({type(exc).__name__}: {exc}); "
                              "truncated or corrupt?") from None
    finally:
        Path(tmp).unlink(missing_ok=True)
    return {k: v for k, v in out.items() if not k.startswith("__")}


#: Recursion limit and thread stack (bytes) of the decode: mat-io recurses once per level of
#: nested objects, and an LTPDA history of a few hundred steps nests that deep (the default
#: limit of 1000 frames failed at about 200 steps); the stack is virtual memory, touched only
#: as deep as the file goes.
_DECODE_RECURSION = 200_000
_DECODE_STACK = 1 << 30


def _deep_call(func: Any, *args: Any) -> Any:
    """``func(*args)`` with warnings as errors, in a thread with a large stack and a high
    recursion limit (restored afterwards); its exception is re-raised here."""
    import sys
    import threading

    result: dict[str, Any] = {}

    def run() -> None:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                result["value"] = func(*args)
        except BaseException as exc:  # re-raised in the caller's thread
            result["error"] = exc

    old_limit, old_stack = sys.getrecursionlimit(), threading.stack_size()
    sys.setrecursionlimit(max(old_limit, _DECODE_RECURSION))
    try:
        threading.stack_size(_DECODE_STACK)
        try:
            worker = threading.Thread(target=run, name="ltpda-matfile-decode")
        finally:
            threading.stack_size(old_stack)
        worker.start()
        worker.join()
    finally:
        sys.setrecursionlimit(old_limit)
    if "error" in result:
        raise result["error"]
    return result["value"]


# --------------------------------------------------------------------------- accessors
def opaque(value: Any) -> bool:
    """True for a decoded MATLAB class object."""
    from matio.utils import MatlabOpaque

    return isinstance(value, MatlabOpaque)


def classname(value: Any) -> str | None:
    """MATLAB class name of a decoded object (or object array), else None."""
    return getattr(value, "classname", None)


def props(value: Any) -> dict[str, Any]:
    """Property dict of a decoded object."""
    p = getattr(value, "properties", None)
    return p if isinstance(p, dict) else {}


def objects(value: Any) -> list[Any]:
    """A decoded object or object array as a list of objects (MATLAB column-major order)."""
    from matio.utils import MatlabOpaque, MatlabOpaqueArray

    if isinstance(value, MatlabOpaque):
        return [value]
    if isinstance(value, MatlabOpaqueArray) or (isinstance(value, np.ndarray) and value.dtype == object):
        out: list[Any] = []
        for item in np.asarray(value, dtype=object).ravel(order="F"):
            out.extend(objects(item))
        return out
    return []


def is_empty(value: Any) -> bool:
    """True for MATLAB ``[]``, ``''`` or ``{}``."""
    if value is None:
        return True
    if isinstance(value, np.ndarray):
        return value.size == 0
    return False


def text(value: Any) -> str:
    """A MATLAB char array as str (``''`` when empty)."""
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    arr = np.asarray(value)
    if arr.size == 0:
        return ""
    if arr.dtype.kind == "U":
        return "\n".join(str(x) for x in arr.ravel())  # one string per row of a char matrix
    if arr.dtype == object and arr.size == 1:
        return text(arr.ravel()[0])
    raise TypeError(f"expected a MATLAB char array, got {arr.dtype} of shape {arr.shape}")


def texts(value: Any) -> list[str]:
    """A MATLAB cell array of strings (or one string) as a list of str."""
    if value is None:
        return []
    arr = np.asarray(value, dtype=object) if not isinstance(value, str) else np.array([value], dtype=object)
    if arr.dtype != object:
        return [text(value)] if np.asarray(value).size else []
    return [text(x) for x in arr.ravel(order="F")]


def number(value: Any) -> float | None:
    """A MATLAB numeric scalar as float (None when empty)."""
    arr = np.asarray(value)
    if arr.size == 0:
        return None
    if arr.size != 1 or arr.dtype.kind not in "biuf":
        raise TypeError(f"expected a numeric scalar, got {arr.dtype} of shape {arr.shape}")
    return float(arr.ravel()[0])
