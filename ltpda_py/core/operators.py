"""The Python operators of analysis objects (``a + b``, ``ts * 2.0``, ``-a`` ...).

Every operator is the recorded operation ``core.ufunc`` (:func:`~ltpda_py.core.arithmetic.apply_ufunc`).
The commonest ones, ``+ - * /`` of a series without uncertainty with a Python number or with a
series of the same class on the same axis, take a shorter road to the same result. On large
series that road matters: between two passes of numpy over 8 MB of data the caches hold none
of the interpreter's code and data any more, so every Python step of a recorded call costs
several times what it costs on small series (issue 15, docs/performance.md). The operator
therefore, in one function:

1. checks that the call is the common case, that it would be recorded (no result store, not
   nested in another operation: otherwise the general path decides, see
   :mod:`ltpda_py.core.registry`) and, for ``+ -``, that the units are the same object;
2. asks :func:`ltpda_py.core.elision.donor` whether an operand's buffer may take the result
   (a temporary nobody can observe), from the dunder itself as that check requires;
3. computes the values with numpy's ufunc, into that buffer or into a new one, which it locks
   (:mod:`ltpda_py.core.buffers`);
4. makes the result object (the slots of the series operand, the new data, units and name) and
   its history node, exactly as the registry's direct path records them (parameters, inputs
   deduplicated by history);
5. for a large result, tells :mod:`ltpda_py.core.elision` which instruction it returns to.

Anything else goes through :func:`~ltpda_py.core.arithmetic.apply_ufunc` (with the same
elision offer). ``tests/core/test_fastpath.py`` checks this road against the general one (values,
slots, node ids and parameters, errors word for word); ``tests/core/test_elision.py`` checks the
reuse of buffers. ``_ON = False`` switches the short road off.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

import astropy.units as u
import numpy as np

from . import arithmetic as _ar
from . import fusion as _fusion
from . import registry as _registry
from .arithmetic import (
    _EXACT_INT,
    _FAST,
    _KEEP,
    _PLAIN,
    _classes,
    _kept_slots,
    _number_json,
    _quantity_operand,
    _same_axis,
    apply_ufunc,
)
from .buffers import _lock_in_place
from .canonical import _ENC_STR as _json_str
from .elision import MIN_BYTES, donor, offer, produced
from .elision import enabled as _elision_enabled
from .fusion import Pending as _Pending
from .history import History, Node, same_node
from .units import DIMENSIONLESS, unit_div, unit_mul

__all__ = ["ARITHMETIC_DUNDERS"]

_ON = True  # the short road of the module docstring (tests switch it off to compare)
_ELIDE = _elision_enabled()
_SERIES: frozenset[type] = frozenset()  # TimeSeries, FrequencySeries, XYData (filled on first use)
_RLOCAL = _registry._local
_OP, _VERSION = "core.ufunc", 1
_IN0, _IN1 = '{"$in":0}', '{"$in":1}'


def _series_types() -> frozenset[type]:
    global _SERIES
    _SERIES = _classes()[5]
    return _SERIES


def _general(name: str, reflected: bool) -> Callable[[Any, Any], Any]:
    """An operator without a short road (``**``): :func:`apply_ufunc`, Quantities as Constants."""
    def method(self: Any, other: Any) -> Any:
        if type(other) not in _PLAIN and isinstance(other, np.ndarray) and isinstance(other, u.Quantity):
            other = _quantity_operand(other)
        return apply_ufunc(name, other, self) if reflected else apply_ufunc(name, self, other)
    return method


def _large(a: Any, b: Any) -> bool:
    """True when an operand is a series whose data are worth an elision check."""
    ya = getattr(a, "_y", None)
    if ya is not None and ya.nbytes >= MIN_BYTES:
        return True
    yb = getattr(b, "_y", None)
    return yb is not None and yb.nbytes >= MIN_BYTES


def _elided(name: str, a: Any, b: Any, buf: np.ndarray | None) -> Any:
    """``apply_ufunc(name, a, b)``, offering ``buf`` (an unobservable operand's buffer) for the
    result, and recording the result for the next operator (see :mod:`ltpda_py.core.elision`)."""
    if buf is not None:
        offer(buf)
        try:
            out = apply_ufunc(name, a, b)
        finally:
            offer(None)
    else:
        out = apply_ufunc(name, a, b)
    if type(out) in _SERIES:
        produced(out, sys._getframe(2))  # 0: here, 1: the dunder, 2: the code with the operator
    return out


def _short(name: str, reflected: bool) -> Callable[[Any, Any], Any]:
    """The operator ``name`` with the short road of the module docstring (``self`` the series)."""
    fn, sym = _FAST[name]
    mode = 0 if name == "multiply" else 1 if name in ("add", "subtract") else 2
    ufunc_json = _json_str(name)

    def method(self: Any, other: Any) -> Any:
        cls = type(self)
        series = _SERIES or _series_types()
        number = short = False
        # step 1: the common case, recorded by the registry's direct path
        if cls in series and _ON and self._dy is None and _registry._STORE is None \
                and not getattr(_RLOCAL, "depth", 0) and self._history is not None:
            kind = type(other)
            if kind is float or (kind is int and -_EXACT_INT <= other <= _EXACT_INT):
                number = True  # + - need the units of a number: dimensionless (else a conversion)
                short = mode != 1 or self._units is DIMENSIONLESS
            elif kind is cls and not reflected and other._dy is None and other._history is not None \
                    and (other is self or _same_axis(self, other)):
                short = mode != 1 or other._units is self._units
        if short:
            buf = None
            large = self._yv.nbytes >= MIN_BYTES
            if large and _ELIDE:
                # step 2a: the data from a fused chain (core/fusion.py)
                y = _fusion.next_data(self, other, fn, reflected, number, sys._getframe(1))
                if y is not None:
                    out = _record(fn, sym, mode, ufunc_json, self, other, number, reflected, None, y)
                    if type(y) is _Pending:
                        _fusion.advance(out)
                    else:
                        produced(out, sys._getframe(1))
                    return out
                # step 2b: a buffer nobody can observe (donor() sees self, other as the caller holds them)
                buf = donor(self, reflected)
                if buf is None and not number:
                    buf = donor(other, True)
            out = _record(fn, sym, mode, ufunc_json, self, other, number, reflected, buf)
            if large:
                produced(out, sys._getframe(1))  # step 5: the frame with the operator
            return out
        # the general path, with the same elision offer
        if type(other) not in _PLAIN and isinstance(other, np.ndarray) and isinstance(other, u.Quantity):
            other = _quantity_operand(other)
        if not _ELIDE or not _large(self, other):
            return apply_ufunc(name, other, self) if reflected else apply_ufunc(name, self, other)
        buf = donor(self, reflected) if cls in series else None
        if buf is None and type(other) in series:
            buf = donor(other, not reflected)
        return _elided(name, other, self, buf) if reflected else _elided(name, self, other, buf)

    return method


def _record(fn: np.ufunc, sym: str, mode: int, ufunc_json: str, s: Any, other: Any, number: bool,
            reflected: bool, buf: np.ndarray | None, y: Any = None) -> Any:
    """Steps 3 and 4: the recorded result of ``s op other`` (``other op s`` if ``reflected``),
    with the data ``y`` if given (from a fused chain), else computed here."""
    cls = type(s)
    hs = s._history
    epoch = getattr(s, "_epoch", None)
    if number:
        o_units, o_label = DIMENSIONLESS, repr(other)
        inputs = ((hs.node, hs.selector),)
        o_json = _number_json(other)
    else:
        o_units, o_label = other._units, other._name or "?"
        if epoch is None:
            epoch = getattr(other, "_epoch", None)
        ho = other._history
        if ho.selector == hs.selector and same_node(ho.node, hs.node):
            inputs, o_json = ((hs.node, hs.selector),), _IN0
        else:
            inputs, o_json = ((hs.node, hs.selector), (ho.node, ho.selector)), _IN1
    s_label = s._name or "?"
    if reflected:
        ua, ub, name = o_units, s._units, f"({o_label} {sym} {s_label})"
        params = f'{{"a":{o_json},"b":{_IN0},"ufunc":{ufunc_json}}}'
    else:
        ua, ub, name = s._units, o_units, f"({s_label} {sym} {o_label})"
        params = f'{{"a":{_IN0},"b":{o_json},"ufunc":{ufunc_json}}}'
    units = unit_mul(ua, ub) if mode == 0 else ua if mode == 1 else unit_div(ua, ub)
    if y is None:
        o_y = other if number else other._y
        ya, yb = (o_y, s._y) if reflected else (s._y, o_y)
        # made by this call or written into a buffer nobody can observe: locked in place, no copy
        y = _lock_in_place(fn(ya, yb) if buf is None else _ar._into(fn, ya, yb, buf))
    obj = object.__new__(cls)
    sset = object.__setattr__
    sset(obj, "_name", name)
    sset(obj, "_description", "")
    for slot in _KEEP.get(cls) or _kept_slots(cls):
        sset(obj, slot, getattr(s, slot))
    if "_epoch" in cls._slot_set:
        sset(obj, "_epoch", epoch)
    sset(obj, "_y", y)
    sset(obj, "_dy", None)
    sset(obj, "_units", units)
    sset(obj, "_history", History(Node(_OP, _VERSION, params, inputs)))
    return obj


def _unop(name: str) -> Callable[[Any], Any]:
    def method(self: Any) -> Any:
        return apply_ufunc(name, self)
    return method


def _binop(name: str, reflected: bool = False) -> Callable[[Any, Any], Any]:
    return _short(name, reflected) if name in _FAST else _general(name, reflected)


ARITHMETIC_DUNDERS: dict[str, Callable[..., Any]] = {
    "__add__": _binop("add"), "__radd__": _binop("add", True),
    "__sub__": _binop("subtract"), "__rsub__": _binop("subtract", True),
    "__mul__": _binop("multiply"), "__rmul__": _binop("multiply", True),
    "__truediv__": _binop("divide"), "__rtruediv__": _binop("divide", True),
    "__pow__": _binop("power"), "__rpow__": _binop("power", True),
    "__neg__": _unop("negative"), "__pos__": _unop("positive"), "__abs__": _unop("absolute"),
}
