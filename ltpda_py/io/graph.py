"""History graphs: networkx, DOT, GraphML, W3C PROV-JSON and PNG drawings."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..core.canonical import dumps
from ..core.history import History, provenance_json

__all__ = ["history_graph", "to_dot", "to_prov", "write_graph", "draw_png"]


def history_graph(hist: History) -> Any:
    """The history as a :class:`networkx.DiGraph`.

    Nodes are node ids with attributes ``op``, ``version``, ``params`` (canonical JSON),
    ``label`` and ``is_output`` (the node that made the object); edges run from each input
    node to its consumer with attributes ``selector`` (JSON) and ``position`` (input index) of
    the first such input, and ``selectors`` / ``positions`` (JSON lists) of all of them, since
    several outputs of one node may feed the same consumer.
    """
    import networkx as nx

    g = nx.DiGraph()
    for node in hist.nodes():
        g.add_node(node.id, op=node.op, version=node.version, params=node.params_json,
                   label=f"{node.op}\n{node.id[:8]}", is_output=node.id == hist.node.id)
        for k, (parent, sel) in enumerate(node.inputs):
            if g.has_edge(parent.id, node.id):  # several outputs of one node feed this node
                edge = g.edges[parent.id, node.id]
                edge["selectors"] = dumps(json.loads(edge["selectors"]) + [sel])
                edge["positions"] = dumps(json.loads(edge["positions"]) + [k])
            else:
                g.add_edge(parent.id, node.id, selector=dumps(sel), position=k, selectors=dumps([sel]),
                           positions=dumps([k]))
    g.graph["output_selector"] = dumps(hist.selector)
    return g


def _dot_escape(text: str) -> str:
    return text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")


def to_dot(hist: History) -> str:
    """Graphviz DOT text of the history (no graphviz needed to produce it)."""
    lines = ["digraph history {", "  rankdir=TB;", '  node [shape=box, fontname="Helvetica"];']
    for node in hist.nodes():
        params = {k: v for k, v in node.params.items() if not (isinstance(v, dict) and "$in" in v)}
        short = ", ".join(f"{k}={json.dumps(v)[:24]}" for k, v in list(params.items())[:4])
        style = ', style=bold' if node.id == hist.node.id else ""
        label = _dot_escape(f"{node.op}\n{node.id[:8]}\n{short}")
        lines.append(f'  "{node.id}" [label="{label}"{style}];')
        for parent, sel in node.inputs:
            label = "" if sel is None else f' [label="{_dot_escape(str(sel))}"]'
            lines.append(f'  "{parent.id}" -> "{node.id}"{label};')
    lines.append("}")
    return "\n".join(lines) + "\n"


def _utc(value: Any) -> str | None:
    """A recorded Unix time as an xsd:dateTime (ISO 8601, UTC), or None."""
    import datetime as dt
    import math

    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    try:
        return dt.datetime.fromtimestamp(value, dt.UTC).isoformat()
    except (OverflowError, OSError, ValueError):
        return None


def _qname(text: str) -> str:
    """A string made safe for the local part of a PROV qualified name (percent-encoded)."""
    from urllib.parse import quote

    return quote(text, safe="")


def _content(obj: Any) -> dict[str, Any]:
    """PROV attributes of an analysis object: name, units, data hashes and one content hash."""
    import hashlib

    from ..core.canonical import blob_id
    from ..core.units import unit_str
    from ._cf import cf_units_string

    attrs: dict[str, Any] = {"prov:label": obj.name or type(obj).__name__, "ltpda:name": obj.name,
                             "ltpda:type": type(obj).__name__}
    units = getattr(obj, "units", None)
    if units is not None and hasattr(units, "physical_type"):
        attrs["ltpda:units"] = unit_str(units) or "1"
        attrs["ltpda:cf_units"] = cf_units_string(units)
    data = {k: blob_id(a) for k, a in obj._data_arrays().items()}
    if getattr(obj, "_members", None) is not None:
        data = {k: _content(m)["ltpda:content_hash"] for k, m in obj.items()}
    attrs["ltpda:data_hashes"] = dumps(data)
    text = dumps({"type": type(obj).__name__, "name": obj.name, "units": attrs.get("ltpda:units", ""),
                  "meta": obj._meta() if getattr(obj, "_members", None) is None else {}, "data": data})
    attrs["ltpda:content_hash"] = hashlib.sha256(text.encode()).hexdigest()[:40]
    return attrs


def _objects(obj: Any) -> list[Any]:
    out = [obj]
    if getattr(obj, "_members", None) is not None:
        for member in obj.values():
            out.extend(_objects(member))
    return out


def to_prov(source: Any) -> dict[str, Any]:
    """W3C PROV-JSON of a history, readable by the ``prov`` package.

    Parameters
    ----------
    source : History or analysis object
        With an object (or a Collection) the entities of the object and of all its members
        also carry ``ltpda:name``, ``ltpda:units`` (astropy's string; ``ltpda:cf_units`` the CF
        spelling), ``ltpda:data_hashes`` and ``ltpda:content_hash`` (SHA-256 over type, name,
        units, metadata and data hashes). A bare History knows no data: its entities carry
        the node id and output selector only.

    Returns
    -------
    dict
        Each node is an activity (``ltpda:op``, ``ltpda:version``, ``ltpda:params``,
        ``prov:startTime`` as an xsd:dateTime), associated with the software agent
        ``ltpda_py <version>`` (acting for the recorded user), and each output it made is an
        entity (wasGeneratedBy), used by its consumers (used) and derived from that node's
        inputs (wasDerivedFrom).
    """
    from ..core.history import environment

    hist = source if isinstance(source, History) else source.history
    known = {} if isinstance(source, History) else {
        (o.history.node.id, o.history.selector): o for o in _objects(source) if o.history is not None}
    version = environment().get("ltpda_py", "unknown")
    software = f"ltpda:software-ltpda_py-{_qname(version)}"
    doc: dict[str, Any] = {
        "prefix": {"ltpda": "urn:ltpda-py:", "prov": "http://www.w3.org/ns/prov#",
                   "xsd": "http://www.w3.org/2001/XMLSchema#"},
        "activity": {}, "entity": {}, "wasGeneratedBy": {}, "used": {}, "wasDerivedFrom": {},
        "agent": {software: {"prov:type": {"$": "prov:SoftwareAgent", "type": "prov:QUALIFIED_NAME"},
                             "prov:label": f"ltpda_py {version}", "ltpda:version": version}},
        "wasAssociatedWith": {}, "actedOnBehalfOf": {},
    }

    def entity(node_id: str, sel: Any) -> str:
        ent = f"ltpda:out-{node_id}" + ("" if sel is None else f"-{_qname(str(sel))}")
        if ent not in doc["entity"]:
            attrs: dict[str, Any] = {"ltpda:node": node_id}
            if sel is not None:
                attrs["ltpda:selector"] = dumps(sel)
            obj = known.get((node_id, sel))
            if obj is not None:
                attrs.update(_content(obj))
            doc["entity"][ent] = attrs
            produced[ent] = node_id
        return ent

    produced: dict[str, str] = {}
    outputs: dict[str, list[str]] = {}
    nodes = hist.nodes()
    for node in nodes:
        for parent, sel in node.inputs:
            outputs.setdefault(parent.id, []).append(entity(parent.id, sel))
    for node_id, sel in [(hist.node.id, hist.selector), *known]:
        outputs.setdefault(node_id, []).append(entity(node_id, sel))
    people: set[str] = set()
    for node in nodes:
        act = f"ltpda:node-{node.id}"
        prov = json.loads(provenance_json(node))
        attrs = {"ltpda:op": node.op, "ltpda:version": node.version, "ltpda:params": node.params_json}
        start = _utc(prov.get("utc"))
        if start is not None:
            attrs["prov:startTime"] = start
        doc["activity"][act] = attrs
        person = f"ltpda:agent-{_qname(str(prov.get('user', 'unknown')))}-at-{_qname(str(prov.get('host', 'unknown')))}"
        if person not in people:
            people.add(person)
            doc["agent"][person] = {"prov:type": {"$": "prov:Person", "type": "prov:QUALIFIED_NAME"}}
            doc["actedOnBehalfOf"][f"_:deleg-{len(people)}"] = {"prov:delegate": software, "prov:responsible": person}
        doc["wasAssociatedWith"][f"_:assoc-{node.id}"] = {"prov:activity": act, "prov:agent": software}
        doc["wasAssociatedWith"][f"_:assoc-{node.id}-user"] = {"prov:activity": act, "prov:agent": person}
        inputs = []
        for k, (parent, sel) in enumerate(node.inputs):
            ent = entity(parent.id, sel)
            inputs.append(ent)
            doc["used"][f"_:used-{node.id}-{k}"] = {"prov:activity": act, "prov:entity": ent}
        for j, out in enumerate(dict.fromkeys(outputs.get(node.id, []))):
            for k, ent in enumerate(dict.fromkeys(inputs)):
                doc["wasDerivedFrom"][f"_:deriv-{node.id}-{j}-{k}"] = {
                    "prov:generatedEntity": out, "prov:usedEntity": ent, "prov:activity": act}
    for ent, node_id in produced.items():
        doc["wasGeneratedBy"][f"_:gen-{ent.split(':', 1)[1]}"] = {"prov:entity": ent,
                                                                 "prov:activity": f"ltpda:node-{node_id}"}
    return doc


def write_graph(hist: Any, path: str | Path, fmt: str) -> Path:
    """Write the history graph as ``dot``, ``graphml``, ``prov`` (JSON) or ``png``.

    ``hist`` is a History or an analysis object (whose entities then carry name, units and
    content hash in the PROV export, see :func:`to_prov`).
    """
    import networkx as nx

    path = Path(path)
    if fmt == "prov":
        path.write_text(json.dumps(to_prov(hist), indent=1))
        return path
    hist = hist if isinstance(hist, History) else hist.history
    if fmt == "dot":
        path.write_text(to_dot(hist))
    elif fmt == "graphml":
        nx.write_graphml(history_graph(hist), path)
    elif fmt == "png":
        draw_png(hist, path)
    else:
        raise ValueError(f"fmt: expected one of dot, graphml, prov, png; got {fmt!r}")
    return path


def draw_png(hist: History, path: str | Path) -> Path:
    """Draw the history graph (layered by generation) to a PNG file with matplotlib."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import networkx as nx

    g = history_graph(hist)
    for layer, nodes in enumerate(nx.topological_generations(g)):
        for n in nodes:
            g.nodes[n]["layer"] = layer
    pos = nx.multipartite_layout(g, subset_key="layer", align="horizontal")
    pos = {k: (x, -y) for k, (x, y) in pos.items()}
    width = max(6.0, 1.6 * max(len(list(nx.topological_generations(g))), 4))
    fig, ax = plt.subplots(figsize=(width, max(4.0, 0.9 * g.number_of_nodes() ** 0.5 * 3)))
    colors = ["#f4a261" if g.nodes[n]["is_output"] else "#a8dadc" for n in g]
    nx.draw_networkx(g, pos, ax=ax, labels={n: g.nodes[n]["label"] for n in g}, node_color=colors,
                     node_size=2200, font_size=7, arrows=True, node_shape="s")
    ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
