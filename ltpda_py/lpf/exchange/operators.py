"""Optics-independent exchange operators on a radiosity mesh (assembly and cache).

:func:`exchange_operators` assembles, once per mesh, what the radiosity solve needs and
caches it in-process: for ``solver="symmetric"`` (default) the symmetry-adapted blocks
``M``, ``Q``, ``P`` of the EH orbit representatives, for ``solver="full"`` the dense
view-factor matrix; in both cases the TM momentum and moment per unit power leaving each EH
patch (:func:`~ltpda_py.lpf.viewfactors.rect_to_cube_vector_view_factors`).  The method is
described in :mod:`ltpda_py.lpf.exchange` ("Operators and solution"); the first version's
pairwise assembly is :mod:`.pairwise`.
"""

from __future__ import annotations

import functools
import itertools
import threading
import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ...core.kernel_gate import use_compiled
from ...ssm._threads import max_workers, run_tasks, single_threaded_blas
from ..viewfactors import rect_to_cube_vector_view_factors
from . import _fold_kernel, operator_cache
from .face_pairs import _face_pair_blocks, _face_pair_tasks
from .mesh import RadiosityMesh
from .pairwise import pairwise_operator_arrays
from .symmetry import _CHI_OUT, _GROUP, _char

__all__ = ["ExchangeOperators", "exchange_operators"]

#: Fold the face-pair blocks with the compiled kernel (:mod:`._fold_kernel`, the same sums
#: bit for bit) when numba is available; False keeps the numpy ``reduceat`` (tests compare).
_USE_FOLD_KERNEL: bool = True
#: the fold kernel's name at the gate (``core.kernel_gate``; its fallback is ``np.add.reduceat``)
_FOLD_KERNEL = "ltpda_py.lpf.exchange._fold_kernel:_fold"


# ------------------------------------------------------------------------ operators
@dataclass(frozen=True, eq=False)
class ExchangeOperators:
    """Optics-independent exchange operators on a radiosity mesh.

    Attributes
    ----------
    mesh : RadiosityMesh
    solver : {"symmetric", "full"}
    rows : ndarray of int
        Sub-patches whose view-factor rows were assembled (EH orbit representatives, or
        all sub-patches).
    F : ndarray, shape (ns, ns) or None
        Full view-factor matrix (``solver="full"`` only).
    W : ndarray, shape (ns, 6) or (n_rep_eh, 6)
        Momentum × c (N s / J · c = dimensionless) and moment × c (m) delivered to the TM
        per unit power leaving each EH sub-patch (zero for TM patches); for the symmetric
        solver for the EH representatives only.
    raw_closure_error : float
        ``max_k |Σ_j F_kj − 1|`` over the assembled rows (no correction is applied by the
        face-grid assembly).
    blocks : dict
        Symmetric solver: per character ``χ``, the symmetric matrices ``M`` and ``Q`` of the
        module notes in one array ``"MQ"`` (``M`` on and below the diagonal, ``Q`` above it)
        with the diagonal of ``Q`` in ``"Qd"``, and the coupling ``"P"`` (EH reps × TM reps).
        One array instead of two saves a third of the operators' memory (new memory is
        costly on the project machine: docs/performance.md, session 9).
    timings : dict
        Seconds spent in assembly, obstruction, vector view factors and products (the
        symmetric solver computes the vector view factors in a thread beside the assembly:
        its ``"vector"`` seconds are part of the ``"assembly"`` wall time).
    """

    mesh: RadiosityMesh
    rows: np.ndarray
    F: np.ndarray | None
    W: np.ndarray
    raw_closure_error: float = float("nan")
    solver: str = "symmetric"
    blocks: dict = field(default_factory=dict, repr=False)
    timings: dict = field(default_factory=dict, repr=False)


def exchange_operators(
    mesh: RadiosityMesh,
    solver: Literal["symmetric", "full"] = "symmetric",
    *,
    assembly: Literal["grid", "pairwise"] = "grid",
    n_prism: int = 3,
    n_general: int = 2,
    ng: int = 8,
    enforce_closure: bool = False,
    edge_crossings: bool = False,
    opposite_once: bool = False,
) -> ExchangeOperators:
    """Assemble the exchange operators on a radiosity mesh (cached in-process; the symmetric
    ones also on disk, shared by processes and runs: :mod:`.operator_cache`).

    Parameters
    ----------
    mesh : RadiosityMesh
    solver : {"symmetric", "full"}
        Symmetry-adapted blocks from the orbit representatives (default), or the full
        dense view-factor matrix.
    assembly : {"grid", "pairwise"}
        Face-pair assembly with exact obstruction (default), or the first version's
        pair-by-pair assembly (``solver="full"`` only; for benchmarking).
    n_prism, n_general : int
        Gauss points per piece for partially visible EH–EH pairs (see
        :func:`~ltpda_py.lpf.viewfactors.obstructed_grid_view_factors`).  The pieces are
        split at the kinks of the integrand; with the defaults (3, 2) the rows close to
        ~1e-5 (1e-3 with ``n_general=1``), and (6, 2) changes the gains by < 1e-9.
    ng : int
        Gauss points per axis for the TM momentum of each EH patch.
    enforce_closure : bool
        Pairwise assembly only: rescale the approximate obstructed view factors so that
        closure holds (symmetric Sinkhorn iteration).
    edge_crossings : bool
        Also split the split quadrature's outer axis where a kink line crosses an inner edge
        of the emitter patch (regula falsi): the quadrature of ``lpf.force_block`` versions 1
        and 2. Without it (default) the default gains take ~10 % less time and move by
        <= 4e-7 of their largest entry (docs/performance.md, session 8).
    opposite_once : bool
        ``solver="symmetric"``: the TM shadow between the two walls of one axis is computed
        for one pair of each reciprocal couple of representatives (``I <= J``); the symmetric
        block takes the other from reciprocity instead of averaging the two estimates (the
        assembly of ``lpf.force_block`` version 4: a quarter of the opposite walls' shadow
        work saved, the gains move by <= 1.4e-7 of their largest entry;
        docs/performance.md, session 14). The full solver assembles every pair either way.
    """
    # checked before the cache: a bad value equal to a cached good one (4.0 == 4, 1 == True)
    # must not return the cached result
    if solver not in ("symmetric", "full"):
        raise ValueError(f"solver must be 'symmetric' or 'full', got {solver!r}")
    if assembly not in ("grid", "pairwise"):
        raise ValueError(f"assembly must be 'grid' or 'pairwise', got {assembly!r}")
    for flag, value in (("edge_crossings", edge_crossings), ("opposite_once", opposite_once)):
        if not isinstance(value, (bool, np.bool_)):
            raise ValueError(f"{flag} must be True or False, got {value!r}")
    if isinstance(ng, (bool, np.bool_)) or not isinstance(ng, (int, np.integer)) or ng < 1:
        raise ValueError(f"ng must be an int >= 1 (Gauss points per axis), got {ng!r}")
    return _cached_operators(mesh, solver, assembly, n_prism, n_general, int(ng), enforce_closure,
                             bool(edge_crossings), bool(opposite_once))


@functools.lru_cache(maxsize=8)
def _cached_operators(mesh, solver, assembly, n_prism, n_general, ng, enforce_closure, edge_crossings,
                      opposite_once) -> ExchangeOperators:
    if assembly == "pairwise":
        if solver != "full":
            raise ValueError("assembly='pairwise' requires solver='full'")
        F, W, raw, seconds = pairwise_operator_arrays(mesh, ng=3, n_leaf=4,
                                                      enforce_closure=enforce_closure)
        return ExchangeOperators(mesh=mesh, rows=np.arange(mesh.size), F=F, W=W,
                                 raw_closure_error=raw, solver="full",
                                 timings={"assembly": seconds})
    if solver == "full":
        return _full_operators(mesh, n_prism, n_general, ng, edge_crossings)
    # shared with other processes and later runs through the verified on-disk store
    return operator_cache.fetch(mesh, n_prism, n_general, ng,
                                lambda: _symmetric_operators(mesh, n_prism, n_general, ng, edge_crossings,
                                                             opposite_once),
                                edge_crossings=edge_crossings, opposite_once=opposite_once)


exchange_operators.cache_clear = _cached_operators.cache_clear  # type: ignore[attr-defined]
exchange_operators.cache_info = _cached_operators.cache_info  # type: ignore[attr-defined]


def _reciprocal_average(P: np.ndarray, AE: np.ndarray, lower: np.ndarray, block: int = 64) -> np.ndarray:
    """``M = P / AE``, its ``lower`` entries taken from the transpose, then the average of the
    two reciprocal estimates ``(M + Mᵀ) / 2``, computed in place in ``P`` (returned).

    The same operations as ``M = P / AE[None, :]; M = np.where(lower, M.T, M);
    0.5 * (M + M.T)`` entry by entry, so the same bits; by pairs of blocks, without the three
    matrices of fresh memory those make (on the project machine fresh memory costs more than
    the arithmetic: docs/performance.md, session 7).  Blocks of 64: a pair of them and their
    transposes stay in the L1/L2 caches (n = 1728: 10.3 ms, against 15.7 ms with 256 and
    22.5 ms with 512; measured in session 9).
    """
    np.divide(P, AE[None, :], out=P)
    n = P.shape[0]
    for i0 in range(0, n, block):
        i1 = min(i0 + block, n)
        for j0 in range(i0, n, block):
            j1 = min(j0 + block, n)
            a, b = P[i0:i1, j0:j1], P[j0:j1, i0:i1]  # the same block on the diagonal
            s_ij = np.where(lower[i0:i1, j0:j1], b.T, a)
            s_ji = np.where(lower[j0:j1, i0:i1], a.T, b)
            avg = 0.5 * (s_ij + s_ji.T)
            a[...] = avg
            b[...] = avg.T
    return P


def _addends_commute(tasks, rep_pos: np.ndarray, nre: int) -> bool:
    """True if the compiled fold may add the face-pair blocks ``tasks``
    (:func:`~.face_pairs._face_pair_tasks`) into ``PEE`` / ``PET`` from the worker threads,
    in any order, under one lock per (target, emitter face): no element is reached by more
    than two blocks once they are folded onto the representatives (rows ``rep_pos[rows]``,
    columns ``rep_pos[cols]``), so its sum ``(0 + a) + b`` does not depend on the order, and
    two blocks that reach a common element have the same emitter face (the same lock)."""
    groups: dict = {}
    for k1, rows, k2, cols, *_ in tasks:
        cp = rep_pos[cols] - (0 if k2 < 6 else nre)
        groups.setdefault(k2 < 6, []).append((k1, np.unique(rep_pos[rows]), np.unique(cp)))
    for blocks in groups.values():
        for i, (ki, ri, ci) in enumerate(blocks):
            for j in range(i + 1, len(blocks)):
                kj, rj, cj = blocks[j]
                rij = np.intersect1d(ri, rj, assume_unique=True)
                cij = np.intersect1d(ci, cj, assume_unique=True)
                if rij.size == 0 or cij.size == 0:
                    continue
                if ki != kj:
                    return False
                for _, rk, ck in blocks[j + 1:]:
                    if (np.intersect1d(rij, rk, assume_unique=True).size
                            and np.intersect1d(cij, ck, assume_unique=True).size):
                        return False
    return True


def _emitter_row_ranges(tasks, rep_pos: np.ndarray) -> dict | None:
    """The rows ``[r0, r1)`` of ``PEE`` / ``PET`` that the blocks of each lock key
    ``(receiver is EH, emitter face)`` reach (``rep_pos[rows]`` of its tasks), or None if
    two keys' ranges of one target overlap (then the targets are zeroed before the assembly)."""
    ranges: dict = {}
    for k1, rows, k2, *_ in tasks:
        r = rep_pos[rows]
        lo, hi = int(r.min()), int(r.max()) + 1
        lo0, hi0 = ranges.get((k2 < 6, k1), (lo, hi))
        ranges[k2 < 6, k1] = (min(lo0, lo), max(hi0, hi))
    for is_eh in (True, False):
        spans = sorted(v for k, v in ranges.items() if k[0] == is_eh)
        if any(a[1] > b[0] for a, b in itertools.pairwise(spans)):
            return None
    return ranges


class _LazyZeros:
    """The fold's targets, one tuple of ``n`` arrays per receiver kind (``targets[True]``:
    the ``n`` characters' ``PEE``, ``targets[False]``: their ``PET``), zeroed row range by
    row range by the thread that first adds to it.

    ``ranges`` maps each lock key ``(receiver is EH, emitter face)`` to its row range
    (:func:`_emitter_row_ranges`); :meth:`ready` is called holding the key's lock before any
    add, :meth:`finish` after the assembly (rows no key reaches are zeroed at the start).
    With ``ranges=None`` the targets are ``np.zeros``, else ``alloc(shape)`` (``np.empty``;
    tests pass garbage).  Why: an add reads an element before
    it writes it; on memory the process has not touched, the read maps the kernel's zero page
    and the write then faults again, copies and flushes the TLB of every CPU the process runs
    on (an inter-processor interrupt, a VM exit on the project machine: 6 % of the warm gains'
    CPU samples in session 10); rows written first fault once."""

    def __init__(self, shapes: dict, n: int, ranges: dict | None, alloc=np.empty):
        alloc = np.zeros if ranges is None else alloc
        self.targets = {k: tuple(alloc(shape) for _ in range(n)) for k, shape in shapes.items()}
        self._ranges = ranges or {}
        self._done: set = set()
        if ranges is None:
            return
        for is_eh, arrs in self.targets.items():  # rows no key reaches
            covered = np.zeros(arrs[0].shape[0], dtype=bool)
            for key, (r0, r1) in ranges.items():
                if key[0] == is_eh:
                    covered[r0:r1] = True
            for a in arrs:
                a[~covered] = 0.0

    def ready(self, key) -> None:
        """Zero the rows of ``key`` if no thread has (call holding the key's lock)."""
        if key in self._done or key not in self._ranges:
            return
        r0, r1 = self._ranges[key]
        for a in self.targets[key[0]]:
            a[r0:r1] = 0.0
        self._done.add(key)

    def finish(self) -> None:
        """Zero the rows of every key no block was added to (after the assembly)."""
        for key in self._ranges:
            self.ready(key)


def _pack_upper(MQ: np.ndarray, Q: np.ndarray, block: int = 64) -> None:
    """Overwrite the strict upper triangle of the symmetric ``MQ`` (holding ``M``) with that of
    the symmetric ``Q``: one array holds both (``M`` on and below the diagonal, ``Q`` above),
    which is what the radiosity solve reads (:func:`~.solve._radiosity_lower`)."""
    n = MQ.shape[0]
    above = np.triu(np.ones((block, block), dtype=bool), 1)  # a diagonal tile's upper part
    for i0 in range(0, n, block):
        i1 = min(i0 + block, n)
        MQ[i0:i1, i1:] = Q[i0:i1, i1:]
        np.copyto(MQ[i0:i1, i0:i1], Q[i0:i1, i0:i1], where=above[: i1 - i0, : i1 - i0])


def _area_blocks(mesh: RadiosityMesh) -> dict:
    """``"AE"``, ``"AT"`` (areas of the EH and TM representatives, m²) and ``"cT"`` (the recoil
    momentum and moment of each TM representative per unit power leaving it, ``-(2/3) n`` and
    ``-(2/3) c × n``) of the symmetric operators of ``mesh``."""
    nre = mesh.n_rep_eh
    tmr = mesh.reps[nre:]
    nT = mesh.normal[tmr]
    return {"AE": mesh.area[mesh.reps[:nre]], "AT": mesh.area[tmr],
            "cT": np.concatenate([-(2.0 / 3.0) * nT, -(2.0 / 3.0) * np.cross(mesh.centre[tmr], nT)], axis=1)}


def _character_block(M: np.ndarray, P: np.ndarray, AT: np.ndarray, Q: np.ndarray) -> dict:
    """One character's read-only ``{"MQ", "Qd", "P"}`` from the symmetric EH block ``M`` and the
    coupling ``P``: ``Q = X Xᵀ`` with ``X = P / √A_T`` is computed into the scratch ``Q`` (numpy's
    syrk, the same bits as ``X @ X.T``) and packed above the diagonal of ``M`` (in place)."""
    X = P / np.sqrt(AT)[None, :]
    np.matmul(X, X.T, out=Q)
    Qd = Q.diagonal().copy()
    _pack_upper(M, Q)
    out = {"MQ": M, "Qd": Qd, "P": P}
    for arr in out.values():
        arr.flags.writeable = False
    return out


def _vector_rows(mesh: RadiosityMesh, ehr: np.ndarray, ng: int, out: dict) -> None:
    """``out["W"]``: momentum × c and moment × c on the TM per unit power leaving each EH
    representative ``ehr`` (shape (len(ehr), 6)), or ``out["error"]`` (run in a thread)."""
    t0 = time.perf_counter()
    try:
        u, m = rect_to_cube_vector_view_factors(mesh.lo[ehr], mesh.hi[ehr], mesh.normal[ehr],
                                                mesh.geometry.half, ng)
        out["W"] = np.concatenate([u, m], axis=1)
        out["seconds"] = time.perf_counter() - t0
    except BaseException as exc:  # re-raised by the caller
        out["error"] = exc


def _add_folded(target: dict, chis, rpos: np.ndarray, uq: np.ndarray, accs) -> None:
    """Add the folded block ``accs`` (one array per character ``chis``) into ``target`` at
    rows ``rpos`` and columns ``uq`` (in place on a view where both are ranges)."""
    r0, r1 = int(rpos.min()), int(rpos.max()) + 1
    contiguous = np.array_equal(rpos, np.arange(r0, r1))
    u0, u1 = int(uq[0]), int(uq[-1]) + 1
    # uq is sorted and unique: a range when its span is its length (every block of the
    # default meshes), then the add is in place on a view, without a gather and a scatter
    cols = slice(u0, u1) if u1 - u0 == len(uq) else uq
    for c, acc in zip(chis, accs, strict=True):
        if contiguous:
            target[c][r0:r1, cols] += acc
        else:
            target[c][np.ix_(rpos, uq)] += acc


def _full_operators(mesh, n_prism, n_general, ng, edge_crossings=False):
    t0 = time.perf_counter()
    N = mesh.size
    F = np.zeros((N, N))
    for _, rows, _, cols, blk in _face_pair_blocks(mesh, [(k, False) for k in range(12)],
                                                   n_prism, n_general, edge_crossings=edge_crossings):
        F[np.ix_(rows, cols)] = blk
    t1 = time.perf_counter()
    eh = np.flatnonzero(~mesh.is_tm)
    u, m = rect_to_cube_vector_view_factors(mesh.lo[eh], mesh.hi[eh], mesh.normal[eh],
                                            mesh.geometry.half, ng)
    W = np.zeros((N, 6))
    W[eh, :3] = u
    W[eh, 3:] = m
    raw = float(np.max(np.abs(F.sum(axis=1) - 1.0)))
    F.flags.writeable = False
    W.flags.writeable = False
    return ExchangeOperators(mesh=mesh, rows=np.arange(N), F=F, W=W, raw_closure_error=raw,
                             solver="full",
                             timings={"assembly": t1 - t0, "vector": time.perf_counter() - t1})


def _symmetric_operators(mesh, n_prism, n_general, ng, edge_crossings=False, opposite_once=False):
    t0 = time.perf_counter()
    grids = mesh.grids
    reps = mesh.reps
    nre = mesh.n_rep_eh
    nrt = len(reps) - nre
    rep_pos = np.empty(mesh.size, dtype=np.int64)  # index of each sub-patch's representative
    g_of = np.empty(mesh.size, dtype=np.int64)  # mirror mapping the representative onto it
    for g in _GROUP:
        rep_pos[mesh.mirror[g, reps]] = np.arange(len(reps))
        g_of[mesh.mirror[g, reps]] = g
    chis = [0, *sorted(set(_CHI_OUT))]  # χ = 0 only for the closure diagnostic
    char = np.array([[_char(c, g) for g in _GROUP] for c in range(8)])
    char_chis = np.ascontiguousarray(char[chis])
    # rows: the EH +X, +Y, +Z quadrants.  EH–EH blocks between perpendicular walls are
    # computed for one order only (X→Y, X→Z, Y→Z); the other follows from the symmetry of
    # P_EE D⁻¹ (reciprocity), which halves the obstruction work.
    emitters = [(k, True) for k in range(6) if grids[k].nsign < 0]
    skip = {(k1, k2) for k1 in range(6) for k2 in range(6)
            if grids[k1].axis > grids[k2].axis}
    face_of_rep = np.searchsorted(mesh.face_start, reps, side="right") - 1
    tasks = _face_pair_tasks(mesh, emitters, skip)
    # the compiled fold adds each block into PEE / PET from the worker threads, under one
    # lock per (target, emitter face) -- blocks of different emitters reach different rows --
    # when no element is reached by more than two blocks: (0 + a) + b = (0 + b) + a, so the
    # order in which the threads finish does not change the bits; otherwise the main thread
    # adds the folded blocks in task order (as the numpy fold always does)
    in_workers = _addends_commute(tasks, rep_pos, nre)
    locks = {(k2 < 6, k1): threading.Lock() for k1, _, k2, *_ in tasks}
    # the targets start as zeros written by the thread that first adds to their rows (under
    # the lock of those rows), not as np.zeros: an add reads first, and fresh zero pages read
    # then written cost a second page fault and a TLB flush of both CPUs (docs/performance.md)
    zero = _LazyZeros({True: (nre, nre), False: (nre, nrt)}, len(chis),
                      _emitter_row_ranges(tasks, rep_pos))
    PEE = dict(zip(chis, zero.targets[True], strict=True))
    PET = dict(zip(chis, zero.targets[False], strict=True))
    targets = zero.targets

    def reduce_block(k1, rows, k2, cols, blk):
        """Fold one face-pair block onto the orbit representatives, per character (runs in
        the worker threads)."""
        rpos = rep_pos[rows]
        is_eh = k2 < 6
        cp = rep_pos[cols] - (0 if is_eh else nre)
        order = np.argsort(cp, kind="stable")
        cp_sorted = cp[order]
        starts = np.flatnonzero(np.r_[True, cp_sorted[1:] != cp_sorted[:-1]])
        uq = cp_sorted[starts]
        gsorted = g_of[cols][order]
        if (_USE_FOLD_KERNEL and _fold_kernel.HAVE_NUMBA
                and np.max(np.diff(np.r_[starts, len(order)])) <= _fold_kernel.MAX_GROUP
                and use_compiled(_FOLD_KERNEL)):  # False while ltpda run defers its compilation
            lock = locks[is_eh, k1]
            if in_workers and lock.acquire(blocking=False):  # else the main thread adds it
                try:
                    zero.ready((is_eh, k1))
                    _fold_kernel.fold_add(blk, order, starts, gsorted, char_chis, rpos, uq, targets[is_eh])
                finally:
                    lock.release()
                return None
            return (is_eh, k1), rpos, uq, _fold_kernel.fold_block(blk, order, starts, gsorted, char_chis)
        sub = blk[:, order]
        accs = [np.add.reduceat(sub * char[c, gsorted][None, :], starts, axis=1) for c in chis]
        return (is_eh, k1), rpos, uq, accs

    ehr = reps[:nre]
    pair_ranks = None
    if opposite_once:
        # the walls of one axis: the raw entries (I, g·J) and (J, g·I) are equal (mirror
        # symmetry and reciprocity), so only I <= J are shadowed; `lower` below takes I > J
        # from the transpose
        def pair_ranks(k1, rows, k2, cols):
            if grids[k1].axis != grids[k2].axis:
                return None
            return rep_pos[rows], rep_pos[cols]
    # the TM momentum of the EH patches (numpy, one thread) beside the face-pair threads
    vector: dict = {}
    side = threading.Thread(target=_vector_rows, args=(mesh, ehr, ng, vector), name="ltpda-vector")
    side.start()
    try:
        for folded in _face_pair_blocks(mesh, emitters, n_prism, n_general, skip,
                                        post=reduce_block, edge_crossings=edge_crossings, tasks=tasks,
                                        pair_ranks=pair_ranks):
            if folded is not None:
                key, rpos, uq, accs = folded
                with locks[key]:  # workers may be adding other blocks of this emitter face
                    zero.ready(key)
                    _add_folded(PEE if key[0] else PET, chis, rpos, uq, accs)
    finally:
        side.join()
    zero.finish()
    t1 = time.perf_counter()
    if "error" in vector:
        raise vector["error"]
    W = vector["W"]
    blocks = _area_blocks(mesh)
    AE, AT = blocks["AE"], blocks["AT"]
    axis_of = np.array([grids[k].axis for k in face_of_rep[:nre]])
    lower = axis_of[:, None] > axis_of[None, :]  # entries filled from the transpose
    if opposite_once:  # the opposite walls' entries I > J (not shadowed) from the transpose
        idx = np.arange(nre)
        lower |= (axis_of[:, None] == axis_of[None, :]) & (idx[:, None] > idx[None, :])
    done: dict = {}

    qbuf = threading.local()  # one product buffer per thread, for this assembly

    def product(c):
        M = _reciprocal_average(PEE[c], AE, lower)
        if c == 0:
            done[c] = (M * AE[None, :]).sum(axis=1) + PET[c].sum(axis=1)  # the row sums
            return
        Q = getattr(qbuf, "Q", None)
        if Q is None:
            Q = qbuf.Q = np.empty((nre, nre))
        done[c] = _character_block(M, PET[c], AT, Q)

    # one character per thread, each product on a one-thread BLAS: the same bits as a
    # multi-threaded BLAS (syrk / gemm, measured), and no BLAS worker threads left spinning
    # (busy-waiting) beside the next assembly's threads (perf: 9 % of the gains' CPU samples)
    with single_threaded_blas():
        run_tasks([functools.partial(product, c) for c in chis], max_workers())
    rowsum = done.pop(0)
    blocks.update((c, done[c]) for c in chis if c != 0)
    t3 = time.perf_counter()
    W.flags.writeable = False
    return ExchangeOperators(
        mesh=mesh, rows=ehr, F=None, W=W, raw_closure_error=float(np.max(np.abs(rowsum - 1))),
        solver="symmetric", blocks=blocks,
        timings={"assembly": t1 - t0, "vector": vector["seconds"], "products": t3 - t1},
    )
