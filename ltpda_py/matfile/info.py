"""A readable summary of what an LTPDA MAT-file holds (for ``ltpda info``)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from . import _mat
from ._history import history_tree
from .read import _entries, _path_arg

__all__ = ["describe"]


def _text_or_repr(value: Any) -> str:
    """A char field as text, or a short description of what is there instead."""
    try:
        return _mat.text(value)
    except TypeError:
        arr = np.asarray(value)
        return f"<{arr.dtype} of shape {arr.shape}, not text>"


def _summary(obj: Any) -> str:
    cls = _mat.classname(obj)
    p = _mat.props(obj)
    name = _text_or_repr(p.get("name"))
    parts = [f"{cls} {name!r}"]
    if cls == "ao" and _mat.opaque(p.get("data")):
        data = p["data"]
        dp = _mat.props(data)
        y = dp.get("y", _mat.props(dp.get("yaxis")).get("data") if _mat.opaque(dp.get("yaxis")) else None)
        parts.append(f"{_mat.classname(data)} n={0 if y is None else getattr(y, 'size', 0)}")
        if "fs" in dp and not _mat.is_empty(dp["fs"]):
            try:
                parts.append(f"fs={_mat.number(dp['fs']):g} Hz")
            except TypeError as exc:  # a summary shows what is there; read_ltpda refuses it
                parts.append(f"fs unreadable ({exc})")
    elif cls == "ssm":
        ins = [_text_or_repr(_mat.props(pt).get("name")) for b in _mat.objects(p.get("inputs"))
               for pt in _mat.objects(_mat.props(b).get("ports"))]
        outs = [_text_or_repr(_mat.props(pt).get("name")) for b in _mat.objects(p.get("outputs"))
                for pt in _mat.objects(_mat.props(b).get("ports"))]
        parts.append(f"inputs={ins} outputs={outs}")
    elif cls == "collection":
        parts.append(f"{len(_mat.objects(p.get('objs')))} objects")
    if "UUID" in p and not _mat.is_empty(p["UUID"]):
        parts.append(f"UUID {_text_or_repr(p['UUID'])}")
    if "hist" in p:
        tree = history_tree(p.get("hist"), p.get("historyArray"))
        chain = " <- ".join(f"{s['method']}" for s in reversed(tree["steps"]))
        if chain:
            parts.append(f"LTPDA history: {chain}")
    return ", ".join(parts)


def describe(path: str | os.PathLike[str]) -> str:
    """Several lines: file, SHA-256, and one line per LTPDA object (class, name, data, history)."""
    full = _path_arg(path)
    mf = _mat.read_matfile(full)
    lines = [f"{full}", f"  sha256 {mf.sha256}"]
    for where, obj in _entries(mf):
        lines.append(f"  {where.rsplit(': ', 1)[-1]}: {_summary(obj)}")
    return "\n".join(lines)
