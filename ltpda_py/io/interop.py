"""Conversions to other libraries: xarray, pandas, astropy Quantity, GWpy.

Every conversion keeps the units and the axis: a unit is carried over exactly or the
conversion refuses. The results are plain objects of the other library, outside the history;
converting back (``lp.TimeSeries(gwpy_ts)``, ``TimeSeries.from_xarray``) makes a new literal
leaf. One name per axis everywhere (files, xarray, pandas): ``time`` (s) for a TimeSeries,
``f`` (Hz) for a FrequencySeries, ``x`` for XYData.

GWpy has no notion of a relative time axis: a TimeSeries with an ``epoch`` maps to GPS time
``gps(epoch) + t0``; one without an epoch maps its ``t0`` to GPS seconds unchanged (t = 0 is
the GPS epoch, 1980-01-06 00:00:00 UTC), as GWpy does for plain numbers.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.collection import Collection
from ..core.constant import Constant
from ..core.errors import LtpdaError, ShapeError
from ..core.estimate import ParameterEstimate
from ..core.series import FrequencySeries, Series, TimeSeries
from ..core.units import unit_str
from ._layout import group_name

__all__ = ["AXIS", "to_quantity", "to_pandas", "to_gwpy", "to_dataset", "estimate_to_xarray",
           "collection_to_xarray", "gps_start"]

#: Axis (dimension) name and unit of each series type, used by every conversion.
AXIS = {"TimeSeries": "time", "FrequencySeries": "f", "XYData": "x"}


def _axis(obj: Series) -> tuple[str, np.ndarray, str]:
    name = AXIS[type(obj).__name__]
    if isinstance(obj, TimeSeries):
        return name, obj.t, "s"
    if isinstance(obj, FrequencySeries):
        return name, np.array(obj.f), "Hz"
    return name, np.array(obj.x), unit_str(obj.xunits) or "1"


def to_quantity(obj: Series | Constant) -> Any:
    """The values as an :class:`astropy.units.Quantity` in the object's units.

    The uncertainty ``dy`` (if any) is not part of a Quantity; take ``obj.dy`` beside it.

    >>> import ltpda_py as lp
    >>> lp.TimeSeries([1.0, 2.0], fs=1.0, units="mK").to_quantity()
    <Quantity [1., 2.] mK>
    """
    import astropy.units as u

    return u.Quantity(np.array(obj.y), obj.units, copy=True)


def to_pandas(obj: Series) -> Any:
    """A :class:`pandas.Series` indexed by the axis (``time`` in s, ``f`` in Hz, or ``x``).

    ``attrs`` carries ``units``, ``axis_units``, ``name``, ``description`` and the history id,
    and the axis metadata the index does not hold: for a TimeSeries ``fs`` (Hz), ``t0`` (s) and
    ``epoch`` (the ISO instant the index's seconds count from, or None for a relative axis);
    for a FrequencySeries ``fs``, ``enbw`` (Hz) and ``navs`` (scalars, or numpy arrays when per
    frequency, as from ``lpsd``). ``dy`` becomes a second column when :func:`to_pandas` is
    given a series with uncertainties (a DataFrame with columns ``y`` and ``dy``).
    """
    import pandas as pd

    axis, values, axis_units = _axis(obj)
    index = pd.Index(values, name=axis)
    if obj.dy is None:
        out = pd.Series(np.array(obj.y), index=index, name=obj.name or None)
    else:
        out = pd.DataFrame({"y": np.array(obj.y), "dy": np.array(obj.dy)}, index=index)
    out.attrs.update(units=unit_str(obj.units) or "1", axis_units=axis_units, name=obj.name,
                     description=obj.description, history_id=obj.history.id if obj.history is not None else "")
    if isinstance(obj, TimeSeries):
        out.attrs.update(fs=obj.fs, t0=obj.t0, epoch=obj.epoch)
    elif isinstance(obj, FrequencySeries):
        out.attrs.update({k: (np.array(v) if isinstance(v, np.ndarray) else v)
                          for k, v in (("fs", obj.fs), ("enbw", obj.enbw), ("navs", obj.navs))})
    return out


def to_gwpy(obj: TimeSeries | FrequencySeries) -> Any:
    """A GWpy ``TimeSeries`` or ``FrequencySeries`` with the same units and axis.

    GWpy's series hold data, unit, axis and name only: the uncertainty ``dy`` and a
    FrequencySeries' ``enbw``, ``navs`` and ``fs`` have no place there and are **not carried**
    (take them from the object beside the result, or use :meth:`to_xarray`, which keeps them,
    for a lossless export). ``lp.TimeSeries(gwpy_series)`` / ``lp.FrequencySeries(gwpy_series)``
    read data, unit, axis and name back.

    Raises
    ------
    ShapeError
        For a FrequencySeries whose frequencies are not evenly spaced: GWpy holds the axis as
        ``f0, df`` and rebuilds ``f0 + k·df``, which must match the frequencies to within a few
        units of their rounding (4 ε max|f|), else the series is refused (use ``to_pandas``
        or ``to_xarray`` for LPSD estimates). The start time of a TimeSeries becomes GWpy's
        float64 GPS ``t0``: about 0.2 µs of resolution at present-day GPS times.
    LtpdaError
        If GWpy is not installed (``pip install ltpda_py[gwpy]``).
    """
    try:
        import gwpy.frequencyseries
        import gwpy.timeseries
    except ImportError:  # pragma: no cover - exercised only without the extra
        raise LtpdaError("to_gwpy needs GWpy: pip install 'ltpda_py[gwpy]'") from None
    if isinstance(obj, TimeSeries):
        return gwpy.timeseries.TimeSeries(np.array(obj.y), t0=gps_start(obj), sample_rate=obj.fs,
                                          unit=obj.units, name=obj.name or None)
    if isinstance(obj, FrequencySeries):
        f = np.asarray(obj.f)
        f0 = float(f[0]) if f.size else 0.0
        df = (float(f[-1]) - f0) / (f.size - 1) if f.size > 1 else 1.0
        out = gwpy.frequencyseries.FrequencySeries(np.array(obj.y), f0=f0, df=df, unit=obj.units,
                                                   name=obj.name or None)
        rebuilt = np.asarray(out.frequencies.value)  # GWpy's axis: f0 + k * df
        worst = float(np.max(np.abs(rebuilt - f))) if f.size else 0.0
        if worst > 4 * np.finfo(float).eps * float(np.max(np.abs(f))):  # more than the rounding of f
            raise ShapeError(f"obj: the frequencies are not evenly spaced to their rounding: GWpy rebuilds them as "
                             f"f0 + k*df, which differs from these by up to {worst:.3g} Hz; use to_pandas() or "
                             "to_xarray(), which keep them exactly")
        return out
    raise ShapeError(f"obj: expected a TimeSeries or FrequencySeries, got {type(obj).__name__}")


def gps_start(ts: TimeSeries) -> float:
    """GPS time in s of the first sample: ``gps(epoch) + t0``, or ``t0`` without an epoch."""
    if ts.epoch is None:
        return float(ts.t0)
    from astropy.time import Time

    return float(Time(ts.epoch, scale="utc").gps) + float(ts.t0)


def to_dataset(obj: Any) -> Any:
    """Any analysis object as xarray: its own ``to_xarray`` where it has one, else the forms below."""
    if isinstance(obj, ParameterEstimate):
        return estimate_to_xarray(obj)
    if isinstance(obj, Collection):
        return collection_to_xarray(obj)
    if hasattr(obj, "to_xarray"):
        return obj.to_xarray()
    raise ShapeError(f"obj: no xarray form for {type(obj).__name__}")


def estimate_to_xarray(obj: ParameterEstimate) -> Any:
    """A Dataset: ``value`` and ``error`` over ``param``, ``cov`` and ``corr`` over (param, param2)."""
    import xarray as xr

    names = list(obj.names)
    err = np.array(obj.errors)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = np.array(obj.cov) / np.outer(err, err)
    return xr.Dataset(
        {"value": ("param", np.array(obj.values)), "error": ("param", err),
         "cov": (("param", "param2"), np.array(obj.cov)), "corr": (("param", "param2"), corr)},
        coords={"param": names, "param2": names, "units": ("param", [unit_str(x) or "1" for x in obj.units])},
        attrs={"name": obj.name, "chi2": np.nan if obj.chi2 is None else float(obj.chi2),
               "dof": -1 if obj.dof is None else int(obj.dof)})


def collection_to_xarray(obj: Collection) -> Any:
    """An :class:`xarray.DataTree` with one node per member (nested collections nest).

    Node and variable names are the member names percent-encoded as in the files
    (:func:`~ltpda_py.io._layout.group_name`: ``/`` → ``%2F``, ``%`` → ``%25``), since xarray
    forbids ``/`` in them."""
    import xarray as xr

    children = {}
    for key, member in obj.items():
        conv = to_dataset(member)
        node = group_name(key)  # xarray forbids "/" in node and variable names: the files' encoding
        if isinstance(conv, xr.DataTree):
            children[node] = conv
        else:
            ds = conv.to_dataset(name=group_name(member.name or "value")) if isinstance(conv, xr.DataArray) else conv
            children[node] = xr.DataTree(dataset=ds)
    return xr.DataTree(children=children, name=group_name(obj.name) if obj.name else None)
