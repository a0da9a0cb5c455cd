"""Compiled folding of a face-pair view-factor block onto the orbit representatives (numba).

:func:`fold_block` computes, for every character ``χ`` in a list, what
``np.add.reduceat(blk[:, order] * char[χ, g[order]], starts, axis=1)`` computes in
:func:`ltpda_py.lpf.exchange.operators._symmetric_operators`: the sum, in the stable sorted
column order, of each row's columns that map to the same representative, each weighted by
the character ``±1`` of the mirror that maps the representative onto the column.  One pass
over the block for all characters instead of one product array and one ``reduceat`` per
character.  ``reduceat`` adds to each group's first element numpy's sum of the others,
which is sequential from 0.0 below 8 elements; the groups have at most four columns (the
in-plane mirrors of a face), so the kernel adds in that order and the sums are the same bit
for bit
(``tests/lpf/test_exchange.py`` compares the operators with the numpy folding).

:func:`fold_add` adds those sums straight into the rows and columns of the operator blocks
being assembled (one 2-D array per character), which saves the folded block (fresh memory:
~180 MB per run at M = 4) and the main thread's pass that added it.
"""

from __future__ import annotations

import numpy as np

from .._vf_kernel import HAVE_NUMBA

if HAVE_NUMBA:
    import numba

__all__ = ["HAVE_NUMBA", "fold_add", "fold_block"]

#: Largest group for which ``np.add.reduceat`` adds sequentially (numpy's pairwise
#: summation starts at 8 elements); larger groups are refused (the caller uses numpy).
MAX_GROUP = 7


#: Rows folded together: the same column groups and signs hold for every row, so the kernel
#: works on tiles of ``_TILE`` rows, one SIMD vector per sum.
_TILE = 8


def _fold(blk, order, starts, gs, ch, rows, cols, targets):  # pragma: no cover - compiled
    nr = blk.shape[0]
    n = order.shape[0]
    ng = starts.shape[0] - 1
    nc = ch.shape[0]
    sg = np.empty((n, nc))  # the sign of each sorted column for each character
    for j in range(n):
        for c in range(nc):
            sg[j, c] = ch[c, gs[j]]
    vt = np.empty((n, _TILE))  # a tile of rows, transposed, in the sorted column order
    t = np.empty(_TILE)
    ob = np.empty((_TILE, ng))  # the tile's sums for one character
    # the target columns are a range in every block of the default meshes: then the tile's
    # sums are added to the target rows as contiguous runs
    c0 = cols[0] if ng > 0 else 0
    run = ng > 0 and cols[ng - 1] - c0 == ng - 1
    for r0 in range(0, nr, _TILE):
        m = min(_TILE, nr - r0)
        for j in range(n):
            cj = order[j]
            for q in range(m):
                vt[j, q] = blk[r0 + q, cj]
            for q in range(m, _TILE):
                vt[j, q] = 0.0
        for c in range(nc):
            tgt = targets[c]
            for k in range(ng):
                j0 = starts[k]
                # reduceat: the first element plus numpy's sum of the rest (sequential from
                # 0.0 below 8 elements), for each row of the tile
                for q in range(_TILE):
                    t[q] = 0.0
                for j in range(j0 + 1, starts[k + 1]):
                    s = sg[j, c]
                    for q in range(_TILE):
                        t[q] = t[q] + vt[j, q] * s
                s0 = sg[j0, c]
                for q in range(_TILE):
                    ob[q, k] = vt[j0, q] * s0 + t[q]
            for q in range(m):
                i = rows[r0 + q]
                if run:
                    for k in range(ng):
                        tgt[i, c0 + k] += ob[q, k]
                else:
                    for k in range(ng):
                        tgt[i, cols[k]] += ob[q, k]


if HAVE_NUMBA:
    _fold = numba.njit(cache=True, nogil=True, error_model="numpy")(_fold)


def _check_groups(starts: np.ndarray, n: int) -> np.ndarray:
    bounds = np.ascontiguousarray(np.r_[starts, n], dtype=np.int64)
    if np.max(np.diff(bounds)) > MAX_GROUP:
        raise ValueError(f"fold_block: groups of more than {MAX_GROUP} columns are not supported")
    return bounds


def fold_add(blk: np.ndarray, order: np.ndarray, starts: np.ndarray, gsorted: np.ndarray,
             char: np.ndarray, rows: np.ndarray, cols: np.ndarray, targets: tuple) -> None:
    """Add the character-weighted column-group sums of a block into operator blocks.

    ``targets[c][rows[r], cols[k]] += fold_block(...)[c, r, k]``: one addition per element,
    so an element that two blocks reach gets ``(0 + a) + b`` — the same bits in either order.

    Parameters
    ----------
    blk, order, starts, gsorted, char
        As for :func:`fold_block`.
    rows : ndarray of int, shape (nr,)
        Target row of each block row.
    cols : ndarray of int, shape (ng,)
        Target column of each column group.
    targets : tuple of ndarray, one per character, each 2-D float64 C-contiguous
        Modified in place.  The caller serialises calls that reach the same elements.
    """
    bounds = _check_groups(starts, len(order))
    if len(targets) != char.shape[0] or not all(
            t.dtype == np.float64 and t.ndim == 2 and t.flags.c_contiguous and t.flags.writeable
            for t in targets):
        raise ValueError("fold_add: targets must be one writeable C-contiguous 2-D float64 array per character")
    rows = np.ascontiguousarray(rows, dtype=np.int64)
    cols = np.ascontiguousarray(cols, dtype=np.int64)
    if len(rows) != blk.shape[0] or len(cols) != len(starts):
        raise ValueError("fold_add: one target row per block row and one target column per group")
    shape = targets[0].shape
    if (len(rows) and (rows.min() < 0 or rows.max() >= shape[0])) or (
            len(cols) and (cols.min() < 0 or cols.max() >= shape[1])):
        raise ValueError(f"fold_add: rows/cols outside the targets of shape {shape}")
    if any(t.shape != shape for t in targets):
        raise ValueError("fold_add: targets of different shapes")
    _fold(np.ascontiguousarray(blk, dtype=float), np.ascontiguousarray(order, dtype=np.int64), bounds,
          np.ascontiguousarray(gsorted, dtype=np.int64), np.ascontiguousarray(char, dtype=float),
          rows, cols, tuple(targets))


def fold_block(blk: np.ndarray, order: np.ndarray, starts: np.ndarray, gsorted: np.ndarray,
               char: np.ndarray) -> np.ndarray:
    """Character-weighted sums of the column groups of a view-factor block.

    Parameters
    ----------
    blk : ndarray, shape (nr, nc)
        View factors of one face pair (dimensionless).
    order : ndarray of int, shape (nc,)
        Stable sort of the columns by representative.
    starts : ndarray of int, shape (ng,)
        First sorted column of each group (as for ``np.add.reduceat``).
    gsorted : ndarray of int, shape (nc,)
        Mirror (group element) mapping the representative onto each sorted column.
    char : ndarray, shape (n_chi, 8)
        Characters ``±1`` of the group elements, one row per character.

    Returns
    -------
    ndarray, shape (n_chi, nr, ng)
        The sums added to zero (``-0.0`` comes out as ``0.0``).
    """
    out = np.zeros((char.shape[0], blk.shape[0], len(starts)))
    fold_add(blk, order, starts, gsorted, char, np.arange(blk.shape[0]), np.arange(len(starts)),
             tuple(out))
    return out
