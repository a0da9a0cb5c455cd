"""History nodes: a Merkle DAG of operations.

A :class:`Node` is one call of a registered operation. Its identity is the hash of exactly
``(operation name, operation version, canonical parameters, input ids and selectors)``; the
same computation therefore has the same id on any machine and in any session. Provenance (UTC
time, user, host, versions) is stored beside the node and is not part of the id.

An analysis object refers to the node that made it through a :class:`History`: the node plus
a *selector* that picks one output of a multi-output operation (``None`` for the only
output, a member name or an index otherwise).

Nodes are immutable and are never kept in a global table: they live as long as an object
refers to them.
"""

from __future__ import annotations

import getpass
import hashlib
import json
import platform
import socket
import sys
from collections.abc import Iterator, Mapping
from functools import cache
from hashlib import sha256 as _sha256
from time import time as _now
from typing import Any

import numpy as np

from .buffers import own
from .canonical import decode, dumps, same_node

__all__ = ["Node", "History", "environment", "node_id", "same_node", "FORMAT"]

#: Version of the node-hash recipe; part of every id.
FORMAT = "ltpda_py.node/1"

Selector = str | int | None


def node_id(op: str, version: int, params_json: str, inputs: tuple[tuple[str, Selector], ...]) -> str:
    """The content id of a node: SHA-256 of its identity fields (40 hex digits)."""
    parts = [FORMAT, op, str(version), params_json]
    parts.extend(f"{nid}:{_sel(sel)}" for nid, sel in inputs)
    return hashlib.sha256("\x1f".join(parts).encode()).hexdigest()[:40]


def _node_id_of(node: Node) -> str:
    """:func:`node_id` of ``node``, whose inputs' ids are known (the same text, hashed)."""
    text = f"{FORMAT}\x1f{node.op}\x1f{node.version}\x1f{node.params_json}"
    for parent, sel in node.inputs:
        text += f"\x1f{parent._id}:{'null' if sel is None else _sel(sel)}"
    return _sha256(text.encode()).hexdigest()[:40]


def _compute_ids(node: Node) -> str:
    """Fill in the ids of ``node`` and of every ancestor whose id is not known yet.

    Ids are computed lazily, on first use (most intermediate results are never asked for
    theirs); the walk is iterative, so a chain of any length needs no recursion.
    """
    stack = [node]
    while stack:
        top = stack[-1]
        if top._id is not None:
            stack.pop()
            continue
        missing = [parent for parent, _ in top.inputs if parent._id is None]
        if missing:
            stack.extend(missing)
            continue
        object.__setattr__(top, "_id", _node_id_of(top))
        stack.pop()
    return node._id


def _sel(sel: Selector) -> str:
    if sel is None:
        return "null"
    if isinstance(sel, int):
        return str(sel)
    return dumps(sel)


@cache
def environment() -> dict[str, str]:
    """Provenance of this process: user, host, Python and package versions (not in the id)."""
    from importlib import metadata

    env = {
        "user": _safe(getpass.getuser),
        "host": _safe(socket.gethostname),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
    }
    for pkg in ("ltpda_py", "numpy", "scipy", "astropy", "xarray", "h5netcdf", "networkx"):
        try:
            env[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            env[pkg] = "unknown"
    return env


def _safe(fn: Any) -> str:
    try:
        return str(fn())
    except Exception:  # pragma: no cover - provenance must never break a computation
        return "unknown"


class Node:
    """One recorded operation call.

    Parameters
    ----------
    op, version
        Registered operation name and version.
    params_json
        Canonical JSON of the full parameters (defaults included), inputs as ``{"$in": k}``.
    inputs
        ``(node, selector)`` for each input analysis object, in order.
    blobs
        Literal arrays referenced by the parameters, by blob id.
    provenance
        Free-form provenance; defaults to the UTC time and :func:`environment`.
    """

    __slots__ = ("_id", "_params", "blobs", "inputs", "op", "params_json", "provenance", "version")

    def __init__(
        self,
        op: str,
        version: int,
        params_json: str,
        inputs: tuple[tuple[Node, Selector], ...] = (),
        blobs: Mapping[str, np.ndarray] | None = None,
        provenance: Mapping[str, Any] | None = None,
        id: str | None = None,
    ) -> None:
        sset = object.__setattr__
        sset(self, "op", op)
        sset(self, "version", version if type(version) is int else int(version))
        sset(self, "params_json", params_json)
        sset(self, "inputs", inputs if type(inputs) is tuple else tuple(inputs))
        owned = {k: own(v, exclusive=True) if isinstance(v, np.ndarray) else v
                 for k, v in blobs.items()} if blobs else {}
        sset(self, "blobs", owned)  # literal arrays nobody can write (core/buffers.py)
        sset(self, "provenance", provenance if provenance is not None else {"utc": _now()})
        sset(self, "_id", None)  # computed on first use (see the ``id`` property); ``_params`` too
        if id is not None:
            computed = self.id
            if id != computed:
                from .errors import TamperError

                raise TamperError(
                    f"history node {id[:12]} ({op}): stored id does not match its content "
                    f"(recomputed {computed[:12]}); its parameters or inputs were edited"
                )

    @property
    def id(self) -> str:
        """The content id: SHA-256 of (op, version, canonical parameters, input ids and selectors)."""
        nid = self._id
        return nid if nid is not None else _compute_ids(self)

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError("history nodes are immutable")

    @property
    def params(self) -> dict[str, Any]:
        """Canonical parameters as a dict (inputs as ``{"$in": k}``, arrays as blob refs)."""
        try:
            return self._params
        except AttributeError:
            object.__setattr__(self, "_params", json.loads(self.params_json))
            return self._params

    def call_arguments(self, inputs: list[Any]) -> dict[str, Any]:
        """Parameters decoded into call values, with ``inputs`` substituted for references."""
        return decode(self.params, inputs, self.blobs)

    def ancestors(self) -> list[Node]:
        """This node and all its ancestors, parents before children (topological order)."""
        order: list[Node] = []
        seen: set[str] = set()
        stack: list[tuple[Node, bool]] = [(self, False)]
        while stack:
            node, expanded = stack.pop()
            if expanded:
                order.append(node)
                continue
            if node.id in seen:
                continue
            seen.add(node.id)
            stack.append((node, True))
            for parent, _ in reversed(node.inputs):
                if parent.id not in seen:
                    stack.append((parent, False))
        return order

    def __repr__(self) -> str:
        return f"Node({self.op!r} v{self.version}, id={self.id[:12]}, inputs={len(self.inputs)})"


class History:
    """The history of one analysis object: the node that made it and an output selector."""

    __slots__ = ("node", "selector", "source")

    def __init__(self, node: Node, selector: Selector = None, source: str | None = None) -> None:
        object.__setattr__(self, "node", node)
        object.__setattr__(self, "selector", selector)
        object.__setattr__(self, "source", source)

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError("history is immutable")

    @property
    def id(self) -> str:
        """Id of the producing node."""
        return self.node.id

    @property
    def op(self) -> str:
        """Name of the producing operation."""
        return self.node.op

    def nodes(self) -> list[Node]:
        """All nodes of the history, parents first."""
        return self.node.ancestors()

    def __iter__(self) -> Iterator[Node]:
        return iter(self.nodes())

    def __len__(self) -> int:
        return len(self.nodes())

    def __repr__(self) -> str:
        sel = "" if self.selector is None else f"[{self.selector!r}]"
        return f"History({self.node.op}{sel}, id={self.node.id[:12]}, nodes={len(self)})"


def provenance_json(node: Node) -> str:
    """Provenance of a node as JSON, with the process environment merged in."""
    prov = dict(environment())
    prov.update(node.provenance)
    return dumps(prov)
