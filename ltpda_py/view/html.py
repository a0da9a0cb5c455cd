"""HTML representations for Jupyter: one small table per object, escaped.

The rows are the facts an analyst checks first: type, name, units, length or shape, time or
frequency axis, uncertainty, history depth and short node id. Everything shown is escaped
with :func:`html.escape`, so names and descriptions taken from a file cannot inject markup.
"""

from __future__ import annotations

from html import escape
from typing import Any

import astropy.units as u
import numpy as np

from ..core.ao import AnalysisObject
from ..core.collection import Collection
from ..core.histdiff import HistoryDiff
from ..core.history import History
from ..core.methods import attach
from ..core.series import exact_decimal
from ..core.units import unit_str

__all__ = ["facts", "object_html", "history_html", "diff_html"]

_STYLE = ("<style>.ltpda-t{border-collapse:collapse;font-family:monospace;font-size:12px}"
          ".ltpda-t td,.ltpda-t th{border:1px solid #ccc;padding:2px 6px;text-align:left}"
          ".ltpda-t th{background:#eef}</style>")


def facts(obj: AnalysisObject) -> list[tuple[str, str]]:
    """The (label, text) rows shown for ``obj`` (plain text, not yet escaped)."""
    rows = [("type", type(obj).__name__), ("name", obj.name or "—")]
    if obj.description:
        rows.append(("description", obj.description))
    units = getattr(obj, "units", None)
    if isinstance(units, u.UnitBase):
        rows.append(("units", unit_str(units) or "1"))
    rows += _axis_rows(obj)
    hist = obj.history
    if hist is not None:
        rows.append(("history", f"{hist.op} · {len(hist)} node(s) · id {hist.id[:12]}"))
    return rows


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def _with_unit(name: str, unit: Any) -> str:
    text = unit_str(unit)
    return f"{name} [{text}]" if text else name


def _axis_rows(obj: Any) -> list[tuple[str, str]]:
    kind = type(obj).__name__
    rows: list[tuple[str, str]] = []
    if kind == "Constant":
        value, dy = np.asarray(obj.value), obj.dy
        unit = unit_str(obj.units)
        if value.size == 1:
            text = _fmt(complex(value.reshape(())) if value.dtype.kind == "c" else float(value.reshape(())))
            if dy is not None:
                text += f" ± {_fmt(float(np.asarray(dy).reshape(())))}"
            rows.append(("value", f"{text} {unit}".strip()))
        else:
            rows.append(("shape", str(value.shape)))
    elif kind == "TimeSeries":
        rows += [("length", f"{len(obj)} samples"), ("fs", f"{exact_decimal(obj.fs)} Hz"),
                 ("t0", f"{exact_decimal(obj.t0)} s"), ("duration", f"{exact_decimal(obj.nsecs)} s")]
        if obj.epoch:
            rows.append(("epoch", obj.epoch))
    elif kind in ("FrequencySeries", "XYData"):
        x = obj.f if kind == "FrequencySeries" else obj.x
        xu = "Hz" if kind == "FrequencySeries" else (unit_str(obj.xunits) or "1")
        rows.append(("length", f"{len(obj)} points"))
        if len(x):
            finite = x[np.isfinite(x)]
            if finite.size:  # min … max (XYData x need not be sorted)
                rows.append(("range", f"{_fmt(float(finite.min()))} … {_fmt(float(finite.max()))} {xu}"))
    elif kind == "Collection":
        rows.append(("members", ", ".join(obj.names) or "—"))
    elif kind == "ParameterEstimate":
        rows += [(n, f"{_fmt(v)} ± {_fmt(e)} {unit_str(pu)}".rstrip())
                 for n, v, e, pu in zip(obj.names, obj.values, obj.errors, obj.units)]
        if obj.reduced_chi2 is not None:
            rows.append(("χ²/dof", _fmt(obj.reduced_chi2)))
    elif kind == "StateSpaceModel":
        rows += [("inputs", ", ".join(_with_unit(n, x) for n, x in zip(obj.inputs, obj.input_units))),
                 ("outputs", ", ".join(_with_unit(n, x) for n, x in zip(obj.outputs, obj.output_units))),
                 ("states", str(len(obj.states))),
                 ("time", "continuous" if obj.dt is None else f"dt = {_fmt(obj.dt)} s")]
    dy = getattr(obj, "dy", None)
    if kind != "Constant" and dy is not None:
        rows.append(("uncertainty", "dy given"))
    return rows


def _table(rows: list[tuple[str, str]], head: str | None = None) -> str:
    body = "".join(f"<tr><th>{escape(k)}</th><td>{escape(v)}</td></tr>" for k, v in rows)
    cap = f"<caption>{escape(head)}</caption>" if head else ""
    return f"{_STYLE}<table class='ltpda-t'>{cap}{body}</table>"


def object_html(obj: AnalysisObject) -> str:
    """HTML table of :func:`facts` (members listed for a Collection)."""
    html = _table(facts(obj))
    if isinstance(obj, Collection) and len(obj):
        rows = "".join(f"<tr><td>{escape(k)}</td><td>{escape(type(m).__name__)}</td>"
                       f"<td>{escape(_units_text(m))}"
                       f"</td><td>{escape(m._summary())}</td></tr>" for k, m in obj.items())
        html += (f"<table class='ltpda-t'><tr><th>member</th><th>type</th><th>units</th><th>summary</th></tr>"
                 f"{rows}</table>")
    return html


def _units_text(obj: Any) -> str:
    units = getattr(obj, "units", None)
    return (unit_str(units) or "1") if isinstance(units, u.UnitBase) else ""


def history_html(hist: History) -> str:
    """HTML table of the nodes of a history, leaves first."""
    rows = "".join(f"<tr><td>{i}</td><td>{escape(n.op)} v{n.version}</td><td>{escape(n.id[:12])}</td>"
                   f"<td>{escape(', '.join(p.id[:8] for p, _ in n.inputs))}</td></tr>"
                   for i, n in enumerate(hist.nodes()))
    return (f"{_STYLE}<table class='ltpda-t'><tr><th>#</th><th>operation</th><th>node</th><th>inputs</th></tr>"
            f"{rows}</table>")


def diff_html(d: HistoryDiff) -> str:
    """HTML table of the causes of a history diff, first divergence first."""
    if d.identical:
        return f"{_STYLE}<p>identical histories ({escape(d.id_a[:12])})</p>"
    rows = "".join(f"<tr><td>{i + 1}</td><td>{escape(c.kind)}</td><td>{escape(c.op_a)}</td>"
                   f"<td>{escape(str(c.key or ''))}</td><td>{escape(_short(c.old))}</td>"
                   f"<td>{escape(_short(c.new))}</td>"
                   f"<td>{escape(' ← '.join(c.path))}</td></tr>" for i, c in enumerate(d.changes))
    return (f"{_STYLE}<table class='ltpda-t'><tr><th>#</th><th>kind</th><th>operation</th><th>key</th><th>a</th>"
            f"<th>b</th><th>path (output ← … ← cause)</th></tr>{rows}</table>")


def _short(v: Any, n: int = 60) -> str:
    t = repr(v)
    return t if len(t) <= n else t[: n - 1] + "…"


attach(AnalysisObject, "_repr_html_", object_html)
attach(History, "_repr_html_", history_html)
attach(HistoryDiff, "_repr_html_", diff_html)
