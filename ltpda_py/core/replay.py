"""Replay: re-execute a history from its leaves and check the result against the stored one.

Replay walks the DAG in topological order, runs each node once (shared sub-graphs are run
once and reused), looks each operation up in the registry by name and version, and calls it
with the node's recorded parameters. The recomputed node must have the same id as the stored
one (it does by construction unless the installation's operations bind parameters
differently), and the recomputed data are compared with the stored data: bit-exact by
default (``rtol=0``), or within an explicit tolerance for replays in another environment.

A file whose hashes were recomputed can still ask for any recorded computation, for example
``noise.white`` with ``nsecs = 1e13``. Before a node runs, replay estimates the number of
elements it will make, from the operation's own estimator (``size=`` of
:func:`~ltpda_py.core.registry.operation`) or from a generic rule on the recorded parameters
(``fs * nsecs``, ``fs * total``, ``fs * duration``), and refuses above
:data:`MAX_ELEMENTS` (default ``10**9`` elements, 8 GB of float64; set the environment
variable ``LTPDA_REPLAY_MAX_ELEMENTS`` or pass ``max_elements=``). The recorded parameters
must be exactly those of the operation.
"""

from __future__ import annotations

import inspect
import math
import os
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from .errors import ReplayError
from .history import Node, Selector
from .progress import progress
from .registry import lookup, run_unrecorded

__all__ = ["replay", "replay_many", "compare", "select_output", "execute_node", "estimate_elements", "MAX_ELEMENTS"]


def _env_limit() -> int:
    text = os.environ.get("LTPDA_REPLAY_MAX_ELEMENTS", "")
    try:
        return int(float(text)) if text else 10**9
    except ValueError:
        return 10**9


#: Largest number of elements one replayed node may make (see the module docstring).
MAX_ELEMENTS = _env_limit()

_LENGTH_PARAMS = ("nsecs", "total", "duration")


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value)


def estimate_elements(spec: Any, args: Mapping[str, Any]) -> float | None:
    """Estimated number of elements a call of ``spec`` with ``args`` makes, or None if unknown."""
    if spec.size is not None:
        return float(spec.size(args))
    fs = _number(args.get("fs"))
    if fs is None:
        return None
    lengths = [x for x in (_number(args.get(k)) for k in _LENGTH_PARAMS) if x is not None]
    if not lengths:
        return None
    return abs(fs) * max(abs(x) for x in lengths)


def select_output(result: Any, selector: Selector, node: Node) -> Any:
    """The output of ``result`` that ``selector`` names."""
    if selector is None:
        return result
    try:
        return result[selector]
    except (KeyError, IndexError, TypeError):
        raise ReplayError(f"node {node.id[:12]} ({node.op}) has no output {selector!r}") from None


class _Runner:
    """Runs nodes once each, in topological order, freeing results nobody needs any more."""

    def __init__(self, roots: list[Node], rerecord: bool = False, max_elements: float | None = None) -> None:
        self.rerecord = rerecord
        self.max_elements = MAX_ELEMENTS if max_elements is None else max_elements
        order: list[Node] = []
        seen: set[str] = set()
        for root in roots:
            for node in root.ancestors():
                if node.id not in seen:
                    seen.add(node.id)
                    order.append(node)
        self.order = order
        self.pending: dict[str, int] = {}
        for node in order:
            for parent, _ in node.inputs:
                self.pending[parent.id] = self.pending.get(parent.id, 0) + 1
        for root in roots:
            self.pending[root.id] = self.pending.get(root.id, 0) + 1
        self.results: dict[str, Any] = {}

    def release(self, node_id: str) -> None:
        """One consumer of ``node_id`` is done with it."""
        self.pending[node_id] -= 1
        if self.pending[node_id] == 0:
            self.results.pop(node_id, None)

    def run_node(self, node: Node) -> Any:
        inputs = [select_output(self.results[parent.id], sel, parent) for parent, sel in node.inputs]
        result = execute_node(node, inputs, rerecord=self.rerecord, max_elements=self.max_elements)
        self.results[node.id] = result
        for parent, _ in node.inputs:
            self.release(parent.id)
        return result


def execute_node(node: Node, inputs: list[Any], *, rerecord: bool = False, max_elements: float | None = None) -> Any:
    """Run one stored node's operation on its (already selected) ``inputs``; the node is attached.

    The recorded parameters must be exactly those of the registered operation, and the output
    size estimated from them must be within ``max_elements`` (default :data:`MAX_ELEMENTS`).
    With ``rerecord`` the call goes through the recording wrapper and must record the same id.

    Raises
    ------
    ReplayError
        Naming the node, when it cannot or must not run, or when it fails.
    """
    limit = MAX_ELEMENTS if max_elements is None else max_elements
    spec = lookup(node.op, node.version)
    args = node.call_arguments(inputs)
    if set(args) != set(spec.signature.parameters):
        raise ReplayError(f"node {node.id[:12]} ({node.op} v{node.version}): recorded parameters "
                          f"{sorted(args)} are not those of the operation {sorted(spec.signature.parameters)}")
    size = estimate_elements(spec, args)
    if size is not None and not (math.isfinite(size) and size <= limit):
        raise ReplayError(f"node {node.id[:12]} ({node.op} v{node.version}) would make about {size:.3g} "
                          f"elements, above the replay limit of {limit:.3g} "
                          "(LTPDA_REPLAY_MAX_ELEMENTS or max_elements=); not run")
    ordered = {p: args[p] for p in spec.signature.parameters if p in args}
    bound = inspect.BoundArguments(spec.signature, ordered)  # type: ignore[arg-type]
    try:
        if rerecord:
            result = spec.wrapper(*bound.args, **bound.kwargs)
        else:
            result = run_unrecorded(spec, node, bound.args, bound.kwargs)
    except Exception as exc:
        raise ReplayError(f"replaying node {node.id[:12]} ({node.op} v{node.version}) failed: "
                          f"{type(exc).__name__}: {exc}") from exc
    new_hist = _any_history(result)
    if new_hist is not None and new_hist.node.id != node.id:
        raise ReplayError(f"node {node.id[:12]} ({node.op}): replay recorded a different node "
                          f"{new_hist.node.id[:12]}; parameters bind differently in this installation")
    return result


def _any_history(result: Any) -> Any:
    if isinstance(result, tuple):
        return result[0].history if result else None
    return getattr(result, "history", None)


def compare(stored: Any, new: Any, *, rtol: float = 0.0, atol: float = 0.0, where: str = "") -> str | None:
    """Describe the first difference between two analysis objects, or None if they agree."""
    if type(stored) is not type(new):
        return f"{where}type {type(new).__name__} != stored {type(stored).__name__}"
    if getattr(stored, "_members", None) is not None:
        if list(stored.names) != list(new.names):
            return f"{where}members {list(new.names)} != stored {list(stored.names)}"
        for key in stored.names:
            diff = compare(stored[key], new[key], rtol=rtol, atol=atol, where=f"{where}{key}: ")
            if diff:
                return diff
        return None
    if stored.name != new.name:
        return f"{where}name {new.name!r} != stored {stored.name!r}"
    su, nu = getattr(stored, "units", None), getattr(new, "units", None)
    if su != nu:
        return f"{where}units {nu} != stored {su}"
    if stored._meta() != new._meta():
        return f"{where}metadata {new._meta()} != stored {stored._meta()}"
    sa, na = stored._data_arrays(), new._data_arrays()
    if sa.keys() != na.keys():
        return f"{where}data fields {sorted(na)} != stored {sorted(sa)}"
    for key, a in sa.items():
        b = na[key]
        if a.shape != b.shape:
            return f"{where}{key}: shape {b.shape} != stored {a.shape}"
        if rtol == 0.0 and atol == 0.0:
            if a.dtype != b.dtype:
                return f"{where}{key}: dtype {b.dtype} != stored {a.dtype}"
            if a.tobytes() != b.tobytes():
                av = np.ascontiguousarray(a).view(np.uint8).reshape(a.size, -1) if a.size else a
                bv = np.ascontiguousarray(b).view(np.uint8).reshape(b.size, -1) if b.size else b
                bad = np.flatnonzero(np.any(av != bv, axis=1))
                return (f"{where}{key}: not bit-identical ({bad.size} of {a.size} values differ, "
                        f"first at index {bad[0]})")
        elif not np.allclose(b, a, rtol=rtol, atol=atol, equal_nan=True):
            err = np.nanmax(np.abs(b - a) / np.maximum(np.abs(a), np.finfo(float).tiny))
            return f"{where}{key}: differs beyond rtol={rtol}, atol={atol} (max relative difference {err:.3g})"
    return None


def replay_many(objects: Iterable[Any], *, rtol: float = 0.0, atol: float = 0.0,
                rerecord: bool = False, max_elements: float | None = None) -> list[tuple[Any, Any, str | None]]:
    """Replay several objects sharing one run of every common node.

    By default each node's implementation runs on its recorded (already canonical) parameters
    and the result is attached to the stored node, whose id was verified when it was loaded.
    With ``rerecord=True`` every call goes through the public wrapper again and the recorded
    node id must come out identical (slower; checks that this installation binds and
    normalises parameters as the one that made the history).

    Returns ``(stored, new, difference-or-None)`` per object, in the order given. Nodes run in
    topological order and each result is freed as soon as its last consumer has run, so memory
    stays at the working set of the pipeline, not its whole history. A node estimated to make
    more than ``max_elements`` elements (default :data:`MAX_ELEMENTS`) is refused.
    """
    objs = list(objects)
    runner = _Runner([o.history.node for o in objs], rerecord, max_elements)
    by_root: dict[str, list[int]] = {}
    for i, o in enumerate(objs):
        by_root.setdefault(o.history.node.id, []).append(i)
    out: list[tuple[Any, Any, str | None] | None] = [None] * len(objs)
    for node in progress(runner.order, desc="replay", unit="node", min_items=50):
        result = runner.run_node(node)
        for i in by_root.get(node.id, ()):
            obj = objs[i]
            new = select_output(result, obj.history.selector, node)
            out[i] = (obj, new, compare(obj, new, rtol=rtol, atol=atol))
            runner.release(node.id)
    return out  # type: ignore[return-value]


def replay(obj: Any, *, rtol: float = 0.0, atol: float = 0.0, rerecord: bool = False,
           max_elements: float | None = None) -> Any:
    """Re-create ``obj`` from its history alone and check it against ``obj``.

    Parameters
    ----------
    obj
        An analysis object (typically loaded from a file).
    rtol, atol
        Tolerances of the comparison; ``0`` (default) demands bit-identical data.
    rerecord
        Re-run every node through the recording wrapper and require identical node ids.
    max_elements
        Refuse a node estimated to make more elements (default :data:`MAX_ELEMENTS`).

    Returns
    -------
    The re-created object (with an identical history).

    Raises
    ------
    ReplayError
        Naming the node whose output differs, that failed to run, or that would exceed the
        size limit.
    UnknownOperationError
        If an operation (or version) of the history is not known to this installation.
    """
    ((_, new, diff),) = replay_many([obj], rtol=rtol, atol=atol, rerecord=rerecord, max_elements=max_elements)
    if diff:
        node = obj.history.node
        raise ReplayError(f"replay of {obj.name!r} diverges at node {node.id[:12]} ({node.op} v{node.version}): {diff}")
    return new
