"""Compiled evaluation of a fused elementwise chain ``((x op a) op b) …`` (numba).

:func:`_fused` computes, block by block in a buffer that stays in the first-level cache, what
numpy computes with one pass per operator over the whole arrays: the same IEEE ``+ − × ÷``
of float64 operands in the same order, so the same bits (no fast-math, no contraction into
fused multiply-adds; ``tests/core/test_fusion.py`` compares with numpy on random chains).
It returns False as soon as a block of the result holds a value that is not finite: numpy
might then have raised a floating-point warning that the kernel cannot report, and the
caller evaluates the chain with numpy instead (:mod:`ltpda_py.core.fusion`).

The indices are unsigned: with an index of unknown sign numba keeps the wrap-around of
negative indices, and LLVM then does not vectorise the loops (measured: 4× slower).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["BLOCK", "KIND_ARRAY", "KIND_LEFT", "KIND_RIGHT", "OPS"]

#: Elements per block (8 kB: the block, and one block of each operand, stay in L1).
BLOCK = 1024
#: Operation codes of the steps.
OPS = {"add": 0, "subtract": 1, "multiply": 2, "divide": 3, "true_divide": 3}
#: Step kinds: ``acc op number``, ``number op acc`` (a reflected first operation), ``acc op array``.
KIND_RIGHT, KIND_LEFT, KIND_ARRAY = 0, 1, 2


def _step(c, kind, b, x, xo, arr, ao, dst, do, m):  # pragma: no cover - compiled
    """``dst[do:do+m] = x[xo:xo+m] op b`` (or ``b op x``, or ``x op arr[ao:ao+m]``) for code ``c``.

    Offsets and ``m`` are unsigned: numba then indexes without the wrap-around of negative
    indices, and LLVM vectorises the loops.
    """
    if kind == KIND_ARRAY:
        if c == 0:
            for i in range(m):
                dst[do + i] = x[xo + i] + arr[ao + i]
        elif c == 1:
            for i in range(m):
                dst[do + i] = x[xo + i] - arr[ao + i]
        elif c == 2:
            for i in range(m):
                dst[do + i] = x[xo + i] * arr[ao + i]
        else:
            for i in range(m):
                dst[do + i] = x[xo + i] / arr[ao + i]
    elif kind == KIND_RIGHT:
        if c == 0:
            for i in range(m):
                dst[do + i] = x[xo + i] + b
        elif c == 1:
            for i in range(m):
                dst[do + i] = x[xo + i] - b
        elif c == 2:
            for i in range(m):
                dst[do + i] = x[xo + i] * b
        else:
            for i in range(m):
                dst[do + i] = x[xo + i] / b
    else:
        if c == 0:
            for i in range(m):
                dst[do + i] = b + x[xo + i]
        elif c == 1:
            for i in range(m):
                dst[do + i] = b - x[xo + i]
        elif c == 2:
            for i in range(m):
                dst[do + i] = b * x[xo + i]
        else:
            for i in range(m):
                dst[do + i] = b / x[xo + i]


def _step_in_place(c, kind, b, acc, arr, ao, m):  # pragma: no cover - compiled
    """:func:`_step` with ``x = dst = acc`` at offset 0 (written so: for a destination that
    may overlap its source LLVM checks the overlap at run time and, since it does, takes the
    scalar loop)."""
    if kind == KIND_ARRAY:
        if c == 0:
            for i in range(m):
                acc[i] = acc[i] + arr[ao + i]
        elif c == 1:
            for i in range(m):
                acc[i] = acc[i] - arr[ao + i]
        elif c == 2:
            for i in range(m):
                acc[i] = acc[i] * arr[ao + i]
        else:
            for i in range(m):
                acc[i] = acc[i] / arr[ao + i]
    elif kind == KIND_RIGHT:
        if c == 0:
            for i in range(m):
                acc[i] = acc[i] + b
        elif c == 1:
            for i in range(m):
                acc[i] = acc[i] - b
        elif c == 2:
            for i in range(m):
                acc[i] = acc[i] * b
        else:
            for i in range(m):
                acc[i] = acc[i] / b
    else:
        if c == 0:
            for i in range(m):
                acc[i] = b + acc[i]
        elif c == 1:
            for i in range(m):
                acc[i] = b - acc[i]
        elif c == 2:
            for i in range(m):
                acc[i] = b * acc[i]
        else:
            for i in range(m):
                acc[i] = b / acc[i]


def _fused(src, codes, kinds, consts, aidx, a0, a1, a2, a3, out):  # pragma: no cover - compiled
    """Evaluate the steps ``(codes, kinds, consts, aidx)`` on ``src`` into ``out``.

    ``src`` and the operand arrays ``a0 … a3`` (step ``k`` uses ``a[aidx[k]]``) have the
    length of ``out``; at least two steps.  Returns False at the first block with a value
    that is not finite (``out`` is then incomplete), else True.
    """
    n = np.uint64(src.shape[0])
    last = codes.shape[0] - 1
    zero = np.uint64(0)
    block = np.uint64(BLOCK)
    exp = np.uint64(0x7FF0000000000000)
    # the block buffer on a 64-byte boundary (misaligned 512-bit stores cost about 15 %)
    raw = np.empty(BLOCK + 8)
    first = np.uint64(((64 - raw.ctypes.data % 64) % 64) // 8)
    acc = raw[first:first + block]
    bits = acc.view(np.uint64)
    c0, k0, b0, j0 = codes[0], kinds[0], consts[0], aidx[0]
    x0 = a0 if j0 == 0 else a1 if j0 == 1 else a2 if j0 == 2 else a3
    for s in range(zero, n, block):
        m = min(n - s, block)
        _step(c0, k0, b0, src, s, x0, s, acc, zero, m)
        for k in range(1, last + 1):
            j = aidx[k]
            arr = a0 if j == 0 else a1 if j == 1 else a2 if j == 2 else a3
            _step_in_place(codes[k], kinds[k], consts[k], acc, arr, s, m)
        # out = acc, and the largest exponent field: all ones only for inf and NaN (an integer
        # maximum, which LLVM vectorises; a floating-point or boolean reduction it does not)
        top = zero
        for i in range(m):
            out[s + i] = acc[i]
            top = max(top, bits[i] & exp)
        if top == exp:
            return False
    return True


# the helpers inlined into the kernel's numba IR: with calls, LLVM did not inline them and the
# kernel was 10 % slower (compilation 3.5 s instead of 3.3 s)
_OPTIONS = {"cache": True, "nogil": True, "error_model": "numpy", "boundscheck": False}
_step = numba.njit(inline="always", **_OPTIONS)(_step)
_step_in_place = numba.njit(inline="always", **_OPTIONS)(_step_in_place)
_fused = numba.njit(**_OPTIONS)(_fused)
