"""Temporary elision: an arithmetic result may reuse the buffer of an operand nobody can observe.

In ``((ts * 2.0 + 1.0) * ts) - 3.0`` every intermediate series exists only on the
interpreter's value stack, between the operation that made it and the one that consumes it.
numpy reuses such temporaries in place ("temporary elision"); without it every step of a chain
on large series allocates and faults in a fresh buffer, which costs more than the arithmetic.
This module decides, conservatively, when the consumed operand is such a temporary, so that
:mod:`ltpda_py.core.arithmetic` can write the result into the operand's buffer. The values are
the same bits either way (IEEE ``+ - * /`` of float64, elementwise); only the memory differs.

An operand's buffer is reused only when **all** of these hold:

1. this interpreter counts references the way the calibration at import found (CPython 3.9 to
   3.13; a temporary must show fewer references than any named value: a local, a global, a
   list item, an attribute); otherwise elision is off;
2. the operand holds exactly the references a value on the caller's stack holds (nothing else:
   no variable, container, cache, view or other object);
3. the caller's current instruction is a binary operator whose operand in that position was made
   by the binary operator just before it in the same code (``(x op y) op z`` or
   ``z op (x op y)``), not reached by a jump;
4. the operand is the very object that the arithmetic of this library returned last, in this
   thread, to that earlier instruction of that frame (a weak reference identifies it);
5. its data are real float64, at least :data:`MIN_BYTES` long, without uncertainty, and their
   buffer is an owner array this library locked (:mod:`ltpda_py.core.buffers`) that only this
   one view refers to.

Anything else (a variable, ``functools.reduce``, ``sum``, numpy object arrays, a result cache,
another thread, a debugger that holds the frame's values) fails one of the checks and gets a
fresh buffer. Set ``LTPDA_NO_ELISION=1`` to switch elision off.

Residual: if the arithmetic raises after writing (a floating-point warning turned into an
error), the consumed temporary holds the new values; it is then reachable only through the
frames of the traceback, never through a name, container or view of the user's.
"""

from __future__ import annotations

import dis
import os
import sys
import threading
import weakref
from typing import Any

import numpy as np

from .buffers import _registered

__all__ = ["MIN_BYTES", "enabled", "produced", "donor", "take"]

#: Smallest buffer worth reusing (numpy uses the same threshold for its own elision).
MIN_BYTES = 256 * 1024

_tl = threading.local()
_SIMPLE_LOADS = frozenset({"LOAD_CONST", "LOAD_FAST", "LOAD_NAME", "LOAD_GLOBAL", "LOAD_DEREF",
                           "LOAD_CLASSDEREF"})
_F8 = np.dtype(np.float64)


def _count(obj: Any) -> int:
    return sys.getrefcount(obj)


class _Probe:
    """Stands in for an analysis object in the calibration: same call shape as the dunders."""

    __slots__ = ("__weakref__", "seen")

    def __add__(self, other: Any) -> int:
        return _count(self)

    def __radd__(self, other: Any) -> int:
        return _count(self)

    def __mul__(self, other: Any) -> int:
        return _count(other)


def _calibrate() -> int | None:
    """References that a stack temporary shows inside a dunder (None: elision unsafe here)."""
    if sys.implementation.name != "cpython" or not ((3, 9) <= sys.version_info[:2] <= (3, 13)):
        return None
    if getattr(sys, "_is_gil_enabled", lambda: True)() is False:  # free-threaded build
        return None
    if os.environ.get("LTPDA_NO_ELISION"):
        return None

    class Holder:
        pass

    def local_cases() -> tuple[list[int], list[int]]:
        p = _Probe()
        holder = Holder()
        holder.p = _Probe()
        items = [_Probe()]
        temps = [_Probe() + 1, 1 + _Probe(), _Probe() * _Probe()]
        named = [p + 1, 1 + p, _Probe() * p, holder.p + 1, items[0] + 1, items[0] * items[0]]
        return temps, named

    temps, named = local_cases()
    scope: dict[str, Any] = {"_Probe": _Probe}
    exec("g = _Probe()\nnamed = [g + 1, 1 + g]\ntemps = [_Probe() + 1]", scope)  # module-level names
    temps += scope["temps"]
    named += scope["named"]
    if len(set(temps)) != 1 or min(named) <= temps[0]:
        return None
    return temps[0]


_TEMP_REFS = _calibrate()


def enabled() -> bool:
    """True when this interpreter supports temporary elision (see the module docstring)."""
    return _TEMP_REFS is not None


_SITES: dict[tuple[int, int], tuple[Any, tuple[int, int]]] = {}


def _site(code: Any, lasti: int) -> tuple[int, int]:
    """:func:`_site_of`, cached by code object identity (the entry keeps the code object)."""
    hit = _SITES.get((id(code), lasti))
    if hit is not None and hit[0] is code:
        return hit[1]
    if len(_SITES) > 4096:
        _SITES.clear()
    found = _SITES[(id(code), lasti)] = (code, _site_of(code, lasti))
    return found[1]


def _site_of(code: Any, lasti: int) -> tuple[int, int]:
    """Offsets of the instructions that made the (left, right) operands of the binary operator
    at ``lasti`` in ``code``, when they are the binary operator just before (else -1)."""
    instrs = [i for i in dis.get_instructions(code) if i.opname not in ("EXTENDED_ARG", "CACHE")]
    pos = next((k for k, ins in enumerate(instrs) if ins.offset == lasti), None)
    if pos is None or instrs[pos].opname != "BINARY_OP" or instrs[pos].is_jump_target or pos < 2:
        return -1, -1
    before, two_before = instrs[pos - 1], instrs[pos - 2]
    right = before.offset if before.opname == "BINARY_OP" else -1
    left = -1
    if before.opname in _SIMPLE_LOADS and not before.is_jump_target and two_before.opname == "BINARY_OP" \
            and not (before.opname == "LOAD_GLOBAL" and before.arg is not None and before.arg & 1):
        left = two_before.offset
    return left, right


def produced(out: Any, frame: Any) -> None:
    """Record that the arithmetic returns ``out`` (a large series) to ``frame``'s current
    instruction (the frame that called the dunder)."""
    _tl.last = (weakref.ref(out), id(frame), frame.f_code, frame.f_lasti)


def donor(operand: Any, right: bool) -> np.ndarray | None:
    """The buffer of ``operand`` if the calling dunder may write its result there, else None.

    Must be called directly from the binary dunder (``__add__``...) that received ``operand``
    as ``self`` or ``other`` (the reference counts are calibrated for that call shape);
    ``right`` tells whether ``operand`` is the right-hand operand of the operator.
    """
    if sys.getrefcount(operand) != _TEMP_REFS:  # the same call shape as _count() in the calibration
        return None
    last = getattr(_tl, "last", None)
    if last is None or last[0]() is not operand:
        return None
    frame = sys._getframe(2)
    if id(frame) != last[1] or frame.f_code is not last[2]:
        return None
    if _site(frame.f_code, frame.f_lasti)[1 if right else 0] != last[3]:
        return None
    y = operand._y
    base = y.base
    # the whole of a locked owner (1-D: same shape, strides and dtype means the same memory)
    if (operand._dy is not None or type(base) is not np.ndarray or base.base is not None
            or y.dtype != _F8 or base.dtype != _F8 or base.shape != y.shape or base.strides != y.strides
            or base.flags.writeable or base.nbytes < MIN_BYTES or not _registered(base)):
        return None
    # one reference each from: the operand's slot (y) or y.base (base), the local name, the call
    if sys.getrefcount(y) != 3 or sys.getrefcount(base) != 3:
        return None
    return base


def offer(buffer: np.ndarray | None) -> None:
    """Hand ``buffer`` (from :func:`donor`) to the next arithmetic call of this thread."""
    _tl.donor = buffer


def take() -> np.ndarray | None:
    """The buffer offered for this call (and forget it), or None."""
    buffer = getattr(_tl, "donor", None)
    if buffer is not None:
        _tl.donor = None
    return buffer
