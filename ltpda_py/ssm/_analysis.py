"""Analysis kernels for state-space models: poles, zeros, gains, responses, reduction.

Continuous models (``dt=None``): :math:`\\dot x = Ax + Bu`, :math:`y = Cx + Du`,
:math:`G(s) = C(sI-A)^{-1}B + D`. Discrete models (``dt`` > 0):
:math:`x_{k+1} = Ax_k + Bu_k`, :math:`G(z) = C(zI-A)^{-1}B + D`,
evaluated at :math:`z = e^{2\\pi i f \\Delta t}`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from ._discretize import discretize, validate_dt, validate_matrix, validate_ss
from ._simulate import simulate
from ._zeros import invariant_zeros

#: the invariant (transmission) zeros; see :mod:`ltpda_py.ssm._zeros`
transmission_zeros = invariant_zeros

__all__ = [
    "balanced_truncation",
    "dc_gain",
    "frequency_response",
    "hankel_singular_values",
    "impulse_response",
    "is_stable",
    "minreal",
    "poles",
    "step_response",
    "transmission_zeros",
]

Matrices = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


def _dt(dt: float | None) -> float | None:
    return None if dt is None else validate_dt(dt)


# --------------------------------------------------------------------------- poles
def poles(A: ArrayLike) -> NDArray[np.complex128]:
    """Poles: the eigenvalues of ``A`` (sorted by real part, then imaginary part)."""
    A_ = validate_matrix("A", A, (None, None), "(n_states, n_states)")
    if A_.shape[0] != A_.shape[1]:
        raise ValueError(f"A: expected a square array (n_states, n_states), got {A_.shape}")
    lam = np.linalg.eigvals(A_).astype(complex)
    return lam[np.lexsort((lam.imag, lam.real))]


def is_stable(A: ArrayLike, dt: float | None = None) -> bool:
    """Asymptotic stability: all :math:`\\operatorname{Re}\\lambda < 0` (continuous) or all
    :math:`|\\lambda| < 1` (discrete, ``dt`` given)."""
    lam = poles(A)
    if lam.size == 0:
        return True
    if _dt(dt) is None:
        return bool(np.max(lam.real) < 0.0)
    return bool(np.max(np.abs(lam)) < 1.0)


def dc_gain(A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike, dt: float | None = None):
    """Zero-frequency gain.

    Continuous: :math:`G(0) = D - C A^{-1} B`; discrete: :math:`G(1) = C (I-A)^{-1} B + D`.

    Raises
    ------
    ValueError
        When the gain is infinite: a pole at :math:`s = 0` (resp. :math:`z = 1`).
    """
    A_, B_, C_, D_ = validate_ss(A, B, C, D)
    n = A_.shape[0]
    if n == 0:
        return D_.copy()
    M = -A_ if _dt(dt) is None else np.eye(n) - A_
    where = "s = 0" if dt is None else "z = 1"
    if np.linalg.cond(M) > 1.0 / (n * np.finfo(float).eps):
        raise ValueError(f"A: the model has a pole at {where}; its DC gain is infinite")
    return C_ @ np.linalg.solve(M, B_) + D_


# --------------------------------------------------------------------------- frequency response
def _hessenberg_solve(H: NDArray, s: NDArray, G: NDArray) -> NDArray:
    """Solve :math:`(s_k I - H) X_k = G` for every ``s_k``; ``H`` upper Hessenberg.

    Gaussian elimination with adjacent-row partial pivoting, vectorised over the
    frequencies: :math:`O(n^2)` work per frequency instead of :math:`O(n^3)`.
    """
    n = H.shape[0]
    M = -np.broadcast_to(H, (s.size, n, n)).astype(complex)
    idx = np.arange(n)
    M[:, idx, idx] += s[:, None]
    R = np.broadcast_to(G, (s.size, *G.shape)).astype(complex)
    for k in range(n - 1):
        swap = np.abs(M[:, k + 1, k]) > np.abs(M[:, k, k])
        if np.any(swap):
            rows_k = M[swap, k, k:].copy()
            M[swap, k, k:] = M[swap, k + 1, k:]
            M[swap, k + 1, k:] = rows_k
            r_k = R[swap, k].copy()
            R[swap, k] = R[swap, k + 1]
            R[swap, k + 1] = r_k
        piv = M[:, k, k]
        nz = piv != 0
        lk = np.zeros_like(piv)
        lk[nz] = M[nz, k + 1, k] / piv[nz]
        M[:, k + 1, k:] -= lk[:, None] * M[:, k, k:]
        R[:, k + 1] -= lk[:, None] * R[:, k]
    diag = M[:, idx, idx]
    scale = np.max(np.abs(M), axis=(1, 2))
    bad = np.min(np.abs(diag), axis=1) <= 1e3 * n * np.finfo(float).eps * scale
    if np.any(bad):
        raise _PoleHit(int(np.argmax(bad)))
    X = np.empty_like(R)
    for k in range(n - 1, -1, -1):
        acc = R[:, k] - np.einsum("fj,fjm->fm", M[:, k, k + 1 :], X[:, k + 1 :])
        X[:, k] = acc / diag[:, k, None]
    return X


class _PoleHit(Exception):
    def __init__(self, index: int) -> None:
        self.index = index


def frequency_response(
    A: ArrayLike,
    B: ArrayLike,
    C: ArrayLike,
    D: ArrayLike,
    f: ArrayLike,
    dt: float | None = None,
) -> NDArray[np.complex128]:
    """Complex frequency response :math:`G` at frequencies ``f`` [Hz].

    .. math::

        G(f) = C (\\sigma I - A)^{-1} B + D, \\qquad
        \\sigma = 2\\pi i f \\;\\text{(continuous)}, \\quad
        \\sigma = e^{2\\pi i f \\Delta t} \\;\\text{(discrete)}.

    ``A`` is first reduced to upper Hessenberg form :math:`A = QHQ^T` (orthogonal, hence
    backward stable); each :math:`(\\sigma I - H) X = Q^T B` is then solved in
    :math:`O(n^2)` by pivoted elimination, vectorised over frequencies in chunks.

    Parameters
    ----------
    A, B, C, D : array_like
        The model.
    f : array_like, 1-D
        Frequencies in Hz (finite; may be negative or zero).
    dt : float, optional
        Sample time of a discrete model.

    Returns
    -------
    ndarray, shape (n_outputs, n_inputs, n_f), complex

    Raises
    ------
    ValueError
        Bad inputs, or a frequency that coincides with a pole (infinite response).
    """
    A_, B_, C_, D_ = validate_ss(A, B, C, D)
    T = _dt(dt)
    f_ = np.asarray(f, dtype=float) if np.isrealobj(np.asarray(f)) else None
    if f_ is None or f_.ndim != 1 or not np.all(np.isfinite(f_)):
        raise ValueError(f"f: expected a finite real 1-D array of frequencies, got {np.shape(f)}")
    n, m = B_.shape
    p = C_.shape[0]
    out = np.empty((p, m, f_.size), dtype=complex)
    out[...] = D_[:, :, None]
    if n == 0 or f_.size == 0:
        return out
    H, Q = sla.hessenberg(A_, calc_q=True)
    G = Q.T @ B_
    CQ = C_ @ Q
    sig = 2j * np.pi * f_ if T is None else np.exp(2j * np.pi * f_ * T)
    chunk = max(1, int(2**21 // (n * n)))
    for start in range(0, f_.size, chunk):
        sl = slice(start, start + chunk)
        try:
            X = _hessenberg_solve(H, sig[sl], G)  # (nf, n, m)
        except _PoleHit as hit:
            bad = f_[sl][hit.index]
            raise ValueError(
                f"f: frequency {bad!r} Hz coincides with a pole of the model"
            ) from None
        out[:, :, sl] += np.einsum("pn,fnm->pmf", CQ, X)
    return out


# --------------------------------------------------------------------------- time responses
def _time_grid(t: ArrayLike, dt: float | None) -> tuple[int, float]:
    t_ = np.asarray(t, dtype=float)
    if t_.ndim != 1 or t_.size < 1 or not np.all(np.isfinite(t_)):
        raise ValueError(f"t: expected a finite 1-D array of times, got shape {t_.shape}")
    if t_[0] != 0.0:
        raise ValueError(f"t: expected a uniform grid starting at 0, got t[0] = {t_[0]!r}")
    if t_.size == 1:
        return 1, (dt if dt is not None else 1.0)
    h = float(t_[1] - t_[0])
    if h <= 0 or not np.allclose(np.diff(t_), h, rtol=1e-9, atol=0):
        raise ValueError("t: expected a uniformly spaced, increasing time grid")
    if dt is not None and not np.isclose(h, dt, rtol=1e-9):
        raise ValueError(f"t: spacing {h!r} must equal the sample time dt = {dt!r}")
    return t_.size, h


def step_response(
    A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike, t: ArrayLike, dt: float | None = None
) -> NDArray[np.float64]:
    """Unit-step responses of every input, shape ``(n_outputs, n_inputs, n_t)``.

    ``t`` is a uniform grid starting at 0 (spacing ``dt`` for a discrete model). A
    continuous model is sampled exactly: a step is piecewise constant, so the
    zero-order-hold discretisation on the grid reproduces :math:`y(t_k)` without
    approximation.
    """
    A_, B_, C_, D_ = validate_ss(A, B, C, D)
    T = _dt(dt)
    nt, h = _time_grid(t, T)
    Ad, Bd, Cd, Dd = (A_, B_, C_, D_) if T is not None else discretize(A_, B_, C_, D_, h)
    m = B_.shape[1]
    out = np.empty((C_.shape[0], m, nt))
    for j in range(m):
        u = np.zeros((m, nt))
        u[j] = 1.0
        out[:, j, :] = simulate(Ad, Bd, Cd, Dd, u)
    return out


def impulse_response(
    A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike, t: ArrayLike, dt: float | None = None
) -> NDArray[np.float64]:
    """Impulse responses, shape ``(n_outputs, n_inputs, n_t)``.

    Continuous: :math:`h(t_k) = C e^{A t_k} B` (the :math:`D\\,\\delta(t)` term has no
    sampled value and is omitted). Discrete: the Markov parameters
    :math:`h_0 = D`, :math:`h_k = C A^{k-1} B` (unit pulse at :math:`k = 0`).
    """
    A_, B_, C_, D_ = validate_ss(A, B, C, D)
    T = _dt(dt)
    nt, h = _time_grid(t, T)
    n, m = B_.shape
    p = C_.shape[0]
    out = np.empty((p, m, nt))
    if T is None:
        Ad = sla.expm(A_ * h)
        zero_u = np.zeros((0, nt))
        for j in range(m):
            out[:, j, :] = simulate(Ad, np.zeros((n, 0)), C_, np.zeros((p, 0)), zero_u, x0=B_[:, j])
        return out
    for j in range(m):
        u = np.zeros((m, nt))
        u[j, 0] = 1.0
        out[:, j, :] = simulate(A_, B_, C_, D_, u)
    return out


# --------------------------------------------------------------------------- reduction
def _gramians(A: NDArray, B: NDArray, C: NDArray, dt: float | None) -> tuple[NDArray, NDArray]:
    if dt is None:
        Wc = sla.solve_continuous_lyapunov(A, -B @ B.T)
        Wo = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
    else:
        Wc = sla.solve_discrete_lyapunov(A, B @ B.T)
        Wo = sla.solve_discrete_lyapunov(A.T, C.T @ C)
    return 0.5 * (Wc + Wc.T), 0.5 * (Wo + Wo.T)


def _psd_factor(W: NDArray) -> NDArray:
    """``L`` with ``W = L L^T`` for a symmetric positive semi-definite ``W``."""
    lam, V = np.linalg.eigh(W)
    lam = np.clip(lam, 0.0, None)
    return V * np.sqrt(lam)


def _balance(A: NDArray, B: NDArray, C: NDArray, dt: float | None):
    if not is_stable(A, dt):
        raise ValueError("A: balanced truncation needs a stable model (it uses the Gramians)")
    Wc, Wo = _gramians(A, B, C, dt)
    Lc, Lo = _psd_factor(Wc), _psd_factor(Wo)
    U, hsv, Vt = np.linalg.svd(Lo.T @ Lc)
    return hsv, Lc, Lo, U, Vt


def hankel_singular_values(
    A: ArrayLike, B: ArrayLike, C: ArrayLike, dt: float | None = None
) -> NDArray[np.float64]:
    """Hankel singular values :math:`\\sigma_i = \\sqrt{\\lambda_i(W_c W_o)}`, descending.

    :math:`W_c, W_o` solve :math:`AW_c + W_cA^T + BB^T = 0`, :math:`A^TW_o + W_oA + C^TC = 0`
    (continuous) or the discrete Stein equations; computed by the square-root method as
    the singular values of :math:`L_o^T L_c`.
    """
    Bs, Cs = np.shape(B), np.shape(C)
    D0 = np.zeros((Cs[0] if len(Cs) == 2 else 0, Bs[1] if len(Bs) == 2 else 0))
    A_, B_, C_, _ = validate_ss(A, B, C, D0)
    return _balance(A_, B_, C_, _dt(dt))[0]


def balanced_truncation(
    A: ArrayLike,
    B: ArrayLike,
    C: ArrayLike,
    D: ArrayLike,
    order: int | None = None,
    tol: float | None = None,
    dt: float | None = None,
) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
    """Reduce a stable model by balanced truncation.

    The balancing transformation (square-root method) is
    :math:`T = L_c V_r \\Sigma_r^{-1/2}`, :math:`T^{+} = \\Sigma_r^{-1/2} U_r^T L_o^T`,
    from the SVD :math:`L_o^T L_c = U \\Sigma V^T`; the reduced model is
    :math:`(T^{+}AT,\\ T^{+}B,\\ CT,\\ D)`. The reduction error obeys

    .. math::

        \\sigma_{r+1} \\le \\|G - G_r\\|_\\infty \\le 2 \\sum_{i>r} \\sigma_i .

    Parameters
    ----------
    order : int, optional
        Reduced order ``r``.
    tol : float, optional
        Keep the states whose Hankel singular value exceeds ``tol * sigma_1`` (used when
        ``order`` is not given; default ``1e-10``).

    Returns
    -------
    Ar, Br, Cr, Dr, hsv
        The reduced model and *all* Hankel singular values of the original.
    """
    A_, B_, C_, D_ = validate_ss(A, B, C, D)
    T = _dt(dt)
    n = A_.shape[0]
    if n == 0:
        return A_, B_, C_, D_, np.zeros(0)
    hsv, Lc, Lo, U, Vt = _balance(A_, B_, C_, T)
    if order is None:
        rtol = 1e-10 if tol is None else float(tol)
        if not np.isfinite(rtol) or rtol < 0:
            raise ValueError(f"tol: expected a non-negative number, got {tol!r}")
        r = int(np.sum(hsv > rtol * hsv[0])) if hsv[0] > 0 else 0
    else:
        if not isinstance(order, int | np.integer) or not 0 <= order <= n:
            raise ValueError(f"order: expected an integer in [0, {n}], got {order!r}")
        r = int(order)
        if r and hsv[r - 1] <= np.finfo(float).eps * hsv[0]:
            raise ValueError(
                f"order: {r} exceeds the numerical rank of the Hankel operator "
                f"(sigma_{r} = {hsv[r - 1]:.2e}); use a smaller order or minreal()"
            )
    s = 1.0 / np.sqrt(hsv[:r])
    Tr = (Lc @ Vt[:r].T) * s
    Ti = (U[:, :r].T @ Lo.T) * s[:, None]
    return Ti @ A_ @ Tr, Ti @ B_, C_ @ Tr, D_.copy(), hsv


def _krylov_basis(A: NDArray, B: NDArray, tol: float) -> NDArray:
    """Orthonormal basis of the controllable subspace :math:`\\mathrm{span}[B, AB, \\dots]`."""
    n = A.shape[0]
    scale = max(np.linalg.norm(A, 2), np.linalg.norm(B, 2), np.finfo(float).tiny)

    def orth(Z: NDArray) -> NDArray:
        if Z.size == 0:
            return Z[:, :0]
        U, sv, _ = np.linalg.svd(Z, full_matrices=False)
        return U[:, sv > tol * scale]

    V = orth(B)
    new = V
    while new.shape[1] and V.shape[1] < n:
        Z = A @ new
        for _ in range(2):  # re-orthogonalise (classical Gram-Schmidt twice)
            Z = Z - V @ (V.T @ Z)
        new = orth(Z)
        V = np.hstack([V, new])
    return V


def minreal(A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike, tol: float = 1e-9) -> Matrices:
    """Minimal realisation: remove uncontrollable, then unobservable states.

    Orthogonal projection on the controllable subspace (Krylov basis of
    :math:`[B, AB, A^2B, \\dots]`, orthonormalised by SVD with rank threshold
    ``tol * max(||A||, ||B||)``), then the same on the dual :math:`(A^T, C^T)`. Works for
    unstable models (no Gramians) and for continuous and discrete models alike.
    """
    A_, B_, C_, D_ = validate_ss(A, B, C, D)
    if not np.isfinite(tol) or tol <= 0:
        raise ValueError(f"tol: expected a positive number, got {tol!r}")
    V = _krylov_basis(A_, B_, tol)
    A1, B1, C1 = V.T @ A_ @ V, V.T @ B_, C_ @ V
    W = _krylov_basis(A1.T, C1.T, tol)
    return W.T @ A1 @ W, W.T @ B1, C1 @ W, D_.copy()
