"""Plots of analysis objects (views, not recorded operations). matplotlib is imported lazily.

``plot(*objects)`` draws series on shared axes by kind: time series against time in s (since
their epoch, named on the axis, when they have one); real frequency series log-log; complex
frequency series as magnitude (log-log) and phase (degrees, log-frequency) panels; complex time
series and complex XYData as real-part and imaginary-part panels; XYData linearly. Several
objects of one kind share an axis when their units convert: they are drawn in the first one's
unit (the legend says which were converted); units that do not convert get panels of their own.
Objects of different kinds get panels one above the other. Axis labels carry the units; the
legend labels every object by name (qualified by its collection path where names clash).
Values a log axis cannot show (y ≤ 0) and infinite values are counted in the legend entry, never
dropped silently. Time series whose epochs differ are refused (ShapeError), as ``a + b`` is.
Collections are flattened; objects that are not series (constants, models, estimates) are
skipped, and it is an error if nothing is left to draw.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..core.series import FrequencySeries, Series, TimeSeries
from ..core.units import unit_str
from ._axes import check_epochs

__all__ = ["plot"]


def _flatten(objects: tuple[Any, ...], skipped: list[str],
             prefix: tuple[str, ...] = ()) -> list[tuple[Series, tuple[str, ...]]]:
    """The series in ``objects`` with their paths (collection names/keys, then the name)."""
    out: list[tuple[Series, tuple[str, ...]]] = []
    for obj in objects:
        members = getattr(obj, "_members", None)
        if members is not None:
            for key, m in members.items():
                sub = _flatten((m,), skipped, prefix + (obj.name or "(unnamed)",))
                # a member is known by its key in the collection
                out.extend((s, p[:-1] + (str(key),)) if s is m else (s, p) for s, p in sub)
        elif isinstance(obj, Series):
            out.append((obj, prefix + (obj.name or "(unnamed)",)))
        else:
            skipped.append(type(obj).__name__)
    return out


def _unique_labels(paths: list[tuple[str, ...]]) -> list[str]:
    """The shortest path suffix that tells every object apart; a number if even paths clash."""
    depth = {i: 1 for i in range(len(paths))}
    while True:
        labels = ["/".join(p[-depth[i]:]) for i, p in enumerate(paths)]
        clash = [i for i, lab in enumerate(labels) if labels.count(lab) > 1 and depth[i] < len(paths[i])]
        if not clash:
            break
        for i in clash:
            depth[i] += 1
    seen: dict[str, int] = {}
    out = []
    for lab in labels:
        seen[lab] = seen.get(lab, 0) + 1
        out.append(lab if labels.count(lab) == 1 else f"{lab} #{seen[lab]}")
    return out


def _literal(text: str) -> str:
    """``text`` drawn literally by matplotlib: ``$`` escaped so it does not start mathtext."""
    return text.replace("$", r"\$")


def _kind(obj: Series) -> str:
    cplx = obj.y.dtype.kind == "c"
    if isinstance(obj, TimeSeries):
        return "time-complex" if cplx else "time"
    if isinstance(obj, FrequencySeries):
        return "complex" if cplx else "freq"
    return f"xy{'-complex' if cplx else ''}:{unit_str(obj.xunits)}"


def _ulabel(units: Any) -> str:
    text = unit_str(units)
    if not text:
        return "[1]"
    try:
        return f"[{units.to_string('latex_inline')}]"
    except Exception:  # pragma: no cover - exotic units
        return f"[{text}]"


class _Item:
    """One object to draw: its arrays in the panel's unit and its legend label."""

    def __init__(self, obj: Series, label: str, unit: Any) -> None:
        self.obj = obj
        factor = 1.0 if obj.units == unit else float(obj.units.to(unit))
        self.y = np.asarray(obj.y) * factor
        self.dy = None if obj.dy is None else np.abs(np.asarray(obj.dy)) * factor
        self.label = _literal(label)
        if obj.units != unit:
            self.label += f" (from {unit_str(obj.units) or '1'})"


def _group(series: list[tuple[Series, str]]) -> list[tuple[str, Any, list[_Item]]]:
    """Panels groups: by kind, then by convertible unit (the first object's unit)."""
    groups: list[tuple[str, Any, list[_Item]]] = []
    for s, label in series:
        kind = _kind(s)
        for k, unit, items in groups:
            if k == kind and (s.units == unit or s.units.is_equivalent(unit)):
                items.append(_Item(s, label, unit))
                break
        else:
            groups.append((kind, s.units, [_Item(s, label, s.units)]))
    return groups


def _draw(ax: Any, x: np.ndarray, y: np.ndarray, dy: np.ndarray | None, label: str, logx: bool, logy: bool,
          errors: bool, kw: dict[str, Any]) -> Any:
    keep = np.ones(x.shape, dtype=bool)
    if logx:
        keep &= x > 0
    notes = []
    ninf = int(np.count_nonzero(np.isinf(y[keep])))
    if ninf:
        notes.append(f"{ninf} inf not drawn")
    if logy:
        nonpos = keep & ~(y > 0) & ~np.isnan(y)
        if nonpos.any():
            notes.append(f"{int(nonpos.sum())} ≤ 0 not on log axis")
        keep &= y > 0
    if notes:
        label += f" ({'; '.join(notes)})"
    line = ax.plot(x[keep], y[keep], label=label, **kw)[0]
    if errors and dy is not None:
        lo, hi = y - dy, y + dy
        if logy:
            # clip the lower edge to a positive floor below every drawn value, so the band stays
            pos = np.concatenate([lo[keep][lo[keep] > 0], y[keep]])
            pos = pos[np.isfinite(pos)]
            if pos.size:
                lo = np.where(lo > 0, lo, pos.min() / 10.0)
        ax.fill_between(x[keep], lo[keep], hi[keep], color=line.get_color(), alpha=0.25, linewidth=0)
    return line


def _scales(ax: Any, logx: bool, logy: bool) -> None:
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")


def _time_xlabel(items: list[_Item]) -> str:
    check_epochs([it.obj for it in items], "plot")
    epochs = [it.obj.epoch for it in items if it.obj.epoch is not None]
    return f"Time [s] since {epochs[0]}" if epochs else "Time [s]"


def plot(*objects: Any, ax: Any = None, save: str | Path | None = None, title: str | None = None,
         logx: bool | None = None, logy: bool | None = None, errors: bool = True, dpi: int = 150,
         **kwargs: Any) -> Any:
    """Plot series (and collections of them); returns the matplotlib figure.

    Parameters
    ----------
    *objects : series or Collection
        What to draw; several objects of one kind share an axis when their units convert.
    ax : matplotlib Axes or sequence of Axes, optional
        Axes to draw into, one per panel (a complex series needs two: magnitude and phase for a
        frequency series, real and imaginary part otherwise). Default: a new figure.
    save : str or Path, optional
        Also write the figure to this file (PNG by extension), at ``dpi``.
    title : str, optional
        Title of the first panel (drawn literally).
    logx, logy : bool, optional
        Override the default scales (log-log for frequency series, linear otherwise).
    errors : bool
        Shade ``y ± dy`` where an object has uncertainties (``|y| ± dy`` on the magnitude panel
        of a complex frequency series); on a log axis the lower edge is clipped to a small
        positive floor.
    **kwargs
        Passed to :meth:`matplotlib.axes.Axes.plot` for every line (e.g. ``lw``, ``alpha``).

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ShapeError
        Time series whose epochs differ (their samples are not simultaneous).
    """
    import matplotlib.pyplot as plt

    skipped: list[str] = []
    flat = _flatten(objects, skipped)
    if not flat:
        if skipped:
            raise TypeError(f"plot: cannot plot {', '.join(sorted(set(skipped)))} (series or collections of them only)")
        raise ValueError("plot: nothing to plot (no series given)")
    labels = _unique_labels([p for _, p in flat])
    groups = _group([(s, lab) for (s, _), lab in zip(flat, labels)])
    for kind, _, items in groups:
        if kind.startswith("time"):
            _time_xlabel(items)  # refuse differing epochs before drawing anything
    npanel = sum(2 if "complex" in k else 1 for k, _, _ in groups)
    if ax is None:
        fig, axes = plt.subplots(npanel, 1, figsize=(8.0, 3.2 * npanel), squeeze=False)
        axes = list(axes[:, 0])
    else:
        axes = list(ax) if isinstance(ax, (list, tuple, np.ndarray)) else [ax]
        axes = list(np.ravel(np.array(axes, dtype=object)))
        if len(axes) != npanel:
            raise ValueError(f"ax: these objects need {npanel} axes (one per panel; two for a complex "
                             f"series; one per group of units that do not convert), got {len(axes)}")
        fig = axes[0].figure
    i = 0
    for kind, unit, items in groups:
        ul = _ulabel(unit)
        if kind in ("time", "time-complex") or kind.startswith("xy"):
            if kind.startswith("time"):
                xlabel, xs = _time_xlabel(items), [it.obj.t for it in items]
            else:
                xlabel, xs = f"x {_ulabel(items[0].obj.xunits)}", [it.obj.x for it in items]
            lx, ly = bool(logx), bool(logy)
            if "complex" in kind:
                panels = [axes[i], axes[i + 1]]
                parts = [("Real part", np.real), ("Imaginary part", np.imag)]
            else:
                panels = [axes[i]]
                parts = [("Amplitude" if kind == "time" else "y", np.real)]
            for p, (quantity, part) in zip(panels, parts):
                for it, x in zip(items, xs):
                    dy = it.dy if part is np.real else None
                    _draw(p, x, part(it.y), dy, it.label, lx, ly, errors, kwargs)
                _scales(p, lx, ly)
                p.set_ylabel(f"{quantity} {ul}")
            panels[-1].set_xlabel(xlabel)
            if len(panels) == 2:
                panels[0].set_xlabel(xlabel)
        elif kind == "freq":
            a = axes[i]
            lx = True if logx is None else logx
            if logy is None:
                ly = all(np.all(it.y[it.obj.f > 0] > 0) if lx else np.all(it.y > 0) for it in items)
            else:
                ly = logy
            for it in items:
                _draw(a, it.obj.f, it.y, it.dy, it.label, lx, ly, errors, kwargs)
            _scales(a, lx, ly)
            a.set_xlabel("Frequency [Hz]")
            a.set_ylabel(f"Value {ul}")
            panels = [a]
        else:  # complex frequency series
            am, ap = axes[i], axes[i + 1]
            lx = True if logx is None else logx
            ly = True if logy is None else logy
            for it in items:
                f = it.obj.f
                _draw(am, f, np.abs(it.y), it.dy, it.label, lx, ly, errors, kwargs)
                keep = f > 0 if lx else np.ones(f.shape, dtype=bool)
                ap.plot(f[keep], np.degrees(np.angle(it.y[keep])), label=it.label, **kwargs)
            _scales(am, lx, ly)
            _scales(ap, lx, False)
            am.set_ylabel(f"Magnitude {ul}")
            ap.set_ylabel("Phase [deg]")
            ap.set_xlabel("Frequency [Hz]")
            panels = [am, ap]
        for p in panels:
            lines = p.get_lines()
            if lines and (len(items) > 1 or any(it.obj.name for it in items)
                          or any(ln.get_label() != "(unnamed)" for ln in lines)):  # a note to show
                # handles passed explicitly: matplotlib would drop labels that start with "_"
                p.legend(lines, [ln.get_label() for ln in lines], fontsize=8)
            p.grid(True, which="both", alpha=0.3)
        i += len(panels)
    if title:
        axes[0].set_title(_literal(title))
    fig.tight_layout()
    if save is not None:
        fig.savefig(save, dpi=dpi)
    return fig
