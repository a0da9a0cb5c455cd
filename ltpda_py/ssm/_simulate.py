"""Fast, exact-recursion simulation of discrete-time state-space models.

The model is :math:`x_{k+1} = A x_k + B u_k`, :math:`y_k = C x_k + D u_k`.

Method (``"lifted"``)
---------------------
Split the :math:`N` steps into :math:`P` blocks of length :math:`L` and write the
block inputs as :math:`U_b = [u_{bL}; \\dots; u_{bL+L-1}]`. Then, exactly,

.. math::

    s_{b+1} = A^L s_b + w_b, \\qquad w_b = K U_b,\\quad K = [A^{L-1}B,\\ \\dots,\\ AB,\\ B]

    Y_b = \\mathcal{O} s_b + \\mathcal{T} U_b,\\qquad
    \\mathcal{O} = \\begin{bmatrix} C \\\\ CA \\\\ \\vdots \\\\ CA^{L-1}\\end{bmatrix},\\quad
    \\mathcal{T}_{jr} = \\begin{cases} D & j = r \\\\ C A^{j-r-1} B & j > r \\\\ 0 & j < r
    \\end{cases}

with :math:`s_b = x_{bL}`. All :math:`w_b` come from one matrix product, the short block
recursion is solved by recursive doubling (:math:`\\log_2 P` vectorised steps, pairing
:math:`s_{2j+2} = F^2 s_{2j} + (F w_{2j} + w_{2j+1})`), and all outputs from one BLAS-3
product :math:`[s_b^T\\ U_b^T]\\,[\\mathcal{O}\\ \\mathcal{T}]^T` laid out so that the result
*is* the time-major output array (no transpose copy). No eigendecomposition is used, so
defective or badly non-normal :math:`A` are handled.

The within-block matrices (:math:`K`, :math:`\\mathcal{O}`, :math:`\\mathcal{T}`) are formed by
repeated multiplication in float64: each is applied once per block, so its rounding is not
fed back. The transition powers :math:`A^L, A^{2L}, A^{4L}, \\dots` of the recursion are
different: a float64 error :math:`\\delta` in them is *systematic* and, for slow or lightly
damped modes, is amplified by about :math:`1/(1-|\\lambda^L|)` (measured: 1e-10 relative
output error on the benchmark model, versus 2e-12 for the step-by-step loop). They are
therefore computed in double-double arithmetic (error-free BLAS slice products, the Ozaki
scheme) and rounded once, which makes the lifted result *more* accurate than the loop
(3e-13 against an extended-precision reference on the same model).

Accuracy guard
--------------
After a lifted run, a set of blocks spread over the record is re-simulated step by step
(vectorised across blocks) from the lifted block-start states; outputs, states and the
next block-start state must agree to a tight tolerance relative to the componentwise
magnitude bound :math:`|C||x| + |D||u|`. This is a backward-error check: it certifies
that the lifted result satisfies the one-step recursion to rounding level. If it fails
(for instance strong transient growth of :math:`\\|A^j\\|`), ``method="auto"`` falls back
to the plain sequential recursion (``"loop"``), which is exact by construction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._discretize import validate_matrix, validate_ss
from ._threads import WorkerChoice, max_workers, run_tasks, single_threaded_blas

__all__ = ["simulate"]

Method = Literal["auto", "lifted", "loop"]
Workers = Literal["auto", "blas"] | int

#: relative tolerance of the lifted-vs-sequential consistency check
_CHECK_RTOL = 1e-11
#: number of blocks re-simulated step by step by the check
_CHECK_BLOCKS = 64
#: recursion length below which the doubling scan uses a plain loop (fewer, larger BLAS
#: calls matter on a loaded machine: every multi-threaded call can stall on scheduling)
_SCAN_LEAF = 256
#: block rows per task of the parallel products (a shape-only rule: the bits never depend
#: on the number of workers)
_ROWS = 1024
#: block rows per task of the output product (its result chunk stays in cache for the copy)
_OUT_ROWS = 256
#: ``workers="auto"`` splits the products into tasks from this many blocks on (shorter
#: records keep the plain BLAS calls, and with them their results from before issue 15)
_POOL_MIN_BLOCKS = 4 * _ROWS
#: measured number of workers per problem shape
_WORKERS = WorkerChoice()


@dataclass(frozen=True)
class SimulationInfo:
    """How :func:`simulate_detailed` computed its result.

    Attributes
    ----------
    method : str
        ``"lifted"``, ``"loop"`` or ``"static"`` (no states).
    block_length : int
        Lifting block length :math:`L` (1 for the loop).
    check_error : float
        Worst relative discrepancy found by the consistency check (NaN if not run).
    fell_back : bool
        True when the lifted result failed the check and the loop was used instead.
    """

    method: str
    block_length: int
    check_error: float
    fell_back: bool


# --------------------------------------------------------------------------- public API
def simulate(
    Ad: ArrayLike,
    Bd: ArrayLike,
    Cd: ArrayLike,
    Dd: ArrayLike,
    u: ArrayLike,
    x0: ArrayLike | None = None,
    return_states: bool = False,
    *,
    method: Method = "auto",
    block_length: int | None = None,
    workers: Workers = "auto",
) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Simulate :math:`x_{k+1} = A_d x_k + B_d u_k,\\; y_k = C_d x_k + D_d u_k`.

    Parameters
    ----------
    Ad, Bd, Cd, Dd : array_like
        Discrete model, shapes ``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)``.
    u : array_like, shape (n_inputs, n_steps)
        Input samples :math:`u_0 \\dots u_{N-1}` (one row per input).
    x0 : array_like, shape (n_states,), optional
        Initial state :math:`x_0`; zero by default.
    return_states : bool
        Also return the states :math:`x_0 \\dots x_{N-1}` (as :func:`scipy.signal.dlsim`).
    method : {"auto", "lifted", "loop"}
        ``"lifted"``: block-lifted BLAS-3 algorithm (see module notes). ``"loop"``: the
        plain sequential recursion. ``"auto"`` (default): lifted when it pays, checked,
        with fallback to the loop if the check fails.
    block_length : int, optional
        Lifting block length; chosen from the dimensions by default.
    workers : "auto", int or "blas"
        Threads of the lifted method. ``"auto"`` (default): the number that was fastest for
        this problem shape, measured on earlier calls (:class:`~ltpda_py.ssm._threads.WorkerChoice`);
        an int: that many. The BLAS is held at one thread and the work is cut into tasks by
        shape alone, so the result is bit-identical for every number of workers (and does
        not depend on the machine's load). ``"blas"``: no task split; the BLAS runs with
        its own default threads (the behaviour before issue 15; its bits depend on the BLAS
        thread count). ``"auto"`` takes ``"blas"`` for records of fewer than
        ``_POOL_MIN_BLOCKS`` (4096) lifting blocks, which keeps their results as before.

    Returns
    -------
    y : ndarray, shape (n_outputs, n_steps)
        Outputs; each row (one output over time) is contiguous in memory (the array may be
        a column slice of a slightly longer, block-padded buffer).
    x : ndarray, shape (n_states, n_steps)
        States, only if ``return_states``; ``x[:, k]`` is the state *before* step ``k``.

    Raises
    ------
    ValueError
        Mis-shaped or non-finite matrices, ``u`` or ``x0`` (the message names the
        argument and the expected shape), or an unknown ``method``.

    Examples
    --------
    >>> import numpy as np
    >>> y = simulate([[0.5]], [[1.0]], [[1.0]], [[0.0]], np.ones((1, 4)))
    >>> y.tolist()
    [[0.0, 1.0, 1.5, 1.75]]
    """
    y, x, _ = simulate_detailed(
        Ad, Bd, Cd, Dd, u, x0, return_states, method=method, block_length=block_length, workers=workers
    )
    return (y, x) if return_states else y


def simulate_detailed(
    Ad: ArrayLike,
    Bd: ArrayLike,
    Cd: ArrayLike,
    Dd: ArrayLike,
    u: ArrayLike,
    x0: ArrayLike | None = None,
    return_states: bool = False,
    *,
    method: Method = "auto",
    block_length: int | None = None,
    workers: Workers = "auto",
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, SimulationInfo]:
    """As :func:`simulate`, but always returns ``(y, x_or_None, SimulationInfo)``."""
    A, B, C, D = validate_ss(Ad, Bd, Cd, Dd)
    n, m = B.shape
    p = C.shape[0]
    U = validate_matrix("u", u, (m, None), "(n_inputs, n_steps)")
    N = U.shape[1]
    if x0 is None:
        s0 = np.zeros(n)
    else:
        x0a = np.asarray(x0)
        if x0a.ndim == 2 and 1 in x0a.shape:
            x0a = x0a.reshape(-1)
        s0 = validate_matrix(
            "x0",
            x0a.reshape(1, -1) if x0a.ndim == 1 else x0a,
            (1, n),
            "(1, n_states) or (n_states,)",
        )[0]
    if method not in ("auto", "lifted", "loop"):
        raise ValueError(f"method: expected 'auto', 'lifted' or 'loop', got {method!r}")
    if block_length is not None and (
        not isinstance(block_length, int | np.integer) or block_length < 1
    ):
        raise ValueError(f"block_length: expected a positive integer, got {block_length!r}")
    if workers not in ("auto", "blas") and (
        isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1
    ):
        raise ValueError(f"workers: expected 'auto', 'blas' or a positive integer, got {workers!r}")

    if n == 0:
        y = (U.T @ D.T).T
        x = np.zeros((0, N)) if return_states else None
        return y, x, SimulationInfo("static", 1, float("nan"), False)

    L = int(block_length) if block_length is not None else _choose_block_length(n, m, p, N)
    use_lifted = method == "lifted" or (method == "auto" and N >= 4 * L and L > 1)
    if not use_lifted:
        y, x = _simulate_loop(A, B, C, D, U, s0, return_states)
        return y, x, SimulationInfo("loop", 1, float("nan"), False)

    P = -(-N // L)
    if workers == "blas" or (workers == "auto" and P < _POOL_MIN_BLOCKS):
        y, x, S, Ublk = _simulate_lifted(A, B, C, D, U, s0, L, return_states, None)
    else:
        key = (n, m, p, L, P // _ROWS, return_states)
        w = _WORKERS.pick(key) if workers == "auto" else min(int(workers), max_workers())
        with _WORKERS.timed(key, w), single_threaded_blas():
            y, x, S, Ublk = _simulate_lifted(A, B, C, D, U, s0, L, return_states, w)
    if method == "lifted":
        return y, x, SimulationInfo("lifted", L, float("nan"), False)
    err = _check_lifted(A, B, C, D, Ublk, S, y, x, L, N)
    if err <= _CHECK_RTOL:
        return y, x, SimulationInfo("lifted", L, err, False)
    y, x = _simulate_loop(A, B, C, D, U, s0, return_states)
    return y, x, SimulationInfo("loop", 1, err, True)


# --------------------------------------------------------------------------- loop
def _simulate_loop(
    A: NDArray, B: NDArray, C: NDArray, D: NDArray, U: NDArray, s0: NDArray, want_x: bool
) -> tuple[NDArray, NDArray | None]:
    """Plain sequential recursion (the definition); exact up to one rounding per step."""
    N = U.shape[1]
    n = A.shape[0]
    BU = U.T @ B.T  # (N, n): B u_k for every step in one product
    X = np.empty((N, n))
    x = s0.copy()
    for k in range(N):
        X[k] = x
        x = A @ x + BU[k]
    Y = C @ X.T + D @ U  # (p, N), rows contiguous
    return Y, (np.ascontiguousarray(X.T) if want_x else None)


# --------------------------------------------------------------------------- lifted
def _choose_block_length(n: int, m: int, p: int, N: int) -> int:
    """Block length balancing the Toeplitz part against the block recursion.

    Flops per step are about :math:`2p(n + mL) + 2nm + 4n^2/L` (+ :math:`2n(n+mL)` for
    states): the minimum is at :math:`L = n\\sqrt{2/(pm)}`. Small BLAS-3 products run
    well below peak, so larger blocks pay: we take three times that optimum, clipped to
    [16, 64] (measured on the 48-state benchmark: L = 24...32 best, 16 within 15 %).
    """
    L = round(3.0 * n * np.sqrt(2.0 / max(p * max(m, 1), 1)))
    return min(max(L, 16), 64)


def _lifting_matrices(A: NDArray, B: NDArray, C: NDArray, D: NDArray, L: int, want_x: bool):
    """``K``, ``G`` (and ``Gx``) of the lifted form, by repeated multiplication.

    Their rounding errors are not fed back through the recursion (each is applied once
    per block), so plain float64 is enough here, unlike for the transition powers.
    """
    n, m = B.shape
    p = C.shape[0]
    # Z rows are [s_b^T, U_b^T]; G maps them to the L*p outputs (time-major, j*p + i).
    G = np.zeros((n + L * m, L * p))
    K = np.empty((L * m, n))  # rows j*m+r of K^T: (A^{L-1-j} B)[:, r]
    Gx = np.zeros((n + L * m, L * n)) if want_x else None
    CAj = C.copy()  # C A^j
    AjB = B.copy()  # A^j B
    Aj = np.eye(n)  # A^j
    markov = [D]  # h_0 = D, h_{j+1} = C A^j B
    for j in range(L):
        G[:n, j * p : (j + 1) * p] = CAj.T
        K[(L - 1 - j) * m : (L - j) * m] = AjB.T
        if want_x:
            Gx[:n, j * n : (j + 1) * n] = Aj.T
        markov.append(CAj @ B)
        CAj = CAj @ A
        AjB = A @ AjB
        if want_x:
            Aj = A @ Aj
    # Toeplitz part: output step j, input step r <= j gets h_{j-r}
    for j in range(L):
        for r in range(j + 1):
            G[n + r * m : n + (r + 1) * m, j * p : (j + 1) * p] = markov[j - r].T
    if want_x:
        # state at step j, input r < j gets A^{j-1-r} B: read from K (row block L-1-(j-1-r))
        for j in range(1, L):
            for r in range(j):
                q = j - 1 - r  # power of A
                Gx[n + r * m : n + (r + 1) * m, j * n : (j + 1) * n] = K[
                    (L - 1 - q) * m : (L - q) * m
                ]
    return K, G, Gx


def _split_slices(M: NDArray, beta: int, count: int, axis: int) -> list[NDArray]:
    """Split ``M`` exactly-ish into ``count`` slices of at most ``beta`` significant bits.

    The scale is shared along ``axis`` (rows of a left factor, columns of a right factor),
    so that every entry of a slice is an integer multiple of one power of two per row
    (column). Extraction is the error-free ``(x + sigma) - sigma`` trick.
    """
    amax = np.max(np.abs(M), axis=axis, keepdims=True)
    e = np.where(amax > 0, np.ceil(np.log2(np.where(amax > 0, amax, 1.0))), 0.0).astype(int)
    R = M.copy()
    out = []
    for s in range(count):
        sigma = np.ldexp(0.75, e + 53 - (s + 1) * beta)
        S = (R + sigma) - sigma
        out.append(S)
        R = R - S
    return out


def _exact_product(X: NDArray, Y: NDArray, count: int = 3) -> tuple[NDArray, NDArray]:
    """``X @ Y`` as an unevaluated sum ``hi + lo`` accurate to about ``2**-69`` (Ozaki scheme).

    Each slice product ``X_s @ Y_t`` is computed *exactly* by BLAS because all its
    terms are integers times one common power of two and their sum fits in 53 bits.
    The exact partial products are summed with error-free transformations.
    """
    n = X.shape[1]
    beta = int((53 - np.ceil(np.log2(max(n, 2)))) // 2)
    xs = _split_slices(X, beta, count, axis=1)
    ys = _split_slices(Y, beta, count, axis=0)
    terms = [xs[i] @ ys[j] for i in range(count) for j in range(count - i)]
    terms.sort(key=lambda t: -float(np.max(np.abs(t), initial=0.0)))
    hi = np.zeros((X.shape[0], Y.shape[1]))
    lo = np.zeros_like(hi)
    for t in terms:  # TwoSum accumulation
        s = hi + t
        bp = s - hi
        lo += (hi - (s - bp)) + (t - bp)
        hi = s
    return hi, lo


def _dd_matmul(a: tuple[NDArray, NDArray], b: tuple[NDArray, NDArray]) -> tuple[NDArray, NDArray]:
    """Double-double matrix product ``(ah + al) @ (bh + bl)``."""
    hi, lo = _exact_product(a[0], b[0])
    lo += a[0] @ b[1] + a[1] @ b[0]
    s = hi + lo  # renormalise (FastTwoSum)
    return s, lo - (s - hi)


def _accurate_powers(A: NDArray, L: int, levels: int) -> list[tuple[NDArray, NDArray]]:
    """``[A^L, A^(2L), A^(4L), ...]`` (``levels + 1`` of them) as double-double pairs.

    Computed in double-double (binary powering, then squaring); each entry is
    ``(hi, lo)`` with ``hi`` the correctly rounded float64 power. In
    plain float64 every squaring doubles the relative error of the previous power, and
    for slow or lightly damped modes (eigenvalues close to the unit circle) that
    systematic error is amplified by :math:`1/(1-|\\lambda|)` in the recursion; rounding
    only once keeps the block recursion as accurate as the step-by-step one.
    """
    n = A.shape[0]
    base = (A, np.zeros_like(A))
    result = (np.eye(n), np.zeros((n, n)))
    k = L
    first = True
    while k:
        if k & 1:
            result = base if first else _dd_matmul(result, base)
            first = False
        k >>= 1
        if k:
            base = _dd_matmul(base, base)
    powers = [result]
    for _ in range(levels):
        result = _dd_matmul(result, result)
        powers.append(result)
    return powers


def _scan_levels(P: int) -> int:
    levels = 0
    while P > _SCAN_LEAF:
        P //= 2
        levels += 1
    return levels


def _scan(
    Fs: list[tuple[NDArray, NDArray]], W: NDArray, s0: NDArray, level: int = 0, workers: int | None = None
) -> NDArray:
    """Solve :math:`s_{b+1} = F s_b + w_b` (row form) for ``b = 0..P-1`` by recursive doubling.

    ``Fs[k]`` must be :math:`F^{2^k}` as a double-double pair. Returns ``S`` of shape
    ``(P + 1, n)`` with ``S[0] = s0``; pairs are combined as
    :math:`s_{2j+2} = F^2 s_{2j} + (F w_{2j} + w_{2j+1})` and the odd states recovered
    as :math:`s_{2j+1} = F s_{2j} + w_{2j}`. Work is about :math:`4 n^2 P` flops in
    :math:`\\log_2 P` vectorised stages. Single applications use the rounded power; the
    sequential leaf uses both halves of the pair, so that no rounding error of the power is
    repeated systematically.
    """
    P, n = W.shape
    S = np.empty((P + 1, n))
    S[0] = s0
    Ft = Fs[level][0].T
    if P <= _SCAN_LEAF:
        Flt = Fs[level][1].T
        s = S[0].copy()
        for b in range(P):
            s = s @ Ft + (s @ Flt + W[b])
            S[b + 1] = s
        return S
    Q = P // 2
    W_even = W[0 : 2 * Q : 2]
    W2 = _times(W_even, Ft, workers)
    W2 += W[1 : 2 * Q : 2]
    S_even = _scan(Fs, W2, s0, level + 1, workers)  # s_0, s_2, ..., s_{2Q}
    S[0 : 2 * Q + 1 : 2] = S_even
    odd = _times(S_even[:Q], Ft, workers)
    odd += W_even
    S[1 : 2 * Q : 2] = odd
    if P % 2:
        S[P] = S[P - 1] @ Ft + W[P - 1]
    return S


def _simulate_lifted(
    A: NDArray,
    B: NDArray,
    C: NDArray,
    D: NDArray,
    U: NDArray,
    s0: NDArray,
    L: int,
    want_x: bool,
    workers: int | None = None,
) -> tuple[NDArray, NDArray | None, NDArray, NDArray]:
    """The lifted algorithm (module notes). ``workers=None``: plain BLAS calls (the BLAS
    threads as configured); an int: the large products as row-chunk tasks on that many
    workers (:func:`~ltpda_py.ssm._threads.run_tasks`; call with a one-thread BLAS)."""
    n, m = B.shape
    p = C.shape[0]
    N = U.shape[1]
    P = -(-N // L)
    K, G, Gx = _lifting_matrices(A, B, C, D, L, want_x)
    # block inputs, row b = [u_{bL}^T, ..., u_{bL+L-1}^T] (zero-padded at the end)
    Z = np.empty((P, n + L * m))
    Ublk = Z[:, n:]
    if P * L == N:
        Ublk[...] = U.T.reshape(P, L * m)
    else:
        flat = np.zeros((P * L, m))
        flat[:N] = U.T
        Ublk[...] = flat.reshape(P, L * m)
    if workers is None:
        W = Ublk @ K  # (P, n): w_b^T
        powers = _accurate_powers(A, L, _scan_levels(P))
    else:  # the powers (a chain of small products) alongside the row chunks of W
        W = np.empty((P, n))
        box: list = []
        tasks = [lambda: box.append(_accurate_powers(A, L, _scan_levels(P)))]
        run_tasks(tasks + [_product(Ublk, K, W, rows) for rows in _row_chunks(P)], workers)
        powers = box[0]
    S = _scan(powers, W, s0, workers=workers)  # (P+1, n)
    Z[:, :n] = S[:P]
    Y = _output_major(Z, G, p, L, P, workers)[:, :N]
    X = _output_major(Z, Gx, n, L, P, workers)[:, :N] if want_x else None
    return Y, X, S, Ublk


def _times(X: NDArray, Y: NDArray, workers: int | None) -> NDArray:
    """``X @ Y``; with ``workers``, in row-chunk tasks when ``X`` has several chunks."""
    if workers is None or X.shape[0] <= _ROWS:
        return X @ Y
    out = np.empty((X.shape[0], Y.shape[1]))
    run_tasks([_product(X, Y, out, rows) for rows in _row_chunks(X.shape[0])], workers)
    return out


def _row_chunks(P: int, size: int = _ROWS) -> list[slice]:
    """Fixed row slices of ``size`` rows (the task split of the parallel products)."""
    return [slice(r, min(r + size, P)) for r in range(0, P, size)]


def _product(X: NDArray, Y: NDArray, out: NDArray, rows: slice):
    """Task: ``out[rows] = X[rows] @ Y``."""

    def task() -> None:
        np.matmul(X[rows], Y, out=out[rows])

    return task


def _output_major(Z: NDArray, G: NDArray, p: int, L: int, P: int, workers: int | None = None) -> NDArray:
    """``Z @ G`` laid out channel-major: row ``i`` is channel ``i`` over time, contiguous.

    Columns of ``G`` are ordered ``j * p + i`` (step ``j`` of the block, channel ``i``), so
    the product for one channel, ``Z @ G[:, i::p]`` of shape ``(P, L)``, *is* that channel's
    time series in C order: one BLAS-3 product per channel writes straight into the result
    and no transposed copy of the (large) output is ever made.
    """
    out = np.empty((p, P * L))
    Gc = np.ascontiguousarray(G.reshape(G.shape[0], L, p).transpose(2, 0, 1))  # (p, n+Lm, L)
    if workers is None:
        for i in range(p):
            np.matmul(Z, Gc[i], out=out[i].reshape(P, L))
        return out
    # one wide product per chunk of _OUT_ROWS block rows, its columns ordered channel-major
    # (i * L + j), then copied into place as p runs of contiguous samples: faster than p
    # narrow products (measured 25 % on the benchmark model), and each task is independent
    Gp = Gc.transpose(1, 0, 2).reshape(G.shape[0], p * L)
    o = out.reshape(p, P, L)

    def chunk(rows: slice):
        def task() -> None:
            R = Z[rows] @ Gp
            o[:, rows, :] = R.reshape(-1, p, L).transpose(1, 0, 2)

        return task

    run_tasks([chunk(rows) for rows in _row_chunks(P, _OUT_ROWS)], workers)
    return out


def _check_lifted(
    A: NDArray,
    B: NDArray,
    C: NDArray,
    D: NDArray,
    Ublk: NDArray,
    S: NDArray,
    y: NDArray,
    x: NDArray | None,
    L: int,
    N: int,
) -> float:
    """Re-simulate a spread of blocks step by step from the lifted block-start states.

    For each checked block the sequential recursion is run from the lifted
    :math:`s_b` (vectorised over blocks); its outputs, states and end state are compared
    with the lifted ones. Each discrepancy is divided by the magnitude of the terms that
    formed it, :math:`\\max_j (|C||x_j| + |D||u_j|)` for outputs and
    :math:`\\max_j (|A||x_j| + |B||u_j|)` for states, per block and component; the worst
    ratio is returned (0 when nothing could be checked).
    """
    m = B.shape[1]
    full = N // L  # blocks entirely inside the record
    if full == 0:
        return 0.0
    sel = np.unique(np.linspace(0, full - 1, min(_CHECK_BLOCKS, full)).round().astype(int))
    Ut = Ublk[sel].reshape(len(sel), L, m)
    xs = S[sel].copy()
    absA, absB, absC, absD = np.abs(A).T, np.abs(B).T, np.abs(C).T, np.abs(D).T
    y_err = np.zeros((len(sel), C.shape[0]))
    y_scale = np.zeros_like(y_err)
    x_err = np.zeros_like(xs)
    x_scale = np.zeros_like(xs)
    for j in range(L):
        uj = Ut[:, j, :]
        t = sel * L + j
        xa, ua = np.abs(xs), np.abs(uj)
        y_err = np.maximum(y_err, np.abs(xs @ C.T + uj @ D.T - y[:, t].T))
        y_scale = np.maximum(y_scale, xa @ absC + ua @ absD)
        if x is not None:
            x_err = np.maximum(x_err, np.abs(xs - x[:, t].T))
        x_scale = np.maximum(x_scale, xa @ absA + ua @ absB)
        xs = xs @ A.T + uj @ B.T
    x_err = np.maximum(x_err, np.abs(xs - S[sel + 1]))
    worst = 0.0
    tiny = np.finfo(float).tiny
    for err, scale in ((y_err, y_scale), (x_err, x_scale)):
        if not (np.all(np.isfinite(err)) and np.all(np.isfinite(scale))):
            return float("inf")
        r = err / np.maximum(scale, tiny)
        worst = max(worst, float(r.max(initial=0.0)))
    return worst
