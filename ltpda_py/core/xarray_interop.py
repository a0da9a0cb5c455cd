"""Reading the time axis of xarray objects: ``TimeSeries.from_xarray``.

A DataArray (or a Dataset holding a variable ``y``, such as a group of a file written by
``lp.save`` opened with ``xarray.open_dataset(path, group=...)``) gives a TimeSeries only when
its sampling is known without guessing:

1. The axis comes from the index coordinate of the one dimension, or from the attributes the
   library writes (``fs``, ``t0``, ``epoch``; on a Dataset they are the dataset's attributes).
   With neither, the sampling is unknown and the input is refused.
2. A numeric coordinate must say its unit (``units`` attribute or encoding): a time unit such
   as ``s`` or ``ms``, or CF's ``"seconds since <date>"`` (the date becomes the epoch). A
   unitless coordinate is accepted only when the attributes confirm it as seconds.
   A ``datetime64`` coordinate gives the epoch itself (its CF reference date or the library's
   ``epoch`` attribute when there is one, else the first sample) and ``t0`` relative to it.
3. The coordinate must be evenly spaced to its own rounding precision (the float rounding of
   its values, 1 ns for datetime64); ``fs`` is the shortest decimal number that reproduces
   it (so a 10 Hz coordinate gives exactly 10.0, not 9.999999999999998).
4. When both the attributes and the coordinate are there, they must agree (within that
   precision); the attributes' exact values are then used. Disagreement is refused.
5. Units: the data's ``units`` attribute is read; ``units=`` converts from it (or is used when
   there is none); units that cannot be converted are refused.
6. Packed or masked values (CF ``scale_factor``, ``add_offset``, ``_FillValue``,
   ``missing_value`` among the attributes of the data, its uncertainty or its coordinate:
   xarray left them undecoded, ``decode_cf=False`` or ``mask_and_scale=False``) are refused:
   the stored numbers are not the values. Decode them with xarray first.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

import astropy.units as u
import numpy as np

from .epoch import canonical_epoch, datetime64_ns, epoch_from_ns, epoch_ns
from .errors import ShapeError, UnitError
from .units import conversion_factor, parse_unit

__all__ = ["timeseries_fields", "data_units", "exact_units", "frequency_axis", "per_frequency", "refuse_packed",
           "uncertainty_values", "check_name"]

#: CF attributes that make the stored numbers differ from the values (packing and masking)
_PACKING = ("scale_factor", "add_offset", "_FillValue", "missing_value")


def exact_units(attrs: Any) -> Any:
    """The units of ``attrs``: astropy's exact string in ``ltpda_units`` (what ``to_xarray`` and
    ``lp.save`` write beside the CF spelling in ``units``) when there, else ``units``."""
    exact = attrs.get("ltpda_units")
    return exact if isinstance(exact, str) else attrs.get("units")


def uncertainty_values(dy: Any, data_attrs: Any, unit_text: Any) -> np.ndarray:
    """The values of the uncertainty variable or coordinate ``dy`` in the data's units
    ``unit_text``: from its own units attributes, else the data's (packing refused)."""
    refuse_packed(dy.attrs, "da: the uncertainty dy")
    own = dy.attrs if ("units" in dy.attrs or "ltpda_units" in dy.attrs) else data_attrs
    return data_units({"units": exact_units(own)}, np.asarray(dy.values), unit_text)[0]


def check_name(da: Any, name: Any) -> None:
    """ShapeError if the name would come from a DataArray name that is not a string."""
    if name is None and da.name is not None and not isinstance(da.name, str):
        raise ShapeError(f"da: the DataArray's name {da.name!r} is not a string; pass name=")


def refuse_packed(attrs: Any, what: str) -> None:
    """ShapeError if ``attrs`` hold CF packing or masking attributes (rule 6 above)."""
    found = [k for k in _PACKING if k in attrs]
    if found:
        raise ShapeError(f"{what}: the attributes {', '.join(found)} say the stored numbers are packed or masked "
                         "(CF); decode them with xarray first (open_dataset(..., decode_cf=True, "
                         "mask_and_scale=True), or xarray.decode_cf(ds))")


_SINCE = re.compile(r"^\s*(\w+)\s+since\s+(.+?)\s*$")


def _select(obj: Any) -> tuple[Any, dict[str, Any], Any]:
    """The data variable, the merged attributes and the optional uncertainty variable."""
    if not (hasattr(obj, "data_vars") or (hasattr(obj, "coords") and hasattr(obj, "dims"))):
        raise ShapeError(f"da: expected an xarray DataArray or Dataset, got {type(obj).__name__}")
    if hasattr(obj, "data_vars"):  # a Dataset
        names = list(obj.data_vars)
        if "y" in names or "y_real" in names:
            attrs = {**obj.attrs}
            if attrs.get("ltpda_type", "TimeSeries") != "TimeSeries":
                raise ShapeError(f"da: this group holds a {attrs['ltpda_type']}, not a TimeSeries")
            meta = attrs.get("meta")
            if isinstance(meta, str):
                try:
                    meta = json.loads(meta)  # exact values written by the library
                except ValueError:
                    raise ShapeError("da: the group's 'meta' attribute is not valid JSON") from None
                attrs.update(meta)
                attrs["_relative"] = meta.get("epoch") is None  # a CF reference date is then not an epoch
            if "y" in names:
                da = obj["y"]
            else:
                da = obj["y_real"].copy(data=_complex(obj["y_real"].values, obj["y_imag"].values))
            attrs = {**da.attrs, **attrs}
            return da, attrs, obj["dy"] if "dy" in names else None
        if len(names) != 1:
            raise ShapeError(f"da: a Dataset with variables {names}; pass the DataArray to read")
        obj = obj[names[0]]
    if getattr(obj, "ndim", None) != 1:
        raise ShapeError(f"da: expected a 1-D DataArray, got dims {getattr(obj, 'dims', None)}")
    dy = obj.coords["dy"] if "dy" in obj.coords and obj.coords["dy"].dims == obj.dims else None
    return obj, dict(obj.attrs), dy


def _complex(re_: np.ndarray, im: np.ndarray) -> np.ndarray:
    out = np.empty(re_.shape, dtype=np.complex128)
    out.real, out.imag = re_, im  # exact, also for inf/NaN parts (re + 1j*im is not)
    return out


def _attr_float(attrs: dict[str, Any], key: str) -> float | None:
    if key not in attrs or attrs[key] is None:
        return None
    try:
        value = float(np.asarray(attrs[key]).reshape(()))
    except (TypeError, ValueError):
        raise ShapeError(f"da: attribute {key!r} = {attrs[key]!r} is not a number") from None
    if not math.isfinite(value):
        raise ShapeError(f"da: attribute {key!r} = {value!r} is not finite")
    return value


def _shortest(fs_est: float, residual: Any, tol: float) -> float | None:
    """The shortest decimal fs whose grid reproduces the coordinate within ``tol``, or ``1/T``
    for a decimal period ``T`` (s) with fewer digits that does (daily, hourly or minutely
    samples: ``1/86400`` Hz is no short decimal, 86400 s is); the fs decimal on a tie.

    None when no value fits, or when the coordinate does not single it out: a neighbour with
    the same number of digits fits as well (a short series at GPS-size times, for instance),
    unless a period with fewer digits is singled out.
    """
    if not (math.isfinite(fs_est) and fs_est > 0):
        return None
    fs, fs_digits = _shortest_decimal(fs_est, residual, tol)
    period, period_digits = _shortest_decimal(1.0 / fs_est, lambda c: residual(1.0 / c), tol)
    if period is not None and period_digits < fs_digits:
        return 1.0 / period
    return fs


def _shortest_decimal(est: float, residual: Any, tol: float) -> tuple[float | None, int]:
    """``(c, digits)``: the shortest decimal ``c`` near ``est`` with ``residual(c) <= tol``;
    ``(None, digits)`` if a neighbour with as many digits fits as well (ambiguous), ``(None,
    99)`` if none fits (see :func:`_shortest`)."""
    for digits in range(1, 18):
        cand = float(f"{est:.{digits}g}")
        if cand > 0 and residual(cand) <= tol:
            step = 10.0 ** (math.floor(math.log10(cand)) - digits + 1)
            if any(c > 0 and residual(c) <= tol for c in (cand - step, cand + step)):
                return None, digits
            return cand, digits
    return None, 99


def _check_increasing(values: np.ndarray, dim: Any) -> None:
    """ShapeError unless the time coordinate's values are finite and strictly increasing."""
    if values.dtype.kind in "iuf" and not np.all(np.isfinite(values)):
        raise ShapeError(f"da: the time coordinate {dim!r} contains NaN or inf")
    if values.dtype.kind in "iufM" and values.size > 1 and not np.all(values[1:] > values[:-1]):
        raise ShapeError(f"da: the time coordinate {dim!r} is not strictly increasing")


def _coord_units(coord: Any) -> str | None:
    refuse_packed(coord.attrs, f"da: the coordinate {coord.name!r}")
    for source in (coord.attrs, getattr(coord, "encoding", {})):
        value = source.get("units")
        if isinstance(value, str) and value.strip():
            return value
    return None


#: CF calendars on which an ISO 8601 date names the same instant (for "standard" and
#: "gregorian" only from 1582-10-15 on; before it they are Julian)
_ISO_CALENDARS = ("proleptic_gregorian", "standard", "gregorian")
_REFORM_NS = -12219292800 * 10**9  # 1582-10-15T00:00:00Z


def _check_calendar(coord: Any, epoch: str | None) -> None:
    """ShapeError unless the coordinate's CF ``calendar`` reads dates as ISO 8601 does."""
    calendar = None
    for source in (coord.attrs, getattr(coord, "encoding", {})):
        if isinstance(source.get("calendar"), str):
            calendar = source["calendar"].strip().lower()
            break
    if calendar is None or calendar == "proleptic_gregorian":
        return
    if calendar not in _ISO_CALENDARS:
        raise ShapeError(f"da: the time coordinate's calendar is {calendar!r}; only ISO 8601 (proleptic "
                         "Gregorian) dates are read, decode the times with xarray (use_cftime) and convert them")
    if epoch is not None and epoch_ns(epoch) < _REFORM_NS:
        raise ShapeError(f"da: the time coordinate's calendar {calendar!r} is Julian before 1582-10-15, and its "
                         f"reference {epoch} is earlier: that date is not the ISO 8601 date of the same name")


#: the UDUNITS-2 spellings of time units that CF ("<unit> since <date>") uses, as astropy's
_CF_TIME_UNITS = {name: unit for unit, names in {
    "s": ("seconds", "second", "secs", "sec", "s"), "min": ("minutes", "minute", "mins", "min"),
    "h": ("hours", "hour", "hrs", "hr", "h"), "d": ("days", "day", "d"),
    "ms": ("milliseconds", "millisecond", "msecs", "msec", "ms"),
    "us": ("microseconds", "microsecond", "usecs", "usec", "us"),
}.items() for name in names}


def _numeric_axis(t: np.ndarray, units: str | None, attrs: dict[str, Any]) -> dict[str, Any]:
    epoch = None
    if units is not None:
        m = _SINCE.match(units)
        unit_text = m.group(1) if m else units
        if m:
            epoch = canonical_epoch(m.group(2), "da time coordinate units")
        unit_text = _CF_TIME_UNITS.get(unit_text.strip(), unit_text.replace("seconds", "s")
                                       .replace("second", "s"))
        try:
            factor = conversion_factor(parse_unit(unit_text, "time coordinate units"), u.s)
        except UnitError:
            raise UnitError(f"da: the time coordinate's units {units!r} are not a time") from None
        t = t * factor if factor != 1.0 else t
    n = t.size
    tol = 8 * np.finfo(float).eps * float(np.max(np.abs(t))) if n else 0.0

    def residual(fs: float) -> float:
        return float(np.max(np.abs(t[0] + np.arange(n) / fs - t))) if n else 0.0

    return {"t_first": float(t[0]) if n else None, "residual": residual, "tol": tol, "epoch": epoch,
            "no_units": units is None,
            "fs_est": (n - 1) / float(t[-1] - t[0]) if n > 1 and t[-1] != t[0] else None}


def _datetime_axis(values: np.ndarray, coord: Any, attrs: dict[str, Any]) -> dict[str, Any]:
    if np.any(values != values):  # NaT
        raise ShapeError("da: the time coordinate contains NaT")
    ns = datetime64_ns(values, "da: the time coordinate")
    ref = None
    units = _coord_units(coord)
    m = _SINCE.match(units) if units else None
    if attrs.get("epoch") is not None:
        ref = canonical_epoch(attrs["epoch"], "da.attrs['epoch']")
    elif m:
        ref = canonical_epoch(m.group(2), "da time coordinate units")
    elif ns.size:
        ref = epoch_from_ns(int(ns[0]))
    rel = (ns - epoch_ns(ref)) if ref is not None else ns  # exact integers
    n = ns.size
    tol = 1.0 + 4 * np.finfo(float).eps * float(np.max(np.abs(rel))) if n else 0.0

    def residual(fs: float) -> float:
        grid = float(rel[0]) + np.arange(n) * (1e9 / fs)
        return float(np.max(np.abs(grid - rel))) if n else 0.0

    span = int(rel[-1] - rel[0]) if n > 1 else 0
    return {"t_first": float(rel[0]) / 1e9 if n else None, "residual": residual, "tol": tol, "epoch": ref,
            "fs_est": (n - 1) * 1e9 / span if span else None, "ns": True}


def data_units(attrs: dict[str, Any], values: np.ndarray, units: Any) -> tuple[np.ndarray, Any]:
    """Values and units from the ``units`` attribute, converted to ``units=`` when given."""
    refuse_packed(attrs, "da")
    stored = exact_units(attrs)
    if units is None:
        return values, stored if stored is not None else ""
    if stored is None or parse_unit(stored, "da.attrs['units']") == parse_unit(units):
        return values, units
    try:
        factor = conversion_factor(parse_unit(stored, "da.attrs['units']"), parse_unit(units))
    except UnitError:
        raise UnitError(f"units: the data are in [{stored}], which cannot be converted to {units!r}") from None
    return values * factor, units


def timeseries_fields(obj: Any, units: Any = None, name: str | None = None) -> dict[str, Any]:
    """Keyword arguments of ``lp.TimeSeries`` read from an xarray object (rules above)."""
    da, attrs, dy_var = _select(obj)
    dim = da.dims[0]
    fs_attr, t0_attr = _attr_float(attrs, "fs"), _attr_float(attrs, "t0")
    epoch_attr = attrs.get("epoch")
    epoch_attr = canonical_epoch(epoch_attr, "da.attrs['epoch']") if epoch_attr not in (None, "") else None
    axis = None
    if dim in da.coords:
        coord = da.coords[dim]
        values = np.asarray(coord.values)
        _check_increasing(values, dim)
        if values.dtype.kind == "M":
            axis = _datetime_axis(values, coord, attrs)
        elif values.dtype.kind in "iuf":
            axis = _numeric_axis(values.astype(np.float64), _coord_units(coord), attrs)
            _check_calendar(coord, axis["epoch"])
        else:
            raise ShapeError(f"da: the coordinate {dim!r} has dtype {values.dtype}, not a time")
    if axis is None:
        if fs_attr is None or t0_attr is None:
            raise ShapeError(f"da: no coordinate along {dim!r} and no 'fs' and 't0' attributes, so the sampling is "
                             "unknown; pass the Dataset of a saved group (its attributes carry fs and t0) or a "
                             "DataArray with a time coordinate")
        fs, t0, epoch = fs_attr, t0_attr, epoch_attr
    else:
        fs, t0, epoch = _reconcile(axis, fs_attr, t0_attr, epoch_attr, da.sizes[dim])
        if attrs.get("_relative"):
            epoch = None
    values, unit_text = data_units(attrs, np.asarray(da.values), units)
    dy = None
    if dy_var is not None:
        dy = uncertainty_values(dy_var, attrs, unit_text)
    check_name(da, name)
    the_name = name if name is not None else (da.name if isinstance(da.name, str) and da.name != "y"
                                              else attrs.get("name", "") or "")
    description = attrs.get("description")
    if not isinstance(description, str):
        long_name = attrs.get("long_name")
        description = long_name if isinstance(long_name, str) and long_name != the_name else ""
    return {"y": values, "fs": fs, "t0": t0, "units": unit_text, "dy": dy, "epoch": epoch, "name": the_name,
            "description": description}


def frequency_axis(da: Any) -> np.ndarray:
    """The frequency coordinate of a 1-D DataArray in Hz (its ``units`` must be a frequency)."""
    dim = da.dims[0]
    if dim not in da.coords:
        raise ShapeError(f"da: no frequency coordinate along {dim!r}")
    coord = da.coords[dim]
    units = _coord_units(coord)
    if units is None:
        raise ShapeError(f"da: the frequency coordinate {dim!r} has no 'units' attribute; set it (e.g. 'Hz')")
    try:
        factor = conversion_factor(parse_unit(units, "frequency coordinate units"), u.Hz)
    except UnitError:
        raise UnitError(f"da: the frequency coordinate's units {units!r} are not a frequency") from None
    raw = np.asarray(coord.values)
    if raw.dtype.kind not in "iuf":
        raise ShapeError(f"da: the frequency coordinate {dim!r} has dtype {raw.dtype}; expected real numbers")
    f = raw.astype(np.float64)
    return f * factor if factor != 1.0 else f


def per_frequency(da: Any, key: str, unit: Any) -> Any:
    """The ``enbw`` or ``navs`` of a FrequencySeries DataArray: a coordinate along its axis
    (per-frequency values, what ``to_xarray`` writes; converted from its ``units`` to ``unit``
    when it has them), else the attribute ``key``, else None. Validated by the constructor."""
    coord = da.coords.get(key)
    if coord is None:
        return da.attrs.get(key)
    if coord.dims not in (da.dims, ()):
        raise ShapeError(f"da: the coordinate {key!r} has dims {coord.dims}; expected one value per frequency "
                         f"along {da.dims[0]!r}, or a scalar")
    if key in da.attrs:
        raise ShapeError(f"da: both a coordinate and an attribute {key!r}; keep one")
    refuse_packed(coord.attrs, f"da: the coordinate {key!r}")
    values = np.asarray(coord.values)
    text = exact_units(coord.attrs)
    if unit is None or text is None or values.dtype.kind not in "iuf":
        return values
    try:
        factor = conversion_factor(parse_unit(text, f"da.coords[{key!r}] units"), unit)
    except UnitError:
        raise UnitError(f"da: the coordinate {key!r} is in [{text}], not convertible to [{unit}]") from None
    return values * factor if factor != 1.0 else values


def _reconcile(axis: dict[str, Any], fs_attr: float | None, t0_attr: float | None, epoch_attr: str | None,
               n: int) -> tuple[float, float, str | None]:
    residual, tol = axis["residual"], axis["tol"]
    scale = 1e9 if axis.get("ns") else 1.0
    if n >= 2 and residual(axis["fs_est"] or math.inf) > max(tol, 1e-6 * scale / (axis["fs_est"] or 1.0)):
        raise ShapeError("da: the time coordinate is not evenly sampled")
    if axis.get("no_units") and fs_attr is None:  # unitless values are accepted only if the attributes confirm them
        raise ShapeError("da: the time coordinate has no 'units' attribute, so its values could be seconds, "
                         "samples or days; set coordinate.attrs['units'] = 's' (or a CF 'seconds since <date>')")
    epoch = axis["epoch"]
    if epoch_attr is not None and epoch is not None and epoch_ns(epoch) != epoch_ns(epoch_attr):
        raise ShapeError(f"da: the epoch attribute {epoch_attr} disagrees with the coordinate's reference {epoch}")
    epoch = epoch_attr if epoch_attr is not None else epoch
    t_first = axis["t_first"]
    if fs_attr is not None:
        if n >= 2 and residual(fs_attr) > tol:
            raise ShapeError(f"da: the attribute fs = {fs_attr} Hz disagrees with the time coordinate "
                             f"(about {axis['fs_est']:.12g} Hz)")
        fs = fs_attr
    elif n >= 2:
        found = _shortest(axis["fs_est"], residual, tol)
        if found is None:
            raise ShapeError(f"da: the time coordinate (about {axis['fs_est']:.12g} Hz) does not determine fs to its "
                             "own precision (several values fit); give the 'fs' attribute")
        fs = found
    else:
        raise ShapeError("da: a single sample and no 'fs' attribute: the sampling frequency is unknown")
    if t0_attr is not None:
        if t_first is not None and abs(t0_attr - t_first) * scale > tol:
            raise ShapeError(f"da: the attribute t0 = {t0_attr} s disagrees with the first coordinate value "
                             f"{t_first} s")
        return fs, t0_attr, epoch
    if t_first is None:
        raise ShapeError("da: an empty coordinate and no 't0' attribute: the start time is unknown")
    return fs, t_first, epoch
