"""Invariant zeros of a state-space model (Emami-Naeini and Van Dooren, 1982).

The invariant zeros of :math:`(A, B, C, D)` are the complex numbers :math:`s_0` at which the
Rosenbrock system matrix

.. math::

    P(s) = \\begin{bmatrix} A - sI & B \\\\ C & D \\end{bmatrix}
    \\qquad (n + p) \\times (n + m)

has a rank below its *normal rank* (its rank at almost every :math:`s`). For a minimal
realisation they are the transmission zeros, the zeros of the Smith-McMillan form of
:math:`G(s) = C(sI - A)^{-1}B + D`; a non-minimal realisation adds the decoupling zeros
where :math:`P` loses rank (an uncontrollable mode of a square system, for example), and
none where it keeps it.

A square pencil's determinant cannot be used when :math:`p \\ne m`, and compressing a
non-square system to square ones by combining its outputs or inputs is not rank-preserving:
an uncontrollable but observable mode keeps :math:`P` at full column rank (no zero), yet
becomes a zero of every output compression. The algorithm here works on :math:`P` itself,
with orthogonal transformations only (backward stable):

1. *Deflation* (``_reduce``). Compress the rows of :math:`D`:
   :math:`U^T D = \\begin{bmatrix} D_1 \\\\ 0 \\end{bmatrix}`, :math:`D_1` of full row
   rank. The rows of :math:`U^T C` beside the zero rows, :math:`C_2`, are column-compressed
   by an orthogonal state transformation :math:`V`: :math:`C_2 V = [0 \\;\\; \\tilde C_2]`,
   :math:`\\tilde C_2` of full column rank :math:`\\rho`. Those :math:`\\rho` rows fix
   :math:`\\rho` states; eliminating them (a unimodular transformation, rank-preserving at
   every :math:`s`) leaves the system

   .. math::

       (A_{11},\\; B_1,\\; \\begin{bmatrix} A_{21} \\\\ C_{11} \\end{bmatrix},\\;
       \\begin{bmatrix} B_2 \\\\ D_1 \\end{bmatrix})

   with :math:`n - \\rho` states and the same invariant zeros. Repeat until the
   feed-through has full row rank (zero rows, :math:`\\rho = 0`, are dropped).
2. The same on the dual system :math:`(A^T, C^T, B^T, D^T)`, after which the feed-through
   :math:`D_f` is square and invertible (or no state is left: no zeros).
3. Compress the columns of :math:`[C_f \\;\\; D_f]` to :math:`[0 \\;\\; \\tilde D]`
   with an orthogonal :math:`W`; the zeros are the :math:`n_f` generalised eigenvalues of
   the regular pencil :math:`([A_f \\;\\; B_f] W_1,\\; [I \\;\\; 0] W_1)`, where
   :math:`W_1` is the first :math:`n_f` columns of :math:`W` (QZ algorithm).

Ranks are decided with the singular values against ``max(n+p, n+m) * eps * ||P||``.

References
----------
A. Emami-Naeini and P. Van Dooren, "Computation of zeros of linear multivariable systems",
Automatica 18 (1982) 415-430.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from ._discretize import validate_ss

__all__ = ["invariant_zeros", "transmission_zeros_v1"]

Matrices = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


def _rank(sv: NDArray, tol: float) -> int:
    return int(np.count_nonzero(sv > tol))


def _reduce(A: NDArray, B: NDArray, C: NDArray, D: NDArray, tol: float) -> Matrices:
    """Deflate ``(A, B, C, D)`` until ``D`` has full row rank; the invariant zeros are kept.

    See step 1 of the module notes. Every pass removes :math:`\\rho \\ge 1` states or ends.
    """
    while True:
        n, p = A.shape[0], C.shape[0]
        if p == 0 or n == 0:
            return A, B, C, D
        if D.size:
            U, sv, _ = np.linalg.svd(D)
            r = _rank(sv, tol)
        else:
            U, r = np.eye(p), 0
        if r == p:
            return A, B, C, D
        Cu, Du = U.T @ C, U.T @ D
        C1, D1, C2 = Cu[:r], Du[:r], Cu[r:]
        _, s2, Vt = np.linalg.svd(C2)
        rho = _rank(s2, tol)
        if rho == 0:  # rows of P that are zero for every s: they carry no zero
            C, D = C1, D1
            continue
        V = np.vstack([Vt[rho:], Vt[:rho]]).T  # null space of C2 first, then its row space
        k = n - rho
        At, Bt, C1v = V.T @ A @ V, V.T @ B, C1 @ V
        A, B = At[:k, :k], Bt[:k]
        C = np.vstack([At[k:, :k], C1v[:, :k]])
        D = np.vstack([Bt[k:], D1])


def invariant_zeros(A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike) -> NDArray[np.complex128]:
    """Invariant zeros: where the system matrix :math:`P(s)` drops below its normal rank.

    Parameters
    ----------
    A, B, C, D : array_like
        The model, shapes ``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)``; any ``p`` and
        ``m`` (square, non-square, SISO, MIMO, without inputs or outputs).

    Returns
    -------
    ndarray of complex
        The finite zeros, sorted by real then imaginary part; values of :math:`s`
        (continuous) or :math:`z` (discrete: the algebra is the same). A generic
        non-square system has none; a mode that is uncontrollable *and* keeps
        :math:`P` at full rank (it is observable in a tall system) is no zero.

    Notes
    -----
    Emami-Naeini/Van Dooren deflation to a regular pencil, then QZ (module notes). For a
    square system with invertible :math:`D` the zeros are the eigenvalues of
    :math:`A - B D^{-1} C`; for a SISO system the roots of the numerator of :math:`G(s)`
    (with the cancelled pole-zero pairs of a non-minimal realisation).

    Examples
    --------
    >>> import numpy as np
    >>> A, B, C, D = np.diag([-1.0, -2.0]), np.array([[1.0], [0.0]]), np.eye(2), np.zeros((2, 1))
    >>> invariant_zeros(A, B, C, D).size  # the mode at -2 is uncontrollable but observable
    0
    """
    A_, B_, C_, D_ = validate_ss(A, B, C, D)
    n, m = B_.shape
    p = C_.shape[0]
    if n == 0:
        return np.zeros(0, dtype=complex)
    P = np.block([[A_, B_], [C_, D_]])
    tol = max(n + p, n + m) * np.finfo(float).eps * max(float(np.linalg.norm(P, 2)), 1.0)
    Ar, Br, Cr, Dr = _reduce(A_, B_, C_, D_, tol)
    Ad, Bd, Cd, Dd = _reduce(Ar.T, Cr.T, Br.T, Dr.T, tol)  # the dual: now D square, invertible
    Af, Bf, Cf, Df = Ad.T, Cd.T, Bd.T, Dd.T
    nf, pf = Af.shape[0], Cf.shape[0]
    if nf == 0:
        return np.zeros(0, dtype=complex)
    if pf == 0:
        z = np.linalg.eigvals(Af).astype(complex)
    else:
        Q, _ = np.linalg.qr(np.hstack([Cf, Df]).T, mode="complete")
        W1 = Q[:, ::-1][:, :nf]  # [Cf Df] W = [0 D~]: the first nf columns annihilate [Cf Df]
        alpha, beta = sla.eig(np.hstack([Af, Bf]) @ W1, W1[:nf], right=False, homogeneous_eigvals=True)
        ok = beta != 0
        z = (alpha[ok] / beta[ok]).astype(complex)
    return z[np.lexsort((z.imag, z.real))]


# --------------------------------------------------------------------------- version 1
def _pencil_zeros(A: NDArray, B: NDArray, C: NDArray, D: NDArray) -> NDArray[np.complex128]:
    n, m = B.shape
    p = C.shape[0]
    M = np.block([[A, B], [C, D]])
    N = np.zeros((n + p, n + m))
    N[:n, :n] = np.eye(n)
    ab = sla.eig(M, N, right=False, homogeneous_eigvals=True)
    alpha, beta = ab[0], ab[1]
    scale = np.maximum(np.abs(alpha), np.abs(beta))
    ok = (scale > 0) & (np.abs(beta) > 1e-9 * scale) & np.isfinite(alpha)
    # alpha = beta = 0 marks a singular pencil (non-minimal directions), not a zero
    ok &= scale > 1e3 * np.finfo(float).eps * max(1.0, np.max(np.abs(M)))
    return alpha[ok] / beta[ok]


def transmission_zeros_v1(A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike) -> NDArray:
    """Zeros as computed by version 1 of ``ssm.zeros``, kept only to replay old files.

    Finite generalised eigenvalues of the Rosenbrock pencil; a non-square system was
    compressed to square ones with two fixed pseudo-random combinations of its outputs or
    inputs and the common zeros kept. That compression is wrong when a mode is
    uncontrollable but observable (or the dual): it reports a spurious zero there (issue 12).
    Use :func:`invariant_zeros`.
    """
    A_, B_, C_, D_ = validate_ss(A, B, C, D)
    m = B_.shape[1]
    p = C_.shape[0]
    if p == m:
        z = _pencil_zeros(A_, B_, C_, D_)
    else:
        rng = np.random.default_rng(12345)  # fixed: results are deterministic
        k = min(p, m)
        sets = []
        for _ in range(2):
            if p > m:
                W = np.linalg.qr(rng.standard_normal((p, k)))[0].T
                sets.append(_pencil_zeros(A_, B_, W @ C_, W @ D_))
            else:
                V = np.linalg.qr(rng.standard_normal((m, k)))[0]
                sets.append(_pencil_zeros(A_, B_ @ V, C_, D_ @ V))
        z1, z2 = sets
        tol = 1e-6 * max(1.0, float(np.max(np.abs(A_), initial=0.0)))
        z = np.array(
            [a for a in z1 if z2.size and np.min(np.abs(z2 - a)) <= tol * max(1, abs(a))],
            dtype=complex,
        )
    z = np.asarray(z, dtype=complex)
    return z[np.lexsort((z.imag, z.real))]
