"""Series analysis objects: :class:`TimeSeries`, :class:`FrequencySeries`, :class:`XYData`."""

from __future__ import annotations

import math
from typing import Any

import astropy.units as u
import numpy as np

from .ao import AnalysisObject, as_data, as_uncertainty
from .cf_units import unit_attrs
from .epoch import epoch_arg
from .errors import ShapeError
from .fusion import Pending, materialize
from .normalize import finite_float, name_arg, positive_float, units_arg
from .registry import operation
from .units import parse_unit, unit_str

__all__ = ["Series", "TimeSeries", "FrequencySeries", "XYData"]


def exact_decimal(x: float) -> str:
    """The shortest decimal that reads back as ``x`` (``10`` for 10.0): values that differ look
    different (reprs and HTML of the objects)."""
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


class Series(AnalysisObject):
    """Common base of 1-D series: data ``y`` with ``units`` and optional uncertainty ``dy``."""

    __slots__ = ()

    @property
    def y(self) -> np.ndarray:
        """Data values (read-only array) in :attr:`units`."""
        v = self._yv
        return v if type(v) is not Pending else materialize(self, v)

    # The data live in the slot ``_yv`` of each class: an array, or, for an intermediate result
    # of a fused arithmetic chain, a Pending recipe that the first read computes
    # (core/fusion.py).  Every reader inside the library goes through ``_y``.
    @property
    def _y(self) -> np.ndarray:
        v = self._yv
        return v if type(v) is not Pending else materialize(self, v)

    @_y.setter
    def _y(self, value: np.ndarray) -> None:  # used by object.__setattr__ of the constructors
        object.__setattr__(self, "_yv", value)

    @property
    def dy(self) -> np.ndarray | None:
        """Standard uncertainty of :attr:`y` (same units), or None."""
        return self._dy

    @property
    def units(self) -> u.UnitBase:
        """Units of :attr:`y` (astropy)."""
        return self._units

    def __len__(self) -> int:
        return self._yv.shape[0]

    def _summary(self) -> str:
        return f"n={len(self)}"

    def _data_arrays(self) -> dict[str, np.ndarray]:
        out = {"y": self._y}
        if self._dy is not None:
            out["dy"] = self._dy
        return out

    # arithmetic and numpy ufuncs -------------------------------------------------------
    def __array_ufunc__(self, ufunc: np.ufunc, method: str, *inputs: Any, **kwargs: Any) -> Any:
        from .arithmetic import array_ufunc

        return array_ufunc(ufunc, method, inputs, kwargs)

    # numpy functions (NEP 18) and conversion: see core/methods.py -----------------------
    def __array_function__(self, func: Any, types: Any, args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
        from .methods import array_function

        return array_function(self, func, args, kwargs)

    def __array__(self, dtype: Any = None, copy: Any = None) -> Any:
        from .methods import refuse_array

        raise refuse_array(self)

    from .operators import ARITHMETIC_DUNDERS as _dunders

    locals().update(_dunders)
    del _dunders

    def to(self, units: str | u.UnitBase) -> Any:
        """Convert to ``units`` (recorded); values and uncertainties scale together."""
        from .ops import to

        return to(self, units)


class TimeSeries(Series):
    """Evenly sampled time series.

    Parameters
    ----------
    y : array_like
        1-D data (real or complex), copied in and frozen.
    fs : float
        Sampling frequency in Hz (> 0).
    t0 : float
        Time of the first sample in s, relative to ``epoch``.
    units : str or astropy unit
        Units of ``y`` (``"K"``, ``"m s-2"``, ``"Hz(-1/2)"``...).
    dy : array_like or float, optional
        Standard uncertainty of ``y``; propagated through arithmetic (uncorrelated Gaussian).
    epoch : str, datetime, numpy.datetime64 or astropy Time, optional
        Absolute UTC time of ``t = 0``; validated and stored in one canonical ISO 8601 spelling,
        ``YYYY-MM-DDTHH:MM:SS[.f]Z`` (see :mod:`ltpda_py.core.epoch`). Series whose epochs
        differ are not combined sample by sample.
    name, description : str
        Object name and free-text description.

    Examples
    --------
    >>> import ltpda_py as lp
    >>> ts = lp.TimeSeries([1.0, 2.0, 3.0], fs=1.0, units="K", name="T")
    >>> ts.units
    Unit("K")
    """

    __slots__ = ("_dy", "_epoch", "_fs", "_t0", "_units", "_yv")
    _fields = ("y", "dy", "fs", "t0", "units", "epoch")

    @property
    def fs(self) -> float:
        """Sampling frequency in Hz."""
        return self._fs

    @property
    def t0(self) -> float:
        """Time of the first sample in s."""
        return self._t0

    @property
    def epoch(self) -> str | None:
        """Absolute time of t = 0 (ISO 8601 UTC) or None."""
        return self._epoch

    @property
    def t(self) -> np.ndarray:
        """Sample times in s: ``t0 + k / fs``."""
        return self._t0 + np.arange(len(self)) / self._fs

    x = t

    @property
    def nsecs(self) -> float:
        """Duration in s (number of samples / fs)."""
        return len(self) / self._fs

    @classmethod
    def _from_stored(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any], units: str, name: str,
                     description: str) -> TimeSeries:
        return cls._make(y=arrays["y"], dy=arrays.get("dy"), fs=meta["fs"], t0=meta["t0"], units=parse_unit(units),
                         epoch=meta.get("epoch"), name=name, description=description)

    def _meta(self) -> dict[str, Any]:
        meta = {"fs": self._fs, "t0": self._t0}
        if self._epoch is not None:
            meta["epoch"] = self._epoch
        return meta

    def _summary(self) -> str:
        epoch = f" since {self._epoch}" if self._epoch is not None else ""
        return f"n={len(self)} fs={exact_decimal(self._fs)} Hz t0={exact_decimal(self._t0)} s{epoch}"

    def to_xarray(self) -> Any:
        """An :class:`xarray.DataArray` with a ``t`` coordinate in s and CF attributes.

        ``fs``, ``t0``, ``epoch`` and the description (when set) are attributes, ``dy`` (when
        set) a coordinate along ``t``: :meth:`from_xarray` reads all of them back exactly.
        """
        import xarray as xr

        units = unit_attrs(self._units)  # CF spelling in "units", astropy's exact string in "ltpda_units"
        coords: dict[str, Any] = {"time": ("time", self.t, {"units": "s", "standard_name": "time", "axis": "T"})}
        if self._dy is not None:
            coords["dy"] = ("time", np.array(self._dy), {**units, "long_name": "standard uncertainty"})
        attrs = {**units, "long_name": self._description or self._name, "fs": self._fs, "t0": self._t0}
        if self._epoch is not None:
            attrs["epoch"] = self._epoch
        if self._description:  # also when it equals the name (long_name alone cannot tell)
            attrs["description"] = self._description
        return xr.DataArray(np.array(self._y), dims=("time",), coords=coords, name=self._name or None, attrs=attrs)

    @classmethod
    def from_xarray(cls, da: Any, *, units: str | None = None, name: str | None = None) -> TimeSeries:
        """A TimeSeries (a new literal leaf) from an evenly sampled 1-D DataArray or a saved group.

        See :mod:`ltpda_py.core.xarray_interop` for the exact rules.

        Parameters
        ----------
        da : xarray.DataArray or xarray.Dataset
            A 1-D DataArray with a time coordinate (s, a CF ``"seconds since <date>"`` unit, or
            datetime64) and/or the ``fs``/``t0``/``epoch`` attributes the library writes; or a
            Dataset holding ``y`` (a group of a saved file, whose attributes carry the axis).
        units : str, optional
            Units of the result: the data are converted from their ``units`` attribute.
        name : str, optional
            Name of the result (default: the DataArray's name).

        Raises
        ------
        ShapeError
            If the sampling is unknown, uneven, or the attributes and coordinate disagree.
        UnitError
            If the coordinate is not a time or the units cannot be converted.
        """
        from .xarray_interop import timeseries_fields

        return cls(**timeseries_fields(da, units, name))


@operation(
    "TimeSeries",
    1,
    public_path="lp.TimeSeries",
    normalize={"fs": positive_float("fs"), "t0": finite_float("t0"), "units": units_arg, "name": name_arg,
               "epoch": epoch_arg},
)
def _timeseries(
    y: Any,
    fs: float = 1.0,
    t0: float = 0.0,
    units: str = "",
    dy: Any = None,
    epoch: str | None = None,
    name: str = "",
    description: str = "",
) -> TimeSeries:
    data = as_data(y, "y")
    n = data.shape[0]
    if not (math.isfinite(n / fs) and math.isfinite(t0 + n / fs)):
        raise ShapeError(f"fs: {n} samples at fs={fs!r} Hz from t0={t0!r} s span {n / fs!r} s, beyond float64's "
                         "range: the sample times would be infinite")
    return TimeSeries._make(y=data, dy=as_uncertainty(dy, data), fs=fs, t0=t0,
                            units=parse_unit(units), epoch=epoch, name=name, description=description)


TimeSeries._constructor = _timeseries


class FrequencySeries(Series):
    """Frequency-domain series: ``f`` in Hz and real or complex ``y``.

    Parameters
    ----------
    f : array_like
        Frequencies in Hz: 1-D, finite, non-negative, strictly increasing.
    y : array_like
        Values (real or complex), same length as ``f``.
    units : str or astropy unit
        Units of ``y`` (e.g. ``"K2 / Hz"`` for a PSD, ``"N / W"`` for a response).
    dy : array_like, optional
        Standard uncertainty of ``y``.
    enbw : float, optional
        Equivalent noise bandwidth in Hz of the estimator that made it.
    navs : int, optional
        Number of averages of the estimator.
    fs : float, optional
        Sampling frequency in Hz of the data it was estimated from.
    """

    __slots__ = ("_dy", "_enbw", "_f", "_fs", "_navs", "_units", "_yv")
    _fields = ("f", "y", "dy", "units", "enbw", "navs", "fs")

    @property
    def f(self) -> np.ndarray:
        """Frequencies in Hz."""
        return self._f

    x = f

    @property
    def enbw(self) -> float | np.ndarray | None:
        """Equivalent noise bandwidth in Hz (scalar, per-frequency array, or None)."""
        return self._enbw

    @property
    def navs(self) -> int | np.ndarray | None:
        """Number of averages (scalar, per-frequency array, or None)."""
        return self._navs

    @property
    def fs(self) -> float | None:
        """Sampling frequency of the source data in Hz, or None."""
        return self._fs

    def _summary(self) -> str:
        if not len(self):
            return "n=0"
        return f"n={len(self)} f={float(self._f[0]):g}…{float(self._f[-1]):g} Hz"

    def _data_arrays(self) -> dict[str, np.ndarray]:
        out = {"f": self._f, **super()._data_arrays()}
        if isinstance(self._enbw, np.ndarray):
            out["enbw"] = self._enbw
        if isinstance(self._navs, np.ndarray):
            out["navs"] = self._navs
        return out

    @classmethod
    def _from_stored(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any], units: str, name: str,
                     description: str) -> FrequencySeries:
        return cls._make(f=arrays["f"], y=arrays["y"], dy=arrays.get("dy"), units=parse_unit(units),
                         enbw=arrays.get("enbw", meta.get("enbw")), navs=arrays.get("navs", meta.get("navs")),
                         fs=meta.get("fs"), name=name, description=description)

    def _meta(self) -> dict[str, Any]:
        meta: dict[str, Any] = {}
        if self._enbw is not None and not isinstance(self._enbw, np.ndarray):
            meta["enbw"] = self._enbw
        if self._navs is not None and not isinstance(self._navs, np.ndarray):
            meta["navs"] = self._navs
        if self._fs is not None:
            meta["fs"] = self._fs
        return meta

    def to_xarray(self) -> Any:
        """An :class:`xarray.DataArray` with an ``f`` coordinate in Hz and CF attributes.

        ``dy`` (when set) is a coordinate along ``f``; ``enbw`` (Hz) and ``navs`` are
        attributes when scalar and coordinates along ``f`` when given per frequency; ``fs`` (Hz)
        and the description (when set) are attributes: :meth:`from_xarray` reads all of them
        back exactly.
        """
        import xarray as xr

        units = unit_attrs(self._units)
        coords: dict[str, Any] = {"f": ("f", np.array(self._f), {"units": "Hz"})}
        attrs: dict[str, Any] = {**units, "long_name": self._description or self._name}
        if self._dy is not None:
            coords["dy"] = ("f", np.array(self._dy), {**units, "long_name": "standard uncertainty"})
        for key, value, meta in (("enbw", self._enbw, {"units": "Hz", "long_name": "equivalent noise bandwidth"}),
                                 ("navs", self._navs, {"long_name": "number of averages"})):
            if isinstance(value, np.ndarray):
                coords[key] = ("f", np.array(value), meta)
            elif value is not None:
                attrs[key] = value
        if self._fs is not None:
            attrs["fs"] = self._fs
        if self._description:
            attrs["description"] = self._description
        return xr.DataArray(np.array(self._y), dims=("f",), coords=coords, name=self._name or None, attrs=attrs)

    @classmethod
    def from_xarray(cls, da: Any, *, units: str | None = None, name: str | None = None) -> FrequencySeries:
        """A FrequencySeries (literal leaf) from a 1-D DataArray with a frequency coordinate.

        The coordinate's ``units`` must be a frequency (converted to Hz); ``units=`` converts
        the data from their ``units`` attribute (incompatible units are refused). A ``dy``
        coordinate along the frequency axis is the uncertainty (in the data's units, or its
        own ``units``); the attributes ``enbw`` (Hz), ``navs``, ``fs`` (Hz) and
        ``description`` are read as the constructor's arguments (and validated by it), and so
        are ``enbw`` and ``navs`` coordinates along the frequency axis (per-frequency values;
        ``enbw`` in its own ``units``, else Hz), as :meth:`to_xarray` writes them.
        """
        from .xarray_interop import check_name, data_units, frequency_axis, per_frequency, uncertainty_values

        if getattr(da, "ndim", None) != 1 or not hasattr(da, "coords"):
            raise ShapeError(f"da: expected a 1-D xarray DataArray, got {type(da).__name__}")
        attrs = dict(da.attrs)
        values, unit_text = data_units(attrs, np.asarray(da.values), units)
        dy = None
        if "dy" in da.coords and da.coords["dy"].dims == da.dims:
            dy = uncertainty_values(da.coords["dy"], attrs, unit_text)
        check_name(da, name)
        if name is None:
            name = da.name or ""
        description = attrs.get("description")
        return cls(frequency_axis(da), values, units=unit_text, dy=dy, enbw=per_frequency(da, "enbw", u.Hz),
                   navs=per_frequency(da, "navs", None), fs=attrs.get("fs"), name=name,
                   description=description if isinstance(description, str) else "")


def _check_axis(x: np.ndarray, argument: str, *, nonneg: bool) -> None:
    if not np.all(np.isfinite(x)):
        raise ShapeError(f"{argument}: must be finite")
    if x.size > 1 and not np.all(np.diff(x) > 0):
        raise ShapeError(f"{argument}: must be strictly increasing")
    if nonneg and x.size and x[0] < 0:
        raise ShapeError(f"{argument}: frequencies must be >= 0 Hz")


def _same_length(x: np.ndarray, y: np.ndarray, xa: str) -> None:
    if x.shape != y.shape:
        raise ShapeError(f"y: expected the length of {xa} ({x.shape[0]}), got {y.shape[0]}")


def _opt_meta(value: Any, n: int, argument: str, kind: type) -> Any:
    """``enbw`` (``kind=float``: finite, > 0, Hz) or ``navs`` (``kind=int``: whole numbers
    >= 1), a scalar or one value per frequency; anything else is refused, naming ``argument``
    (a fractional ``navs`` is not truncated)."""
    if value is None:
        return None
    what = "finite numbers > 0 (Hz)" if kind is float else "whole numbers >= 1"
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ShapeError(f"{argument}: expected {what}, a scalar or one per frequency ({exc})") from None
    if arr.dtype.kind not in "iuf":
        raise ShapeError(f"{argument}: expected {what}, got dtype {arr.dtype}")
    if arr.ndim != 0 and arr.shape != (n,):
        raise ShapeError(f"{argument}: expected a scalar or an array of length {n}, got shape {arr.shape}")
    if kind is int and arr.dtype.kind in "iu":  # exact integers: compared as they are
        bad = (arr < 1) | (arr > np.iinfo(np.int64).max) if arr.dtype.kind == "u" else arr < 1
    else:
        vals = arr.astype(np.float64)
        bad = ~np.isfinite(vals) | (vals <= 0)
        if kind is int:
            bad |= (vals < 1) | (vals != np.floor(vals)) | (vals >= 2.0**63)
    if np.any(bad):
        first = arr.reshape(-1)[int(np.flatnonzero(np.reshape(bad, -1))[0])]
        raise ShapeError(f"{argument}: expected {what}, got {first!r}")
    if arr.ndim == 0:
        return kind(arr)
    out = arr.astype(np.float64 if kind is float else np.int64)
    out.setflags(write=False)
    return out


@operation("FrequencySeries", 1, public_path="lp.FrequencySeries", normalize={"units": units_arg, "name": name_arg})
def _frequencyseries(
    f: Any,
    y: Any,
    units: str = "",
    dy: Any = None,
    enbw: Any = None,
    navs: Any = None,
    fs: float | None = None,
    name: str = "",
    description: str = "",
) -> FrequencySeries:
    freq = as_data(f, "f")
    if freq.dtype.kind == "c":
        raise ShapeError("f: frequencies must be real")
    _check_axis(freq, "f", nonneg=True)
    data = as_data(y, "y")
    _same_length(freq, data, "f")
    return FrequencySeries._make(f=freq, y=data, dy=as_uncertainty(dy, data), units=parse_unit(units),
                                 enbw=_opt_meta(enbw, len(freq), "enbw", float),
                                 navs=_opt_meta(navs, len(freq), "navs", int),
                                 fs=None if fs is None else positive_float("fs")(fs),
                                 name=name, description=description)


FrequencySeries._constructor = _frequencyseries


class XYData(Series):
    """Paired data ``y(x)`` with units on both axes (x need not be evenly spaced)."""

    __slots__ = ("_dy", "_units", "_x", "_xunits", "_yv")
    _fields = ("x", "y", "dy", "xunits", "units")

    @property
    def x(self) -> np.ndarray:
        """Abscissa values in :attr:`xunits`."""
        return self._x

    @property
    def xunits(self) -> u.UnitBase:
        """Units of :attr:`x`."""
        return self._xunits

    def _data_arrays(self) -> dict[str, np.ndarray]:
        return {"x": self._x, **super()._data_arrays()}

    def _meta(self) -> dict[str, Any]:
        return {"xunits": unit_str(self._xunits)}

    @classmethod
    def _from_stored(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any], units: str, name: str,
                     description: str) -> XYData:
        return cls._make(x=arrays["x"], y=arrays["y"], dy=arrays.get("dy"), xunits=parse_unit(meta["xunits"]),
                         units=parse_unit(units), name=name, description=description)

    def to_xarray(self) -> Any:
        """An :class:`xarray.DataArray` with an ``x`` coordinate, ``dy`` (when set) a coordinate
        along ``x`` in the units of the data, and the CF ``long_name`` and the description
        (when set) as attributes."""
        import xarray as xr

        units = unit_attrs(self._units)
        coords: dict[str, Any] = {"x": ("x", np.array(self._x), unit_attrs(self._xunits))}
        if self._dy is not None:
            coords["dy"] = ("x", np.array(self._dy), {**units, "long_name": "standard uncertainty"})
        attrs: dict[str, Any] = {**units, "long_name": self._description or self._name}
        if self._description:
            attrs["description"] = self._description
        return xr.DataArray(np.array(self._y), dims=("x",), coords=coords, name=self._name or None, attrs=attrs)


@operation("XYData", 1, public_path="lp.XYData",
           normalize={"units": units_arg, "xunits": units_arg, "name": name_arg})
def _xydata(x: Any, y: Any, xunits: str = "", units: str = "", dy: Any = None, name: str = "",
            description: str = "") -> XYData:
    xs = as_data(x, "x")
    data = as_data(y, "y")
    _same_length(xs, data, "x")
    return XYData._make(x=xs, y=data, dy=as_uncertainty(dy, data), xunits=parse_unit(xunits),
                        units=parse_unit(units), name=name, description=description)


XYData._constructor = _xydata
