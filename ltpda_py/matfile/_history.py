"""LTPDA metadata as JSON-safe data: plists, parameter values and the history tree.

LTPDA records, for every method call, a ``history`` object: the method (``minfo``: name, class,
package, category, version hash), the plist it used, the variable names of its inputs, the
histories of its inputs, the processing time (ms since 1970, UTC), a UUID and the creator
(user, host, OS, MATLAB and toolbox versions). :func:`history_tree` flattens that tree into a
list of steps keyed by UUID (shared sub-histories appear once; parents before children), which
is stored as provenance of the import node and drawn beside our own nodes.

Values are converted exactly where they are small (numbers keep their full double value,
non-finite ones become the strings ``"NaN"``, ``"Inf"``, ``"-Inf"``); arrays above
:data:`MAX_INLINE` elements are summarised by shape, dtype and SHA-256 of their bytes instead of
being copied into the provenance.
"""

from __future__ import annotations

import hashlib
import math
from datetime import UTC, datetime, timedelta
from typing import Any

import numpy as np

from ..core.errors import FileFormatError, UnitError
from ..core.units import unit_str
from . import _mat
from ._units import ltpda_unit

__all__ = ["MAX_INLINE", "plist_dict", "value_json", "history_tree", "utc_iso", "creator_dict"]

MAX_INLINE = 1000


def utc_iso(ms: float | None, where: str = "time") -> str:
    """ISO 8601 UTC text of a time in ms since 1970 (LTPDA ``utc_epoch_milli``), exact to the ms
    (to the µs for fractional ms); the year has four digits (0001-9999).

    Raises
    ------
    FileFormatError
        Naming ``where``, for a missing or non-finite time, or one outside the years 1-9999.
    """
    if ms is None:
        raise FileFormatError(f"{where}: no time value (empty utc_epoch_milli)")
    if not math.isfinite(ms):
        raise FileFormatError(f"{where}: time {ms!r} ms is not finite")
    whole = int(ms)
    try:
        if whole != ms:
            stamp = datetime(1970, 1, 1, tzinfo=UTC) + timedelta(microseconds=round(ms * 1000))
            frac = f"{stamp.microsecond:06d}"
        else:
            stamp = datetime(1970, 1, 1, tzinfo=UTC) + timedelta(milliseconds=whole)
            frac = f"{whole % 1000:03d}"
    except (OverflowError, ValueError):
        raise FileFormatError(f"{where}: time {ms!r} ms since 1970 is outside the years 1-9999") from None
    return (f"{stamp.year:04d}-{stamp.month:02d}-{stamp.day:02d}T{stamp.hour:02d}:{stamp.minute:02d}:"
            f"{stamp.second:02d}.{frac}Z")


def _utc_or_none(ms: float | None) -> str | None:
    """:func:`utc_iso`, or None where the value is no valid time (metadata, kept as a number)."""
    try:
        return utc_iso(ms)
    except FileFormatError:
        return None


def _float(x: float) -> Any:
    if math.isfinite(x):
        return x
    return "NaN" if math.isnan(x) else ("Inf" if x > 0 else "-Inf")


def _array(arr: np.ndarray) -> Any:
    if arr.dtype.kind in "U":
        return _mat.text(arr)
    if arr.dtype.kind == "b":
        flat = [bool(x) for x in arr.ravel(order="F")]
        return flat[0] if arr.size == 1 else {"$matrix": [list(arr.shape), flat]}
    if arr.dtype.kind in "iuf":
        if arr.size == 1:
            x = arr.ravel()[0]
            return int(x) if arr.dtype.kind in "iu" else _float(float(x))
        if arr.size > MAX_INLINE:
            return _summary(arr)
        flat = [int(x) if arr.dtype.kind in "iu" else _float(float(x)) for x in arr.ravel(order="F")]
        return {"$matrix": [list(arr.shape), flat]}
    if arr.dtype.kind == "c":
        if arr.size > MAX_INLINE:
            return _summary(arr)
        flat = [[_float(float(x.real)), _float(float(x.imag))] for x in arr.ravel(order="F")]
        return {"$complex_matrix": [list(arr.shape), flat]}
    return {"$unsupported": str(arr.dtype)}


def _summary(arr: np.ndarray) -> dict[str, Any]:
    data = np.ascontiguousarray(arr)
    return {"$array": {"shape": list(arr.shape), "dtype": arr.dtype.str,
                       "sha256": hashlib.sha256(data.tobytes()).hexdigest()}}


def value_json(value: Any, depth: int = 0) -> Any:
    """A decoded MATLAB value as JSON-safe data (see the module docstring)."""
    if depth > 40:
        return {"$truncated": "nesting deeper than 40 levels"}
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _float(float(value))
    if isinstance(value, str):
        return value
    if _mat.opaque(value):
        return _object_json(value, depth)
    if isinstance(value, np.ndarray):
        if value.dtype == object:
            items = [value_json(v, depth + 1) for v in value.ravel(order="F")]
            if value.size == 0:
                return []
            if getattr(value, "classname", None):  # an object array
                return items if len(items) != 1 else items[0]
            return {"$cell": [list(value.shape), items]}
        if value.dtype.names:
            out = {}
            recs = [{n: value_json(rec[n], depth + 1) for n in value.dtype.names} for rec in value.ravel(order="F")]
            out = recs[0] if len(recs) == 1 else {"$struct_array": recs}
            return out
        return _array(value)
    return {"$unsupported": type(value).__name__}


def _object_json(obj: Any, depth: int) -> Any:
    cls = _mat.classname(obj)
    p = _mat.props(obj)
    if cls == "time":
        ms = _mat.number(p.get("utc_epoch_milli"))
        return {"$time": {"utc_epoch_milli": None if ms is None else _float(ms), "utc": _utc_or_none(ms)}}
    if cls == "unit":
        try:
            return {"$unit": unit_str(ltpda_unit(p))}
        except UnitError as exc:
            return {"$unit_unconverted": str(exc)}
    if cls == "plist":
        return {"$plist": plist_dict(obj, depth + 1)}
    if cls == "paramValue":
        opts = p.get("options")
        idx = _mat.number(p.get("valIndex"))
        items = list(np.asarray(opts, dtype=object).ravel(order="F")) if isinstance(opts, np.ndarray) else []
        if idx is not None and 1 <= idx <= len(items):
            return value_json(items[int(idx) - 1], depth + 1)
        return {"$paramValue": value_json(opts, depth + 1)}
    out: dict[str, Any] = {"$class": cls}
    for key in ("name", "UUID"):
        if key in p and not _mat.is_empty(p[key]):
            try:
                out[key] = _mat.text(p[key])
            except TypeError:
                pass
    return out


def plist_dict(pl: Any, depth: int = 0) -> dict[str, Any]:
    """An LTPDA plist (or array of them) as ``{KEY: value}`` (keys as LTPDA stores them)."""
    out: dict[str, Any] = {}
    for one in _mat.objects(pl):
        for par in _mat.objects(_mat.props(one).get("params")):
            pp = _mat.props(par)
            key = _mat.text(pp.get("key"))
            out[key] = value_json(pp.get("val"), depth + 1)
    return out


def param_info(pl: Any) -> list[dict[str, Any]]:
    """Parameters of a plist with their value, description and (for paramValue) units."""
    out = []
    for one in _mat.objects(pl):
        for par in _mat.objects(_mat.props(one).get("params")):
            pp = _mat.props(par)
            val = pp.get("val")
            units = None
            if _mat.classname(val) == "paramValue":
                prop = _mat.props(val).get("property")
                if isinstance(prop, np.ndarray) and prop.dtype.names and "units" in prop.dtype.names:
                    uobj = prop.ravel()[0]["units"]
                    if _mat.opaque(uobj):
                        units = _mat.props(uobj)
            out.append({"key": _mat.text(pp.get("key")), "value": value_json(val),
                        "description": _mat.text(pp.get("desc")), "units_props": units})
    return out


def creator_dict(obj: Any) -> dict[str, Any]:
    """An LTPDA ``provenance`` object (creator) as a dict of strings."""
    return {k: _safe_text(v) for k, v in _mat.props(obj).items()}


def _safe_text(v: Any) -> Any:
    try:
        return _mat.text(v)
    except TypeError:
        return value_json(v)


def _minfo(mi: Any) -> dict[str, Any]:
    p = _mat.props(mi)
    out = {"method": _safe_text(p.get("mname")), "class": _safe_text(p.get("mclass")),
           "package": _safe_text(p.get("mpackage")), "category": _safe_text(p.get("mcategory")),
           "version": _safe_text(p.get("mversion"))}
    children = [_minfo(c) for c in _mat.objects(p.get("children"))]
    if children:
        out["children"] = children
    return out


def history_tree(hist: Any, history_array: Any = None) -> dict[str, Any]:
    """Flatten an LTPDA history tree: ``{"root": uuid, "steps": [step, ...]}``, parents first.

    Each step holds ``uuid``, ``method``, ``class``, ``package``, ``category``, ``version``
    (LTPDA's method version hash), ``plist``, ``invars``, ``inputs`` (parent UUIDs),
    ``proctime_ms``, ``proctime_utc``, ``object_class`` and ``creator``.
    """
    by_uuid = {}
    for h in _mat.objects(history_array):
        uid = _safe_text(_mat.props(h).get("UUID"))
        by_uuid[uid] = h
    steps: dict[str, dict[str, Any]] = {}
    order: list[str] = []
    anonymous = [0]

    def parent_items(p: dict[str, Any]) -> list[tuple[bool, Any]]:
        """The parents in order: ``(True, history object)`` or ``(False, UUID not in the file)``."""
        items: list[tuple[bool, Any]] = [(True, parent) for parent in _mat.objects(p.get("inhists"))]
        inh = p.get("inhists")
        if (isinstance(inh, np.ndarray) and inh.dtype.kind == "U") or (
                isinstance(inh, np.ndarray) and inh.dtype == object and not _mat.objects(inh)):
            for ref in _mat.texts(inh):  # LTPDA 3.x stores parent UUIDs and a history array
                if ref in by_uuid:
                    items.append((True, by_uuid[ref]))
                elif ref:
                    items.append((False, ref))
        return items

    def enter(h: Any) -> tuple[str, dict[str, Any]]:
        p = _mat.props(h)
        uid = _safe_text(p.get("UUID"))
        if not uid:
            uid = f"anon-{anonymous[0]}"
            anonymous[0] += 1
        return uid, p

    def finish(uid: str, p: dict[str, Any], parents: list[str]) -> None:
        step = {"uuid": uid, **_minfo(p.get("methodInfo")), "plist": plist_dict(p.get("plistUsed")),
                "invars": _mat.texts(p.get("methodInvars")), "inputs": parents}
        ms = _mat.number(p.get("proctime")) if not _mat.is_empty(p.get("proctime")) else None
        step["proctime_ms"] = ms
        step["proctime_utc"] = utc_iso(ms, f"history step {uid} proctime") if ms is not None else None
        step["object_class"] = _safe_text(p.get("objectClass"))
        step["creator"] = creator_dict(p.get("creator")) if _mat.opaque(p.get("creator")) else {}
        steps[uid] = step
        order.append(uid)

    def visit(root: Any) -> str:
        """Depth first, parents before the step (an explicit stack: LTPDA histories of
        thousands of steps are ordinary and would exceed Python's recursion limit)."""
        uid, p = enter(root)
        if uid in steps:
            return uid
        stack = [(uid, p, parent_items(p), [])]
        active = {uid}
        while stack:
            uid, p, items, parents = stack[-1]
            if len(parents) == len(items):
                stack.pop()
                active.discard(uid)
                finish(uid, p, parents)
                if stack:
                    stack[-1][3].append(uid)
                continue
            is_object, item = items[len(parents)]
            if not is_object:
                parents.append(item)
                continue
            child, cp = enter(item)
            if child in steps:
                parents.append(child)
            elif child in active:
                raise FileFormatError(f"LTPDA history step {child} is its own ancestor (a cycle)")
            else:
                if len(stack) >= 100000:
                    raise FileFormatError("LTPDA history is nested deeper than 100000 steps")
                active.add(child)
                stack.append((child, cp, parent_items(cp), []))
        return uid

    roots = _mat.objects(hist)
    if not roots:
        return {"root": None, "steps": []}
    root = visit(roots[0])
    return {"root": root, "steps": [steps[k] for k in order]}
