"""LPSD kernel: the detrended, windowed single-bin DFT of every segment of one frequency.

For each frequency the segment sums are products of the data with two kernel rows (windowed
cosine and sine, with the detrending projection applied to the kernel instead of to every
segment). The segments are split into arithmetic progressions of start index whose step is at
least :math:`L` — strided views of the data, multiplied by the kernel rows in BLAS products
without a copy — so the cost is :math:`\\sum_j K_j L_j` multiply–adds with no gather. Every
product is kept below OpenBLAS's multi-threading threshold and vector dot products use
``numpy.einsum``: threaded BLAS calls of these narrow shapes stall on a busy machine.

That is the numpy path. By default (:data:`_USE_NUMBA`, numba importable) the sums, the kernel
rows for detrending of order <= 0 and the Kaiser window come from the compiled kernels of
:mod:`ltpda_py.dsp._lpsd_numba`.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from fractions import Fraction
from typing import NamedTuple

import numpy as np

from . import _lpsd_numba
from .windows import get_window, kaiser_alpha

__all__: list[str] = []

#: Use the compiled kernels of :mod:`ltpda_py.dsp._lpsd_numba` (when numba is importable) for
#: the segment sums and the Kaiser window. False selects the numpy/BLAS path, the reference
#: the kernel tests compare against.
_USE_NUMBA: bool = True


_LOCAL = threading.local()


def _use_numba() -> bool:
    return _USE_NUMBA and _lpsd_numba.HAVE_NUMBA and not getattr(_LOCAL, "numpy", False)


@contextmanager
def numpy_path() -> Iterator[None]:
    """In this thread, compute with the numpy path: the arithmetic of version 1 of the LPSD
    operations, which old files must replay bit for bit."""
    previous = getattr(_LOCAL, "numpy", False)
    _LOCAL.numpy = True
    try:
        yield
    finally:
        _LOCAL.numpy = previous


def _window(win_name: str, length: int, psll: float | None) -> np.ndarray:
    """Window samples: the compiled Kaiser window (bit-identical to ``get_window``) or ``get_window``."""
    if win_name == "kaiser" and length >= 2 and psll is not None and _use_numba():
        return _lpsd_numba.kaiser(length, kaiser_alpha(psll))
    return get_window(win_name, length, psll=psll)


def _runs_cost(starts: np.ndarray, q: int) -> int:
    dq = starts[q:] - starts[:-q]
    return q + int(np.count_nonzero(dq[q:] != dq[:-q]))


def _choose_classes(starts: np.ndarray, length: int) -> int:
    """Number of interleaved classes Q: members k, k+Q, ... are >= length apart.

    Among feasible Q, pick one that minimises the number of constant-stride runs
    (candidates near the minimum and multiples of continued-fraction
    denominators of the mean stride, which make the start sequence periodic)."""
    k = starts.size
    d = np.diff(starts)
    dmin = int(d.min())
    q0 = -(-length // dmin)
    if q0 >= k:
        return k
    if np.all(d == d[0]):
        return q0
    cands = set(range(q0, min(q0 + 4, k)))
    mean_stride = Fraction((int(starts[-1]) - int(starts[0])), k - 1).limit_denominator(k)
    cf_den = [1, 0]
    x = mean_stride
    for _ in range(12):
        a = x.numerator // x.denominator
        cf_den.append(a * cf_den[-1] + cf_den[-2])
        q = cf_den[-1]
        if q >= k:
            break
        mult = -(-q0 // q)
        cands.update(c for c in (mult * q, (mult + 1) * q) if c < k)
        frac = x - a
        if frac == 0:
            break
        x = 1 / frac
    return min(sorted(cands), key=lambda q: _runs_cost(starts, q))


#: Largest rows x columns of one matrix product. Keeps each BLAS call below OpenBLAS's
#: multi-threading threshold (m*n*k <= 65536 * 4 with n = 2): on a shared machine threaded
#: products of this narrow shape stall; single-threaded ones stream at memory speed.
_BLOCK = 1 << 17
#: Rows of a block of long segments (whose columns are then split to stay within _BLOCK).
_MIN_ROWS = 8


def _runs(starts: np.ndarray, length: int) -> list[tuple[int, int, int, int, int]]:
    """Blocks ``(s0, step, count, out0, out_step)`` covering every segment once.

    Segments are split into ``Q`` interleaved classes whose members are >= ``length``
    apart (so a block is a strided matrix with leading dimension >= its width: a BLAS
    operand, no copy), each class into runs of constant stride, each run into blocks of
    at most ``max(_MIN_ROWS, _BLOCK // length)`` rows. Sorted by first start, consecutive
    blocks of different classes read overlapping data while it is still in cache."""
    k = starts.size
    if k == 1:
        return [(int(starts[0]), length, 1, 0, 1)]
    rows = max(_MIN_ROWS, _BLOCK // length)
    q = _choose_classes(starts, length)
    # member g of class g % q is followed by g + q; d[g] is that stride. A run of constant
    # stride starts at each class's first member and wherever the stride into a member
    # differs from the stride out of it.
    d = starts[q:] - starts[:-q]
    head = np.zeros(k, dtype=bool)
    head[:q] = True
    if k > 2 * q:
        head[q : k - q] = d[q:] != d[:-q]
    heads = np.flatnonzero(head)
    cls = heads % q
    order = np.lexsort((heads, cls))
    heads, cls = heads[order], cls[order]
    last = cls + q * ((k - 1 - cls) // q)  # last member of each head's class
    nxt = np.empty_like(heads)
    nxt[:-1] = heads[1:]
    same = np.zeros(heads.size, dtype=bool)
    same[:-1] = cls[1:] == cls[:-1]
    counts = np.where(same, (nxt - heads) // q, (last - heads) // q + 1)
    steps = np.full(heads.size, length, dtype=np.int64)
    multi = counts > 1
    steps[multi] = d[heads[multi]]
    out: list[tuple[int, int, int, int, int]] = []
    st = starts.tolist()
    for h, c, stp in zip(heads.tolist(), counts.tolist(), steps.tolist()):
        for r0 in range(0, c, rows):
            g = h + q * r0
            out.append((st[g], stp if c - r0 > 1 else length, min(rows, c - r0), g, q))
    out.sort()
    return out


def _segment_products(x: np.ndarray, starts: np.ndarray, cols_t: np.ndarray) -> np.ndarray:
    """``Z[k, c] = x[starts[k] : starts[k] + L] . cols_t[c]`` for all segments, shape (K, c).

    Each block of several segments (see :func:`_runs`) is a strided view of ``x`` multiplied
    by the kernel rows in BLAS products of at most ``_BLOCK`` elements (long segments are
    summed over column chunks), small enough to run single-threaded; a lone segment uses
    ``numpy.einsum`` dot products (single-threaded SIMD). A threaded BLAS call of this narrow
    shape stalls on a busy machine. ``x`` must be C-contiguous."""
    length = cols_t.shape[1]
    k = starts.size
    nc = cols_t.shape[0]
    out = np.empty((k, nc))
    item = x.itemsize
    cols = cols_t.T
    for s0, step, count, o0, ostep in _runs(starts, length):
        rows = slice(o0, o0 + ostep * (count - 1) + 1, ostep)
        if count == 1:
            seg = x[s0 : s0 + length]
            for c in range(nc):
                out[o0, c] = np.einsum("j,j->", seg, cols_t[c])
            continue
        width = max(1, _BLOCK // count)
        if length <= width:
            view = np.ndarray(shape=(count, length), dtype=x.dtype, buffer=x, offset=s0 * item,
                              strides=(step * item, item))
            out[rows] = view @ cols
            continue
        acc = np.zeros((count, nc))
        for c0 in range(0, length, width):
            c1 = min(length, c0 + width)
            view = np.ndarray(shape=(count, c1 - c0), dtype=x.dtype, buffer=x, offset=(s0 + c0) * item,
                              strides=(step * item, item))
            acc += view @ cols[c0:c1]
        out[rows] = acc
    return out


class _Columns(NamedTuple):
    cols: np.ndarray  # (2, L): detrend-projected w cos, w sin (rows contiguous)
    s1: float
    s2: float


class _Work:
    """Reusable buffers for the kernel rows (L only decreases along the plan)."""

    __slots__ = ("basis", "buf", "length", "s1", "s2", "w")

    def __init__(self) -> None:
        self.length = -1
        self.buf = np.empty(0)
        self.w = np.empty(0)
        self.basis: np.ndarray | None = None
        self.s1 = self.s2 = 0.0

    def rows(self, length: int) -> np.ndarray:
        """A (4, length) scratch array (cols rows 0-1, cos/sin scratch rows 2-3)."""
        if self.buf.size < 4 * length:
            self.buf = np.empty(4 * length)
        return self.buf[: 4 * length].reshape(4, length)


_BLK = 1024


def _phase_cos_sin(m: float, length: int, out: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of 2π m n / L for n = 0..L-1, by angle addition on blocks of 1024.

    With ``out`` (shape (2, L)), the results are written there."""
    theta = 2.0 * np.pi * m / length
    if out is None:
        out = np.empty((2, length))
    c, s = out[0], out[1]
    if length <= 4 * _BLK:
        ph = theta * np.arange(length)
        np.cos(ph, out=c)
        np.sin(ph, out=s)
        return c, s
    nb = -(-length // _BLK)
    fine = theta * np.arange(_BLK)
    coarse = theta * _BLK * np.arange(nb)
    cf, sf = np.cos(fine), np.sin(fine)
    cc, sc = np.cos(coarse)[:, None], np.sin(coarse)[:, None]
    full = nb * _BLK
    if full == length:
        c2, s2 = c.reshape(nb, _BLK), s.reshape(nb, _BLK)
    else:
        c2, s2 = np.empty((nb, _BLK)), np.empty((nb, _BLK))
    tmp = np.empty((nb, _BLK))
    np.multiply(cc, cf, out=c2)
    np.multiply(sc, sf, out=tmp)
    c2 -= tmp
    np.multiply(sc, cf, out=s2)
    np.multiply(cc, sf, out=tmp)
    s2 += tmp
    if full != length:
        c[:] = c2.ravel()[:length]
        s[:] = s2.ravel()[:length]
    return c, s


def _columns(
    m: float,
    length: int,
    win_name: str,
    psll: float | None,
    order: int,
    work: _Work | dict,
) -> _Columns:
    """Kernel rows :math:`P\\,(w\\cos\\theta_n)`, :math:`P\\,(w\\sin\\theta_n)`.

    Detrending is the orthogonal projection :math:`P = I - QQ^T` onto the
    complement of the polynomials of degree <= order (Q orthonormal). As P is
    symmetric, :math:`c^T (P x) = (P c)^T x`: projecting the two kernel rows once
    per frequency detrends every segment at no cost per segment.

    The returned rows live in ``work``'s buffer: they are valid until the next call."""
    if not isinstance(work, _Work):  # a fresh workspace (callers passing a dict)
        work = _Work()
    if work.length != length:
        w = _window(win_name, length, psll)
        basis = None
        if order >= 1:
            t = np.linspace(-1.0, 1.0, length) if length > 1 else np.zeros(1)
            basis, _ = np.linalg.qr(np.vander(t, order + 1, increasing=True))
        work.w, work.basis, work.length = w, basis, length
        work.s1, work.s2 = float(np.sum(w)), float(np.einsum("j,j->", w, w))  # no threaded BLAS
    w = work.w
    buf = work.rows(length)
    cols = buf[:2]
    if _use_numba() and order <= 0:
        _lpsd_numba.kernel_rows(w, m, order == 0, cols, _BLK)
        return _Columns(cols, work.s1, work.s2)
    c, s = _phase_cos_sin(m, length, buf[2:])
    np.multiply(w, c, out=cols[0])
    np.multiply(w, s, out=cols[1])
    if order == 0:
        cols -= cols.mean(axis=1, keepdims=True)
    elif order >= 1:
        assert work.basis is not None
        coef = np.einsum("cj,jk->ck", cols, work.basis)
        cols -= np.einsum("ck,jk->cj", coef, work.basis)
    return _Columns(cols, work.s1, work.s2)


def _dft_segments(x: np.ndarray, starts: np.ndarray, col: _Columns) -> np.ndarray:
    """Detrended, windowed DFT of every segment at the plan's bin: complex (K,)."""
    if _use_numba():
        z = _lpsd_numba.segment_products(x, starts, col.cols)
    else:
        z = _segment_products(x, starts, col.cols)
    return z[:, 0] - 1j * z[:, 1]
