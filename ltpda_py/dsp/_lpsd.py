"""LPSD: spectral estimation on a logarithmic frequency axis.

M. Tröbs and G. Heinzel, *Improved spectrum estimation from digitized time
series on a logarithmic frequency axis*, Measurement 39 (2006) 120–129, with
its corrigendum. For every frequency :math:`f_j` a segment length :math:`L_j`
is chosen so that the resolution bandwidth :math:`r_j = f_s/L_j` grows with
:math:`f_j`; the data are cut into :math:`K_j` overlapping segments of
:math:`L_j` samples, each detrended and windowed, and the DFT is evaluated at
the single (generally non-integer) bin :math:`m_j = f_j / r_j`:

.. math::

    X_k(f_j) = \\sum_{n=0}^{L_j-1} w_n\\, \\tilde x_{s_k + n}\\, e^{-2\\pi i m_j n / L_j},
    \\qquad
    P_{xy}(f_j) = \\frac{2}{K_j} \\sum_k X_k \\overline{Y_k} \\times
      \\begin{cases} 1/(f_s S_{2,j}) & \\text{density} \\\\
                   1/S_{1,j}^2 & \\text{spectrum}\\end{cases}

(:math:`\\tilde x` is the segment minus its least-squares polynomial).

Two frequency plans are offered:

``grid="ltpda"`` (default)
    LTPDA's ``ltf_plan``: starting at :math:`f = b_{min} f_s/N`, each next
    frequency is :math:`f + r`, with the desired resolution
    :math:`r' = f\\,((N/2)^{1/J_{des}} - 1)` raised to
    :math:`\\sqrt{r' r_{lim}}` below :math:`r_{lim} = (f_s/N)(1 + (1-\\xi)(K_{des}-1))`,
    :math:`L = \\mathrm{round}(f_s/r)` clipped to ``[Lmin, N]``. Segments start at
    :math:`\\mathrm{round}(k\\,(N-L)/(K-1))` with
    :math:`K = \\mathrm{round}((N-L)/((1-\\xi)L) + 1)`. This is the plan of the
    LTPDA toolbox and of the ``lpsd`` package, whose spectra this module reproduces.
``grid="paper"``
    Equations (12)–(20) of the paper: exactly logarithmic
    :math:`f_j = f_{min} \\exp(j g/(J-1))`, :math:`g = \\ln(f_{max}/f_{min})`,
    :math:`r'_j = f_j(e^{g/(J-1)} - 1)`, :math:`r''` from :math:`r_{avg}` and
    :math:`r_{min}` (``Kdes``, ``Kmin``), :math:`L = \\mathrm{round}(f_s/r'')`;
    segments start every :math:`D = \\mathrm{round}((1-\\xi)L)` samples,
    :math:`K = \\lfloor (N-L)/D + 1 \\rfloor`.

Layout: the plan and the segment placement live in :mod:`ltpda_py.dsp._lpsd_plan`, the
single-bin segment DFTs in :mod:`ltpda_py.dsp._lpsd_kernel`; this module holds the estimators.

Implementation: for each frequency the segment sums are products of the data
with two kernel rows (windowed cosine and sine, with the detrending
projection applied to the kernel instead of to every segment).
The segments are split into arithmetic progressions of start index whose step
is at least :math:`L` — strided views of the data, multiplied by the kernel
rows in BLAS products without a copy — so the cost is :math:`\\sum_j K_j L_j`
multiply–adds with no gather. Every product is kept below OpenBLAS's
multi-threading threshold and vector dot products use ``numpy.einsum``: threaded
BLAS calls of these narrow shapes stall on a busy machine. With numba (the default,
:data:`ltpda_py.dsp._lpsd_kernel._USE_NUMBA`) the segment sums, the kernel rows (detrending
of order <= 0), the Kaiser window and the standard errors run in the compiled kernels of
:mod:`ltpda_py.dsp._lpsd_numba` instead: the window bit for bit as :func:`~ltpda_py.dsp.windows.get_window`, the
sums in another (vectorised) order, within 1e-12 relative of the numpy path (tested in
``tests/dsp/test_lpsd_kernel.py``; about 3e-14 on white noise). The loop over
frequencies can be shared between threads (``LTPDA_NUM_THREADS``, default 1);
the results are bit-identical for any number of threads.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext
from typing import Literal, NamedTuple

import numpy as np

from ._lpsd_kernel import (  # noqa: F401  (re-exported: the kernel's historical import path)
    _BLK,
    _BLOCK,
    _MIN_ROWS,
    _choose_classes,
    _Columns,
    _columns,
    _dft_segments,
    _phase_cos_sin,
    _runs,
    _runs_cost,
    _segment_products,
    _use_numba,
    _Work,
    numpy_path,
)
from ._lpsd_numba import _ro
from ._lpsd_numba import relvar as _relvar_compiled
from ._lpsd_plan import (  # noqa: F401  (re-exported: the plan's historical import path)
    Grid,
    LpsdPlan,
    _check_int,
    _check_olap,
    _plan_ltpda,
    _plan_paper,
    _round_half_up,
    _segment_starts,
    lpsd_frequencies,
)
from ._uncertainty import lpsd_relvar
from ._welch import check_choice, check_data, check_fs, check_order, check_pair, check_segment_order
from .windows import canonical_name, kaiser_alpha, kaiser_rov, window_info

__all__ = [
    "LogSpectrumResult",
    "LpsdPlan",
    "lcohere",
    "lcpsd",
    "lpsd",
    "lpsd_frequencies",
    "ltfe",
]

Scaling = Literal["density", "spectrum"]
Convention = Literal["ltpda", "scipy"]


class LogSpectrumResult(NamedTuple):
    """Result of an LPSD estimator.

    Attributes
    ----------
    f : numpy.ndarray
        Frequencies [Hz].
    values : numpy.ndarray
        Estimate at each frequency (real for lpsd/lcohere, complex for lcpsd/ltfe);
        [x]²/Hz or [x]² for lpsd, [x][y]/Hz or [x][y] for lcpsd, [y]/[x] for ltfe.
    r : numpy.ndarray
        Resolution bandwidth :math:`f_s/L` [Hz].
    enbw : numpy.ndarray
        Equivalent noise bandwidth :math:`f_s S_2/S_1^2` of each segment window [Hz].
    navs : numpy.ndarray
        Number of averaged segments (int64).
    L : numpy.ndarray
        Segment lengths [samples] (int64).
    relvar : numpy.ndarray or None
        Relative variance :math:`\\operatorname{Var}\\hat S/S^2` of each psd value for
        Gaussian noise (:func:`ltpda_py.dsp._uncertainty.lpsd_relvar`); None for the cross
        estimators.
    """

    f: np.ndarray
    values: np.ndarray
    r: np.ndarray
    enbw: np.ndarray
    navs: np.ndarray
    L: np.ndarray
    relvar: np.ndarray | None = None


class _Setup(NamedTuple):
    fs: float
    plan: LpsdPlan
    win: str
    psll: float | None
    olap: float
    order: int
    grid: str
    v1_starts: bool = False


def _setup(
    n: int,
    fs: float,
    window: str,
    psll: float | None,
    olap: float | None,
    detrend_order: int,
    Kdes: int,
    Jdes: int,
    Lmin: int,
    bmin: float,
    grid: str,
    Kmin: int,
    fmin: float | None,
    fmax: float | None,
    v1_starts: bool = False,
) -> _Setup:
    fs = check_fs(fs)
    order = check_order(detrend_order)
    win = canonical_name(window)
    if win == "kaiser":
        psll = 200.0 if psll is None else psll
        rov = kaiser_rov(kaiser_alpha(psll))
    else:
        rov = window_info(win, 16, psll=psll).rov
    olap_ = rov if olap is None else _check_olap(olap)
    plan = lpsd_frequencies(
        n, fs, olap_, Kdes=Kdes, Jdes=Jdes, Lmin=Lmin, bmin=bmin, grid=grid,
        Kmin=Kmin, fmin=fmin, fmax=fmax,
    )  # fmt: skip
    check_segment_order(order, int(plan.L.min()), "L (the shortest LPSD segment)")
    return _Setup(fs, plan, win, psll, olap_, order, grid, bool(v1_starts))


def _workers(nf: int) -> int:
    """Threads for the frequency loop: ``LTPDA_NUM_THREADS`` (default 1, at most the usable CPUs).

    Threads change only the speed: every frequency is computed by the same operations,
    whichever thread runs it, so the results are bit-identical for any thread count. The
    default is one thread: on a shared machine extra threads of this loop mostly wait."""
    try:
        want = max(1, int(os.environ.get("LTPDA_NUM_THREADS", "1")))
    except ValueError:
        want = 1
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        cpus = os.cpu_count() or 1
    return max(1, min(want, cpus, nf // 8))


def _estimate(
    s: _Setup, x: np.ndarray, y: np.ndarray | None, kind: str, scaling: str = "density",
    uncertainty: bool = True, convention: str = "ltpda",
) -> LogSpectrumResult:
    """Core loop over frequencies. ``kind`` in {"psd", "cpsd", "tfe", "coh"}.

    ``uncertainty=False`` leaves ``relvar`` None; ``convention="scipy"`` gives the cross
    spectrum ``<conj(X) Y>`` (both as version 1 of the operations).

    Frequencies are shared between threads (:func:`_workers`), each taking the next frequency
    not yet taken (so that a thread delayed by other processes does not hold back the others);
    the numerical work (window, kernel rows, segment sums, standard errors) releases the GIL."""
    n = x.size
    if _use_numba():  # read-only views once, not one per frequency (the kernels' argument type)
        x = _ro(x)
        y = None if y is None else _ro(y)
    plan = s.plan
    nf = plan.f.size
    cplx = kind in ("cpsd", "tfe")
    values = np.empty(nf, dtype=complex if cplx else float)
    relvar = np.empty(nf) if kind == "psd" and uncertainty else None
    enbw = np.empty(nf)
    navs = np.empty(nf, dtype=np.int64)

    todo = iter(range(nf))
    lock = threading.Lock()

    def take() -> Iterator[int]:
        while True:
            with lock:
                j = next(todo, None)
            if j is None:
                return
            yield j

    numpy_mode = not _use_numba()  # the caller's path (numpy_path() is thread-local): every thread uses it

    def run() -> None:
        with numpy_path() if numpy_mode else nullcontext():
            compute()

    def compute() -> None:
        work = _Work()  # per thread; along increasing j the segment length L only decreases
        for j in take():
            length = int(plan.L[j])
            starts = _segment_starts(n, length, s.olap, s.grid, s.v1_starts)
            col = _columns(float(plan.m[j]), length, s.win, s.psll, s.order, work)
            xk = _dft_segments(x, starts, col)
            navs[j] = starts.size
            enbw[j] = s.fs * col.s2 / col.s1**2
            pxx = np.mean(xk.real**2 + xk.imag**2)
            if kind == "psd":
                norm = 2.0 / (s.fs * col.s2) if scaling == "density" else 2.0 / col.s1**2
                values[j] = pxx * norm
                if relvar is not None:
                    relvar[j] = _relvar_compiled(col.cols, starts) if _use_numba() else lpsd_relvar(col.cols, starts)
                continue
            assert y is not None
            yk = _dft_segments(y, starts, col)
            pxy = np.mean(np.conjugate(xk) * yk)
            if kind == "cpsd":  # LTPDA's convention: <X conj(Y)>
                norm = 2.0 / (s.fs * col.s2) if scaling == "density" else 2.0 / col.s1**2
                values[j] = (np.conjugate(pxy) if convention == "ltpda" else pxy) * norm
            elif kind == "tfe":
                values[j] = pxy / pxx
            else:
                pyy = np.mean(yk.real**2 + yk.imag**2)
                # <= 1 by Cauchy-Schwarz (= 1 for K = 1); min() drops a rounding excess of an ulp
                # (version 2; version 1 kept its value as computed, and old files replay it)
                coh = (pxy.real**2 + pxy.imag**2) / (pxx * pyy)
                values[j] = coh if s.v1_starts else min(coh, 1.0)

    nw = _workers(nf)
    if nw == 1:
        run()
    else:
        with ThreadPoolExecutor(max_workers=nw) as pool:
            for fut in [pool.submit(run) for _ in range(nw)]:
                fut.result()
    return LogSpectrumResult(plan.f, values, plan.r, enbw, navs, plan.L, relvar)


# --------------------------------------------------------------------------- public API

_PARAMS = """
    fs : float
        Sampling frequency [Hz].
    window : str, default "kaiser"
        Window name (:func:`ltpda_py.dsp.windows.window_names`).
    psll : float, optional
        Kaiser side-lobe attenuation [dB]; default 200 for ``window="kaiser"``.
    olap : float, optional
        Overlap fraction in [0, 1); default: the window's recommended overlap.
    detrend_order : int, default 0
        Polynomial removed from each segment: -1 none, 0 mean, 1..9; every segment of the
        plan must be longer than ``detrend_order + 1`` samples.
    Kdes, Jdes, Lmin, bmin, grid, Kmin, fmin, fmax
        Frequency plan, see :func:`lpsd_frequencies`.
    v1_starts : bool, default False
        Segment starts of version 1 of the LPSD operations (to replay old files; see
        :func:`ltpda_py.dsp._lpsd_plan._segment_starts`).
"""


def lpsd(
    x: np.ndarray,
    fs: float,
    *,
    window: str = "kaiser",
    psll: float | None = None,
    olap: float | None = None,
    detrend_order: int = 0,
    scaling: Scaling = "density",
    Kdes: int = 100,
    Jdes: int = 1000,
    Lmin: int = 0,
    bmin: float = 1.0,
    grid: Grid = "ltpda",
    Kmin: int = 1,
    fmin: float | None = None,
    fmax: float | None = None,
    uncertainty: bool = True,
    v1_starts: bool = False,
) -> LogSpectrumResult:
    """Power spectral density on a logarithmic frequency axis (LPSD).

    Parameters
    ----------
    x : array_like
        Real, finite 1-D series.
    {params}
    scaling : {{"density", "spectrum"}}, default "density"
        :math:`2\\langle|X|^2\\rangle/(f_s S_2)` [x²/Hz] or
        :math:`2\\langle|X|^2\\rangle/S_1^2` [x²].
    uncertainty : bool, default True
        Compute ``relvar``; False leaves it None (version 1 of ``dsp.lpsd``).

    Returns
    -------
    LogSpectrumResult
        ``(f, values, r, enbw, navs, L)``.

    Raises
    ------
    ValueError
        Non-finite data, bad window, overlap, detrend order or plan parameters.
    """
    xa = check_data(x, "x")
    check_choice(scaling, "scaling", ("density", "spectrum"))
    s = _setup(xa.size, fs, window, psll, olap, detrend_order, Kdes, Jdes, Lmin, bmin, grid,
               Kmin, fmin, fmax, v1_starts)  # fmt: skip
    return _estimate(s, xa, None, "psd", scaling, uncertainty=uncertainty)


def lcpsd(
    x: np.ndarray,
    y: np.ndarray,
    fs: float,
    *,
    window: str = "kaiser",
    psll: float | None = None,
    olap: float | None = None,
    detrend_order: int = 0,
    scaling: Scaling = "density",
    Kdes: int = 100,
    Jdes: int = 1000,
    Lmin: int = 0,
    bmin: float = 1.0,
    grid: Grid = "ltpda",
    Kmin: int = 1,
    fmin: float | None = None,
    fmax: float | None = None,
    convention: Convention = "ltpda",
    v1_starts: bool = False,
) -> LogSpectrumResult:
    """Cross spectral density :math:`\\langle X \\bar Y\\rangle` on a log axis (LTPDA's convention).

    Convention as :func:`ltpda_py.dsp._welch.cpsd` and LTPDA's ``ltpda_dft`` C core: the
    complex conjugate of :func:`scipy.signal.csd`'s ``conj(X) Y``.

    Parameters
    ----------
    x, y : array_like
        Real, finite 1-D series of equal length.
    {params}
    scaling : {{"density", "spectrum"}}, default "density"
    convention : {{"ltpda", "scipy"}}, default "ltpda"
        :math:`\\langle X \\bar Y\\rangle`, or :math:`\\langle \\bar X Y\\rangle` as
        :func:`scipy.signal.csd` (version 1 of ``dsp.lcpsd``).

    Returns
    -------
    LogSpectrumResult
        ``values`` complex, [x][y]/Hz or [x][y].
    """
    xa, ya = check_pair(x, y)
    check_choice(scaling, "scaling", ("density", "spectrum"))
    check_choice(convention, "convention", ("ltpda", "scipy"))
    s = _setup(xa.size, fs, window, psll, olap, detrend_order, Kdes, Jdes, Lmin, bmin, grid,
               Kmin, fmin, fmax, v1_starts)  # fmt: skip
    return _estimate(s, xa, ya, "cpsd", scaling, convention=convention)


def ltfe(
    x: np.ndarray,
    y: np.ndarray,
    fs: float,
    *,
    window: str = "kaiser",
    psll: float | None = None,
    olap: float | None = None,
    detrend_order: int = 0,
    Kdes: int = 100,
    Jdes: int = 1000,
    Lmin: int = 0,
    bmin: float = 1.0,
    grid: Grid = "ltpda",
    Kmin: int = 1,
    fmin: float | None = None,
    fmax: float | None = None,
    v1_starts: bool = False,
) -> LogSpectrumResult:
    """Transfer function :math:`P_{{xy}}/P_{{xx}}` from ``x`` to ``y`` on a log axis.

    Parameters
    ----------
    x, y : array_like
        Input and output series, real, finite, of equal length.
    {params}
    Returns
    -------
    LogSpectrumResult
        ``values`` complex, [y]/[x].
    """
    xa, ya = check_pair(x, y)
    s = _setup(xa.size, fs, window, psll, olap, detrend_order, Kdes, Jdes, Lmin, bmin, grid,
               Kmin, fmin, fmax, v1_starts)  # fmt: skip
    return _estimate(s, xa, ya, "tfe")


def lcohere(
    x: np.ndarray,
    y: np.ndarray,
    fs: float,
    *,
    window: str = "kaiser",
    psll: float | None = None,
    olap: float | None = None,
    detrend_order: int = 0,
    Kdes: int = 100,
    Jdes: int = 1000,
    Lmin: int = 0,
    bmin: float = 1.0,
    grid: Grid = "ltpda",
    Kmin: int = 1,
    fmin: float | None = None,
    fmax: float | None = None,
    v1_starts: bool = False,
) -> LogSpectrumResult:
    """Magnitude-squared coherence :math:`|P_{{xy}}|^2/(P_{{xx}}P_{{yy}})` on a log axis.

    Parameters
    ----------
    x, y : array_like
        Real, finite 1-D series of equal length.
    {params}
    Returns
    -------
    LogSpectrumResult
        ``values`` real in [0, 1]; identically 1 where ``navs == 1``.
    """
    xa, ya = check_pair(x, y)
    s = _setup(xa.size, fs, window, psll, olap, detrend_order, Kdes, Jdes, Lmin, bmin, grid,
               Kmin, fmin, fmax, v1_starts)  # fmt: skip
    return _estimate(s, xa, ya, "coh")


for _fn in (lpsd, lcpsd, ltfe, lcohere):
    _fn.__doc__ = (_fn.__doc__ or "").format(params=_PARAMS.strip("\n").lstrip())
