"""Selecting and joining time series: ``split`` by time or samples, ``join``."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from ..core.collection import make_collection
from ..core.errors import ShapeError, UnitError
from ..core.normalize import name_arg
from ..core.registry import operation
from ..core.series import TimeSeries
from ._axes import check_epochs

__all__ = ["split", "join", "join_v1"]


def _is_interval(value: Any) -> bool:
    return isinstance(value, (list, tuple)) and len(value) == 2 and all(
        isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) for v in value)


def _ltpda_end(start: float, stop: float, end: float) -> float:
    """LTPDA's end conventions (``ao/split``): an end of 0 means "to the end", a negative end
    counts back from the end. They apply where the end is <= 0 and not after the start, so
    they never change an ordinary interval ``stop > start``."""
    if stop > start or stop > 0:
        return stop
    return end + stop  # stop == 0: the end itself; stop < 0: that far before it


def _sample_range(ts: TimeSeries, times: Any, samples: Any, what: str) -> tuple[int, int]:
    n = len(ts)
    if samples is not None:
        i0, i1 = (int(v) for v in samples)
        if samples[0] != i0 or samples[1] != i1:
            raise ShapeError(f"samples: expected integer sample indices, got {samples!r}")
        i1 = int(_ltpda_end(i0, i1, n))
        if not 0 <= i0 < i1 <= n:
            raise ShapeError(f"samples: interval {what}[{i0}, {i1}) is outside the data [0, {n}) of {ts.name!r}")
        return i0, i1
    start, stop = float(times[0]), float(times[1])
    t_end = ts.t0 + n / ts.fs
    stop = _ltpda_end(start, stop, t_end)
    if not (ts.t0 <= start < stop <= t_end + 1e-9 / ts.fs):
        raise ShapeError(f"times: interval {what}[{start}, {stop}) s is outside the data "
                         f"[{ts.t0}, {t_end}) s of {ts.name!r}")
    i0 = int(np.ceil((start - ts.t0) * ts.fs - 1e-9))
    i1 = int(np.ceil((stop - ts.t0) * ts.fs - 1e-9))
    if i1 <= i0:
        raise ShapeError(f"times: interval [{start}, {stop}) s holds no sample of {ts.name!r}")
    return i0, min(i1, n)


def _piece(ts: TimeSeries, i0: int, i1: int, name: str) -> TimeSeries:
    return ts._replace(y=ts.y[i0:i1], dy=None if ts.dy is None else ts.dy[i0:i1],
                       t0=ts.t0 + i0 / ts.fs, name=name)


@operation("dsp.split", 1, multi_output=True)
def split(ts: TimeSeries, times: Any = None, samples: Any = None) -> Any:
    """The part of ``ts`` in one interval, or a Collection of parts for several intervals (LTPDA ``ao/split``).

    Parameters
    ----------
    ts : TimeSeries
        Series to split.
    times : [start, stop] or list of them, optional
        Half-open intervals in s on the series' time axis (``t0 + k / fs``). LTPDA's end
        conventions hold: ``stop = 0`` means "to the end of the data", and a negative
        ``stop`` counts back from the end (``[10, -5]``: from 10 s to 5 s before the end).
        They apply only where ``stop <= 0`` and ``stop <= start``, which no ordinary interval
        satisfies.
    samples : [i0, i1] or list of them, optional
        Half-open sample-index intervals (0-based; LTPDA's are 1-based and closed), with
        the same end conventions (``[100, 0]``: sample 100 to the end; ``[0, -10]``: all but
        the last 10). Exactly one of ``times`` and ``samples``.

    Returns
    -------
    TimeSeries or Collection
        One series for one interval; a Collection ``<name>_0, <name>_1...`` for several.
    """
    if not isinstance(ts, TimeSeries):
        raise TypeError(f"ts: expected a TimeSeries, got {type(ts).__name__}")
    if (times is None) == (samples is None):
        raise ShapeError("split: give exactly one of times=[start, stop] and samples=[i0, i1]")
    spec = times if times is not None else samples
    arg = "times" if times is not None else "samples"
    if _is_interval(spec):
        i0, i1 = _sample_range(ts, spec if times is not None else None, spec if samples is not None else None, "")
        return _piece(ts, i0, i1, ts.name)
    if not isinstance(spec, (list, tuple)) or not spec or not all(_is_interval(s) for s in spec):
        raise ShapeError(f"{arg}: expected [start, stop] or a list of [start, stop] intervals, got {spec!r}")
    pieces = []
    for k, s in enumerate(spec):
        i0, i1 = _sample_range(ts, s if times is not None else None, s if samples is not None else None, f"{k}: ")
        pieces.append(_piece(ts, i0, i1, f"{ts.name}_{k}"))
    return make_collection(pieces, name=f"{ts.name}_split")



def _name_or_none(value: Any) -> str | None:
    return None if value is None else name_arg(value)


def _join(series: Any, name: str | None, partner_epoch: bool) -> TimeSeries:
    if not isinstance(series, (list, tuple)) or not series:
        raise ShapeError("series: expected a non-empty list of TimeSeries")
    for i, s in enumerate(series):
        if not isinstance(s, TimeSeries):
            raise TypeError(f"series[{i}]: expected a TimeSeries, got {type(s).__name__}")
    check_epochs(series, "join")  # t0 counts from each series' epoch: different epochs do not order
    ordered = sorted(series, key=lambda s: s.t0)
    first = ordered[0]
    for s in ordered[1:]:
        if s.fs != first.fs:
            raise ShapeError(f"join: sampling frequencies differ: {first.name!r} has {first.fs} Hz, "
                             f"{s.name!r} has {s.fs} Hz")
        if s.units != first.units:
            raise UnitError(f"join: units differ: {first.name!r} is [{first.units}], {s.name!r} is [{s.units}]")
    for prev, nxt in itertools.pairwise(ordered):
        expected = prev.t0 + len(prev) / prev.fs
        if abs(nxt.t0 - expected) * first.fs > 1e-6:
            kind = "overlaps" if nxt.t0 < expected else "leaves a gap after"
            raise ShapeError(f"join: {nxt.name!r} (t0={nxt.t0} s) {kind} {prev.name!r} (ends at {expected} s)")
    y = np.concatenate([s.y for s in ordered])
    dy = np.concatenate([s.dy for s in ordered]) if all(s.dy is not None for s in ordered) else None
    name = name if name is not None else first.name
    if not partner_epoch:  # version 1: the epoch of the earliest series only
        return first._replace(y=y, dy=dy, name=name)
    epoch = next((s.epoch for s in ordered if s.epoch is not None), None)
    return first._replace(y=y, dy=dy, name=name, epoch=epoch)


@operation("dsp.join", 2, normalize={"name": _name_or_none})
def join(series: list[TimeSeries], name: str | None = None) -> TimeSeries:
    """Concatenate contiguous time series in time order.

    All series need the same fs, units and kind of data; each must start where the previous
    one ends (to 1e-6 of a sample). Uncertainties are kept if every series has them. Epochs
    follow arithmetic: series with epochs must name the same instant, and a series without
    an epoch (a relative time axis) takes its partners', so the result has the epoch of any
    series that has one.

    Parameters
    ----------
    series : list of TimeSeries
        The pieces, in any order.
    name : str, optional
        Name of the result (default: the earliest piece's).

    Returns
    -------
    TimeSeries
        The joined series, from the earliest ``t0``.
    """
    return _join(series, name, partner_epoch=True)


@operation("dsp.join", 1, public_path="lp.dsp.select.join_v1")
def join_v1(series: list[TimeSeries], name: str | None = None) -> TimeSeries:
    """Version 1 of :func:`join`, kept so that files holding it replay: the result has the
    epoch of the earliest series only (None when that one has none, even if a later piece
    has one), and ``name`` is not checked. Use :func:`join`."""
    return _join(series, name, partner_epoch=False)
