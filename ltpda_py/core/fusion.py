"""Fused arithmetic chains: ``((ts * 2.0 + 1.0) * ts) - 3.0`` in one pass over the data.

numpy evaluates such an expression one operator at a time, each a pass over the whole array
(8 MB per operand at 1e6 samples).  When the first operator of a chain on a series of at
least :data:`MIN_BYTES` (256 KiB) runs,
this module reads the rest of the chain from the caller's bytecode (the binary operators that
follow directly, each with a constant or a plain name as its right operand: ``(prev) op x``)
and hands the operators of the chain their data in turn:

* every intermediate result is an ordinary analysis object with its own history node (the
  history, node ids and parameters are those of the operator-by-operator evaluation); its
  data are a :class:`Pending` recipe (the source array and the operations so far), which the
  first read of ``y`` (or of anything else that needs the values) computes with numpy, the
  way the operators would have;
* the last operator of the chain computes the final values in one compiled pass, after all
  the bookkeeping of the chain, which so runs with warm caches: with the loop written for the
  chain's shape once it is built (:mod:`ltpda_py.core._fuse_codegen`, from the second chain of
  a shape on, compiled by a child process), until then with the general kernel
  (:mod:`ltpda_py.core._fuse_kernel`, in blocks that stay in the first-level cache).

The values are the same bits either way: IEEE ``+ − × ÷`` of float64, elementwise, in the same
order (``tests/core/test_fusion.py``).  Nothing depends on the prediction being right: an
operator takes the fused data only when its left operand **is** the intermediate object the
chain produced last, its right operand **is** the object the prediction read, and its
operation is the predicted one; anything else (another thread, a tracer that changes a
variable, a debugger) computes as usual, reading the pending values if it needs them.

Floating-point errors: the kernel cannot raise numpy's warnings.  A chain is fused only while
numpy ignores underflow (its default), and the fused values are taken only when all of them
are finite; then none of the operations raised a flag numpy reports (an operation that sets
overflow, invalid or divide-by-zero makes an infinity or a NaN, and along ``(prev) op x`` an
infinite or NaN value stays non-finite to the end).  Otherwise the last operator evaluates
the chain with numpy, operator by operator, with numpy's warnings or errors.

Off with ``LTPDA_NO_FUSION=1`` (read at import), with ``LTPDA_NO_ELISION=1`` or on interpreters
without the reference-count layout of :mod:`ltpda_py.core.elision`, and while the kernel is
deferred (``ltpda run`` on an empty numba cache, :mod:`ltpda_py.exec.deferred`: the fallback
is the operator-by-operator path).  An abandoned chain (an error in the middle) is freed
with its intermediate results.
"""

from __future__ import annotations

import dis
import os
import threading
import weakref
from typing import Any

import numpy as np

from . import _fuse_codegen
from .buffers import _lock_in_place
from .kernel_gate import use_compiled
from .units import DIMENSIONLESS, unit_div, unit_mul

__all__ = ["KERNEL", "Pending", "advance", "materialize", "next_data"]

#: The compiled kernel (``module:function``, as the deferral and precompile tables name it).
KERNEL = "ltpda_py.core._fuse_kernel:_fused"
#: Distinct operand arrays one fused chain may read (the source included).
MAX_ARRAYS = 4


def _min_bytes() -> int:
    text = os.environ.get("LTPDA_FUSION_MIN_BYTES", "").strip()
    if not text:
        return 256 * 1024
    if not text.isdigit():
        raise ValueError(f"LTPDA_FUSION_MIN_BYTES must be a number of bytes (a non-negative integer), got {text!r}")
    return int(text)


#: Smallest series (bytes) whose chains are fused (``LTPDA_FUSION_MIN_BYTES`` overrides it):
#: 256 KiB, where numpy starts reusing temporaries (:data:`ltpda_py.core.elision.MIN_BYTES`).
#: With the chain's own kernel (:mod:`._fuse_codegen`) the fused chain is the faster from there
#: on (measured on Zen 5, ``benchmarks/bench_chain.py``: 0.54x numpy at 1e6 samples, 1.28x at
#: 6e4 where the unfused chain is 1.65x; docs/performance.md).
MIN_BYTES = _min_bytes()
_ON = not os.environ.get("LTPDA_NO_FUSION")
#: Use the kernels written for each chain shape once built (:mod:`._fuse_codegen`); False
#: keeps the general kernel (tests compare the two).
_SPECIALISE = _fuse_codegen.BUILD != "off"
_RIGHT, _LEFT, _ARRAY = 0, 1, 2  # step kinds, as in _fuse_kernel (imported lazily: numba)
_CODES = {np.add: 0, np.subtract: 1, np.multiply: 2, np.divide: 3}
_NB_OPS = {0: np.add, 10: np.subtract, 5: np.multiply, 11: np.divide}  # BINARY_OP arguments
_LOADS = frozenset({"LOAD_CONST", "LOAD_FAST", "LOAD_NAME", "LOAD_GLOBAL", "LOAD_DEREF"})
_F8 = np.dtype(np.float64)
_EXACT_INT = 2**53
_MISSING = object()
_tl = threading.local()


class Pending:
    """The data of an intermediate result of a fused chain, computed on first read.

    Attributes
    ----------
    shape, nbytes, dtype
        Those of the array the recipe computes (read without computing it).
    """

    __slots__ = ("_chain", "_src", "_steps", "dtype", "nbytes", "shape")

    def __init__(self, src: np.ndarray, steps: tuple[tuple[np.ufunc, int, Any], ...],
                 chain: _Chain | None = None) -> None:
        self._src, self._steps, self._chain = src, steps, chain
        self.shape, self.nbytes, self.dtype = src.shape, src.nbytes, src.dtype

    def compute(self) -> np.ndarray:
        """The values, operator by operator with numpy (what the unfused operators compute)."""
        y = None
        with np.errstate(under="ignore"):  # as when the chain was fused
            for fn, kind, b in self._steps:
                if y is None:
                    y = fn(b, self._src) if kind == _LEFT else fn(self._src, b)
                else:
                    fn(y, b, out=y)
        return y


def materialize(obj: Any, pending: Pending) -> np.ndarray:
    """Compute ``pending`` and make it the data of ``obj`` (locked, as every result's data)."""
    y = _lock_in_place(pending.compute())
    object.__setattr__(obj, "_yv", y)
    return y


class _Chain:
    """The fused chain this thread is handing out (one at a time).  The thread holds it by a
    weak reference; the pending data of its intermediate results hold it, so an abandoned
    chain (an error in the middle) goes, with its arrays, when they go."""

    __slots__ = ("__weakref__", "arrays", "current", "expected", "k", "src", "steps")


# ---------------------------------------------------------------- the chain in the bytecode
_PLANS: dict[tuple[int, int], tuple[Any, tuple]] = {}


def _plan(code: Any, lasti: int) -> tuple[tuple[np.ufunc, str, Any], ...]:
    """The operators that follow the binary operator at ``lasti`` in ``code`` as ``(prev) op x``
    with ``x`` a constant or a name: ``(ufunc, load instruction, its argument)`` each."""
    hit = _PLANS.get((id(code), lasti))
    if hit is not None and hit[0] is code:
        return hit[1]
    instrs = [i for i in dis.get_instructions(code) if i.opname not in ("EXTENDED_ARG", "CACHE")]
    pos = next((k for k, ins in enumerate(instrs) if ins.offset == lasti), None)
    out = []
    if pos is not None and instrs[pos].opname == "BINARY_OP":
        for k in range(pos + 1, len(instrs) - 1, 2):
            load, op = instrs[k], instrs[k + 1]
            if (load.opname not in _LOADS or load.is_jump_target or op.is_jump_target
                    or op.opname != "BINARY_OP" or op.arg not in _NB_OPS
                    or (load.opname == "LOAD_GLOBAL" and load.arg is not None and load.arg & 1)):
                break
            out.append((_NB_OPS[op.arg], load.opname, load.argval))
    if len(_PLANS) > 4096:
        _PLANS.clear()
    _PLANS[(id(code), lasti)] = (code, tuple(out))
    return tuple(out)


def _value(frame: Any, local: dict | None, opname: str, name: Any) -> Any:
    if opname == "LOAD_CONST":
        return name
    if opname in ("LOAD_FAST", "LOAD_DEREF", "LOAD_NAME"):
        v = local.get(name, _MISSING)
        if v is not _MISSING or opname != "LOAD_NAME":
            return v
    v = frame.f_globals.get(name, _MISSING)
    return v if v is not _MISSING else frame.f_builtins.get(name, _MISSING)


def _array_ok(a: Any, shape: tuple) -> bool:
    return (type(a) is np.ndarray and a.dtype == _F8 and a.shape == shape and a.flags.c_contiguous
            and a.flags.aligned and not a.flags.writeable)


# ------------------------------------------------------------------------- the operators' side
def next_data(s: Any, other: Any, fn: np.ufunc, reflected: bool, number: bool,
              frame: Any) -> np.ndarray | Pending | None:
    """The data of ``s fn other`` from a fused chain, or None (the caller computes them).

    Called by the operator of a large series on its short road (``core/operators.py``) with the
    frame that executes the operator.  If ``s`` is the intermediate result the chain of this
    thread produced last and ``fn``, ``other`` are its next step, the next step's data: a
    :class:`Pending` recipe, or the fused values for the last step.  Otherwise, if a chain
    starts here, it is fused and the first step's data returned.  The caller then makes the
    result object and passes it to :func:`advance`.
    """
    yv = s._yv
    ch = _chain()
    if type(yv) is Pending:
        if ch is None or reflected or ch.current is None or ch.current() is not s:
            return None
        want_fn, want = ch.expected[ch.k]
        if fn is not want_fn or other is not want:
            _tl.chain = None
            return None
        ch.k += 1
        if ch.k < len(ch.expected):
            return Pending(ch.src, ch.steps[:ch.k + 1], ch)
        # the last operator: the one pass (after all the bookkeeping of the chain, which so
        # runs with warm caches), or numpy's operator-by-operator evaluation
        _tl.chain = None
        out = _run_guarded(ch) if use_compiled(KERNEL) else None
        return _lock_in_place(out if out is not None else Pending(ch.src, ch.steps).compute())
    if not _ON:
        return None
    return _start(s, other, fn, reflected, number, frame)


def _run_guarded(ch: _Chain) -> np.ndarray | None:
    """:func:`_run`; if the kernel fails (it cannot be compiled, say), fusion is switched off
    for the process with a warning in the log and the chain is evaluated by numpy."""
    global _ON
    try:
        return _run(ch.src, ch.steps, ch.arrays)
    except MemoryError:
        raise
    except Exception as exc:  # any other failure of the compiled path: numpy computes
        _ON = False
        from .progress import get_logger

        get_logger("fusion").warning("fused arithmetic chains switched off: the kernel failed (%s: %s)",
                                     type(exc).__name__, exc)
        return None


def _chain() -> _Chain | None:
    ref = getattr(_tl, "chain", None)
    return ref() if ref is not None else None


def advance(out: Any) -> None:
    """Record ``out`` (a result with pending data) as the chain's latest intermediate object."""
    ch = _chain()
    if ch is not None:
        ch.current = weakref.ref(out)


def _units_of(fn: np.ufunc, ua: Any, ub: Any) -> Any:
    """The units of ``a fn b`` as the operators' short road computes them."""
    if fn is np.multiply:
        return unit_mul(ua, ub)
    return ua if fn is not np.divide else unit_div(ua, ub)


def _start(s: Any, other: Any, fn: np.ufunc, reflected: bool, number: bool, frame: Any) -> Pending | None:
    """Fuse the chain that starts with ``s fn other`` (the caller's short-road checks passed)."""
    src = s._yv
    shape = src.shape
    if src.nbytes < MIN_BYTES or not _array_ok(src, shape) or fn not in _CODES:
        return None
    plan = _plan(frame.f_code, frame.f_lasti)
    if not plan or np.geterr()["under"] != "ignore":
        return None
    from .arithmetic import _same_axis

    arrays = [src]
    if number:
        steps = [(fn, _LEFT if reflected else _RIGHT, other)]
        units = _units_of(fn, DIMENSIONLESS, s._units) if reflected else _units_of(fn, s._units, DIMENSIONLESS)
    else:
        o = other._yv
        if not _array_ok(o, shape):
            return None
        if o is not src:
            arrays.append(o)
        steps = [(fn, _ARRAY, o)]
        units = _units_of(fn, s._units, other._units)
    cls = type(s)
    if type(frame.f_globals) is not dict or type(frame.f_builtins) is not dict:
        return None  # a lookup in another mapping may run code: not done twice
    local = None
    if any(p[1] != "LOAD_CONST" and p[1] != "LOAD_GLOBAL" for p in plan):
        local = frame.f_locals
        if type(local) is not dict:
            return None
    expected = []
    # what each following operator's short road will check (it checks again when it runs)
    for op, opname, name in plan:
        v = _value(frame, local, opname, name)
        kind = type(v)
        additive = op is np.add or op is np.subtract
        if kind is float or (kind is int and -_EXACT_INT <= v <= _EXACT_INT):
            if additive and units is not DIMENSIONLESS:
                break
            steps.append((op, _RIGHT, v))
            units = _units_of(op, units, DIMENSIONLESS)
        elif kind is cls and v._dy is None and v._history is not None and _same_axis(s, v) \
                and not (additive and v._units is not units):
            o = v._yv
            if not _array_ok(o, shape):
                break
            if not any(o is a for a in arrays):
                if len(arrays) == MAX_ARRAYS:
                    break
                arrays.append(o)
            steps.append((op, _ARRAY, o))
            units = _units_of(op, units, v._units)
        else:
            break
        expected.append((op, v))
    if not expected or not use_compiled(KERNEL):
        return None
    ch = _Chain()
    ch.current, ch.expected, ch.arrays, ch.k, ch.src, ch.steps = None, expected, arrays, 0, src, tuple(steps)
    _tl.chain = weakref.ref(ch)
    return Pending(src, ch.steps[:1], ch)


_LAYOUTS: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _run(src: np.ndarray, steps: tuple, arrays: list) -> np.ndarray | None:
    """The fused pass: the final values, or None when one of them is not finite."""
    from ._fuse_kernel import _fused

    key = tuple((_CODES[fn], kind, next(j for j, a in enumerate(arrays) if a is b) if kind == _ARRAY else 0)
                for fn, kind, b in steps)
    layout = _LAYOUTS.get(key)
    if layout is None:
        if len(_LAYOUTS) > 1024:
            _LAYOUTS.clear()
        layout = _LAYOUTS[key] = tuple(np.array(col, dtype=np.int64) for col in zip(*key))
    codes, kinds, aidx = layout
    # a Python float, or an int of at most 2**53: exact, as numpy converts it
    consts = np.array([0.0 if kind == _ARRAY else b for _, kind, b in steps], dtype=np.float64)
    pad = arrays + [src] * (MAX_ARRAYS - len(arrays))
    out = np.empty(src.shape)
    special = _fuse_codegen.kernel_for(key) if _SPECIALISE else None
    if special is not None:  # the loop written for this shape (one pass, the same bits)
        ok = special(src.reshape(-1), *(a.reshape(-1) for a in pad), consts, out.reshape(-1))
    else:
        ok = _fused(src, codes, kinds, consts, aidx, pad[0], pad[1], pad[2], pad[3], out)
    return out if ok else None
