"""Drawing a history graph: :func:`show` (inline SVG in Jupyter, SVG or PNG files).

The graph is laid out in generations (leaves at the top, the result at the bottom), as LTPDA's
``viewHistory`` draws it. Each box shows the operation, the object name where one was given,
and up to ``max_params`` key parameters (those that differ from nothing: inputs and blob
references are left out). Drawing uses matplotlib only (no Graphviz needed).
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

from ..core.history import History, Node

__all__ = ["HistoryDrawing", "show", "node_label"]


def node_label(node: Node, max_params: int = 3, width: int = 28) -> str:
    """Box text of a node: operation, name, and up to ``max_params`` scalar parameters."""
    params = node.params
    lines = [node.op]
    name = params.get("name")
    if isinstance(name, str) and name:
        lines.append(f"“{name[:width]}”")
    shown = 0
    for key, value in params.items():
        if key in ("name", "description") or shown >= max_params:
            continue
        if isinstance(value, dict | list):
            text = json.dumps(value)
            if "$in" in text or "$blob" in text or len(text) > width:
                continue
        else:
            text = repr(value)
        line = f"{key}={text}"
        if len(line) <= width:
            lines.append(line)
            shown += 1
    return "\n".join(lines)


class HistoryDrawing:
    """A drawn history: shows inline in Jupyter (SVG); :meth:`save` writes SVG or PNG."""

    def __init__(self, history: History, max_params: int = 3) -> None:
        self.history = history
        self.max_params = max_params

    def figure(self) -> Any:
        """The matplotlib figure (Agg canvas; the caller closes it)."""
        import networkx as nx
        from matplotlib.figure import Figure

        nodes = self.history.nodes()
        g = nx.DiGraph()
        for n in nodes:
            g.add_node(n.id)
            for p, _ in n.inputs:
                g.add_edge(p.id, n.id)
        gens = [sorted(layer) for layer in nx.topological_generations(g)]
        widest = max(len(layer) for layer in gens)
        fig = Figure(figsize=(max(4.0, 2.3 * widest), max(2.5, 1.25 * len(gens))))
        ax = fig.add_subplot()
        pos = {}
        for depth, layer in enumerate(gens):
            for i, nid in enumerate(layer):
                pos[nid] = ((i + 0.5) / len(layer) * widest, -depth)
        by_id = {n.id: n for n in nodes}
        for a, b in g.edges():
            ax.annotate("", xy=pos[b], xytext=pos[a],
                        arrowprops={"arrowstyle": "->", "color": "#555", "shrinkA": 18, "shrinkB": 18})
        for nid, (x, y) in pos.items():
            out = nid == self.history.node.id
            ax.text(x, y, node_label(by_id[nid], self.max_params), ha="center", va="center", fontsize=7,
                    family="monospace", bbox={"boxstyle": "round", "fc": "#f4a261" if out else "#a8dadc", "ec": "#333"})
        ax.set_xlim(-0.2, widest + 0.2)
        ax.set_ylim(-len(gens) + 0.4, 0.6)
        ax.set_axis_off()
        return fig

    def _render(self, fmt: str) -> bytes:
        buf = io.BytesIO()
        self.figure().savefig(buf, format=fmt, dpi=110, bbox_inches="tight")
        return buf.getvalue()

    def _repr_svg_(self) -> str:
        return self._render("svg").decode()

    def save(self, path: str | Path) -> Path:
        """Write the drawing; the format (``.svg`` or ``.png``) comes from the suffix."""
        path = Path(path)
        fmt = path.suffix.lstrip(".").lower()
        if fmt not in ("svg", "png"):
            raise ValueError(f"path: expected a .svg or .png file name, got {path.name!r}")
        path.write_bytes(self._render(fmt))
        return path

    def __repr__(self) -> str:
        return f"<HistoryDrawing of {self.history.op} ({len(self.history)} nodes)>"


def show(obj: Any, max_params: int = 3) -> HistoryDrawing:
    """Draw the history of an analysis object (or a :class:`History`).

    Parameters
    ----------
    obj : AnalysisObject or History
        What to draw.
    max_params : int
        Parameters shown per operation box.

    Returns
    -------
    HistoryDrawing
        Displays inline (SVG) when it is the value of a Jupyter cell; ``.save("h.svg")``.
    """
    hist = obj if isinstance(obj, History) else getattr(obj, "history", None)
    if not isinstance(hist, History):
        raise TypeError(f"obj: expected an analysis object with a history or a History, got {type(obj).__name__}")
    return HistoryDrawing(hist, max_params)
