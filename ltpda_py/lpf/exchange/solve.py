"""The radiosity solve: gain matrices from the exchange operators and the surface optics.

:func:`exchange_gains` is the generic linear exchange ``J = E + diag(ρ) Fᵀ J`` → ``6 × N_facets``
gains.  The symmetric solver eliminates the TM patches, solves each symmetry block by one
Cholesky factorisation (:func:`_spd_solve`) and uses the adjoint (one solve per output);
the dense and the uniform-facet solves are kept for checks (see :mod:`ltpda_py.lpf.exchange`).

The solve runs with a one-thread BLAS (:func:`~ltpda_py.ssm._threads.single_threaded_blas`),
its six symmetry blocks on as many threads as there are CPUs, LAPACK called without the GIL
(:func:`_lapack`; the bits do not depend on the number of threads, tested):
the rounding of a multi-threaded Cholesky factorisation depends on the thread count, so the
gains would otherwise differ in their last bits between machines (and between a serial run
and Dask workers), and these small systems (≲ 800 unknowns per block) are faster on one
thread — a two-thread ``potrf`` stalls whenever another process holds a core.
:func:`caller_blas_solve` restores the caller's thread count for ``lpf.force_block`` version
1, whose stored results were computed that way.
"""

from __future__ import annotations

import contextvars
import ctypes
import functools
import math
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import scipy.linalg

from ...ssm._threads import max_workers, run_tasks, single_threaded_blas
from .operators import ExchangeOperators
from .symmetry import _CHI_OUT, _GROUP, _char

__all__ = ["caller_blas_solve", "exchange_gains", "solve_threads"]

#: BLAS threads of the radiosity solve: 1, or None for the caller's thread count.
_SOLVE_THREADS: contextvars.ContextVar[int | None] = contextvars.ContextVar("lpf_solve_threads", default=1)


def solve_threads() -> int | None:
    """BLAS threads the radiosity solve uses here: 1 (default), or None (the caller's)."""
    return _SOLVE_THREADS.get()


@contextmanager
def caller_blas_solve() -> Iterator[None]:
    """Inside the block the radiosity solve uses the caller's BLAS thread count (the
    thread-count-dependent bits of ``lpf.force_block`` version 1)."""
    token = _SOLVE_THREADS.set(None)
    try:
        yield
    finally:
        _SOLVE_THREADS.reset(token)


# ---------------------------------------------------------------------------- solve
def exchange_gains(
    ops: ExchangeOperators,
    emission_per_kelvin: tuple[float, float],
    reflectivity: tuple[float, float],
    momentum_scale: float,
    *,
    uniform_facets: bool = False,
) -> np.ndarray:
    """Generic linear exchange → 6 × N_facets gain matrix.

    Parameters
    ----------
    ops : ExchangeOperators
    emission_per_kelvin : (float, float)
        'Emitted' quantity per unit area per kelvin for (EH, TM) patches, e.g. W m⁻² K⁻¹.
    reflectivity : (float, float)
        Diffuse reflectivity of (EH, TM).
    momentum_scale : float
        Factor converting the exchanged quantity to momentum rate (1/c for radiation), s/m.
    uniform_facets : bool
        Assume radiosity uniform over each temperature facet (the coarse textbook method;
        needs ``solver="full"`` operators).
    """
    if _SOLVE_THREADS.get() is None:
        return _gains(ops, emission_per_kelvin, reflectivity, momentum_scale, uniform_facets, 1)
    with single_threaded_blas():
        workers = max_workers() if _lapack() is not None else 1
        return _gains(ops, emission_per_kelvin, reflectivity, momentum_scale, uniform_facets, workers)


def _gains(ops, emission_per_kelvin, reflectivity, momentum_scale, uniform_facets, workers):
    if uniform_facets:
        if ops.solver != "full":
            raise ValueError("uniform_facets=True needs operators with solver='full'")
        return momentum_scale * _uniform_facet_gains(ops, emission_per_kelvin, reflectivity)
    if ops.solver == "full":
        return momentum_scale * _dense_gains(ops, emission_per_kelvin, reflectivity)
    return momentum_scale * _symmetric_gains(ops, emission_per_kelvin, reflectivity, workers)


def _symmetric_gains(ops, emis, rho, workers=1):
    """The six output rows, one symmetry block each.  ``workers`` threads take the rows from a
    queue (:func:`~ltpda_py.ssm._threads.run_tasks`): with the one-thread BLAS each row's
    arithmetic is the same whatever their number, and LAPACK is called without the GIL
    (:func:`_lapack`); each thread builds its blocks ``S`` in one reused buffer."""
    mesh = ops.mesh
    nre = mesh.n_rep_eh
    ehr = mesh.reps[:nre]
    tmr = mesh.reps[nre:]
    nf = mesh.geometry.n_facets
    bl = ops.blocks
    AE, AT, cT = bl["AE"], bl["AT"], bl["cT"]
    eE = emis[0] * AE
    eT = emis[1] * AT
    rows_e = np.arange(nre)
    rows_t = np.arange(len(tmr))
    G = np.zeros((6, nf))
    inv8 = 1.0 / math.sqrt(8.0)
    facE = [mesh.facet[mesh.mirror[g, ehr]] for g in _GROUP]
    facT = [mesh.facet[mesh.mirror[g, tmr]] for g in _GROUP]
    buffers = threading.local()

    def row(o, c):
        bE = np.zeros((nre, nf))
        bT = np.zeros((len(tmr), nf))
        for g in _GROUP:  # each row gets one facet per mirror: plain fancy-index adds
            ch = _char(c, int(g)) * inv8
            bE[rows_e, facE[g]] += ch * eE
            bT[rows_t, facT[g]] += ch * eT
        blk = bl[c]
        S = getattr(buffers, "S", None)
        if S is None:
            S = buffers.S = np.empty((nre, nre))
        _radiosity_lower(S, blk["MQ"], blk["Qd"], rho, AE)
        cE = ops.W[:, o] + rho[1] * (blk["P"] @ cT[:, o])
        y = _spd_solve(S, cE)
        # x_E = S^-1 D_E^-1 (b_E + rho_EH D_E P D_T^-1 b_T)
        rhs = bE / AE[:, None] + rho[0] * (blk["P"] @ (bT / AT[:, None]))
        G[o] = math.sqrt(8.0) * (y @ rhs + cT[:, o] @ bT)

    run_tasks([functools.partial(row, o, c) for o, c in enumerate(_CHI_OUT)], workers)
    return G


def _radiosity_lower(S: np.ndarray, MQ: np.ndarray, Qd: np.ndarray, rho: tuple[float, float],
                     AE: np.ndarray, block: int = 64) -> None:
    """The lower triangle (with the diagonal) of ``S = diag(1/AE) − ρ_EH (M + ρ_TM Q)`` into
    ``S``, from ``MQ`` (``M`` on and below the diagonal, ``Q`` above: :mod:`.operators`) and
    the diagonal ``Qd`` of ``Q``. Above the diagonal ``S`` holds nothing of use (within the
    diagonal blocks it is written with what is at hand, beyond them left as it is).

    That triangle is all the factorisation reads (:func:`_spd_solve`: LAPACK ``potrf`` "U" on
    the Fortran view ``S.T``). Entry by entry the operations of the whole-matrix expression
    ``ρ_TM Q``, ``M + ·``, ``−ρ_EH ·``, ``· + 1/AE`` in that order, so the same bits; by
    blocks of ``block`` rows, ``Q`` below the diagonal read as the transpose of the panel
    above it.
    """
    n = S.shape[0]
    for i0 in range(0, n, block):
        i1 = min(i0 + block, n)
        out = S[i0:i1, :i1]
        np.multiply(rho[1], MQ[:i1, i0:i1].T, out=out)  # Q below the diagonal (and junk on it)
        np.add(MQ[i0:i1, :i1], out, out=out)  # M on and below the diagonal
        np.multiply(-rho[0], out, out=out)
    d = np.multiply(-rho[0], np.add(np.diagonal(MQ), np.multiply(rho[1], Qd)))
    d += 1.0 / AE
    S[np.diag_indices_from(S)] = d


_LAPACK_SIGNATURES = {
    "dpotrf": b"void (char *, int *, __pyx_t_5scipy_6linalg_13cython_lapack_d *, int *, int *)",
    "dpotrs": b"void (char *, int *, int *, __pyx_t_5scipy_6linalg_13cython_lapack_d *, int *, "
              b"__pyx_t_5scipy_6linalg_13cython_lapack_d *, int *, int *)",
}
_LAPACK: list = []


def _lapack() -> tuple[Any, Any] | None:
    """scipy's own ``dpotrf`` and ``dpotrs`` (``scipy.linalg.cython_lapack``) as ctypes
    functions, which release the GIL while they run (scipy's ``lapack.dpotrf`` wrapper holds
    it, measured: four factorisations on two threads took as long as one after the other);
    None if they are not there with the expected 32-bit integer signatures."""
    if not _LAPACK:
        try:
            from scipy.linalg import cython_lapack

            api = ctypes.pythonapi
            api.PyCapsule_GetName.restype = ctypes.c_char_p
            api.PyCapsule_GetName.argtypes = [ctypes.py_object]
            api.PyCapsule_GetPointer.restype = ctypes.c_void_p
            api.PyCapsule_GetPointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
            fns = []
            for name, nargs in (("dpotrf", 5), ("dpotrs", 8)):
                cap = cython_lapack.__pyx_capi__[name]
                sig = api.PyCapsule_GetName(cap)
                if sig != _LAPACK_SIGNATURES[name]:
                    raise TypeError(f"{name}: signature {sig!r}")
                fns.append(ctypes.CFUNCTYPE(None, *[ctypes.c_void_p] * nargs)(api.PyCapsule_GetPointer(cap, sig)))
            _LAPACK.append(tuple(fns))
        except Exception:  # another scipy: its lapack wrappers (the same routines)
            _LAPACK.append(None)
    return _LAPACK[0]


def _spd_solve(S: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``S y = b`` for a symmetric positive definite ``S`` (overwritten).

    LAPACK ``potrf``/``potrs`` (upper) on the Fortran-ordered view ``S.T`` (equal to ``S``),
    which saves the copy that :func:`scipy.linalg.cho_factor` makes of a C-ordered matrix:
    called directly without the GIL (:func:`_lapack`), else through scipy's wrappers; the
    same routine with the same arguments either way (tested bit for bit).
    """
    fns = _lapack()
    if fns is not None and S.flags.c_contiguous and S.dtype == np.float64 and b.ndim == 1:
        return _spd_solve_direct(fns, S, b)
    c, info = scipy.linalg.lapack.dpotrf(S.T, lower=0, overwrite_a=1, clean=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"radiosity block not positive definite (potrf info {info})")
    y, info = scipy.linalg.lapack.dpotrs(c, b, lower=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"potrs failed (info {info})")
    return y


def _spd_solve_direct(fns, S: np.ndarray, b: np.ndarray) -> np.ndarray:
    potrf, potrs = fns
    uplo, n, one, info = ctypes.c_char(b"U"), ctypes.c_int(S.shape[0]), ctypes.c_int(1), ctypes.c_int(0)
    ref = ctypes.addressof
    potrf(ref(uplo), ref(n), S.ctypes.data, ref(n), ref(info))
    if info.value != 0:
        raise np.linalg.LinAlgError(f"radiosity block not positive definite (potrf info {info.value})")
    y = np.array(b, dtype=np.float64, copy=True)
    potrs(ref(uplo), ref(n), ref(one), S.ctypes.data, ref(n), y.ctypes.data, ref(n), ref(info))
    if info.value != 0:
        raise np.linalg.LinAlgError(f"potrs failed (info {info.value})")
    return y


def _emission_matrix(mesh, emis):
    nf = mesh.geometry.n_facets
    e_s = np.where(mesh.is_tm, emis[1], emis[0]) * mesh.area
    E = np.zeros((mesh.size, nf))
    E[np.arange(mesh.size), mesh.facet] = e_s
    return E


def _force_from_radiosity(ops: ExchangeOperators, J: np.ndarray) -> np.ndarray:
    """(6, m) momentum-rate × c and moment × c on the TM for radiosity columns J."""
    mesh = ops.mesh
    tm = mesh.is_tm
    out = ops.W.T @ J
    rec = mesh.normal[tm]
    out[:3] -= (2.0 / 3.0) * rec.T @ J[tm]
    out[3:] -= (2.0 / 3.0) * np.cross(mesh.centre[tm], rec).T @ J[tm]
    return out


def _dense_gains(ops, emis, rho):
    mesh = ops.mesh
    rho_s = np.where(mesh.is_tm, rho[1], rho[0])
    ar = mesh.area
    A = -(rho_s * ar)[:, None] * ops.F / ar[None, :]
    A[np.diag_indices_from(A)] += 1.0
    J = scipy.linalg.solve(A, _emission_matrix(mesh, emis), check_finite=False)
    return _force_from_radiosity(ops, J)


def _uniform_facet_gains(ops, emis, rho):
    mesh = ops.mesh
    nf = mesh.geometry.n_facets
    rho_s = np.where(mesh.is_tm, rho[1], rho[0])
    agg = np.zeros((nf, mesh.size))
    agg[mesh.facet, np.arange(mesh.size)] = 1.0
    af = agg @ mesh.area
    # area-weighted aggregation: A_K F_KL = Σ A_k F_kl
    Fc = (agg * mesh.area) @ ops.F @ agg.T / af[:, None]
    rho_c = (agg @ (rho_s * mesh.area)) / af
    Ec = agg @ _emission_matrix(mesh, emis)
    Jc = np.linalg.solve(np.eye(nf) - rho_c[:, None] * Fc.T, Ec)
    # spread uniformly: J_k = J_K A_k / A_K
    J = (agg.T * (mesh.area[:, None] / af[None, :])) @ Jc
    return _force_from_radiosity(ops, J)
