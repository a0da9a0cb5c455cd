"""Moving analysis objects between processes without pickling them.

Analysis objects refuse ``pickle`` (their history must not be forged or lost in transit). A
*payload* is what the storage protocol of ``core`` already defines — the object's type name,
its named arrays, JSON-safe metadata, units, name and description — plus its history as plain
node records (operation, version, canonical parameters, input ids and selectors, blob arrays),
parents first. Payloads hold only numpy arrays, strings, numbers, lists and dicts, so Dask can
ship them; no code travels. Rebuilding a payload recomputes every node id from its content
(:class:`~ltpda_py.core.history.Node` refuses a record whose stored id does not match), so a
corrupted or forged payload is an error, never a silently different history.
"""

from __future__ import annotations

from typing import Any

from ..core.ao import AO_TYPES
from ..core.collection import Collection
from ..core.errors import TamperError
from ..core.history import History, Node
from ..core.units import parse_unit, unit_str

__all__ = ["to_payload", "from_payload"]


def _node_records(nodes: list[Node]) -> list[dict[str, Any]]:
    return [{"id": n.id, "op": n.op, "version": n.version, "params_json": n.params_json,
             "inputs": [[p.id, s] for p, s in n.inputs], "blobs": dict(n.blobs), "provenance": dict(n.provenance)}
            for n in nodes]


def _body(obj: Any) -> dict[str, Any]:
    hist = obj.history
    out: dict[str, Any] = {"type": type(obj).__name__, "name": obj.name, "description": obj.description,
                           "node": hist.node.id if hist is not None else None,
                           "selector": hist.selector if hist is not None else None}
    if isinstance(obj, Collection):
        out["members"] = [[k, _body(m)] for k, m in obj.items()]
        return out
    units = getattr(obj, "units", None)
    out["units"] = unit_str(units) if hasattr(units, "to_string") else ""
    out["arrays"] = {k: v for k, v in obj._data_arrays().items()}
    out["meta"] = obj._meta()
    return out


def to_payload(obj: Any) -> dict[str, Any]:
    """The object and its whole history as plain data (see the module docstring)."""
    nodes: dict[str, Node] = {}
    stack = [obj]
    while stack:
        o = stack.pop()
        if o.history is not None:
            for n in o.history.node.ancestors():
                nodes.setdefault(n.id, n)
        if isinstance(o, Collection):
            stack.extend(o.values())
    order = []
    seen: set[str] = set()
    for n in nodes.values():
        for a in n.ancestors():
            if a.id not in seen:
                seen.add(a.id)
                order.append(a)
    return {"format": "ltpda_py.payload/1", "nodes": _node_records(order), "object": _body(obj)}


def from_payload(payload: dict[str, Any]) -> Any:
    """Rebuild the object of :func:`to_payload`, re-verifying every node id."""
    if not isinstance(payload, dict) or payload.get("format") != "ltpda_py.payload/1":
        raise TamperError("payload: not an ltpda_py object payload")
    nodes: dict[str, Node] = {}
    for rec in payload["nodes"]:
        try:
            inputs = tuple((nodes[pid], sel) for pid, sel in rec["inputs"])
        except KeyError as exc:
            raise TamperError(f"payload: node {rec['id'][:12]} refers to unknown input {exc}") from None
        nodes[rec["id"]] = Node(rec["op"], rec["version"], rec["params_json"], inputs, rec["blobs"],
                                rec["provenance"], id=rec["id"])
    return _build(payload["object"], nodes)


def _build(body: dict[str, Any], nodes: dict[str, Node]) -> Any:
    cls = AO_TYPES.get(body["type"])
    if cls is None:
        raise TamperError(f"payload: unknown object type {body['type']!r}")
    if body["type"] == "Collection":
        obj = Collection._make(members={k: _build(m, nodes) for k, m in body["members"]}, name=body["name"],
                               description=body["description"])
    else:
        arrays = {}
        for k, v in body["arrays"].items():
            a = v.copy()
            a.setflags(write=False)
            arrays[k] = a
        obj = cls._from_stored(arrays, body["meta"], body["units"], body["name"], body["description"])
        parse_unit(body["units"])  # refuse an unparsable unit string early and clearly
    if body["node"] is None:
        return obj
    if body["node"] not in nodes:
        raise TamperError(f"payload: object {body['name']!r} refers to unknown node {body['node'][:12]}")
    return obj._with_history(History(nodes[body["node"]], body["selector"]))
