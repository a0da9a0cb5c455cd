"""Arithmetic and numpy ufuncs on analysis objects, with units and uncertainties.

``a + b``, ``np.sqrt(a)``, ``a ** 2`` ... all go through one registered operation,
``core.ufunc`` (public form :func:`apply_ufunc`), so every expression is recorded and replays.

Units: ``+ - hypot maximum minimum arctan2`` need convertible units (the right operand is
converted to the left operand's units); ``* /`` combine units; powers need a dimensionless,
scalar exponent and keep rational powers exact; ``exp log sin ...`` need dimensionless input.

Uncertainties (``dy``) propagate to first order for uncorrelated Gaussian errors:
``d(f(a, b)) = sqrt((∂f/∂a · da)² + (∂f/∂b · db)²)``. For ``a ** b`` with an uncertain
exponent, ``∂f/∂b = a**b · ln a`` has no value for a real base ``a < 0`` (or ``a = 0`` with
``b <= 0``): refused with a ShapeError where ``db`` is not zero (complex data: principal branch).

Operands: astropy Quantities become recorded :class:`Constant` leaves with their exact unit
(``ts * (2 * u.s)``, ``q * ts``). Series of the same kind on the same axis (same ``fs``, ``t0`` and length for time
series, and the same epoch when both have one; a series without an epoch takes its partner's;
same ``f`` or ``x`` otherwise), :class:`Constant` objects, Python/numpy numbers and
arrays broadcastable to the data (arrays are recorded as literal blobs). A number float64
cannot hold exactly (an integer beyond 2**53, extended precision) is refused with a ShapeError,
as the constructors refuse it (:mod:`ltpda_py.core.exact`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from fractions import Fraction
from functools import cache
from typing import Any

import astropy.units as u
import numpy as np

from .buffers import _lock_in_place
from .canonical import _ENC_STR as _json_str
from .canonical import _HASH_CACHE, dumps
from .canonical import _float as _encode_float
from .elision import MIN_BYTES, take
from .epoch import same_epoch
from .errors import ShapeError, UnitError, UnsupportedError
from .exact import check_listed_integers, may_round, to_float64
from .history import same_node
from .interop import is_gwpy_series
from .registry import operation
from .units import DIMENSIONLESS, conversion_factor, unit_div, unit_mul, unit_pow, unit_str

__all__ = ["apply_ufunc", "array_ufunc", "SUPPORTED_UFUNCS"]

Arr = np.ndarray
_PLAIN = frozenset({float, int, complex, np.ndarray, np.float64, list})
_SERIES: frozenset[type] = frozenset()  # filled by _classes(): TimeSeries, FrequencySeries, XYData

# unary: name -> (derivative f'(a) given a and f(a), unit rule)
_SAME = "same"
_DIMLESS = "dimensionless"
_UNARY: dict[str, tuple[Callable[[Arr, Arr], Arr], str]] = {
    "negative": (lambda a, y: -np.ones_like(a), _SAME),
    "positive": (lambda a, y: np.ones_like(a), _SAME),
    "absolute": (lambda a, y: np.ones_like(np.real(a)), _SAME),
    "conjugate": (lambda a, y: np.ones_like(a), _SAME),
    "sqrt": (lambda a, y: 0.5 / y, "pow:1/2"),
    "cbrt": (lambda a, y: 1.0 / (3.0 * y * y), "pow:1/3"),
    "square": (lambda a, y: 2.0 * a, "pow:2"),
    "reciprocal": (lambda a, y: -1.0 / (a * a), "pow:-1"),
    "exp": (lambda a, y: y, _DIMLESS),
    "expm1": (lambda a, y: y + 1.0, _DIMLESS),
    "exp2": (lambda a, y: y * np.log(2.0), _DIMLESS),
    "log": (lambda a, y: 1.0 / a, _DIMLESS),
    "log2": (lambda a, y: 1.0 / (a * np.log(2.0)), _DIMLESS),
    "log10": (lambda a, y: 1.0 / (a * np.log(10.0)), _DIMLESS),
    "log1p": (lambda a, y: 1.0 / (1.0 + a), _DIMLESS),
    "sin": (lambda a, y: np.cos(a), _DIMLESS),
    "cos": (lambda a, y: -np.sin(a), _DIMLESS),
    "tan": (lambda a, y: 1.0 + y * y, _DIMLESS),
    "arcsin": (lambda a, y: 1.0 / np.sqrt(1.0 - a * a), _DIMLESS),
    "arccos": (lambda a, y: -1.0 / np.sqrt(1.0 - a * a), _DIMLESS),
    "arctan": (lambda a, y: 1.0 / (1.0 + a * a), _DIMLESS),
    "sinh": (lambda a, y: np.cosh(a), _DIMLESS),
    "cosh": (lambda a, y: np.sinh(a), _DIMLESS),
    "tanh": (lambda a, y: 1.0 - y * y, _DIMLESS),
}
_BINARY_SAME_UNITS = {"add", "subtract", "hypot", "maximum", "minimum", "arctan2"}
_BINARY = _BINARY_SAME_UNITS | {"multiply", "divide", "true_divide", "power", "float_power"}
SUPPORTED_UFUNCS = tuple(sorted(set(_UNARY) | _BINARY))
_SYMBOL = {"add": "+", "subtract": "-", "multiply": "*", "divide": "/", "true_divide": "/",
           "power": "**", "float_power": "**"}


class _Operand:
    __slots__ = ("ao", "dy", "label", "units", "y")

    def __init__(self, value: Any, argument: str) -> None:
        Series, Constant = _classes()[:2]
        if isinstance(value, Series):
            self.ao, self.y, self.dy, self.units, self.label = value, value.y, value.dy, value.units, value.name
        elif isinstance(value, Constant):
            self.ao, self.y, self.dy, self.units, self.label = value, value.value, value.dy, value.units, value.name
        elif isinstance(value, (int, float, complex, np.number, np.ndarray, list)) and not isinstance(value, bool):
            arr = np.asarray(value)
            if arr.dtype.kind not in "iufc":
                raise ShapeError(f"{argument}: expected numeric data, got dtype {arr.dtype}")
            check_listed_integers(value, arr, argument)
            if may_round(arr.dtype) and not (arr.ndim == 0 and arr.dtype.kind in "iu"
                                             and -_EXACT_INT <= int(arr) <= _EXACT_INT):
                arr = to_float64(arr, argument)  # 64-bit integers, extended precision: exactly, or refused
            self.ao, self.y, self.dy, self.units = None, arr, None, DIMENSIONLESS
            self.label = repr(value.item() if isinstance(value, np.generic) else value) if arr.ndim == 0 else "array"
        else:
            raise TypeError(f"{argument}: cannot combine an analysis object with {type(value).__name__}")
        self.label = self.label or "?"


@cache
def _classes() -> tuple[type, ...]:
    from .constant import Constant
    from .series import FrequencySeries, Series, TimeSeries, XYData

    global _SERIES
    _SERIES = frozenset((TimeSeries, FrequencySeries, XYData))
    return Series, Constant, TimeSeries, FrequencySeries, XYData, _SERIES


def _template(ops: list[_Operand]) -> Any:
    """The series that gives the result its axis (and a check that axes agree)."""
    Series, _, TimeSeries, FrequencySeries, XYData, _ = _classes()

    series = [o.ao for o in ops if isinstance(o.ao, Series)]
    if not series:
        return None
    first = series[0]
    for other in series[1:]:
        if type(other) is not type(first):
            raise ShapeError(f"cannot combine {type(first).__name__} {first.name!r} with "
                             f"{type(other).__name__} {other.name!r}")
        if len(other) != len(first):
            raise ShapeError(f"length mismatch: {first.name!r} has {len(first)} samples, "
                             f"{other.name!r} has {len(other)}")
        if isinstance(first, TimeSeries) and (other.fs != first.fs or other.t0 != first.t0):
            raise ShapeError(f"time axes differ: {first.name!r} (fs={first.fs} Hz, t0={first.t0} s) vs "
                             f"{other.name!r} (fs={other.fs} Hz, t0={other.t0} s)")
        if isinstance(first, TimeSeries) and other.epoch is not None and first.epoch is not None \
                and not same_epoch(first.epoch, other.epoch):
            raise ShapeError(f"epochs differ: {first.name!r} starts at t0={first.t0} s after {first.epoch}, "
                             f"{other.name!r} at t0={other.t0} s after {other.epoch}; the samples are not "
                             "simultaneous, so they are not combined sample by sample")
        if isinstance(first, FrequencySeries) and not np.array_equal(other.f, first.f):
            raise ShapeError(f"frequency axes differ between {first.name!r} and {other.name!r}")
        if isinstance(first, XYData) and (not np.array_equal(other.x, first.x) or other.xunits != first.xunits):
            raise ShapeError(f"x axes differ between {first.name!r} (x in [{unit_str(first.xunits) or '1'}]) and "
                             f"{other.name!r} (x in [{unit_str(other.xunits) or '1'}])")
    n = len(first)
    for o in ops:
        if o.ao is None and o.y.ndim > 0 and o.y.shape not in ((n,), (1,)):
            raise ShapeError(f"array operand of shape {o.y.shape} does not match {first.name!r} "
                             f"of length {n}")
        if o.ao is not None and not isinstance(o.ao, Series) and o.y.ndim > 0 and o.y.shape not in ((n,), (1,)):
            raise ShapeError(f"constant {o.ao.name!r} of shape {o.y.shape} does not match {first.name!r}")
    return first


def _dimensionless_factor(o: _Operand, ufunc: str) -> float:
    if o.units == DIMENSIONLESS:
        return 1.0
    try:
        return conversion_factor(o.units, DIMENSIONLESS)
    except UnitError:
        raise UnitError(f"{ufunc}: argument {o.label!r} must be dimensionless, "
                        f"got [{unit_str(o.units)}]") from None


def _unary(name: str, a: _Operand) -> tuple[Arr, Arr | None, Any]:
    deriv, rule = _UNARY[name]
    x = a.y
    if rule == _DIMLESS:
        factor = _dimensionless_factor(a, name)
        if factor != 1.0:
            x = x * factor
        units = DIMENSIONLESS
    elif rule == _SAME:
        units = a.units
        factor = 1.0
    else:
        units = unit_pow(a.units, Fraction(rule.split(":")[1]))
        factor = 1.0
    y = getattr(np, name)(x)
    dy = None
    if a.dy is not None:
        dy = np.abs(deriv(x, y)) * (a.dy * factor)
    return y, dy, units


def _binary(name: str, a: _Operand, b: _Operand) -> tuple[Arr, Arr | None, Any]:
    ya, yb, da, db = a.y, b.y, a.dy, b.dy
    if name in _BINARY_SAME_UNITS:
        if b.units != a.units:
            try:
                factor = conversion_factor(b.units, a.units)
            except UnitError:
                raise UnitError(f"{name}: units differ and are not convertible: {a.label!r} is "
                                f"[{unit_str(a.units) or '1'}], {b.label!r} is [{unit_str(b.units) or '1'}]") from None
            yb = yb * factor
            db = None if db is None else db * factor
        units = DIMENSIONLESS if name == "arctan2" else a.units
    elif name == "multiply":
        units = unit_mul(a.units, b.units)
    elif name in ("divide", "true_divide"):
        units = unit_div(a.units, b.units)
    else:  # power
        units = _power_units(a, b)
        if b.units != DIMENSIONLESS:  # the exponent's value and uncertainty (200 ± 10 % is 2 ± 0.1)
            factor = _dimensionless_factor(b, name)
            yb = yb * factor
            db = None if db is None else db * factor
    y = getattr(np, name)(ya, yb)
    dy = _binary_uncertainty(name, ya, yb, y, da, db)
    return y, dy, units


def _power_units(a: _Operand, b: _Operand) -> Any:
    factor = _dimensionless_factor(b, "power")
    if a.units == DIMENSIONLESS:
        return DIMENSIONLESS
    # the exponent's value, not its number in a scaled dimensionless unit (200 % is 2)
    exps = np.unique(np.asarray(b.y) * factor if factor != 1.0 else np.asarray(b.y))
    if exps.size != 1 or np.iscomplexobj(exps):
        raise UnitError(f"power: a base with units [{unit_str(a.units)}] needs a single real exponent")
    p = float(exps[0])
    return unit_pow(a.units, int(p) if p.is_integer() else p)


def _binary_uncertainty(name: str, a: Arr, b: Arr, y: Arr, da: Arr | None, db: Arr | None) -> Arr | None:
    if da is None and db is None:
        return None
    ga: Any
    gb: Any
    if name in ("add", "subtract"):
        ga, gb = 1.0, 1.0
    elif name == "multiply":
        ga, gb = b, a
    elif name in ("divide", "true_divide"):
        ga, gb = 1.0 / b, -a / (b * b)
    elif name in ("power", "float_power"):
        gb = _power_exponent_gradient(a, b, y, db) if db is not None else 0.0  # may refuse: first
        ga = b * np.power(a, b - 1.0)
    elif name == "hypot":
        ga, gb = a / y, b / y
    elif name == "arctan2":
        r2 = a * a + b * b
        ga, gb = b / r2, -a / r2
    else:  # maximum / minimum: derivative of the selected operand
        pick_a = (y == a)
        ga, gb = pick_a.astype(float), (~pick_a).astype(float)
    var = 0.0
    if da is not None:
        var = var + np.abs(ga * da) ** 2
    if db is not None:
        var = var + np.abs(gb * db) ** 2
    return np.sqrt(var) * np.ones(np.shape(y))


def _power_exponent_gradient(a: Arr, b: Arr, y: Arr, db: Arr) -> Arr:
    """``∂(a**b)/∂b = a**b · ln a`` where it exists, or a ShapeError where it does not and the
    exponent's uncertainty ``db`` is not zero (where ``db`` is 0 the term is 0).

    Real data: it exists for ``a > 0``, and is 0 for ``a = 0`` with ``b > 0`` (``a**b`` is 0 on
    both sides). For ``a < 0`` a real ``a**b`` is defined at integer ``b`` only, so it has no
    derivative in ``b``; at ``a = 0`` with ``b <= 0`` it jumps (0, 1, inf). Complex data use
    the principal branch (``a**b = exp(b · Log a)``), differentiable in ``b`` for every
    ``a != 0``.
    """
    complex_ = np.iscomplexobj(a) or np.iscomplexobj(y)
    defined = (a != 0) if complex_ else (a > 0)
    flat = (a == 0) & (np.real(b) > 0)  # 0**b = 0 near b > 0
    undefined = ~(defined | flat) & (np.asarray(db) != 0)
    if np.any(undefined):
        shape = np.broadcast_shapes(np.shape(a), np.shape(b), np.shape(db))
        k = int(np.flatnonzero(np.broadcast_to(undefined, shape))[0])
        base_k = np.broadcast_to(a, shape).reshape(-1)[k].item()
        exp_k = np.broadcast_to(b, shape).reshape(-1)[k].item()
        raise ShapeError(f"power: the exponent has an uncertainty, but a**b has no derivative in b at "
                         f"a = {base_k!r}, b = {exp_k!r} (element {k}): for real data a < 0 gives a real a**b "
                         "at integer b only, and a = 0 with b <= 0 is a jump, so the exponent's uncertainty "
                         "cannot be propagated; use an exact exponent (no dy), abs(a) ** b, or complex data")
    base = np.where(defined, a, 1.0)
    with np.errstate(invalid="ignore"):  # inf * log(1) at the entries the where below discards
        g = y * np.log(base.astype(np.complex128) if complex_ else base)
    return np.where(defined, g, 0.0)


#: Binary ufuncs with a direct path: ufunc name -> (numpy ufunc, symbol in result names).
_FAST: dict[str, tuple[np.ufunc, str]] = {"add": (np.add, "+"), "subtract": (np.subtract, "-"),
                                           "multiply": (np.multiply, "*"), "divide": (np.divide, "/"),
                                           "true_divide": (np.true_divide, "/")}
_EXACT_INT = 2**53  # Python ints up to this size are exact doubles (larger ones: the general path)
_KEEP: dict[type, tuple[str, ...]] = {}  # series class -> slots a derived result copies unchanged


def _kept_slots(cls: type) -> tuple[str, ...]:
    keep = _KEEP.get(cls)
    if keep is None:
        keep = _KEEP[cls] = tuple(s for s in cls._slot_names
                                  if s not in ("_name", "_description", "_y", "_dy", "_units", "_epoch"))
    return keep


def _fast_binary(ufunc: str, a: Any, b: Any) -> Any:
    """``apply_ufunc(ufunc, a, b)`` for the common cases, or None for the general path.

    Common: ``+ - * /`` of a series without uncertainty with a Python float or int, or with a
    series of the same class and the same axis, units the same object for ``+`` and ``-``.
    The result is what the general path makes (same values, units, name, epoch, slots); any
    other case, and every case that the general path would refuse, goes there instead.
    """
    entry = _FAST.get(ufunc)
    if entry is None:
        return None
    series = _SERIES or _classes()[5]
    ta, tb = type(a), type(b)
    if ta in series:
        tmpl, other, kind = a, b, tb
    elif tb in series:
        tmpl, other, kind = b, a, ta
    else:
        return None
    if tmpl._dy is not None:
        return None
    epoch = getattr(tmpl, "_epoch", None)
    if kind is float or (kind is int and -_EXACT_INT <= other <= _EXACT_INT):
        o_units, o_label, o_y = DIMENSIONLESS, repr(other), other
    elif kind is type(tmpl):
        if other._dy is not None or (other is not tmpl and not _same_axis(tmpl, other)):
            return None
        o_units, o_label, o_y = other._units, other._name or "?", other._y
        if epoch is None:
            epoch = getattr(other, "_epoch", None)
    else:
        return None
    t_label = tmpl._name or "?"
    fn, sym = entry
    if tmpl is a:
        ua, ub, la, lb, ya, yb = tmpl._units, o_units, t_label, o_label, tmpl._y, o_y
    else:
        ua, ub, la, lb, ya, yb = o_units, tmpl._units, o_label, t_label, o_y, tmpl._y
    if ufunc == "multiply":
        units = unit_mul(ua, ub)
    elif ufunc == "add" or ufunc == "subtract":
        if ua is not ub:
            return None  # conversion or a refusal: the general path
        units = ua
    else:
        units = unit_div(ua, ub)
    if tmpl._y.nbytes >= MIN_BYTES:
        buf = take()
        if buf is not None and (getattr(ya, "base", None) is buf or getattr(yb, "base", None) is buf):
            return _derive(tmpl, _into(fn, ya, yb, buf), units, f"({la} {sym} {lb})", epoch)
    return _derive(tmpl, fn(ya, yb), units, f"({la} {sym} {lb})", epoch)


def _into(fn: np.ufunc, ya: Any, yb: Any, buf: Arr) -> Arr:
    """``fn(ya, yb)`` written into ``buf``, the buffer of the operand ``ya`` or ``yb`` views: the
    same values as a fresh result (IEEE float64 ``+ - * /`` elementwise), or a fresh result when
    dtype or shape would not fit."""
    for y in (ya, yb):
        if type(y) is np.ndarray and (y.dtype != buf.dtype or y.shape != buf.shape):
            return fn(ya, yb)
        if type(y) not in (np.ndarray, float, int):
            return fn(ya, yb)
    buf.setflags(write=True)
    try:
        fn(ya, yb, out=buf)
    finally:
        buf.setflags(write=False)
    for y in (ya, yb):  # the old view dies with its object; forget any content id cached for it
        if type(y) is np.ndarray:
            _HASH_CACHE.pop(id(y), None)
    return buf


def _same_axis(first: Any, other: Any) -> bool:
    """True when two series of one class have the same axis (else the general path explains)."""
    if first._yv.shape != other._yv.shape:  # the raw slot: pending data (core/fusion.py) keep pending
        return False
    _, _, TimeSeries, FrequencySeries, _, _ = _classes()
    if type(first) is TimeSeries:
        if other._fs != first._fs or other._t0 != first._t0:
            return False
        ea, eb = first._epoch, other._epoch
        return ea is None or eb is None or ea == eb
    if type(first) is FrequencySeries:
        return first._f is other._f or bool(np.array_equal(first._f, other._f))
    if first._xunits is not other._xunits and first._xunits != other._xunits:
        return False
    return first._x is other._x or bool(np.array_equal(first._x, other._x))


def _derive(tmpl: Any, y: Arr, units: Any, name: str, epoch: Any) -> Any:
    """A new series like ``tmpl`` with data ``y`` (just made here), no uncertainty, and ``units``."""
    cls = type(tmpl)
    obj = object.__new__(cls)
    sset = object.__setattr__
    sset(obj, "_name", name)
    sset(obj, "_description", "")
    sset(obj, "_history", None)
    for slot in _KEEP.get(cls) or _kept_slots(cls):
        sset(obj, slot, getattr(tmpl, slot))
    if "_epoch" in cls._slot_set:
        sset(obj, "_epoch", epoch)
    sset(obj, "_y", _lock_in_place(y))  # made by this call (it owns its memory): locked, no copy
    sset(obj, "_dy", None)
    sset(obj, "_units", units)
    return obj


def _direct(args: tuple[Any, ...]) -> tuple[str, tuple[tuple[Any, Any], ...], Any] | None:
    """The registry's shortcut for ``apply_ufunc(ufunc, a, b)`` on the direct path (see
    :func:`_fast_binary`): the canonical parameters, the inputs and the result, exactly as the
    general path records them (``{"a": ..., "b": ..., "ufunc": ...}``, inputs deduplicated by
    history), or None."""
    if len(args) != 3 or type(args[0]) is not str:
        return None
    ufunc, a, b = args
    ha = getattr(a, "_history", None)
    hb = getattr(b, "_history", None)
    if (ha is None and type(a) not in (float, int)) or (hb is None and type(b) not in (float, int)):
        return None  # not a recorded analysis object or a Python number: the general path
    out = _fast_binary(ufunc, a, b)
    if out is None:
        return None
    if ha is not None:
        inputs = ((ha.node, ha.selector),)
        ja = '{"$in":0}'
        if hb is None:
            jb = _number_json(b)
        elif hb.selector == ha.selector and same_node(hb.node, ha.node):
            jb = '{"$in":0}'
        else:
            inputs = ((ha.node, ha.selector), (hb.node, hb.selector))
            jb = '{"$in":1}'
    else:
        inputs = ((hb.node, hb.selector),)
        ja, jb = _number_json(a), '{"$in":0}'
    return f'{{"a":{ja},"b":{jb},"ufunc":{_json_str(ufunc)}}}', inputs, out


def _number_json(x: float | int) -> str:
    """Canonical JSON of a Python float or int operand (what the general encoder writes)."""
    if type(x) is int or math.isfinite(x):
        return repr(x)
    return dumps(_encode_float(x))


@operation("core.ufunc", 1, public_path="lp.apply_ufunc", direct=_direct)
def apply_ufunc(ufunc: str, a: Any, b: Any = None) -> Any:
    """Apply the numpy ufunc named ``ufunc`` to analysis objects (recorded).

    Parameters
    ----------
    ufunc
        Name of the ufunc (``"add"``, ``"sqrt"``...; see ``SUPPORTED_UFUNCS``).
    a, b
        Operands (``b`` None for unary ufuncs): series, constants, numbers or arrays.

    Returns
    -------
    TimeSeries, FrequencySeries, XYData or Constant
        Same kind and axis as the series operand (a Constant if there is none).
    """
    if b is not None:
        out = _fast_binary(ufunc, a, b)
        if out is not None:
            return out
    Constant = _classes()[1]
    if ufunc not in _UNARY and ufunc not in _BINARY:
        raise TypeError(f"ufunc {ufunc!r} is not supported on analysis objects; "
                        f"supported: {', '.join(SUPPORTED_UFUNCS)}")
    nargs = 1 if ufunc in _UNARY else 2
    operands = (a,) if b is None else (a, b)
    if len(operands) != nargs:
        raise TypeError(f"{ufunc}: expected {nargs} operand(s), got {len(operands)}")
    ops = [_Operand(v, f"operand {i}") for i, v in enumerate(operands)]
    if all(o.ao is None for o in ops):
        raise TypeError(f"{ufunc}: at least one operand must be an analysis object")
    tmpl = _template(ops)
    if nargs == 1:
        y, dy, units = _unary(ufunc, ops[0])
        name = f"{ufunc}({ops[0].label})"
    else:
        y, dy, units = _binary(ufunc, ops[0], ops[1])
        sym = _SYMBOL.get(ufunc)
        name = f"({ops[0].label} {sym} {ops[1].label})" if sym else f"{ufunc}({ops[0].label}, {ops[1].label})"
    if tmpl is None:
        y = np.asarray(y)
        if y.dtype.kind not in "fc":
            y = y.astype(np.float64)
        y.setflags(write=False)
        if dy is not None:
            dy = np.asarray(dy, dtype=np.float64)
            dy.setflags(write=False)
        return Constant._make(value=y, dy=dy, units=units, name=name)
    n = len(tmpl)
    y = np.asarray(y)
    if y.shape != (n,):
        y = np.broadcast_to(y, (n,)).copy()
    if y.dtype.kind not in "fc":
        y = y.astype(np.float64)
    if dy is not None:
        dy = np.broadcast_to(np.asarray(dy, dtype=np.float64), (n,)).copy()
        dy.setflags(write=False)
    y.setflags(write=False)
    if nargs == 2 and getattr(tmpl, "_epoch", 1) is None:  # without an epoch it takes its partner's
        other = ops[1].ao if ops[0].ao is tmpl else ops[0].ao
        epoch = getattr(other, "_epoch", None)
        if epoch is not None:
            return tmpl._replace(y=y, dy=dy, units=units, name=name, description="", epoch=epoch)
    return tmpl._replace(y=y, dy=dy, units=units, name=name, description="")


def _quantity_operand(value: Any) -> Any:
    """An astropy Quantity operand becomes a recorded :class:`Constant` leaf (exact unit)."""
    if type(value) in _PLAIN or not isinstance(value, np.ndarray) or not isinstance(value, u.Quantity):
        return value
    if is_gwpy_series(value):
        raise UnsupportedError("a GWpy series has its own axis: convert it with lp.TimeSeries(x) (or "
                        "lp.FrequencySeries) first, so the axes are checked")
    label = f"{value.value.item()!r} {value.unit}" if value.ndim == 0 else ""
    return _classes()[1](value, name=label)


def array_ufunc(ufunc: np.ufunc, method: str, inputs: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
    """Implementation of ``__array_ufunc__`` for analysis objects."""
    if method != "__call__":
        raise TypeError(f"numpy ufunc method {ufunc.__name__}.{method} is not supported on analysis objects")
    if kwargs:
        raise TypeError(f"{ufunc.__name__}: keyword arguments {sorted(kwargs)} are not supported "
                        "(analysis objects are immutable; no out=)")
    return apply_ufunc(ufunc.__name__, *(_quantity_operand(v) for v in inputs))
