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
"""

from __future__ import annotations

import numpy as np

from .._vf_kernel import HAVE_NUMBA

if HAVE_NUMBA:
    import numba

__all__ = ["HAVE_NUMBA", "fold_block"]

#: Largest group for which ``np.add.reduceat`` adds sequentially (numpy's pairwise
#: summation starts at 8 elements); larger groups are refused (the caller uses numpy).
MAX_GROUP = 7


def _fold(blk, order, starts, gs, ch, out):  # pragma: no cover - compiled
    nr = blk.shape[0]
    ng = starts.shape[0] - 1
    nc = ch.shape[0]
    for r in range(nr):
        for k in range(ng):
            j0 = starts[k]
            j1 = starts[k + 1]
            for c in range(nc):
                # reduceat: the first element plus numpy's sum of the rest (sequential from
                # 0.0 below 8 elements)
                t = 0.0
                for j in range(j0 + 1, j1):
                    t = t + blk[r, order[j]] * ch[c, gs[j]]
                out[c, r, k] = blk[r, order[j0]] * ch[c, gs[j0]] + t


if HAVE_NUMBA:
    _fold = numba.njit(cache=True, nogil=True, error_model="numpy")(_fold)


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
    """
    if np.max(np.diff(np.r_[starts, len(order)])) > MAX_GROUP:
        raise ValueError(f"fold_block: groups of more than {MAX_GROUP} columns are not supported")
    out = np.empty((char.shape[0], blk.shape[0], len(starts)))
    _fold(np.ascontiguousarray(blk, dtype=float), np.ascontiguousarray(order, dtype=np.int64),
          np.ascontiguousarray(np.r_[starts, len(order)], dtype=np.int64),
          np.ascontiguousarray(gsorted, dtype=np.int64), np.ascontiguousarray(char, dtype=float),
          out)
    return out
