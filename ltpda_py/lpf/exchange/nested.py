"""Exchange operators of a coarse Richardson level restricted exactly from a finer, nested one.

The meshes of one base ``h`` and grading with refinements ``M_c`` and ``M_f = r M_c``
(:func:`~.mesh.build_mesh`) are nested: every coarse cell is the union of ``r × r`` fine
cells (the parameter grid of the map is divided, so the coarse break points are every
``r``-th fine break point, the same floats). The Galerkin operators of the coarse mesh are
then area-weighted sums of the fine ones, an identity of the exact integrals:

* ``F(I → J) = Σ_{i∈I} (A_i / A_I) Σ_{j∈J} F(i → j)`` (uniform radiosity over ``I`` is the
  area-weighted mixture of its children), hence for the symmetric blocks of :mod:`.operators`
  ``M_c = R M_f Rᵀ`` with ``R[I, i] = A_i / A_I`` (``M = F / A_receiver`` is symmetric) and
  ``P_c = R P_f C`` with ``C`` the plain sum over the TM children;
* the TM momentum per unit power of a patch, ``W_c = R W_f``;
* ``Q_c = X_c X_cᵀ`` with ``X_c = P_c / √A_T`` from the coarse ``P_c``: the TM patches are
  eliminated on the coarse mesh itself, as :mod:`.operators` does on every mesh.

Only the quadrature of the shadow (and the rounding) differs from assembling the coarse mesh
directly, and the fine level's quadrature is the more accurate: at the default levels the
restricted ``M = 2`` gains differ from the assembled ones by ≤ 2.9e-6 of their largest entry,
the extrapolated gains by ≤ 7.6e-7 (docs/performance.md, sessions 12 and 14). This is the
M = 2 level of ``lpf.force_block`` version 4 (:func:`coarsened_operators`, used by
:func:`~.richardson._level_gains` with ``economy=True``), at about a quarter of its
assembly's CPU time.
"""

from __future__ import annotations

import threading
import weakref

import numpy as np
import scipy.sparse as sp

from ...ssm._threads import single_threaded_blas
from .mesh import RadiosityMesh
from .operators import ExchangeOperators, _area_blocks, _character_block
from .symmetry import _CHI_OUT

__all__ = ["cache_clear", "coarsened_operators", "nested_ratio"]



def nested_ratio(fine: RadiosityMesh, coarse: RadiosityMesh) -> int | None:
    """``r`` if every cell of ``coarse`` is the union of ``r × r`` cells of ``fine`` (the
    break points of every face axis of ``coarse`` are those of ``fine`` taken every ``r``-th,
    exactly), else None."""
    if (fine.geometry != coarse.geometry or fine.grading != coarse.grading or fine.h != coarse.h
            or len(fine.grids) != len(coarse.grids) or fine.size <= coarse.size):
        return None
    ratio = None
    for gf, gc in zip(fine.grids, coarse.grids, strict=True):
        if (gf.axis, gf.plane, gf.nsign) != (gc.axis, gc.plane, gc.nsign):
            return None
        for bf, bc in ((gf.bu, gc.bu), (gf.bv, gc.bv)):
            if (len(bf) - 1) % (len(bc) - 1):
                return None
            r = (len(bf) - 1) // (len(bc) - 1)
            if (ratio is not None and r != ratio) or not np.array_equal(bf[::r], bc):
                return None
            ratio = r
    return ratio if ratio and ratio > 1 else None


def _parents(fine: RadiosityMesh, coarse: RadiosityMesh, r: int) -> np.ndarray:
    """Position in ``coarse.reps`` of the coarse representative containing each fine one."""
    pos_c = np.full(coarse.size, -1, dtype=np.int64)
    pos_c[coarse.reps] = np.arange(len(coarse.reps))
    face = np.searchsorted(fine.face_start, fine.reps, side="right") - 1
    nv_f = np.array([g.shape[1] for g in fine.grids])[face]
    nv_c = np.array([g.shape[1] for g in coarse.grids])[face]
    iu, iv = np.divmod(fine.reps - fine.face_start[face], nv_f)
    par = pos_c[coarse.face_start[face] + (iu // r) * nv_c + iv // r]
    if np.any(par < 0):  # cannot happen for nested meshes: reps are the cells with centre > 0
        raise ValueError("coarse mesh: a fine representative lies in no coarse representative")
    return par


def _restrict_symmetric(MQ: np.ndarray, R: sp.csr_matrix, block: int = 64) -> np.ndarray:
    """``R M Rᵀ`` for the symmetric ``M`` held on and below the diagonal of ``MQ``
    (:mod:`.operators`: ``Q`` above it).  ``Z = M Rᵀ`` is made by panels of ``block`` rows
    of ``M`` rebuilt from the lower triangle (the panel's columns beyond it read as the
    transpose of the rows below), so no full copy of ``M`` is made; then ``R Z`` and its
    symmetric part (the average makes the two halves the same bits)."""
    n = MQ.shape[0]
    Z = np.empty((n, R.shape[0]))
    panel = np.empty((block, n))
    for i0 in range(0, n, block):
        i1 = min(i0 + block, n)
        p = panel[: i1 - i0]
        p[:, :i0] = MQ[i0:i1, :i0]
        d = MQ[i0:i1, i0:i1]
        p[:, i0:i1] = np.tril(d) + np.tril(d, -1).T
        p[:, i1:] = MQ[i1:, i0:i1].T
        Z[i0:i1] = (R @ p.T).T
    Mc = np.asarray(R @ Z)
    return 0.5 * (Mc + Mc.T)


#: Restricted operators per fine operators object: weak keys, so that an entry goes when the
#: fine operators do (e.g. ``exchange_operators.cache_clear()``) and never keeps them alive.
_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_LOCK = threading.Lock()


def coarsened_operators(fine_ops: ExchangeOperators, coarse: RadiosityMesh) -> ExchangeOperators:
    """The symmetric exchange operators of ``coarse`` restricted from those of a finer nested
    mesh (module notes; cached in-process as long as ``fine_ops`` lives, see
    :func:`cache_clear`).

    Parameters
    ----------
    fine_ops : ExchangeOperators
        ``solver="symmetric"`` operators of the fine mesh.
    coarse : RadiosityMesh
        A mesh whose cells are unions of ``r × r`` fine cells (:func:`nested_ratio`).

    Returns
    -------
    ExchangeOperators
        On ``coarse``, ``solver="symmetric"``. ``raw_closure_error`` is the fine one, an upper
        bound of the coarse rows' (each coarse row sum is an area-weighted mean of fine ones).
        ``timings["restricted_from"]`` is the fine mesh's ``refine``.

    Raises
    ------
    ValueError
        If ``fine_ops`` are not symmetric operators or the meshes are not nested.
    """
    if not isinstance(fine_ops, ExchangeOperators):
        raise TypeError(f"fine_ops: expected ExchangeOperators, got {type(fine_ops).__name__}")
    if not isinstance(coarse, RadiosityMesh):
        raise TypeError(f"coarse: expected a RadiosityMesh, got {type(coarse).__name__}")
    with _LOCK:  # held while computing (~0.06 s): concurrent callers wait instead of repeating it
        hit = _CACHE.get(fine_ops, {}).get(coarse)
        if hit is None:
            hit = _CACHE.setdefault(fine_ops, {})[coarse] = _restricted(fine_ops, coarse)
    return hit


def cache_clear() -> None:
    """Forget every restricted operator set of this process."""
    with _LOCK:
        _CACHE.clear()


def _restricted(fine_ops: ExchangeOperators, coarse: RadiosityMesh) -> ExchangeOperators:
    fine = fine_ops.mesh
    if fine_ops.solver != "symmetric":
        raise ValueError(f"coarsened_operators needs solver='symmetric' operators, got {fine_ops.solver!r}")
    r = nested_ratio(fine, coarse)
    if r is None:
        raise ValueError("coarse mesh: its cells are not unions of cells of the fine mesh "
                         "(the same geometry, h and grading, refine a divisor of the fine one)")
    par = _parents(fine, coarse, r)
    nre_f, nre_c = fine.n_rep_eh, coarse.n_rep_eh
    A_f = fine.area[fine.reps]
    # the weights A_i / Σ A_i (each row of R sums to 1 to rounding); the solve's areas are the
    # coarse mesh's own, as for assembled operators
    A_sum = np.bincount(par, weights=A_f, minlength=len(coarse.reps))
    pe, pt = par[:nre_f], par[nre_f:] - nre_c
    R = sp.csr_matrix((A_f[:nre_f] / A_sum[pe], (pe, np.arange(nre_f))), shape=(nre_c, nre_f))
    C = sp.csr_matrix((np.ones(len(pt)), (pt, np.arange(len(pt)))), shape=(len(A_sum) - nre_c, len(pt)))
    blocks = _area_blocks(coarse)
    Q = np.empty((nre_c, nre_c))
    with single_threaded_blas():  # the bits of one thread on every machine, as operators.py
        for c in sorted(set(_CHI_OUT)):
            fb = fine_ops.blocks[c]
            Pc = np.ascontiguousarray((C @ (R @ fb["P"]).T).T)
            blocks[c] = _character_block(_restrict_symmetric(fb["MQ"], R), Pc, blocks["AT"], Q)
    W = np.ascontiguousarray(R @ fine_ops.W)
    W.flags.writeable = False
    for key in ("AE", "AT", "cT"):
        blocks[key].flags.writeable = False
    return ExchangeOperators(mesh=coarse, rows=coarse.reps[:nre_c], F=None, W=W,
                             raw_closure_error=fine_ops.raw_closure_error, solver="symmetric",
                             blocks=blocks, timings={"restricted_from": fine.refine})
