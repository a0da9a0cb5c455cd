"""Foreign inputs to the constructors: astropy Quantities and GWpy-like time series.

``lp.TimeSeries(q)`` and friends run :func:`prepare` before the registered constructor
operation records anything, so the history holds only canonical values: plain arrays and unit
strings (and, for a GWpy series, ``fs``, ``t0`` and the epoch). The node is then exactly the
node of ``lp.TimeSeries(values, units="...")`` and replays bit-exactly. The rules:

1. A Quantity given as data (``y``, ``value``, ``x``) brings its unit: without ``units=`` the
   values and the unit are taken as they are (no conversion, so no rounding); with ``units=``
   the values are converted to it (``mK`` data with ``units="K"`` are multiplied by 1e-3), and
   units that cannot be converted are refused with a :class:`UnitError` naming both arguments.
   A plain ``dy`` is in the units of the data as given: with data converted by ``units=`` it
   could mean either unit, so it is refused (a :class:`UnitError`); give it as a Quantity.
2. A Quantity given as ``dy`` is converted to the units of the data; ``fs``, ``f`` and ``enbw``
   to Hz; ``t0`` to s. Incompatible units are refused.
3. A GWpy-like ``TimeSeries`` (duck-typed: a Quantity with ``t0``, ``xindex`` and
   ``sample_rate``; gwpy is never imported) brings its unit, sampling rate, start time and
   name. Its GPS start time becomes an epoch at the whole GPS second (converted to UTC with
   astropy's leap-second table) plus ``t0`` = the fraction of a second, both exact. An
   irregularly sampled GWpy series, or one given together with ``fs``/``t0``/``epoch``, is
   refused.
4. An xarray object is refused with a pointer to ``from_xarray``.

Anything a Quantity could still reach elsewhere (an operation parameter) is refused by the
parameter encoder, never silently stripped of its unit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import astropy.units as u
import numpy as np

from .epoch import canonical_epoch
from .errors import ShapeError, UnitError
from .units import conversion_factor, parse_unit, refuse_function_unit, unit_str

__all__ = ["prepare", "is_gwpy_series", "looks_foreign"]

PLAIN_TYPES = frozenset({float, int, str, bool, type(None), list, tuple, np.ndarray, complex, np.float64})


def looks_foreign(value: Any) -> bool:
    """True for values :func:`prepare` must look at (Quantities, xarray objects)."""
    if type(value) in PLAIN_TYPES:
        return False
    if isinstance(value, np.ndarray):
        return isinstance(value, u.Quantity)
    return hasattr(value, "dims") and hasattr(value, "coords")


def is_gwpy_series(value: Any) -> bool:
    """Duck test for a GWpy ``Series`` (a Quantity with an x-axis: ``xindex`` and ``t0``/``f0``)."""
    return isinstance(value, u.Quantity) and hasattr(type(value), "xindex")


def _scalar_in(q: Any, unit: u.UnitBase, argument: str) -> Any:
    if not isinstance(q, u.Quantity):
        return q
    refuse_function_unit(q.unit, argument)
    try:
        factor = conversion_factor(q.unit, unit)
    except UnitError:
        raise UnitError(f"{argument}: expected a value in [{unit}], got [{q.unit}]") from None
    if q.ndim != 0:
        return q.value * factor
    return float(q.value) * factor if factor != 1.0 else float(q.value)


def _data(q: Any, given: Any, argument: str, units_name: str) -> tuple[Any, Any, float]:
    """Values, units and conversion factor of data ``q`` (a Quantity) when ``units_name`` is
    ``given`` (None: not given; the factor is then 1)."""
    refuse_function_unit(q.unit, argument)
    if given is None:
        return q.value, unit_str(q.unit), 1.0
    target = parse_unit(given, units_name)
    if target == q.unit:
        return q.value, given, 1.0
    try:
        factor = conversion_factor(q.unit, target)
    except UnitError:
        raise UnitError(f"{units_name}: {argument} is a Quantity in [{unit_str(q.unit) or '1'}], which cannot be "
                        f"converted to {units_name}={unit_str(target) or '1'!r}") from None
    return q.value * factor, given, factor


def _refuse_plain_dy(a: dict[str, Any], q: Any, factor: float, argument: str) -> None:
    """UnitError if a plain ``dy`` comes with data ``q`` that ``units=`` converted (rule 1)."""
    dy = a.get("dy")
    if factor == 1.0 or dy is None or isinstance(dy, u.Quantity):
        return
    have, want = unit_str(q.unit) or "1", unit_str(parse_unit(a["units"])) or "1"
    raise UnitError(f"dy: plain numbers beside {argument}, a Quantity in [{have}] converted to units={want!r}, "
                    f"are ambiguous (in [{have}] or in [{want}]?); give dy as a Quantity, e.g. "
                    f"dy=0.1 * u.Unit({have!r}) (converted to [{want}]), or {argument} as plain numbers in [{want}]")


def _uncertainty(dy: Any, units: Any, argument: str = "dy") -> Any:
    if not isinstance(dy, u.Quantity):
        return dy
    refuse_function_unit(dy.unit, argument)
    target = parse_unit(units if units is not None else "")
    try:
        factor = conversion_factor(dy.unit, target)
    except UnitError:
        raise UnitError(f"{argument}: a Quantity in [{unit_str(dy.unit) or '1'}] cannot be converted to the units "
                        f"of the data [{unit_str(target) or '1'}]") from None
    return dy.value * factor if factor != 1.0 else dy.value


def _gwpy_axis(y: Any, given: dict[str, Any]) -> dict[str, Any]:
    clash = sorted(k for k in ("fs", "t0", "epoch") if k in given)
    if clash:
        raise ShapeError(f"y: a GWpy TimeSeries carries its own time axis; do not also pass {', '.join(clash)}")
    try:
        rate = y.sample_rate
    except (AttributeError, ValueError):
        raise ShapeError("y: the GWpy series is irregularly sampled (no sample_rate); a TimeSeries needs even "
                         "sampling") from None
    fs = _scalar_in(rate, u.Hz, "y.sample_rate")
    gps = _scalar_in(y.t0, u.s, "y.t0")
    if not (math.isfinite(fs) and math.isfinite(gps)):
        raise ShapeError("y: the GWpy series has a non-finite sample_rate or t0")
    whole = math.floor(gps)
    from astropy.time import Time

    start = Time(whole, format="gps")
    if start.utc.ymdhms.second == 60:  # a leap second has no UTC label of its own: the next second's,
        whole += 1  # with t0 in (-1, 0] (the time axis is continuous, so epoch + t0 is the same instant)
        start = Time(whole, format="gps")
    epoch = canonical_epoch(start, "y.t0")
    out = {"fs": fs, "t0": gps - whole, "epoch": epoch}
    name = getattr(y, "name", None)
    if name is None:  # GWpy names a series after its channel when it has one
        channel = getattr(y, "channel", None)
        name = getattr(channel, "name", None) if channel is not None else None
    if "name" not in given and name is not None:
        out["name"] = str(name)
    return out


def _refuse_xarray(value: Any, argument: str, cls_name: str) -> None:
    if hasattr(value, "dims") and hasattr(value, "coords"):
        raise ShapeError(f"{argument}: an xarray object; use lp.{cls_name}.from_xarray(...) so that its axis and "
                         "units are read (and checked) instead of dropped")


def _timeseries(a: dict[str, Any]) -> None:
    y = a.get("y")
    _refuse_xarray(y, "y", "TimeSeries")
    if is_gwpy_series(y):
        a.update(_gwpy_axis(y, a))
    if isinstance(y, u.Quantity):
        a["y"], a["units"], factor = _data(y, a.get("units"), "y", "units")
        _refuse_plain_dy(a, y, factor, "y")
    for key, unit in (("fs", u.Hz), ("t0", u.s)):
        if key in a:
            a[key] = _scalar_in(a[key], unit, key)
    if "dy" in a:
        a["dy"] = _uncertainty(a["dy"], a.get("units"))


def _gwpy_frequencies(a: dict[str, Any]) -> None:
    """``lp.FrequencySeries(gwpy_series)``: the GWpy FrequencySeries given as ``f`` brings its
    frequencies (Hz), its data with their unit, and its name."""
    g = a["f"]
    if not hasattr(g, "frequencies"):
        raise ShapeError("f: a GWpy TimeSeries; use lp.TimeSeries(series), or give a FrequencySeries' frequencies")
    if a.get("y") is not None:
        raise ShapeError("f: a GWpy FrequencySeries carries its own frequencies and data; pass it alone "
                         "(lp.FrequencySeries(series)), or give f=series.frequencies, y=series")
    a["f"] = _scalar_in(g.frequencies, u.Hz, "f.frequencies")
    a["y"] = u.Quantity(np.array(g.value), g.unit)
    name = getattr(g, "name", None)
    if "name" not in a and name is not None:
        a["name"] = str(name)


def _frequencyseries(a: dict[str, Any]) -> None:
    if is_gwpy_series(a.get("f")):
        _gwpy_frequencies(a)
    y = a.get("y")
    _refuse_xarray(y, "y", "FrequencySeries")
    if isinstance(y, u.Quantity):
        a["y"], a["units"], factor = _data(y, a.get("units"), "y", "units")
        _refuse_plain_dy(a, y, factor, "y")
    for key in ("f", "fs", "enbw"):
        if key in a:
            a[key] = _scalar_in(a[key], u.Hz, key)
    if "dy" in a:
        a["dy"] = _uncertainty(a["dy"], a.get("units"))


def _xydata(a: dict[str, Any]) -> None:
    if isinstance(a.get("x"), u.Quantity):
        a["x"], a["xunits"], _ = _data(a["x"], a.get("xunits"), "x", "xunits")
    y = a.get("y")
    if isinstance(y, u.Quantity):
        a["y"], a["units"], factor = _data(y, a.get("units"), "y", "units")
        _refuse_plain_dy(a, y, factor, "y")
    if "dy" in a:
        a["dy"] = _uncertainty(a["dy"], a.get("units"))


def _constant(a: dict[str, Any]) -> None:
    if is_gwpy_series(a.get("value")):
        raise ShapeError("value: a GWpy series carries a time or frequency axis, which a Constant would drop; "
                         "use lp.TimeSeries(series) (or pass series.value with units)")
    value = a.get("value")
    if isinstance(value, u.Quantity):
        a["value"], a["units"], factor = _data(value, a.get("units"), "value", "units")
        _refuse_plain_dy(a, value, factor, "value")
    if "dy" in a:
        a["dy"] = _uncertainty(a["dy"], a.get("units"))


_RULES: dict[str, Callable[[dict[str, Any]], None]] = {
    "TimeSeries": _timeseries, "FrequencySeries": _frequencyseries, "XYData": _xydata, "Constant": _constant,
}


def prepare(cls: type, args: tuple[Any, ...], kwargs: dict[str, Any]) -> tuple[tuple[Any, ...], dict[str, Any]]:
    """Arguments of ``cls(...)`` with foreign inputs made canonical (rules in the module docstring).

    Returns the arguments unchanged (and costs a few type checks) when nothing is foreign.
    """
    plain = PLAIN_TYPES
    for v in args:
        if type(v) not in plain and looks_foreign(v):
            break
    else:
        for v in kwargs.values():
            if type(v) not in plain and looks_foreign(v):
                break
        else:
            return args, kwargs
    rule = _RULES.get(cls.__name__)
    if rule is None:
        return args, kwargs
    sig = cls._constructor.__ltpda_op__.signature
    try:
        bound = sig.bind_partial(*args, **kwargs)
    except TypeError:
        return args, kwargs  # the registry reports the bad call with its usual message
    given = dict(bound.arguments)
    rule(given)
    return (), given
