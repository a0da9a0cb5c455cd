"""Canonical, hashable encoding of operation parameters.

Parameters are encoded into a JSON-compatible structure whose serialisation is stable across
processes and machines: floats keep their exact value (Python's ``repr`` round-trips), non-finite
floats, complex numbers, units and fractions get tagged objects, arrays become
content-addressed blobs, and analysis objects become references to the node inputs.

Tagged objects are dicts with exactly one key that starts with ``$``:

``{"$in": k}``       k-th input of the node (an analysis object)
``{"$blob": id}``    a literal array stored by content hash
``{"$float": "nan"}``, ``{"$complex": [re, im]}``, ``{"$unit": "K"}``,
``{"$float": "nan:fff8000000000000"}`` (a NaN other than ``float('nan')``: its 64 bits),
``{"$fraction": [n, d]}``, ``{"$tuple": [...]}``
"""

from __future__ import annotations

import hashlib
import json
import json.encoder as _json_encoder
import math
import operator
import re
import struct
from collections.abc import Callable, Mapping
from fractions import Fraction
from typing import Any

import astropy.units as u
import numpy as np

from .buffers import is_locked, locked_copy
from .errors import HistoryError, ShapeError, UnitError
from .exact import exact_scalar, is_extended, to_float64
from .units import unit_str

__all__ = ["ArgumentLayout", "Encoder", "blob_id", "dumps", "decode", "freeze_array"]

_ID_LEN = 40


_JSON = json.JSONEncoder(sort_keys=True, separators=(",", ":"), allow_nan=False)
#: The C encoder that ``_JSON.encode`` builds on every call, built once (same output; it skips
#: only the circular-reference bookkeeping, and canonical structures are trees).
_C_ENCODE = None if _json_encoder.c_make_encoder is None else _json_encoder.c_make_encoder(
    None, _JSON.default, _json_encoder.encode_basestring_ascii, None, ":", ",", True, False, False)


def dumps(obj: Any) -> str:
    """Serialise a canonical structure to its canonical JSON text."""
    if _C_ENCODE is None or type(obj) is str:  # pragma: no cover - CPython always has the C encoder
        return _JSON.encode(obj)
    try:
        return "".join(_C_ENCODE(obj, 0))
    except RecursionError:  # a circular structure: the checked encoder names the problem
        return _JSON.encode(obj)


def freeze_array(arr: np.ndarray) -> np.ndarray:
    """Return a C-contiguous copy of ``arr`` that nobody can write (an immutable buffer)."""
    return locked_copy(arr)


_TREE_CHUNK = 1 << 22  # 4 MiB: arrays larger than two chunks are hashed as a tree, in parallel
_HASH_CACHE: dict[int, tuple[Any, str]] = {}


def _digest(view: memoryview) -> bytes:
    return hashlib.sha256(view).digest()


def blob_id(arr: np.ndarray) -> str:
    """Content id of an array (40 hex digits): SHA-256 over dtype, shape and bytes.

    Arrays above 8 MiB are hashed as a two-level tree (SHA-256 of the SHA-256 digests of
    4 MiB chunks), computed on two threads; the id is still a pure function of the content.
    Ids of read-only arrays are cached (analysis-object arrays are read-only).
    """
    key = id(arr)
    hit = _HASH_CACHE.get(key)
    if hit is not None and hit[0]() is arr:
        return hit[1]
    data = arr if arr.flags.c_contiguous else np.ascontiguousarray(arr)
    raw = memoryview(data).cast("B") if data.size else memoryview(b"")
    h = hashlib.sha256()
    h.update(f"{arr.dtype.str}|{arr.shape}|".encode())
    if raw.nbytes > 2 * _TREE_CHUNK:
        from concurrent.futures import ThreadPoolExecutor

        chunks = [raw[i : i + _TREE_CHUNK] for i in range(0, raw.nbytes, _TREE_CHUNK)]
        with ThreadPoolExecutor(max_workers=2) as pool:
            for digest in pool.map(_digest, chunks):
                h.update(digest)
    else:
        h.update(raw)
    out = h.hexdigest()[:_ID_LEN]
    if not arr.flags.writeable:
        import weakref

        try:
            ref = weakref.ref(arr, lambda _r, k=key: _HASH_CACHE.pop(k, None))
        except TypeError:  # pragma: no cover - arrays support weakrefs
            return out
        _HASH_CACHE[key] = (ref, out)
    return out


#: The bits of ``float('nan')`` (the NaN written ``"nan"``; any other NaN is written with its bits).
_NAN_BITS = struct.pack(">d", float("nan")).hex()


def _float(x: float) -> Any:
    if math.isfinite(x):
        return x
    if math.isnan(x):
        bits = struct.pack(">d", x).hex()
        return {"$float": "nan" if bits == _NAN_BITS else f"nan:{bits}"}
    return {"$float": "inf" if x > 0 else "-inf"}


def nonfinite_float(val: Any) -> float:
    """The float of a ``"$float"`` tag's value: ``"nan"``, ``"inf"``, ``"-inf"`` or
    ``"nan:<16 hex digits>"`` (the 64 bits of a NaN, big-endian); HistoryError otherwise."""
    if val in ("nan", "inf", "-inf"):
        return float(val)
    if isinstance(val, str) and re.fullmatch(r"nan:[0-9a-f]{16}", val):
        x = struct.unpack(">d", bytes.fromhex(val[4:]))[0]
        if math.isnan(x):
            return x
    raise HistoryError(f"invalid $float value {str(val)[:40]!r} in stored parameters")


def same_node(a: Any, b: Any) -> bool:
    """True when two history nodes have the same id; computes ids only when nothing cheaper
    decides (a different operation, version, parameters or number of inputs: different ids)."""
    if a is b:
        return True
    if a.op != b.op or a.version != b.version or a.params_json != b.params_json or len(a.inputs) != len(b.inputs):
        return False
    return a.id == b.id


_ENC_STR = _json_encoder.encode_basestring_ascii
_FLOAT_REPR = float.__repr__
_INT_REPR = int.__repr__


class _InRefs(dict):
    """``{"$in":k}`` as JSON text, by k (made once per k)."""

    def __missing__(self, k: int) -> str:
        text = self[k] = f'{{"$in":{k}}}'
        return text


_IN = _InRefs()


class ArgumentLayout:
    """What :meth:`Encoder.encode_arguments` precomputes for one operation's signature.

    Parameters
    ----------
    names : sequence of str
        Parameter names in signature order.
    wheres : mapping
        Parameter name -> how errors name it (``"op(x=...)"``).
    """

    __slots__ = ("_where", "fmt", "heads", "names", "sort", "wheres")

    def __init__(self, names: tuple[str, ...], wheres: Mapping[str, str]) -> None:
        self.names = tuple(names)
        self.wheres = tuple(wheres[n] for n in self.names)
        self._where = dict(wheres)
        self.heads = tuple(_ENC_STR(n) + ":" for n in self.names)
        order = sorted(range(len(self.names)), key=lambda i: self.names[i])
        #: ``fmt % sort(pieces)``: the JSON object, keys sorted, from the pieces in signature order
        self.fmt = "{" + ",".join(self.heads[j].replace("%", "%%") + "%s" for j in order) + "}"
        self.sort = (lambda p: ()) if not order else (
            (lambda p: (p[0],)) if len(order) == 1 else operator.itemgetter(*order))

    def where(self, key: str) -> str:
        return self._where.get(key, key)


class Encoder:
    """Encode the bound arguments of one operation call.

    Attributes
    ----------
    inputs : list
        The analysis objects referenced, in order of first appearance (deduplicated by
        history identity).
    blobs : dict
        Blob id -> frozen array for every literal array met.
    """

    __slots__ = ("_keys", "blobs", "inputs", "is_ao")

    def __init__(self, is_ao: Callable[[Any], bool]) -> None:
        self.inputs: list[Any] = []
        self.blobs: dict[str, np.ndarray] = {}
        self._keys: list[tuple[Any, Any]] = []  # (node, selector) of each input, by position
        self.is_ao = is_ao

    def _input(self, value: Any, where: str) -> int:
        """Position of the analysis object ``value`` among the inputs (added if new).

        Inputs are the same when their histories are (node id and selector); a node's id is
        only computed when two different node objects have to be compared.
        """
        hist = value._history
        if hist is None:
            raise HistoryError(f"{where}: analysis object {value.name!r} has no history")
        node, sel = hist.node, hist.selector
        keys = self._keys
        for k, (other, other_sel) in enumerate(keys):
            if other_sel == sel and same_node(other, node):
                return k
        keys.append((node, sel))
        self.inputs.append(value)
        return len(keys) - 1

    def encode_arguments(self, arguments: dict[str, Any], layout: ArgumentLayout) -> str:
        """Encode bound arguments (in signature order) and return their canonical JSON.

        The same text as ``dumps({key: encode(value)[0]})``, written directly for the common
        parameter types (strings, finite floats, ints, None, booleans, analysis objects);
        ``arguments`` is updated in place with the values for the call (frozen arrays...).
        """
        if len(arguments) != len(layout.names):  # pragma: no cover - binders fill every parameter
            return dumps({k: self._encode_into(arguments, k, layout.where(k)) for k in list(arguments)})
        pieces = []
        append = pieces.append
        is_ao = self.is_ao
        names = layout.names
        i = 0
        for key, value in arguments.items():
            if key != names[i]:  # pragma: no cover - binders keep the signature order
                return dumps({k: self._encode_into(arguments, k, layout.where(k)) for k in list(arguments)})
            kind = type(value)
            if kind is str:
                append(_ENC_STR(value))
            elif kind is float and value - value == 0.0:  # finite
                append(_FLOAT_REPR(value))
            elif value is None:
                append("null")
            elif kind is int:
                append(_INT_REPR(value))
            elif kind is bool:
                append("true" if value else "false")
            elif is_ao(value):
                append(_IN[self._input(value, layout.wheres[i])])
            else:
                append(dumps(self._encode_into(arguments, key, layout.wheres[i])))
            i += 1
        return layout.fmt % layout.sort(pieces)

    def _encode_into(self, arguments: dict[str, Any], key: str, where: str) -> Any:
        canon, arguments[key] = self.encode(arguments[key], where)
        return canon

    def encode(self, value: Any, where: str) -> tuple[Any, Any]:
        """Return ``(canonical, value_for_call)``; arrays in the second are frozen copies."""
        kind = type(value)
        if kind is str or value is None or kind is bool or kind is int:
            return value, value
        if kind is float:
            return (value if math.isfinite(value) else _float(value)), value
        if isinstance(value, (bool, str)):
            return value, value
        if isinstance(value, int):
            return value, value
        if isinstance(value, float):
            return _float(value), value
        if self.is_ao(value):
            return {"$in": self._input(value, where)}, value
        if isinstance(value, np.ndarray):
            if type(value) is not np.ndarray and isinstance(value, u.Quantity):
                raise UnitError(f"{where}: an astropy Quantity ({value.unit}) cannot be recorded as plain numbers; "
                                "give it where the operation takes units (a constructor's data, an arithmetic "
                                "operand, lp.Constant(q)) or convert it with .to_value(unit)")
            if type(value) is not np.ndarray and isinstance(value, np.ma.MaskedArray):
                raise ShapeError(f"{where}: masked arrays are not accepted (the mask would be lost); "
                                 "use .filled(value) or .compressed() first")
            if value.ndim == 0:
                return self.encode(exact_scalar(value[()], where), where)
            if value.dtype.kind not in "biufc":
                raise HistoryError(f"{where}: arrays must be numeric, got dtype {value.dtype}")
            if is_extended(value.dtype):
                value = to_float64(value, where)  # extended precision: exactly as float64, or refused
            plain = type(value) is np.ndarray and value.flags.c_contiguous
            frozen = value if (plain and is_locked(value)) else freeze_array(value)
            bid = blob_id(frozen)
            self.blobs.setdefault(bid, frozen)
            return {"$blob": bid}, frozen
        if isinstance(value, np.generic):
            return self.encode(exact_scalar(value, where), where)
        if isinstance(value, complex):
            return {"$complex": [_float(value.real), _float(value.imag)]}, value
        if isinstance(value, u.UnitBase):
            return {"$unit": unit_str(value)}, value
        if isinstance(value, Fraction):
            return {"$fraction": [value.numerator, value.denominator]}, value
        if isinstance(value, list):
            pairs = [self.encode(v, f"{where}[{i}]") for i, v in enumerate(value)]
            return [p[0] for p in pairs], [p[1] for p in pairs]
        if isinstance(value, tuple):
            pairs = [self.encode(v, f"{where}[{i}]") for i, v in enumerate(value)]
            return {"$tuple": [p[0] for p in pairs]}, tuple(p[1] for p in pairs)
        if isinstance(value, Mapping):
            canon: dict[str, Any] = {}
            call: dict[str, Any] = {}
            for key, v in value.items():
                if not isinstance(key, str) or key.startswith("$"):
                    raise HistoryError(f"{where}: mapping keys must be strings not starting with '$', got {key!r}")
                canon[key], call[key] = self.encode(v, f"{where}[{key!r}]")
            return canon, call
        hint = ("; an xarray object: convert it with lp.TimeSeries.from_xarray(...) (or "
                "FrequencySeries.from_xarray) first, which reads its units and axis"
                if type(value).__module__.split(".")[0] == "xarray" else "")
        raise HistoryError(
            f"{where}: cannot record a parameter of type {type(value).__name__} in history "
            f"(use numbers, strings, arrays, units, lists, dicts or analysis objects){hint}"
        )


def decode(obj: Any, inputs: list[Any], blobs: Mapping[str, np.ndarray]) -> Any:
    """Inverse of :meth:`Encoder.encode`: rebuild call values from a canonical structure."""
    if isinstance(obj, list):
        return [decode(v, inputs, blobs) for v in obj]
    if isinstance(obj, dict):
        if len(obj) == 1:
            ((key, val),) = obj.items()
            if key.startswith("$"):
                return _decode_tag(key, val, inputs, blobs)
        return {k: decode(v, inputs, blobs) for k, v in obj.items()}
    return obj


def _decode_tag(key: str, val: Any, inputs: list[Any], blobs: Mapping[str, np.ndarray]) -> Any:
    if key == "$in":
        return inputs[val]
    if key == "$blob":
        return blobs[val]
    if key == "$float":
        return nonfinite_float(val)
    if key == "$complex":
        return complex(decode(val[0], inputs, blobs), decode(val[1], inputs, blobs))
    if key == "$unit":
        return u.Unit(val) if val else u.dimensionless_unscaled
    if key == "$fraction":
        return Fraction(val[0], val[1])
    if key == "$tuple":
        return tuple(decode(v, inputs, blobs) for v in val)
    raise HistoryError(f"unknown tag {key!r} in stored parameters")
