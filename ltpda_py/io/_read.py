"""Reading and verifying files written by :func:`ltpda_py.io.save` (see :mod:`.netcdf`).

Everything read from the file, root attributes included, goes through one error translation:
whatever h5py, json or numpy raise on a corrupt or crafted file becomes the library's
:class:`~ltpda_py.FileFormatError` (or :class:`~ltpda_py.TamperError` when a hash does not
match); no raw ``KeyError``/``OSError``/``RecursionError`` reaches the caller.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..core.ao import AO_TYPES
from ..core.canonical import blob_id
from ..core.collection import Collection
from ..core.errors import FileFormatError, LtpdaError, TamperError
from ..core.history import History, Node
from ._checksum import later, matches
from ._layout import (
    BLOB_RE,
    BLOB_VAR_RE,
    MAX_DEPTH,
    READABLE_FORMATS,
    ROOT,
    group_name,
    legacy_group_name,
    object_hash,
    verify_userblock,
)
from ._probe import probe

__all__ = ["read_file"]

_TRANSLATED = (OSError, KeyError, ValueError, TypeError, RuntimeError, AttributeError, IndexError,
               RecursionError, OverflowError, UnicodeError, AssertionError)


def read_file(path: Path) -> Any:
    """Open, verify and rebuild the object saved in ``path`` (see :func:`ltpda_py.load`)."""
    import h5py

    try:
        exists = path.exists()
    except OSError as exc:  # e.g. ENAMETOOLONG: no such file can exist
        raise FileNotFoundError(f"path: {path} cannot name a file ({exc.strerror or exc})") from None
    if not exists:
        raise FileNotFoundError(f"path: {path} does not exist")
    try:
        intact = verify_userblock(path)
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot be read: {exc}") from None
    if not intact:  # edited, corrupt, format 1 or foreign: let a child process try HDF5 first
        probe(path)
    try:
        handle = h5py.File(path, "r")
    except Exception as exc:
        raise FileFormatError(f"{path}: not a readable netCDF4/HDF5 file (corrupt or truncated?): {exc}") from None
    try:
        return _read(handle, path)
    except LtpdaError:
        raise
    except _TRANSLATED as exc:
        text = str(exc)
        text = text if len(text) < 300 else text[:300] + "..."
        raise FileFormatError(f"{path}: data could not be read (corrupt, truncated or crafted file?): "
                              f"{type(exc).__name__}: {text}") from None
    finally:
        try:
            handle.close()
        except Exception:  # pragma: no cover - closing a read-only file of a corrupt image
            pass


def _read(handle: Any, path: Path) -> Any:
    root = _H5Group(handle)
    fmt = root.attrs.get("ltpda_py_format")
    if fmt not in READABLE_FORMATS or "history" not in handle or ROOT not in handle:
        raise FileFormatError(f"{path}: not an ltpda_py file (format {fmt!r})")
    reader = _Reader(fmt)
    try:
        objects_raw = reader.objects(root[ROOT], ROOT, 0)
        blobs = _read_blobs(root["blobs"], reader.arrays_by_hash, path)
        nodes = _read_nodes(root["history"], blobs, path)
    finally:  # the data arrays were checked meanwhile (worker thread); their errors come first
        reader.verify()
    # absolute: an exported script that reads its large arrays from this file runs from anywhere
    return _build(objects_raw, nodes, str(path.absolute()))


class _H5Var:
    """A dataset read eagerly: ``values`` and ``attrs`` (strings decoded)."""

    __slots__ = ("attrs", "values")

    def __init__(self, dset: Any) -> None:
        import h5py

        self.values = dset.asstr()[()] if h5py.check_string_dtype(dset.dtype) else dset[()]
        self.attrs = _attrs(dset.attrs)


class _H5Group:
    """Minimal read-only view of an HDF5 group with the xarray-like surface the reader uses.

    Reading through h5py directly (the files are plain netCDF4/HDF5) avoids xarray's per-group
    overhead: loading is several times faster for files with many objects.
    """

    def __init__(self, group: Any) -> None:
        if not hasattr(group, "keys"):
            raise FileFormatError(f"{group.name}: expected a group, found a dataset")
        self.group = group
        self.attrs = _attrs(group.attrs)

    def __getitem__(self, key: str) -> Any:
        item = self.group[key]
        return _H5Group(item) if hasattr(item, "keys") else _H5Var(item)

    def __contains__(self, key: str) -> bool:
        return key in self.group

    @property
    def data_vars(self) -> list[str]:
        return [k for k in self.group if not hasattr(self.group[k], "keys")]


def _attrs(attrs: Any) -> dict[str, Any]:
    out = {}
    for key, value in attrs.items():
        if key.startswith("_Netcdf4") or key in ("DIMENSION_LIST", "REFERENCE_LIST", "CLASS", "NAME"):
            continue
        if isinstance(value, bytes):
            value = value.decode("utf-8")
        elif isinstance(value, np.ndarray) and value.size == 1:
            value = value.reshape(()).item()
        out[key] = value
    return out


def _text(attrs: dict[str, Any], key: str, gpath: str, default: str | None = None) -> str:
    value = attrs.get(key, default)
    if not isinstance(value, str):
        raise FileFormatError(f"group {gpath}: attribute {key!r} is missing or not text ({type(value).__name__})")
    return value


def _json(attrs: dict[str, Any], key: str, gpath: str, kind: type, default: str | None = None) -> Any:
    value = json.loads(_text(attrs, key, gpath, default))
    if not isinstance(value, kind):
        raise FileFormatError(f"group {gpath}: attribute {key!r} is not a JSON {kind.__name__}")
    return value


def _complex(real: np.ndarray, imag: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """A complex array from its parts, exactly (``real + 1j*imag`` turns inf*1j into nan+infj)."""
    if real.shape != imag.shape:
        raise FileFormatError(f"complex data: real part {real.shape} and imaginary part {imag.shape} differ in shape")
    out = np.empty(real.shape, dtype=dtype if dtype.kind == "c" else np.complex128)
    out.real = real
    out.imag = imag
    return out


class _Reader:
    def __init__(self, fmt: str) -> None:
        self.fmt = fmt
        self.group_name = group_name if fmt != "1" else legacy_group_name
        self.arrays_by_hash: dict[str, np.ndarray] = {}
        self.pending: list[Any] = []  # verifications of the data arrays (futures)

    def verify(self) -> None:
        """Wait for every data array's verification; raise the first failure, in file order."""
        errors = [f.exception() for f in self.pending]
        self.pending = []
        for exc in errors:
            if exc is not None:
                raise exc

    def objects(self, node: _H5Group, gpath: str, depth: int) -> dict[str, Any]:
        if depth > MAX_DEPTH:
            raise FileFormatError(f"group {gpath}: collections nested deeper than {MAX_DEPTH} levels")
        attrs = dict(node.attrs)
        kind = attrs.get("ltpda_type")
        if not isinstance(kind, str) or kind not in AO_TYPES:
            raise FileFormatError(f"group {gpath}: unknown ltpda_type {kind!r}")
        raw: dict[str, Any] = {"kind": kind, "attrs": attrs, "path": gpath, "fmt": self.fmt}
        if object_hash(attrs) != attrs.get("object_hash"):
            raise TamperError(f"object {attrs.get('name')!r} ({gpath}): its name, units, metadata or history "
                              "reference do not match the stored object hash; the file was edited")
        if kind == "Collection":
            raw["members"] = self.members(node, attrs, gpath, depth)
            return raw
        raw["arrays"] = self.arrays(node, attrs, gpath)
        if kind == "TimeSeries":
            _check_series_meta(attrs, gpath)
        return raw

    def members(self, node: _H5Group, attrs: dict[str, Any], gpath: str, depth: int) -> list[tuple[str, Any]]:
        names = _json(attrs, "members", gpath, list)
        hashes = _json(attrs, "member_hashes", gpath, dict) if "member_hashes" in attrs else None
        if self.fmt != "1" and hashes is None:
            raise TamperError(f"collection {attrs.get('name')!r} ({gpath}): member hashes are missing")
        out = []
        for name in names:
            if not isinstance(name, str):
                raise FileFormatError(f"group {gpath}: member name {name!r} is not text")
            sub = f"{gpath}/{self.group_name(name)}"
            member = self.objects(node[self.group_name(name)], sub, depth + 1)
            stored_name = member["attrs"].get("name")
            if stored_name != name:
                raise TamperError(f"collection {attrs.get('name')!r} ({gpath}): group {sub} holds an object "
                                  f"named {stored_name!r}, not member {name!r}; members were swapped or edited")
            if hashes is not None and hashes.get(name) != member["attrs"].get("object_hash"):
                raise TamperError(f"collection {attrs.get('name')!r} ({gpath}): member {name!r} does not match "
                                  "its hash in the collection; members were swapped or edited")
            out.append((name, member))
        return out

    def arrays(self, node: _H5Group, attrs: dict[str, Any], gpath: str) -> dict[str, np.ndarray]:
        hashes = _json(attrs, "data_hashes", gpath, dict)
        complex_vars = set(_json(attrs, "complex_vars", gpath, list, "[]"))
        dtypes = _json(attrs, "dtypes", gpath, dict, "{}")
        checksums = _json(attrs, "data_checksums", gpath, dict, "{}")
        if self.fmt not in ("1", "2") and "data_checksums" not in attrs:
            raise TamperError(f"object {attrs.get('name')!r} ({gpath}): storage checksums are missing")
        arrays: dict[str, np.ndarray] = {}
        for key, stored_hash in hashes.items():
            dtype = np.dtype(dtypes[key]) if key in dtypes else None
            if dtype is not None and dtype.kind not in "biufc":
                raise FileFormatError(f"group {gpath}: array {key!r} has non-numeric dtype {dtype}")
            names = [f"{key}_real", f"{key}_imag"] if key in complex_vars else [key]
            parts = [node[n].values for n in names]
            if len(parts) == 2:
                arr = _complex(parts[0], parts[1], dtype or np.dtype(complex))
            else:
                arr = parts[0]
            arr = np.asarray(arr, dtype=dtype if dtype is not None else arr.dtype, order="C")
            where = f"object {attrs.get('name')!r} ({gpath}): data array"
            self.pending.append(later(_verify_array, names, parts, [checksums.get(n) for n in names], arr,
                                      stored_hash, f"{where} {key!r}", size=arr.nbytes))
            arr.setflags(write=False)
            arrays[key] = arr
            self.arrays_by_hash[stored_hash] = arr
        return arrays


def _verify_array(names: list[str], parts: list[Any], stored: list[Any], arr: np.ndarray, content_id: str,
                  where: str) -> None:
    """Check the stored parts of one data array by their checksums, else by its SHA-256 content id."""
    prefix = where.rsplit(" ", 1)[0]
    verified = [_check_stored(p, c, f"{prefix} {n!r}") for n, p, c in zip(names, parts, stored)]
    if not all(verified) and blob_id(arr) != content_id:
        raise TamperError(f"{where} does not match its stored hash; the data were edited")


def _check_stored(values: Any, stored: Any, where: str) -> bool:
    """True if ``values`` match their stored checksum; False if there is none to check.

    Raises TamperError (naming ``where``) on a mismatch; FileFormatError for an unknown
    algorithm. Without a checkable checksum (format 1/2, or no ``blake3``) the caller
    re-hashes the SHA-256 content id instead.
    """
    if not isinstance(values, np.ndarray) or values.dtype.kind not in "biufc":
        return False  # not numeric: the content-id check refuses or reports it
    result = matches(values, stored, where)
    if result is False:
        raise TamperError(f"{where} does not match its stored checksum; the data were edited or corrupted")
    return bool(result)


def _check_series_meta(attrs: dict[str, Any], gpath: str) -> None:
    meta = json.loads(attrs.get("meta", "{}"))
    fs, t0 = meta.get("fs"), meta.get("t0")
    ok = all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in (fs, t0))
    if not ok or fs <= 0:
        raise FileFormatError(f"group {gpath}: TimeSeries needs finite fs > 0 and finite t0, found fs={fs!r}, "
                              f"t0={t0!r}")


def _read_blobs(ds: _H5Group, arrays_by_hash: dict[str, np.ndarray], path: Path) -> dict[str, np.ndarray]:
    blobs: dict[str, np.ndarray] = {}
    for vname in ds.data_vars:
        if not BLOB_VAR_RE.match(vname) or vname.endswith("_imag"):
            continue
        var = ds[vname]
        dtype = np.dtype(var.attrs.get("dtype", var.values.dtype.str))
        if dtype.kind not in "biufc":
            raise FileFormatError(f"{path}: blob {vname} has non-numeric dtype {dtype}")
        if vname.endswith("_real"):
            bid = vname[1:-5]
            imag = ds[f"b{bid}_imag"]
            verified = [_check_stored(v.values, v.attrs.get("checksum"), f"{path}: literal data blob {bid[:12]} ({n})")
                        for v, n in ((var, "real part"), (imag, "imaginary part"))]
            arr = _complex(var.values, imag.values, dtype)
        else:
            bid = vname[1:]
            arr = var.values
            verified = [_check_stored(arr, var.attrs.get("checksum"), f"{path}: literal data blob {bid[:12]}")]
        arr = np.asarray(arr, dtype=dtype, order="C")
        if not all(verified) and blob_id(arr) != bid:
            raise TamperError(f"{path}: literal data blob {bid[:12]} does not match its hash; it was edited")
        arr.setflags(write=False)
        blobs[bid] = arr
    for bid, location in json.loads(ds.attrs.get("aliases", "{}")).items():
        if bid not in arrays_by_hash:
            raise TamperError(f"{path}: blob {bid[:12]} refers to {location}, whose data no longer match")
        blobs[bid] = arrays_by_hash[bid]
    return blobs


def _read_nodes(ds: _H5Group, blobs: dict[str, np.ndarray], path: Path) -> dict[str, Node]:
    nodes: dict[str, Node] = {}
    ids = ds["id"].values if "id" in ds else []
    cols = {k: ds[k].values for k in ("op", "params", "inputs", "provenance", "version")} if len(ids) else {}
    for i, nid in enumerate(ids):
        nid = str(nid)
        op = str(cols["op"][i])
        params = str(cols["params"][i])
        try:
            inputs_raw = json.loads(str(cols["inputs"][i]))
            inputs = tuple((nodes[pid], sel) for pid, sel in inputs_raw)
        except KeyError as exc:
            raise TamperError(f"{path}: history node {nid[:12]} ({op}) refers to an unknown or later node "
                              f"{str(exc)[:14]}; the graph was edited") from None
        except (ValueError, TypeError, RecursionError):
            raise TamperError(f"{path}: history node {nid[:12]} ({op}) has unreadable inputs") from None
        if any(sel is not None and not isinstance(sel, (str, int)) for _, sel in inputs):
            raise TamperError(f"{path}: history node {nid[:12]} ({op}) has an invalid output selector")
        node_blobs = {}
        for bid in BLOB_RE.findall(params):
            if bid not in blobs:
                raise TamperError(f"{path}: history node {nid[:12]} ({op}) needs blob {bid[:12]}, which is missing")
            node_blobs[bid] = blobs[bid]
        try:
            prov = json.loads(str(cols["provenance"][i]))
        except (ValueError, RecursionError):
            prov = {}
        if not isinstance(prov, dict):
            prov = {}
        try:
            node = Node(op, int(cols["version"][i]), params, inputs, node_blobs, prov, id=nid)
        except TamperError as exc:
            raise TamperError(f"{path}: {exc}") from None
        nodes[nid] = node
    return nodes


def _build(raw: dict[str, Any], nodes: dict[str, Node], source: str) -> Any:
    attrs = raw["attrs"]
    nid = attrs.get("history_node")
    if nid not in nodes:
        raise TamperError(f"object {attrs.get('name')!r} ({raw['path']}): its history node "
                          f"{str(nid)[:12]} is not in the history table")
    selector = json.loads(_text(attrs, "history_selector", raw["path"], "null"))
    if selector is not None and not isinstance(selector, (str, int)):
        raise FileFormatError(f"group {raw['path']}: history selector {selector!r} is not a name or index")
    hist = History(nodes[nid], selector, source)
    cls = AO_TYPES[raw["kind"]]
    name = _text(attrs, "name", raw["path"], "")
    description = _text(attrs, "description", raw["path"], "")
    if raw["kind"] == "Collection":
        members = {key: _build(m, nodes, source) for key, m in raw["members"]}
        return Collection._make(members=members, name=name, description=description)._with_history(hist)
    meta = _json(attrs, "meta", raw["path"], dict, "{}")
    # format 2: astropy's exact string in ``ltpda_units`` (``units`` is the CF spelling);
    # format 1: astropy's string in ``units``
    units = attrs.get("ltpda_units", "") if raw["fmt"] != "1" else attrs.get("units", "")
    if not isinstance(units, str):
        raise FileFormatError(f"group {raw['path']}: units attribute is not text")
    try:
        obj = cls._from_stored(raw["arrays"], meta, units, name, description)
    except LtpdaError as exc:
        raise FileFormatError(f"group {raw['path']}: stored {raw['kind']} is not valid: {exc}") from None
    return obj._with_history(hist)
