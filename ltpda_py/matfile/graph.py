"""LTPDA's history drawn and exported beside ours.

The import node (``ltpda.read_mat``) keeps LTPDA's history tree in its provenance. These
functions take the history of any object made from an import and add LTPDA's steps:

* :func:`ltpda_graph`: our :func:`ltpda_py.io.graph.history_graph` plus one graph node per
  LTPDA step (id ``ltpda:<UUID>``, attributes ``op`` = ``"<class>/<method>"`` as LTPDA names it,
  ``ltpda`` = True, ``plist``, ``invars``, ``proctime_utc``, ``creator``), edges from each
  LTPDA input step to its consumer and from the last LTPDA step to the import node;
* :func:`ltpda_prov`: W3C PROV-JSON of ours plus an activity per LTPDA step (start time =
  LTPDA's proctime, agent = LTPDA's creator user@host) with ``wasInformedBy`` links;
* :func:`ltpda_steps`: the steps themselves, per import node.
"""

from __future__ import annotations

import json
from typing import Any

from ..core.canonical import dumps
from ..core.history import History
from ..io.graph import history_graph, to_prov
from .read import OP_NAME

__all__ = ["ltpda_steps", "ltpda_graph", "ltpda_prov", "ltpda_dot"]


def _objects(node: Any) -> list[dict[str, Any]]:
    objs = node.provenance.get("ltpda_objects") or []
    out = []
    for info in objs:
        out.append(info)
        out.extend(info.get("members", []))
    return out


def ltpda_steps(hist: History) -> dict[str, list[dict[str, Any]]]:
    """Import node id -> LTPDA history steps (parents first) of every object it imported."""
    out: dict[str, list[dict[str, Any]]] = {}
    for node in hist.nodes():
        if node.op != OP_NAME:
            continue
        steps: list[dict[str, Any]] = []
        seen: set[str] = set()
        for info in _objects(node):
            for step in (info.get("history") or {}).get("steps", []):
                if step["uuid"] not in seen:
                    seen.add(step["uuid"])
                    steps.append(step)
        out[node.id] = steps
    return out


def _roots(node: Any) -> list[str]:
    return [r for r in ((info.get("history") or {}).get("root") for info in _objects(node)) if r]


def ltpda_graph(hist: History) -> Any:
    """Our history graph with LTPDA's steps upstream of each import node (networkx DiGraph)."""
    g = history_graph(hist)
    nodes = {n.id: n for n in hist.nodes()}
    for nid, steps in ltpda_steps(hist).items():
        for step in steps:
            sid = f"ltpda:{step['uuid']}"
            g.add_node(sid, op=f"{step.get('class')}/{step.get('method')}", version=0, ltpda=True,
                       params=dumps(step.get("plist", {})), invars=dumps(step.get("invars", [])),
                       proctime_utc=step.get("proctime_utc") or "", creator=dumps(step.get("creator", {})),
                       label=f"LTPDA {step.get('method')}\n{step['uuid'][:8]}", is_output=False)
            for parent in step.get("inputs", []):
                g.add_edge(f"ltpda:{parent}", sid, selector="null", position=0, selectors="[null]", positions="[0]")
        for root in _roots(nodes[nid]):
            g.add_edge(f"ltpda:{root}", nid, selector="null", position=0, selectors="[null]", positions="[0]")
    return g


def ltpda_prov(hist: History) -> dict[str, Any]:
    """W3C PROV-JSON of the history with LTPDA's steps as activities."""
    doc = to_prov(hist)
    doc.setdefault("wasInformedBy", {})
    nodes = {n.id: n for n in hist.nodes()}
    for nid, steps in ltpda_steps(hist).items():
        for step in steps:
            act = f"ltpda:ltpda-step-{step['uuid']}"
            doc["activity"][act] = {"ltpda:op": f"{step.get('class')}/{step.get('method')}",
                                    "ltpda:ltpda_version": step.get("version"),
                                    "ltpda:plist": dumps(step.get("plist", {})),
                                    "ltpda:invars": dumps(step.get("invars", [])),
                                    "prov:startTime": step.get("proctime_utc")}
            cr = step.get("creator", {})
            agent = f"ltpda:agent-{cr.get('creator', 'unknown')}@{cr.get('hostname', 'unknown')}"
            doc["agent"][agent] = {"prov:type": "prov:Person", "ltpda:matlab_version": cr.get("matlab_version"),
                                   "ltpda:ltpda_version": cr.get("ltpda_version")}
            doc["wasAssociatedWith"][f"_:assoc-ltpda-{step['uuid']}"] = {"prov:activity": act, "prov:agent": agent}
            for parent in step.get("inputs", []):
                doc["wasInformedBy"][f"_:inf-{parent}-{step['uuid']}"] = {
                    "prov:informed": act, "prov:informant": f"ltpda:ltpda-step-{parent}"}
        for root in _roots(nodes[nid]):
            doc["wasInformedBy"][f"_:inf-{root}-{nid}"] = {"prov:informed": f"ltpda:node-{nid}",
                                                           "prov:informant": f"ltpda:ltpda-step-{root}"}
    return doc


def ltpda_dot(hist: History) -> str:
    """Graphviz DOT of :func:`ltpda_graph` (LTPDA steps drawn dashed)."""
    g = ltpda_graph(hist)
    lines = ["digraph history {", "  rankdir=TB;", '  node [shape=box, fontname="Helvetica"];']
    for nid, attrs in g.nodes(data=True):
        label = json.dumps(attrs.get("label", nid))[1:-1]
        style = ", style=dashed" if attrs.get("ltpda") else (", style=bold" if attrs.get("is_output") else "")
        lines.append(f'  "{nid}" [label="{label}"{style}];')
    for a, b in g.edges():
        lines.append(f'  "{a}" -> "{b}";')
    lines.append("}")
    return "\n".join(lines) + "\n"
