"""netCDF4 storage of analysis objects with their history (xarray + h5netcdf).

Layout of a file written by :func:`save`::

    /                 attrs: ltpda_py_format, ltpda_py_version, root ("data")
    /data             the saved object: variables (y, dy, f, x, value...) with CF attributes
                      (units in UDUNITS-2 spelling, long_name; a TimeSeries has a CF ``time``
                      coordinate) and ltpda attributes (ltpda_type, name, ltpda_units (astropy's
                      exact unit string), history_node, history_selector, data_hashes, fs,
                      t0...). A Collection is a group whose members are sub-groups, in the order
                      listed by its ``members`` attribute, each tied to its name and object hash
                      by ``member_hashes``.
    /history          the node table, one row per node along dimension ``node``, parents first:
                      id, op, version, params (canonical JSON), inputs (JSON), provenance (JSON)
    /blobs            literal arrays of leaf nodes, one variable per blob id; blobs whose content
                      equals an object's data array are stored once, in the object group, and
                      listed in the ``aliases`` attribute

Every group opens with ``xarray.open_dataset(path, group="data/F_x", engine="h5netcdf")``.
Complex data are stored as two variables ``<var>_real`` and ``<var>_imag`` (netCDF has no
complex type). Every stored array carries a storage checksum (BLAKE3, :mod:`._checksum`;
the SHA-256 content id when ``blake3`` is not installed) and the user block a CRC-32 of the
rest (:mod:`._image`): :func:`load` checks both, re-derives every node id from the stored
parameters and inputs, checks every object hash, and raises
:class:`~ltpda_py.TamperError` naming the object or node that does not match.

Writes are atomic: the HDF5 metadata are built in memory, written with the large arrays
(straight from numpy) under a temporary name in the same folder and renamed over the target
only when complete (:mod:`ltpda_py.io._fsio`: umask,
symlinks, stale temporaries, disk full).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from astropy.units import UnitBase

from ..core.canonical import blob_id, dumps
from ..core.collection import Collection
from ..core.errors import FileInUseError, LtpdaError, ShapeError, TamperError, UnsupportedError
from ..core.history import Node, provenance_json
from ..core.series import FrequencySeries, TimeSeries, XYData
from ..core.units import parse_unit, unit_div, unit_mul, unit_str
from ._cf import TIME_CHUNK, cf_time_attrs, cf_units_string, write_time_index
from ._checksum import checksum, later
from ._fsio import atomic_file, resolve_target
from ._image import RAW_MIN, SparseImage, segments, userblock_size
from ._layout import FORMAT_VERSION, MAX_DEPTH, ROOT, group_name
from ._layout import object_hash as _object_hash

__all__ = ["save", "load", "read_blob", "FORMAT_VERSION"]

_SECOND = parse_unit("s")
_ROOT = ROOT


# ------------------------------------------------------------------------------------------
# save
# ------------------------------------------------------------------------------------------
def _as_path(path: Any) -> Path:
    """``path`` as a Path; anything but a str or a str path-like is refused, naming ``path``."""
    if isinstance(path, str) or (isinstance(path, os.PathLike) and isinstance(os.fspath(path), str)):
        return Path(path)
    raise UnsupportedError(f"path: expected a str or os.PathLike file name, got {type(path).__name__} {path!r}")


def save(obj: Any, path: str | os.PathLike[str], *, overwrite: bool = True) -> Path:
    """Save an analysis object (or a Collection) with its full history to a netCDF4 file.

    Parameters
    ----------
    obj
        Any analysis object; a :class:`~ltpda_py.Collection` saves all its members.
    path
        Target file (``.nc``). Written atomically; a symlink is written through (the file it
        points to is replaced, the link stays). The new file's mode is ``0o666 & ~umask``.
    overwrite
        Replace an existing file (default). With False an existing file is an error.

    Returns
    -------
    pathlib.Path
        The path written (as given, even if it is a symlink).

    Raises
    ------
    FileExistsError
        If the file exists and ``overwrite`` is False.
    FileInUseError
        If the existing file is held open by another handle (HDF5 lock).
    FileWriteError
        If the file cannot be written (disk full, size limit...); the previous file is intact.
    """
    if not getattr(type(obj), "_ltpda_ao", False):
        raise TypeError(f"obj: expected an analysis object or Collection, got {type(obj).__name__}")
    path = _as_path(path)
    target = resolve_target(path)
    if target.exists():
        if not overwrite:
            raise FileExistsError(f"path: {path} exists (pass overwrite=True to replace it)")
        _check_not_in_use(target)
    groups: dict[str, Any] = {}
    encoding: dict[str, dict[str, Any]] = {}
    nodes: dict[str, Node] = {}
    stored_hashes: dict[str, str] = {}
    _object_groups(obj, _ROOT, groups, encoding, nodes, stored_hashes)
    groups["history"] = _history_dataset(list(nodes.values()))
    groups["blobs"], encoding["blobs"] = _blob_dataset(nodes.values(), stored_hashes)
    root = {"attrs": {"ltpda_py_format": FORMAT_VERSION, "root": _ROOT, "ltpda_py_version": _version(),
                      "Conventions": "CF-1.8"}, "vars": {}, "dims": {}}
    ub = userblock_size(sum(bool(e.get("raw")) for enc in encoding.values() for e in enc.values()))
    image = SparseImage()
    with atomic_file(target) as write_at:

        def write_arrays(raws: list[tuple[int, np.ndarray]]) -> None:  # while the checksums are computed
            for offset, values in raws:
                write_at(offset, values)

        raws = _write(image, {"": root, **groups}, encoding, ub, write_arrays)
        try:
            parts = segments(image, raws, ub)
        except ValueError as exc:  # pragma: no cover - HDF5 never writes into the allocated ranges
            raise LtpdaError(f"internal error assembling the file image of {path}: {exc}") from None
        for offset, data in parts:
            write_at(offset, data)
    return path


def _write(target: Any, groups: dict[str, Any], encoding: dict[str, dict[str, Any]], ub: int,
           write_arrays: Callable[[list[tuple[int, np.ndarray]]], None]) -> list[tuple[int, np.ndarray]]:
    """Write the groups as netCDF4 through h5netcdf into ``target`` (a :class:`SparseImage`).

    Each group is ``{"attrs": {...}, "dims": {name: size}, "vars": {name: (dims, values,
    attrs)}}``; variables that name a dimension are its coordinate. Writing group by group
    through h5netcdf directly avoids xarray's per-group overhead; the result is an ordinary
    netCDF4 file that ``xarray.open_dataset(..., group=...)`` reads. Large arrays (encoding
    ``raw``) are contiguous datasets whose space HDF5 allocates but does not write: their
    ``(file offset, array)`` pairs go to ``write_arrays`` once every variable exists (before
    the attributes, which wait for the checksums) and are returned for :func:`._image.segments`.
    """
    import h5netcdf
    import h5py

    raws: list[tuple[int, np.ndarray]] = []
    pending: list[tuple[Any, dict[str, Any]]] = []
    early = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    early.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    with h5netcdf.File(target, "w", userblock_size=ub) as f:
        for gpath, ds in groups.items():
            grp = f
            for part in gpath.split("/") if gpath else []:
                grp = grp[part] if part in grp.groups else grp.create_group(part)
            for dim, size in ds["dims"].items():
                grp.dimensions[dim] = size
            enc = encoding.get(gpath, {})
            ordered = sorted(ds["vars"].items(), key=lambda kv: kv[0] not in ds["dims"])  # coordinates first
            for vname, (dims, values, attrs) in ordered:
                dtype = h5py.string_dtype() if values.dtype.kind in "OU" else values.dtype
                e = enc.get(vname, {})
                if e.get("time_index"):  # CF time coordinate: written chunk by chunk, see _cf
                    v = grp.create_variable(vname, dims, dtype=np.int32, chunks=(TIME_CHUNK,), compression="gzip",
                                            compression_opts=1, shuffle=True)
                    write_time_index(v._h5ds, values.shape[0])
                elif e.get("raw"):  # allocated, written in place by segments()
                    v = grp.create_variable(vname, dims, dtype=dtype, fill_time="never", dcpl=early)
                    raws.append((v._h5ds.id.get_offset(), values))
                else:
                    options = {}
                    if e.get("compression"):
                        options = {"chunks": e["chunksizes"], "compression": e["compression"],
                                   "compression_opts": e["compression_opts"], "shuffle": True}
                    v = grp.create_variable(vname, dims, dtype=dtype, **options)
                    # h5py directly: what h5netcdf's __setitem__ does for a netCDF4 (not classic) file
                    v._h5ds[...] = values.astype(object) if values.dtype.kind == "U" else values
                pending.append((v._h5ds.attrs, attrs))
            pending.append((grp._h5group.attrs, ds["attrs"]))
        write_arrays(raws)
        for target_attrs, attrs in pending:  # last: the checksums were computed meanwhile
            _set_attrs(target_attrs, attrs)
    return raws


class _Deferred:
    """An attribute whose value (storage checksums) is computed on a worker thread.

    ``{name: future}`` becomes the canonical JSON ``{name: "blake3:..."}`` when the attribute
    is written; a lone entry named ``""`` becomes its checksum text. Absent checksums (no
    ``blake3``) are left out: the attribute is then ``"{}"``, or is not written at all.
    """

    __slots__ = ("futures",)

    def __init__(self, futures: dict[str, Any]) -> None:
        self.futures = futures

    def value(self) -> str | None:
        done = {k: f.result() for k, f in self.futures.items()}
        done = {k: c for k, c in done.items() if c is not None}
        if list(self.futures) == [""]:
            return done.get("")
        return dumps(done)


def _set_attrs(target: Any, attrs: dict[str, Any]) -> None:
    """Write attributes through h5py as h5netcdf writes them in a netCDF4 file.

    Text as variable-length strings; numeric scalars as 1-element arrays (as netCDF-C does).
    """
    for key, value in attrs.items():
        if isinstance(value, _Deferred):
            value = value.value()
            if value is None:
                continue
        if np.isscalar(value) and not isinstance(value, (str, bytes)):
            value = np.atleast_1d(value)
        target[key] = value


def _checksum_later(values: np.ndarray) -> Any:
    """A future of ``checksum(values)`` (large arrays on a worker thread, see ``_checksum.later``)."""
    return later(checksum, values, size=values.nbytes)


def _group(attrs: dict[str, Any], variables: dict[str, tuple] | None = None) -> dict[str, Any]:
    variables = variables or {}
    dims: dict[str, int] = {}
    for vdims, values, _ in variables.values():
        for dim, size in zip(vdims, np.shape(values)):
            dims[dim] = size
    return {"attrs": attrs, "vars": variables, "dims": dims}


def _version() -> str:
    from ..core.history import environment

    return environment().get("ltpda_py", "unknown")


def _check_not_in_use(path: Path) -> None:
    import h5py

    try:
        h5py.File(path, "r+").close()
    except OSError as exc:
        text = str(exc).lower()
        if "lock" in text or "already open" in text or "temporarily unavailable" in text:
            raise FileInUseError(f"path: {path} is open elsewhere; close it before saving over it ({exc})") from None


def _check_storable(obj: Any, text: str, what: str) -> None:
    try:
        text.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise ShapeError(f"object {obj.name!r}: its {what} {text!r} cannot be stored in a file "
                         f"(not valid Unicode text: {exc.reason})") from None


def _object_groups(obj: Any, gpath: str, groups: dict, encoding: dict, nodes: dict, hashes: dict,
                   depth: int = 0) -> str:
    """Add the groups of ``obj`` (and its members) under ``gpath``; return its object hash."""
    if depth > MAX_DEPTH:
        raise ShapeError(f"obj: collections nested deeper than {MAX_DEPTH} levels cannot be saved ({gpath})")
    hist = obj.history
    if hist is None:
        raise TamperError(f"object {obj.name!r} has no history and cannot be saved")
    _check_storable(obj, obj.name, "name")
    _check_storable(obj, obj.description, "description")
    for node in hist.node.ancestors():
        nodes.setdefault(node.id, node)
    attrs: dict[str, Any] = {
        "ltpda_type": type(obj).__name__,
        "name": obj.name,
        "long_name": obj.description or obj.name,
        "description": obj.description,
        "history_node": hist.node.id,
        "history_selector": dumps(hist.selector),
    }
    if isinstance(obj, Collection):
        attrs["members"] = json.dumps(list(obj.names))
        member_hashes = {}
        for key, member in obj.items():
            _check_storable(obj, key, "member name")
            member_hashes[key] = _object_groups(member, f"{gpath}/{group_name(key)}", groups, encoding, nodes, hashes,
                                                depth + 1)
        attrs["member_hashes"] = dumps(member_hashes)
        attrs["object_hash"] = _object_hash(attrs)
        groups[gpath] = _group(attrs)
        return attrs["object_hash"]
    variables: dict[str, tuple] = {}
    enc: dict[str, Any] = {}
    data_hashes: dict[str, str] = {}
    checksums: dict[str, str] = {}
    arrays = obj._data_arrays()
    dims = _dims(obj, arrays)
    main_units = getattr(obj, "units", None)
    has_units = isinstance(main_units, UnitBase)
    cf_units = cf_units_string(main_units) if has_units else None
    matrix_attrs = _matrix_attrs(obj) if set(arrays) == {"A", "B", "C", "D"} else {}
    for key, arr in arrays.items():
        h = blob_id(arr)
        data_hashes[key] = h
        hashes.setdefault(h, f"{gpath}/{key}")
        var_attrs = dict(matrix_attrs.get(key, {}))
        if key in ("y", "value"):
            var_attrs = {"units": cf_units or "1", "long_name": obj.description or obj.name or key}
        elif key == "dy":
            var_attrs = {"units": cf_units or "1", "long_name": f"standard uncertainty of {obj.name or 'y'}"}
        elif key == "f":
            var_attrs = {"units": "Hz", "long_name": "frequency"}
        elif key == "x" and isinstance(obj, XYData):
            var_attrs = {"units": cf_units_string(obj.xunits)}
        elif key in ("enbw",):
            var_attrs = {"units": "Hz", "long_name": "equivalent noise bandwidth"}
        for vname, values in _stored_parts(key, arr):
            variables[vname] = (dims[key], values, var_attrs)
            enc[vname] = _encoding(values)
            checksums[vname] = _checksum_later(values)
    if has_units:
        attrs["units"] = cf_units
        attrs["ltpda_units"] = unit_str(main_units)
    attrs["data_hashes"] = dumps(data_hashes)
    attrs["data_checksums"] = _Deferred(checksums)  # computed while HDF5 writes the metadata
    attrs["complex_vars"] = json.dumps([k for k, a in arrays.items() if a.dtype.kind == "c"])
    attrs["dtypes"] = dumps({k: a.dtype.str for k, a in arrays.items()})
    attrs["meta"] = dumps(obj._meta())
    attrs["object_hash"] = _object_hash(attrs)
    for key, value in obj._meta().items():
        if isinstance(value, (int, float, str)) and not isinstance(value, bool) and key not in attrs:
            attrs[key] = value
    if isinstance(obj, TimeSeries):
        index, tattrs = cf_time_attrs(obj.fs, obj.t0, obj.epoch, len(obj))
        variables["time"] = (("time",), index, tattrs)
        big = TIME_CHUNK <= index.size < 2**31
        small = {"chunksizes": (max(1, index.size),), "compression": "gzip", "compression_opts": 1}
        enc["time"] = {"time_index": True} if big else small
        attrs["time_coordinate"] = "t = t0 + k / fs (s)"
    groups[gpath] = _group(attrs, variables)
    encoding[gpath] = enc
    return attrs["object_hash"]


def _matrix_attrs(obj: Any) -> dict[str, dict[str, Any]]:
    """CF ``long_name`` and ``units`` of a state-space model's matrices.

    Entry (i, j) of A has units state_i / (state_j s) (continuous; state_i / state_j when
    discrete), B: state_i / (input_j s), C: output_i / state_j, D: output_i / input_j. A
    matrix whose entries all share one unit gets it as ``units``; otherwise ``units`` is left
    out (CF has no per-entry units) and ``row_units`` / ``column_units`` list the factors.
    """
    meta = obj._meta()
    try:
        xs, us, ys = ([parse_unit(v) for v in meta[k]] for k in ("state_units", "input_units", "output_units"))
    except (KeyError, TypeError, LtpdaError):
        return {}
    per_time = parse_unit("") if meta.get("dt") is not None else _SECOND
    specs = {
        "A": ("state matrix A (dx/dt = A x + B u)", xs, [unit_mul(x, per_time) for x in xs]),
        "B": ("input matrix B (dx/dt = A x + B u)", xs, [unit_mul(v, per_time) for v in us]),
        "C": ("output matrix C (y = C x + D u)", ys, xs),
        "D": ("feedthrough matrix D (y = C x + D u)", ys, us),
    }
    out: dict[str, dict[str, Any]] = {}
    for key, (long_name, rows, cols) in specs.items():
        entry = {cf_units_string(unit_div(r, c)) for r in rows for c in cols}
        attrs: dict[str, Any] = {"long_name": long_name,
                                 "row_units": json.dumps([cf_units_string(r) for r in rows]),
                                 "column_units": json.dumps([cf_units_string(c) for c in cols]),
                                 "comment": "entry (i, j) has units row_units[i] / column_units[j]"}
        if len(entry) == 1:
            attrs["units"] = entry.pop()
        out[key] = attrs
    return out


def _dims(obj: Any, arrays: dict[str, np.ndarray]) -> dict[str, tuple[str, ...]]:
    if isinstance(obj, TimeSeries):
        axis = "time"
    elif isinstance(obj, FrequencySeries):
        axis = "f"
    elif isinstance(obj, XYData):
        axis = "x"
    else:
        axis = None
    out = {}
    for key, arr in arrays.items():
        if axis is not None and arr.ndim == 1:
            out[key] = (axis,)
        else:
            out[key] = tuple(f"{key}_dim{i}" for i in range(arr.ndim))
    return out


def _stored_parts(key: str, arr: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """The variables an array is stored as (C-contiguous): itself, or its real and imaginary parts."""
    if arr.dtype.kind != "c":
        return [(key, np.ascontiguousarray(arr))]
    return [(f"{key}_real", np.ascontiguousarray(arr.real)), (f"{key}_imag", np.ascontiguousarray(arr.imag))]


def _encoding(arr: np.ndarray) -> dict[str, Any]:
    """Storage of one numeric array: contiguous; at least RAW_MIN bytes: written in place."""
    return {"raw": True} if arr.ndim and arr.nbytes >= RAW_MIN else {}


def _history_dataset(nodes: list[Node]) -> Any:
    cols = {
        "id": [n.id for n in nodes],
        "op": [n.op for n in nodes],
        "version": np.array([n.version for n in nodes], dtype=np.int64),
        "params": [n.params_json for n in nodes],
        "inputs": [dumps([[p.id, s] for p, s in n.inputs]) for n in nodes],
        "provenance": [provenance_json(n) for n in nodes],
    }
    data = {k: (("node",), np.array(v, dtype=object) if k != "version" else v, {}) for k, v in cols.items()}
    return _group({"description": "ltpda_py history nodes, parents first",
                   "node_id": "sha256 of op, version, params, input ids (40 hex)"}, data)


def _blob_dataset(nodes: Any, hashes: dict[str, str]) -> tuple[Any, dict[str, Any]]:
    data: dict[str, Any] = {}
    enc: dict[str, Any] = {}
    aliases: dict[str, str] = {}
    for node in nodes:
        for bid, arr in node.blobs.items():
            if bid in data or bid in aliases:
                continue
            if bid in hashes:
                aliases[bid] = hashes[bid]
                continue
            for part, values in _stored_parts(f"b{bid}", arr):
                attrs = {"dtype": arr.dtype.str, "checksum": _Deferred({"": _checksum_later(values)})}
                data[part] = (tuple(f"b{bid}_dim{i}" for i in range(arr.ndim)), values, attrs)
                enc[part] = _encoding(values)
    return _group({"aliases": dumps(aliases)}, data), enc


# ------------------------------------------------------------------------------------------
# load
# ------------------------------------------------------------------------------------------
def load(path: str | os.PathLike[str]) -> Any:
    """Load what :func:`save` wrote, verifying every hash.

    Returns
    -------
    The saved object (a :class:`~ltpda_py.Collection` if a collection was saved), with its
    history; its ``history.source`` is the file's absolute path (exported scripts read large
    literal arrays from it, from any working directory).

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    FileFormatError
        If the file is not a readable ltpda_py file (corrupt, truncated, foreign, crafted).
    TamperError
        If data, parameters, blobs, member names or the graph were edited (names the object
        or node).
    """
    from ..core.inputs import note_input
    from ._read import read_file

    full = _as_path(path)
    note_input(full)
    return read_file(full)


def read_blob(path: str | os.PathLike[str], blob: str) -> np.ndarray:
    """Read one literal-data blob (by id) from a saved file, verifying its hash.

    Used by exported scripts for arrays too large to inline.
    """
    obj_hist = load(path)
    for node in obj_hist.history.nodes() if not isinstance(obj_hist, Collection) else _all_nodes(obj_hist):
        if blob in node.blobs:
            return node.blobs[blob]
    raise KeyError(f"blob {blob!r} is not in {path}")


def _all_nodes(coll: Collection) -> list[Node]:
    out: list[Node] = []
    for member in coll:
        out.extend(member.history.nodes() if not isinstance(member, Collection) else _all_nodes(member))
    out.extend(coll.history.nodes())
    return out
