"""Why do two results differ? The history diff.

Two histories are aligned by node id. Node ids are content hashes of (operation, version,
parameters, input ids), so two nodes with the same id head identical sub-graphs and need no
further look. Where the ids differ, the two nodes are compared field by field (operation,
version, parameters, leaf data) and their inputs are aligned by position and compared in
turn. A node whose own operation, version and parameters agree differs only because one of
its inputs does; it is a consequence, not a cause, and is reported only as part of the path.

The result lists the causes from the first divergence (the most upstream one, nearest the
leaves) downwards, each with the path of operations that carries it to the compared output.

>>> import ltpda_py as lp
>>> a = lp.noise.white(fs=1.0, nsecs=10, sigma=1.0, seed=1) * 2.0
>>> b = lp.noise.white(fs=1.0, nsecs=10, sigma=1.0, seed=2) * 2.0
>>> d = lp.diff(a, b)
>>> d.identical, d.changes[0].kind, d.changes[0].key, d.changes[0].old, d.changes[0].new
(False, 'parameter', 'seed', 1, 2)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .canonical import dumps
from .errors import LtpdaError
from .history import History, Node

__all__ = ["Change", "HistoryDiff", "diff"]


@dataclass(frozen=True)
class Change:
    """One cause of a difference between two histories.

    Attributes
    ----------
    kind : str
        ``"operation"``, ``"version"``, ``"parameter"``, ``"leaf data"``, ``"inputs"`` (the
        number of inputs differs) or ``"selector"`` (a different output of the same node).
    op_a, op_b : str
        Operation of the two nodes (equal unless ``kind == "operation"``).
    node_a, node_b : str
        The two node ids.
    key : str or None
        The parameter name (``"parameter"`` and ``"leaf data"``).
    old, new : Any
        The values in the first and in the second history (canonical JSON values; for leaf
        data, a numeric summary of each array).
    path : tuple of str
        Operations from the compared output (first) down to this node (last).
    depth : int
        Number of operations between the output and this node (0 for the output itself).
    """

    kind: str
    op_a: str
    op_b: str
    node_a: str
    node_b: str
    key: str | None = None
    old: Any = None
    new: Any = None
    path: tuple[str, ...] = ()
    depth: int = 0
    detail: dict[str, Any] = field(default_factory=dict)

    def describe(self) -> str:
        """One line of text, as the CLI prints it."""
        where = " ← ".join(self.path)
        if self.kind == "operation":
            what = f"operation {self.op_a!r} → {self.op_b!r}"
        elif self.kind == "version":
            what = f"{self.op_a}: version {self.old} → {self.new}"
        elif self.kind == "parameter":
            what = f"{self.op_a}: parameter {self.key}: {_short(self.old)} → {_short(self.new)}"
        elif self.kind == "leaf data":
            what = f"{self.op_a}: data {self.key}: {_summary_text(self.old)} → {_summary_text(self.new)}"
            if "max_abs_diff" in self.detail:
                what += f" (max |Δ| = {self.detail['max_abs_diff']:.6g} at {self.detail['n_differ']} elements)"
        elif self.kind == "inputs":
            what = f"{self.op_a}: {self.old} inputs → {self.new} inputs"
        else:
            what = f"{self.op_a}: output {self.old!r} → {self.new!r}"
        return f"{what}   [in {where}]"

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form (``ltpda diff --json``)."""
        return {"kind": self.kind, "op_a": self.op_a, "op_b": self.op_b, "node_a": self.node_a,
                "node_b": self.node_b, "key": self.key, "old": self.old, "new": self.new,
                "path": list(self.path), "depth": self.depth, "detail": self.detail}


@dataclass(frozen=True)
class HistoryDiff:
    """The differences between two histories, causes first (most upstream first)."""

    id_a: str
    id_b: str
    changes: tuple[Change, ...]

    @property
    def identical(self) -> bool:
        """True when both histories are the same computation (same node id and output)."""
        return not self.changes

    def __bool__(self) -> bool:
        """True when the histories differ (``if lp.diff(a, b): ...``)."""
        return bool(self.changes)

    def __str__(self) -> str:
        if self.identical:
            return f"identical histories ({self.id_a[:12]})"
        lines = [f"histories differ: {self.id_a[:12]} vs {self.id_b[:12]}, {len(self.changes)} cause(s), "
                 "first divergence first:"]
        lines += [f"  {i + 1}. {c.describe()}" for i, c in enumerate(self.changes)]
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"<HistoryDiff {'identical' if self.identical else f'{len(self.changes)} change(s)'}>"

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form: ``{"identical", "a", "b", "changes": [...]}``."""
        return {"identical": self.identical, "a": self.id_a, "b": self.id_b,
                "changes": [c.to_dict() for c in self.changes]}


def diff(a: Any, b: Any) -> HistoryDiff:
    """Compare the histories of two analysis objects (or two :class:`History` objects).

    Parameters
    ----------
    a, b : AnalysisObject or History
        The two results; each must carry a history.

    Returns
    -------
    HistoryDiff
        ``identical`` when both are the same computation; otherwise the causes, from the
        first divergence (nearest the leaves) downwards.

    Raises
    ------
    LtpdaError
        If either argument has no history.
    """
    ha, hb = _history(a, "a"), _history(b, "b")
    walker = _Walker()
    walker.walk(ha.node, ha.selector, hb.node, hb.selector, ())
    order = sorted(range(len(walker.changes)), key=lambda i: (-walker.changes[i].depth, i))
    return HistoryDiff(ha.node.id, hb.node.id, tuple(walker.changes[i] for i in order))


def _history(obj: Any, argument: str) -> History:
    hist = obj if isinstance(obj, History) else getattr(obj, "history", None)
    if not isinstance(hist, History):
        raise LtpdaError(f"{argument}: expected an analysis object with a history or a History, "
                         f"got {type(obj).__name__}")
    return hist


def _label(node: Node) -> str:
    name = node.params.get("name")
    return f"{node.op}({name})" if isinstance(name, str) and name else node.op


class _Walker:
    def __init__(self) -> None:
        self.changes: list[Change] = []
        self.seen: set[tuple[str, str, str, str]] = set()

    def walk(self, na: Node, sa: Any, nb: Node, sb: Any, path: tuple[str, ...]) -> None:
        if na.id == nb.id and sa == sb:
            return
        key = (na.id, repr(sa), nb.id, repr(sb))
        if key in self.seen:
            return
        self.seen.add(key)
        here = (*path, _label(na) if na.op == nb.op else f"{_label(na)} | {_label(nb)}")
        base = {"op_a": na.op, "op_b": nb.op, "node_a": na.id, "node_b": nb.id, "path": here, "depth": len(path)}
        if na.id == nb.id:
            self.changes.append(Change("selector", old=sa, new=sb, **base))
            return
        if na.op != nb.op:
            self.changes.append(Change("operation", **base))
        elif na.version != nb.version:
            self.changes.append(Change("version", old=na.version, new=nb.version, **base))
        else:
            self._params(na, nb, base)
        if len(na.inputs) != len(nb.inputs):
            self.changes.append(Change("inputs", old=len(na.inputs), new=len(nb.inputs), **base))
        for (pa, qa), (pb, qb) in zip(na.inputs, nb.inputs):
            self.walk(pa, qa, pb, qb, here)

    def _params(self, na: Node, nb: Node, base: dict[str, Any]) -> None:
        pa, pb = na.params, nb.params
        for key in sorted(set(pa) | set(pb)):
            va, vb = pa.get(key, _MISSING), pb.get(key, _MISSING)
            if _same(va, vb):
                continue
            blobs_a, blobs_b = _blob_refs(va), _blob_refs(vb)
            if blobs_a and blobs_b and len(blobs_a) == len(blobs_b) and _strip(va) == _strip(vb):
                for ia, ib in zip(blobs_a, blobs_b):
                    if ia != ib:
                        xa, xb = na.blobs.get(ia), nb.blobs.get(ib)
                        self.changes.append(Change("leaf data", key=key, old=_array_summary(ia, xa),
                                                   new=_array_summary(ib, xb), detail=_array_delta(xa, xb), **base))
                continue
            self.changes.append(Change("parameter", key=key, old=_plain(va), new=_plain(vb), **base))


_MISSING = {"$missing": True}


def _same(va: Any, vb: Any) -> bool:
    """True when two canonical parameter values are the same record: their canonical JSON
    texts are equal (Python's ``==`` takes ``0.0`` for ``-0.0``, ``1`` for ``1.0`` and ``True``
    for ``1``, which are different parameters, different node ids and may be different
    results)."""
    return va == vb and dumps(va) == dumps(vb)


def _blob_refs(value: Any) -> list[str]:
    if isinstance(value, dict):
        if set(value) == {"$blob"}:
            return [value["$blob"]]
        return [b for v in value.values() for b in _blob_refs(v)]
    if isinstance(value, list):
        return [b for v in value for b in _blob_refs(v)]
    return []


def _strip(value: Any) -> Any:
    """``value`` with every blob id blanked (to see whether only the blob contents differ)."""
    if isinstance(value, dict):
        return {"$blob": "*"} if set(value) == {"$blob"} else {k: _strip(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _plain(value: Any) -> Any:
    """Canonical JSON value shown to the user (the tagged forms are kept; missing → None)."""
    return None if value is _MISSING else value


def _array_summary(bid: str, arr: np.ndarray | None) -> dict[str, Any]:
    out: dict[str, Any] = {"blob": bid[:12]}
    if arr is None:
        return out
    out.update(dtype=str(arr.dtype), shape=list(arr.shape))
    if arr.size and arr.dtype.kind in "biuf":
        finite = arr[np.isfinite(arr)] if arr.dtype.kind == "f" else arr
        if finite.size:
            out.update(min=float(finite.min()), max=float(finite.max()), mean=float(finite.mean()))
    return out


def _array_delta(xa: np.ndarray | None, xb: np.ndarray | None) -> dict[str, Any]:
    if xa is None or xb is None or xa.shape != xb.shape or xa.dtype.kind not in "biufc" or xb.dtype.kind not in "biufc":
        return {}
    with np.errstate(invalid="ignore"):
        d = np.abs(xa.astype(complex if "c" in (xa.dtype.kind, xb.dtype.kind) else float) - xb)
    differ = ~((xa == xb) | (np.isnan(xa) & np.isnan(xb)) if xa.dtype.kind in "fc" else (xa == xb))
    finite = d[np.isfinite(d)]
    return {"n_differ": int(differ.sum()), "max_abs_diff": float(finite.max()) if finite.size else float("nan")}


def _short(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _summary_text(s: dict[str, Any]) -> str:
    if "mean" in s:
        return f"{s['blob']} {s['dtype']}{tuple(s['shape'])} mean={s['mean']:.6g} [{s['min']:.6g}, {s['max']:.6g}]"
    return f"{s['blob']}" + (f" {s['dtype']}{tuple(s['shape'])}" if "dtype" in s else "")
