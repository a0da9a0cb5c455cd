"""The first version's pair-by-pair operator assembly (benchmark baseline and check).

One analytic view factor per sub-patch pair (:func:`~ltpda_py.lpf.viewfactors.rectangle_view_factors`),
Gauss visible fractions for EH–EH pairs behind the TM
(:func:`~ltpda_py.lpf.viewfactors.obstructed_view_factors`), optional closure by a symmetric
Sinkhorn iteration, and ratio-form vector view factors.  Used through
``exchange_operators(mesh, "full", assembly="pairwise")`` only.
"""

from __future__ import annotations

import time

import numpy as np

from ..viewfactors import obstructed_view_factors, rectangle_view_factors, vector_moment_view_factors
from .mesh import RadiosityMesh

__all__: list[str] = []


def _in_front_pairs(lo_r, hi_r, n_r, lo_c, hi_c, tol):
    """(nr, nc) bool: receiver rectangles c have some part strictly in front of rectangle r."""
    ax = np.argmax(np.abs(n_r), axis=1)
    rows = np.arange(len(ax))
    s = n_r[rows, ax]
    plane = lo_r[rows, ax]
    top = np.where(s[:, None] > 0, hi_c[:, ax].T, -lo_c[:, ax].T) - (s * plane)[:, None]
    return top > tol


def pairwise_operator_arrays(mesh: RadiosityMesh, ng: int, n_leaf: int,
                             enforce_closure: bool) -> tuple[np.ndarray, np.ndarray, float, float]:
    """The first version's assembly: all rows, one pair at a time (analytic view factors,
    Gauss visible fractions for obstructed pairs, ratio-form vector view factors).

    Returns
    -------
    F : ndarray, shape (ns, ns)
        Read-only view-factor matrix.
    W : ndarray, shape (ns, 6)
        Read-only TM momentum × c and moment × c per unit power leaving each patch.
    raw_closure_error : float
        ``max_k |Σ_j F_kj − 1|`` before the optional closure correction.
    seconds : float
        Wall time of the assembly.
    """
    t0 = time.perf_counter()
    rows = np.arange(mesh.size)
    geo = mesh.geometry
    box_hi = np.full(3, geo.half)
    box_lo = -box_hi
    tol = 1e-9 * geo.side
    F = np.zeros((mesh.size, mesh.size))
    chunk = max(1, 4_000_000 // mesh.size)
    for s in range(0, mesh.size, chunk):
        r = rows[s : s + chunk]
        front = _in_front_pairs(mesh.lo[r], mesh.hi[r], mesh.normal[r], mesh.lo, mesh.hi, tol)
        front &= _in_front_pairs(mesh.lo, mesh.hi, mesh.normal, mesh.lo[r], mesh.hi[r], tol).T
        tm_r = mesh.is_tm[r][:, None]
        tm_c = mesh.is_tm[None, :]
        front &= ~(tm_r & tm_c)
        ir, ic = np.nonzero(front & (tm_r | tm_c))
        F[s + ir, ic] = rectangle_view_factors(
            mesh.lo[r[ir]], mesh.hi[r[ir]], mesh.normal[r[ir]],
            mesh.lo[ic], mesh.hi[ic], mesh.normal[ic], check=False,
        )
        ir, ic = np.nonzero(front & ~tm_r & ~tm_c)
        F[s + ir, ic] = obstructed_view_factors(
            mesh.lo[r[ir]], mesh.hi[r[ir]], mesh.normal[r[ir]],
            mesh.lo[ic], mesh.hi[ic], mesh.normal[ic], box_lo, box_hi, n_leaf=n_leaf,
        )
    raw_closure = float(np.max(np.abs(F.sum(axis=1) - 1.0)))
    if enforce_closure:
        _enforce_closure(F, mesh)
    eh = np.flatnonzero(~mesh.is_tm)
    tm_idx = np.flatnonzero(mesh.is_tm)
    W = np.zeros((mesh.size, 6))
    chunk = max(1, 400_000 // len(tm_idx))
    for s in range(0, len(eh), chunk):
        r = eh[s : s + chunk]
        fr = F[r][:, tm_idx]
        ir, ic = np.nonzero(fr > 0)
        u, m = vector_moment_view_factors(
            mesh.lo[r[ir]], mesh.hi[r[ir]], mesh.normal[r[ir]],
            mesh.lo[tm_idx[ic]], mesh.hi[tm_idx[ic]], mesh.normal[tm_idx[ic]],
            f=fr[ir, ic], ng=ng,
        )
        np.add.at(W, r[ir], np.concatenate([u, m], axis=1))
    F.flags.writeable = False
    W.flags.writeable = False
    return F, W, raw_closure, time.perf_counter() - t0


def _enforce_closure(F: np.ndarray, mesh: RadiosityMesh) -> None:
    """In place: rescale EH–EH entries ``A_k F_kj → λ_k λ_j A_k F_kj`` so that every row of
    F sums to 1 (symmetric Sinkhorn iteration; reciprocity is kept)."""
    eh = np.flatnonzero(~mesh.is_tm)
    tm = np.flatnonzero(mesh.is_tm)
    block = F[np.ix_(eh, eh)]
    target = 1.0 - F[np.ix_(eh, tm)].sum(axis=1)
    lam = np.ones(len(eh))
    for _ in range(200):
        new = np.sqrt(lam * target / (block @ lam))
        done = np.max(np.abs(new - lam)) < 1e-14
        lam = new
        if done:
            break
    F[np.ix_(eh, eh)] = block * lam[:, None] * lam[None, :]
