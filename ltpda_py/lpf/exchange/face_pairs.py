"""Face-pair assembly: the view-factor blocks between every pair of faces that see each other.

:func:`_face_pair_blocks` enumerates the face pairs (clipped to the parts in front of each
other), computes each block exactly (:func:`~ltpda_py.lpf.viewfactors.grid_view_factors`,
with the TM shadow for EH–EH pairs,
:func:`~ltpda_py.lpf.viewfactors.obstructed_grid_view_factors`) and spreads the pairs over
:data:`_ASSEMBLY_THREADS` threads; the result does not depend on the number of threads.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ...core.progress import progress
from ..viewfactors import FaceGrid, grid_view_factors, obstructed_grid_view_factors
from .mesh import RadiosityMesh

__all__: list[str] = []

#: Threads used to assemble the face-pair blocks (the machine's cores, at most 4).
_ASSEMBLY_THREADS: int = max(1, min(4, os.cpu_count() or 1))


def _in_front_part(grid: FaceGrid, iu: np.ndarray, iv: np.ndarray, axis: int, plane: float,
                   sign: float) -> tuple[FaceGrid, np.ndarray, np.ndarray] | None:
    """The patches of ``grid`` (patch indices ``iu``, ``iv`` along its two in-plane axes) whose
    centres lie in front of the plane ``x[axis] = plane`` seen from the side ``sign``: the
    clipped grid and its indices, or None if there are none.  ``axis`` is in the grid's plane."""
    b = grid.breaks(axis)
    sel = np.flatnonzero(sign * (0.5 * (b[:-1] + b[1:]) - plane) > 0)
    if sel.size == 0:
        return None
    clipped = grid.with_breaks(axis, b[sel[0] : sel[-1] + 2])
    if axis == grid.uv[0]:
        return clipped, iu[sel], iv
    return clipped, iu, iv[sel]


def _face_pair_tasks(mesh: RadiosityMesh, emitters, skip=frozenset()) -> list[tuple]:
    """The face pairs of :func:`_face_pair_blocks`: ``(k1, rows, k2, cols, emitter grid,
    receiver grid, obstructed)`` for every pair of faces that see each other (``emitters``
    lists ``(k1, quadrant)``; the ``(k1, k2)`` in ``skip`` are left out), ``rows`` and
    ``cols`` the sub-patch indices of the block's rows and columns."""
    grids = mesh.grids
    tasks = []
    for k1, quadrant in emitters:
        g1 = grids[k1]
        nu1, nv1 = g1.shape
        iu0 = int(np.searchsorted(g1.bu, 0.0)) if quadrant else 0
        iv0 = int(np.searchsorted(g1.bv, 0.0)) if quadrant else 0
        base1 = g1._replace(bu=g1.bu[iu0:], bv=g1.bv[iv0:])
        iu_all = np.arange(iu0, nu1)
        iv_all = np.arange(iv0, nv1)
        tm1 = k1 >= 6
        for k2, g2 in enumerate(grids):
            if k2 == k1 or (tm1 and k2 >= 6) or (k1, k2) in skip:
                continue
            A, B = g1.axis, g2.axis
            c1, c2, s1, s2 = g1.plane, g2.plane, g1.nsign, g2.nsign
            e1, ju, jv = base1, iu_all, iv_all
            r2 = g2
            ku = np.arange(g2.shape[0])
            kv = np.arange(g2.shape[1])
            if A == B:
                if not (s1 * (c2 - c1) > 0 and s2 * (c1 - c2) > 0):
                    continue
            else:
                # emitter part in front of the receiver plane and vice versa
                front = _in_front_part(e1, ju, jv, B, c2, s2)
                back = None if front is None else _in_front_part(r2, ku, kv, A, c1, s1)
                if back is None:
                    continue
                (e1, ju, jv), (r2, ku, kv) = front, back
            rows = (mesh.face_start[k1] + ju[:, None] * nv1 + jv[None, :]).ravel()
            cols = (mesh.face_start[k2] + ku[:, None] * g2.shape[1] + kv[None, :]).ravel()
            tasks.append((k1, rows, k2, cols, e1, r2, not tm1 and k2 < 6))
    return tasks


def _face_pair_blocks(mesh: RadiosityMesh, emitters, n_prism: int, n_general: int,
                      skip=frozenset(), post=None, edge_crossings: bool = False, tasks=None,
                      pair_ranks=None):
    """Yield ``(k1, rows, k2, cols, block)``: view factors from (a quadrant of) face ``k1``
    to face ``k2`` for every pair of faces that see each other, except the ``(k1, k2)`` in
    ``skip``; ``emitters`` lists ``(k1, quadrant)``.  With ``post``, yield
    ``post(k1, rows, k2, cols, block)`` instead (computed in the worker threads).
    ``edge_crossings``: as for
    :func:`~ltpda_py.lpf.viewfactors.grid_obstruction._obstructed_grid_view_factors`.
    ``tasks``: the list :func:`_face_pair_tasks` returns for these arguments, if the caller
    has it already.  ``pair_ranks``: None, or ``pair_ranks(k1, rows, k2, cols)`` → None or the
    ``ranks`` of :func:`~ltpda_py.lpf.viewfactors.grid_obstruction._obstructed_grid_view_factors`
    for an obstructed block (the shadow of only one pair of each reciprocal couple)."""
    a = mesh.geometry.half
    if tasks is None:
        tasks = _face_pair_tasks(mesh, emitters, skip)

    def block(task):
        k1, rows, k2, cols, e1, r2, obstructed = task
        blk = grid_view_factors(e1, r2)
        if obstructed:
            ranks = None if pair_ranks is None else pair_ranks(k1, rows, k2, cols)
            blk = obstructed_grid_view_factors(e1, r2, a, blk, n_prism=n_prism,
                                               n_general=n_general, edge_crossings=edge_crossings,
                                               overwrite_F=True, ranks=ranks)
        return (k1, rows, k2, cols, blk) if post is None else post(k1, rows, k2, cols, blk)

    # The face pairs are independent; numpy releases the GIL in the large array
    # operations, so two threads overlap well.  The results are yielded in the task order,
    # so the accumulation (and the result) is the same bit for bit with any number of
    # workers; the threads take the largest tasks first (an obstructed EH–EH block costs
    # several times an unobstructed one of its size), which evens out their ends.
    workers = min(_ASSEMBLY_THREADS, len(tasks)) or 1
    if workers == 1:
        yield from progress(map(block, tasks), total=len(tasks), desc="view factors", unit="face pair")
        return
    order = sorted(range(len(tasks)), key=lambda i: -len(tasks[i][1]) * len(tasks[i][3]) * (4 if tasks[i][6] else 1))
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = [None] * len(tasks)
        for i in order:
            futures[i] = pool.submit(block, tasks[i])
        yield from progress((f.result() for f in futures), total=len(tasks), desc="view factors",
                            unit="face pair")
