"""Compiled mixed fourth difference of the corner-function table of two face grids (numba).

:func:`accumulate` computes, for one (``t``, ``w``) edge-direction pair of
:func:`ltpda_py.lpf.viewfactors.grids.grid_view_factors`, what its numpy code computes::

    d = _diff4(tab[it[:, :, None, None], iw[None, None, :, :]])   # (t1, t2, w1, w2)
    d *= sign
    acc += d.transpose(o1 + o2)

and, for the last pair, ``np.clip(acc / denom, 0.0, None)``, in one pass over the block,
without the gathered 4-D table and numpy's passes over it (the gather, four ``np.diff``, the
sign, the transposed add, the division and the clip; ~0.2 s of one core at the finest mesh
of the force-gain benchmark, ``np.diff`` alone 0.195 s).  The floating-point expression tree
is that of ``_diff4`` (``np.diff`` along axis 0, then 1, 2, 3: each a subtraction
``t[i + 1] - t[i]`` of the previous result), so the result is the same bit for bit
(``tests/lpf/test_grid_kernel.py``): with ``T[i, j, k, l] = tab[it[i, j], iw[k, l]]``::

    D0[i, j, k, l] = T[i + 1, j, k, l] - T[i, j, k, l]
    D1[i, j, k, l] = D0[i, j + 1, k, l] - D0[i, j, k, l]
    D2[i, j, k, l] = D1[i, j, k + 1, l] - D1[i, j, k, l]
    D3[i, j, k, l] = D2[i, j, k, l + 1] - D2[i, j, k, l]

Each ``D0`` row (fixed ``i``, ``j``) is computed once and reused for ``j`` and ``j + 1``, each
``D1`` block once per (``i``, ``j``) and reused for all ``k``: the same values, only not
recomputed (the gathers of ``tab`` are most of the kernel's time).  The table ``tab`` itself
(transcendental functions) stays with numpy
(:func:`~ltpda_py.lpf.viewfactors.rectangles._phi`): numpy's SIMD ``log``/``arctan2`` need not
agree with numba's in the last bit.  No fused multiply-add (numba's default, no ``fastmath``).
"""

from __future__ import annotations

import numpy as np

from .._vf_kernel import HAVE_NUMBA

if HAVE_NUMBA:
    import numba

__all__ = ["HAVE_NUMBA", "accumulate"]


def _accumulate(tab, it, iw, sign, t_first1, t_first2, first, last, denom, acc):  # pragma: no cover - compiled
    n1t = it.shape[0] - 1
    n2t = it.shape[1] - 1
    n1w = iw.shape[0] - 1
    n2w = iw.shape[1] - 1
    # strides of (t1, w1) in the row index and of (t2, w2) in the column index of acc
    # (the transpose o1 + o2 of the numpy code): acc[p1, p2], p1 = p1u * n1v + p1v
    if t_first1:  # the first in-plane axis of grid 1 is t: p1 = t1 * n1w + w1
        ri, rk = n1w, 1
    else:  # p1 = w1 * n1t + t1
        ri, rk = 1, n1t
    if t_first2:
        cj, cl = n2w, 1
    else:
        cj, cl = 1, n2t
    prev = np.empty((n1w + 1, n2w + 1))  # D0 at (i, j)
    cur = np.empty((n1w + 1, n2w + 1))  # D0 at (i, j + 1)
    d1 = np.empty((n1w + 1, n2w + 1))  # D1 at (i, j)
    row = np.empty(n2w + 1)  # D2 at (i, j, k)
    for i in range(n1t):
        a0 = it[i, 0]
        a1 = it[i + 1, 0]
        for k in range(n1w + 1):
            for m in range(n2w + 1):
                c = iw[k, m]
                prev[k, m] = tab[a1, c] - tab[a0, c]
        for j in range(n2t):
            b0 = it[i, j + 1]
            b1 = it[i + 1, j + 1]
            for k in range(n1w + 1):
                for m in range(n2w + 1):
                    c = iw[k, m]
                    x = tab[b1, c] - tab[b0, c]
                    cur[k, m] = x
                    d1[k, m] = x - prev[k, m]
            for k in range(n1w):
                for m in range(n2w + 1):
                    row[m] = d1[k + 1, m] - d1[k, m]
                p1 = i * ri + k * rk
                q = denom[p1]
                base = j * cj
                for m in range(n2w):
                    v = (row[m + 1] - row[m]) * sign  # d *= sign
                    p2 = base + m * cl
                    # acc starts at +0.0 in numpy: 0.0 + v turns a -0.0 into +0.0
                    x = (0.0 if first else acc[p1, p2]) + v
                    if last:
                        x = x / q
                        # np.clip(x, 0.0, None) = np.maximum(x, 0.0): NaN stays (with its
                        # sign), -0.0 and negatives become +0.0 (checked by the tests)
                        if not (x > 0.0 or x != x):
                            x = 0.0
                    acc[p1, p2] = x
            prev, cur = cur, prev


if HAVE_NUMBA:
    _accumulate = numba.njit(cache=True, nogil=True, error_model="numpy")(_accumulate)


def accumulate(tab: np.ndarray, it: np.ndarray, iw: np.ndarray, sign: float, t_first1: bool, t_first2: bool,
               first: bool, last: bool, denom: np.ndarray, acc: np.ndarray) -> None:
    """Add the signed mixed fourth difference of ``tab`` for one edge pair into ``acc``.

    Parameters
    ----------
    tab : ndarray, shape (n_s, n_d)
        Corner function on the unique (difference, squared distance) values.
    it : ndarray of int, shape (n1t + 1, n2t + 1)
        Row of ``tab`` for every pair of break points along ``t`` (grid 1, grid 2).
    iw : ndarray of int, shape (n1w + 1, n2w + 1)
        Column of ``tab`` for every pair of break points along ``w1`` (grid 1), ``w2`` (grid 2).
    sign : float
        Orientation factor of the two edges (``d *= sign``).
    t_first1, t_first2 : bool
        Whether ``t`` is the first in-plane axis of grid 1 / grid 2 (the transpose).
    first : bool
        This is the first pair: ``acc`` is not read (numpy's zeros plus the difference).
    last : bool
        This is the last pair: ``acc`` becomes ``np.clip(acc / denom[:, None], 0.0, None)``.
    denom : ndarray, shape (n1,)
        ``2.0 * np.pi * area1`` of the patches of grid 1 (read only when ``last``).
    acc : ndarray, shape (n1, n2), C order
        Accumulator, updated in place; patches in grid order.

    Raises
    ------
    ValueError
        If ``acc`` is not a C-ordered float64 array of shape (n1t n1w, n2t n2w), ``denom`` not
        of length n1t n1w, or an index of ``it`` / ``iw`` outside ``tab`` (the compiled loop
        does not check its indices).
    """
    tab = np.ascontiguousarray(tab, dtype=float)
    it = np.ascontiguousarray(it, dtype=np.int64)
    iw = np.ascontiguousarray(iw, dtype=np.int64)
    denom = np.ascontiguousarray(denom, dtype=float)
    if it.ndim != 2 or iw.ndim != 2 or tab.ndim != 2 or min(it.shape + iw.shape) < 1:
        raise ValueError("accumulate: tab, it and iw must be 2-D (it and iw not empty)")
    shape = ((it.shape[0] - 1) * (iw.shape[0] - 1), (it.shape[1] - 1) * (iw.shape[1] - 1))
    if acc.dtype != np.float64 or acc.shape != shape or not acc.flags.c_contiguous or not acc.flags.writeable:
        raise ValueError(f"accumulate: acc must be a writeable C-ordered 2-D float64 array of shape {shape}")
    if denom.shape != (shape[0],):
        raise ValueError(f"accumulate: denom must have shape ({shape[0]},), got {denom.shape}")
    for name, ix, n in (("it", it, tab.shape[0]), ("iw", iw, tab.shape[1])):
        if ix.size and (ix.min() < 0 or ix.max() >= n):
            raise ValueError(f"accumulate: {name} indexes outside tab (size {n})")
    _accumulate(tab, it, iw, float(sign), bool(t_first1), bool(t_first2), bool(first), bool(last), denom, acc)
