"""Welch (WOSA) spectral estimators on plain numpy arrays.

The estimators split the data into segments of ``nfft`` samples that overlap by
``round(overlap * nfft)`` samples, detrend each segment with a polynomial of
order ``detrend_order``, multiply it by a window :math:`w`, and average the
modified periodograms. With :math:`X_k` the DFT of segment :math:`k`,

.. math::

    P_{xy}(f_i) = c_i \\, s \\, \\langle X_k(f_i) \\, \\overline{Y_k(f_i)} \\rangle_k ,
    \\qquad
    s = \\begin{cases} 1/(f_s S_2) & \\text{density [units²/Hz]} \\\\
                       1/S_1^2     & \\text{spectrum [units²]} \\end{cases}

with :math:`S_1 = \\sum w_j`, :math:`S_2 = \\sum w_j^2`, :math:`c_i = 2` for
:math:`0 < f_i < f_s/2` and 1 at DC and Nyquist (one-sided spectra). The
average :math:`\\langle\\cdot\\rangle_k` is the mean, or the median divided by the
median bias of Allen et al. (2012, FINDCHIRP, appendix B). The scalings are
those of :func:`scipy.signal.welch` / :func:`scipy.signal.csd`, to which these
functions agree to rounding error; the cross spectrum is LTPDA's
:math:`\\langle X \\bar Y\\rangle`, the complex conjugate of scipy's ``csd``.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np
import scipy.fft as sp_fft

from ._uncertainty import welch_relvar
from .windows import canonical_name, get_window, recommended_overlap

__all__ = ["SpectrumResult", "coherency", "cpsd", "mscohere", "psd", "tfe"]

Average = Literal["mean", "median"]
Scaling = Literal["density", "spectrum"]
Convention = Literal["ltpda", "scipy"]
WindowArg = str | np.ndarray


class SpectrumResult(NamedTuple):
    """Result of a Welch estimator.

    Attributes
    ----------
    f : numpy.ndarray
        Frequencies [Hz], ``k fs / nfft`` for ``k = 0 .. nfft//2``.
    values : numpy.ndarray
        The estimate (real for psd/mscohere, complex for cpsd/tfe); units
        [x]²/Hz (density) or [x]² (spectrum) for psd, [x][y]/Hz or [x][y] for
        cpsd, [y]/[x] for tfe, dimensionless for mscohere.
    enbw : float
        Equivalent noise bandwidth of the window, :math:`f_s S_2/S_1^2` [Hz].
    navs : int
        Number of averaged segments.
    relvar : numpy.ndarray or None
        Relative variance :math:`\\operatorname{Var}\\hat S/S^2` of a mean-averaged psd for
        Gaussian noise (:func:`ltpda_py.dsp._uncertainty.welch_relvar`); None otherwise.
    """

    f: np.ndarray
    values: np.ndarray
    enbw: float
    navs: int
    relvar: np.ndarray | None = None


# --------------------------------------------------------------------------- validation


def check_data(x: object, name: str) -> np.ndarray:
    """Return ``x`` as a finite 1-D float64 array, or raise ValueError naming ``name``."""
    arr = np.asarray(x)
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"{name} must be a real numeric array, got dtype {arr.dtype}")
    if arr.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {arr.shape}")
    if arr.size < 2:
        raise ValueError(f"{name} must have at least 2 samples, got {arr.size}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise ValueError(f"{name} contains {bad} non-finite value(s) (NaN or inf)")
    return arr


def check_pair(x: object, y: object) -> tuple[np.ndarray, np.ndarray]:
    """Validate two series of equal length for cross spectra."""
    xa = check_data(x, "x")
    ya = check_data(y, "y")
    if xa.size != ya.size:
        raise ValueError(f"y must have the same length as x ({xa.size}), got {ya.size}")
    return xa, ya


def check_fs(fs: float) -> float:
    """Return ``fs`` as a positive finite float [Hz], else raise ValueError."""
    try:
        val = float(fs)
    except (TypeError, ValueError):
        raise ValueError(f"fs must be a positive number [Hz], got {fs!r}") from None
    if not np.isfinite(val) or val <= 0:
        raise ValueError(f"fs must be a positive finite number [Hz], got {fs!r}")
    return val


#: Highest polynomial detrending order (LTPDA's ``order`` parameter accepts -1..9).
MAX_ORDER = 9


def check_order(order: int, name: str = "detrend_order") -> int:
    """Detrend order: -1 (none) or 0..9 (polynomial), as LTPDA."""
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or not -1 <= order <= MAX_ORDER:
        raise ValueError(f"{name} must be an int in -1..{MAX_ORDER} (-1 = no detrending), got {order!r}")
    return int(order)


def check_segment_order(order: int, length: int, what: str) -> None:
    """ValueError if segments of ``length`` samples cannot leave a residual after removing a
    polynomial of degree ``order``: with ``length <= order + 1`` the fit passes through every
    sample and the spectrum is rounding noise (about 1e-32 of the true level)."""
    if order >= 0 and length <= order + 1:
        raise ValueError(f"detrend_order: a polynomial of degree {order} fitted to segments of {what}={length} "
                         f"samples leaves no residual (the segments need more than {order + 1} samples); use "
                         "a longer segment or a lower detrend_order")


def check_choice(value: str, name: str, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value


# --------------------------------------------------------------------------- helpers


def _legendre_basis(n: int, order: int) -> np.ndarray:
    """Orthonormal basis (n, order+1) of polynomials of degree <= order on 0..n-1."""
    t = np.linspace(-1.0, 1.0, n) if n > 1 else np.zeros(1)
    vander = np.vander(t, order + 1, increasing=True)
    q, _ = np.linalg.qr(vander)
    return q


def detrend_segments(segs: np.ndarray, order: int) -> np.ndarray:
    """Remove a least-squares polynomial of ``order`` from each row of ``segs``.

    Returns a new array (the input, often a strided view, is not modified).
    Order 0 subtracts the mean exactly as :func:`scipy.signal.detrend` does;
    higher orders project out an orthonormal polynomial basis.
    """
    if order < 0:
        return np.array(segs, dtype=np.float64)
    if order == 0:
        return segs - segs.mean(axis=-1, keepdims=True)
    q = _legendre_basis(segs.shape[-1], order)
    return segs - (segs @ q) @ q.T


def _resolve_window(
    window: WindowArg, nfft: int, psll: float | None
) -> tuple[np.ndarray, float | None]:
    """Window samples and its recommended overlap (None for a user array)."""
    if isinstance(window, str):
        key = canonical_name(window)
        rov = recommended_overlap(key, psll)
        return get_window(key, nfft, psll=psll), rov
    if np.iscomplexobj(window):
        raise ValueError("window array must be real (its samples are weights), got complex values")
    w = np.asarray(window, dtype=np.float64)
    if w.ndim != 1 or w.size != nfft:
        raise ValueError(f"window array must be 1-D of length nfft={nfft}, got shape {w.shape}")
    if not np.all(np.isfinite(w)) or not np.any(w != 0):
        raise ValueError("window array must be finite and not all zero")
    if psll is not None:
        raise ValueError("psll is only used with window='kaiser'")
    return w, None


def _plan(
    n: int, nfft: int | None, window: WindowArg, overlap: float | None, psll: float | None
) -> tuple[int, int, np.ndarray]:
    if nfft is None:
        nfft = n
    if isinstance(nfft, bool) or not isinstance(nfft, int | np.integer):
        raise ValueError(f"nfft must be an int (segment length in samples), got {nfft!r}")
    nfft = int(nfft)
    if nfft < 2:
        raise ValueError(f"nfft must be >= 2, got {nfft}")
    if nfft > n:
        raise ValueError(f"nfft ({nfft}) is longer than the data ({n} samples)")
    win, rov = _resolve_window(window, nfft, psll)
    if overlap is None:
        overlap = 0.5 if rov is None else rov
    ov = float(overlap)
    if not np.isfinite(ov) or not 0.0 <= ov < 1.0:
        raise ValueError(f"overlap must be a fraction in [0, 1), got {overlap!r}")
    noverlap = min(int(np.floor(ov * nfft + 0.5)), nfft - 1)
    return nfft, noverlap, win


def _windowed_ffts(
    x: np.ndarray, win: np.ndarray, nfft: int, noverlap: int, order: int
) -> np.ndarray:
    """rfft of every detrended, windowed segment: shape (nseg, nfft//2 + 1)."""
    step = nfft - noverlap
    segs = np.lib.stride_tricks.sliding_window_view(x, nfft)[::step]
    if order == 0:
        buf = np.subtract(segs, segs.mean(axis=-1, keepdims=True))
    else:
        buf = detrend_segments(segs, order)
    buf *= win
    return sp_fft.rfft(buf, axis=-1)


def _median_bias(n: int) -> float:
    """Bias of the median of n exponential periodograms relative to their mean."""
    ii_2 = 2.0 * np.arange(1.0, (n - 1) // 2 + 1)
    return float(1.0 + np.sum(1.0 / (ii_2 + 1.0) - 1.0 / ii_2))


def _average(p: np.ndarray, average: str) -> np.ndarray:
    if p.shape[0] == 1:
        return p[0]
    if average == "mean":
        return p.mean(axis=0)
    bias = _median_bias(p.shape[0])
    if np.iscomplexobj(p):
        return (np.median(p.real, axis=0) + 1j * np.median(p.imag, axis=0)) / bias
    return np.median(p, axis=0) / bias


def _sumsq(w: np.ndarray) -> float:
    """Sum of squares by a single-threaded SIMD loop (a threaded BLAS ddot can stall)."""
    return float(np.einsum("j,j->", w, w))


def _scale_vector(nfft: int, win: np.ndarray, fs: float, scaling: str) -> np.ndarray:
    s = 1.0 / (fs * _sumsq(win)) if scaling == "density" else 1.0 / np.sum(win) ** 2
    c = np.full(nfft // 2 + 1, 2.0 * s)
    c[0] = s
    if nfft % 2 == 0:
        c[-1] = s
    return c


class _Setup(NamedTuple):
    fs: float
    nfft: int
    noverlap: int
    win: np.ndarray
    order: int
    average: str
    scaling: str


def _setup(
    n: int,
    fs: float,
    nfft: int | None,
    window: WindowArg,
    overlap: float | None,
    detrend_order: int,
    average: str,
    scaling: str,
    psll: float | None,
) -> _Setup:
    fs = check_fs(fs)
    order = check_order(detrend_order)
    check_choice(average, "average", ("mean", "median"))
    check_choice(scaling, "scaling", ("density", "spectrum"))
    nfft_, noverlap, win = _plan(n, nfft, window, overlap, psll)
    check_segment_order(order, nfft_, "nfft")
    return _Setup(fs, nfft_, noverlap, win, order, average, scaling)


def _result(s: _Setup, values: np.ndarray, navs: int) -> SpectrumResult:
    f = sp_fft.rfftfreq(s.nfft, 1.0 / s.fs)
    enbw = s.fs * _sumsq(s.win) / float(np.sum(s.win)) ** 2
    return SpectrumResult(f, values, enbw, navs)


# --------------------------------------------------------------------------- public API

_DOC_PARAMS = """
    fs : float
        Sampling frequency [Hz].
    nfft : int, optional
        Segment (and DFT) length in samples; default: the whole series.
    window : str or numpy.ndarray, default "bh92"
        Window name (see :func:`ltpda_py.dsp.windows.window_names`) or samples
        of length ``nfft``.
    overlap : float, optional
        Segment overlap as a fraction in [0, 1); default: the window's
        recommended overlap (0.5 for a window array). The overlap in samples is
        ``round(overlap * nfft)``.
    detrend_order : int, default 0
        Polynomial removed from each segment: -1 none, 0 mean, 1 linear, ..., 9; ``nfft``
        must exceed ``detrend_order + 1``.
    average : {"mean", "median"}, default "mean"
        How the segment periodograms are combined (median is bias-corrected).
    scaling : {"density", "spectrum"}, default "density"
        Spectral density [units²/Hz] or power spectrum [units²].
    psll : float, optional
        Side-lobe attenuation in dB for ``window="kaiser"``.
"""


def psd(
    x: np.ndarray,
    fs: float,
    nfft: int | None = None,
    *,
    window: WindowArg = "bh92",
    overlap: float | None = None,
    detrend_order: int = 0,
    average: Average = "mean",
    scaling: Scaling = "density",
    psll: float | None = None,
    uncertainty: bool = True,
) -> SpectrumResult:
    """One-sided power spectral density by Welch's method.

    Parameters
    ----------
    x : array_like
        Real, finite 1-D series.
    {params}
    uncertainty : bool, default True
        Compute ``relvar`` (mean average only). False: ``relvar`` is None, as version 1 of
        ``dsp.psd`` had no standard errors.

    Returns
    -------
    SpectrumResult
        ``(f, values, enbw, navs, relvar)``; ``values`` real, [x]²/Hz or [x]².

    Raises
    ------
    ValueError
        Non-finite data, ``nfft`` longer than the data, ``overlap`` outside
        [0, 1), an unknown window, scaling, average or detrend order.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.random.default_rng(0).normal(0, 1, 4096)
    >>> r = psd(x, 10.0, 256, window="hanning")
    >>> r.f.shape, r.navs
    ((129,), 31)
    """
    xa = check_data(x, "x")
    s = _setup(xa.size, fs, nfft, window, overlap, detrend_order, average, scaling, psll)
    spec = _windowed_ffts(xa, s.win, s.nfft, s.noverlap, s.order)
    p = spec.real**2
    p += spec.imag**2
    vals = _average(p, s.average) * _scale_vector(s.nfft, s.win, s.fs, s.scaling)
    relvar = welch_relvar(s.win, s.nfft, s.noverlap, p.shape[0]) if uncertainty and s.average == "mean" else None
    return _result(s, vals, p.shape[0])._replace(relvar=relvar)


def _cross(
    x: np.ndarray, y: np.ndarray, s: _Setup
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segment DFTs of x and y and their product ``conj(X) Y`` (the H1 numerator of tfe)."""
    xf = _windowed_ffts(x, s.win, s.nfft, s.noverlap, s.order)
    yf = _windowed_ffts(y, s.win, s.nfft, s.noverlap, s.order)
    return xf, yf, np.conjugate(xf) * yf


def cpsd(
    x: np.ndarray,
    y: np.ndarray,
    fs: float,
    nfft: int | None = None,
    *,
    window: WindowArg = "bh92",
    overlap: float | None = None,
    detrend_order: int = 0,
    average: Average = "mean",
    scaling: Scaling = "density",
    psll: float | None = None,
    convention: Convention = "ltpda",
) -> SpectrumResult:
    """One-sided cross spectral density :math:`P_{{xy}} = \\langle X \\bar Y \\rangle` (LTPDA's convention).

    LTPDA's ``ao/cpsd`` (m-code and C core) averages ``X conj(Y)``; this is the complex
    conjugate of :func:`scipy.signal.csd` (``conj(X) Y``). The transfer function
    :func:`tfe` is ``conj(P_xy) / P_xx`` in this convention.

    Parameters
    ----------
    x, y : array_like
        Real, finite 1-D series of equal length.
    {params}
    convention : {{"ltpda", "scipy"}}, default "ltpda"
        ``"ltpda"``: :math:`\\langle X \\bar Y\\rangle`; ``"scipy"``:
        :math:`\\langle \\bar X Y\\rangle` as :func:`scipy.signal.csd` (version 1 of
        ``dsp.cpsd``).

    Returns
    -------
    SpectrumResult
        ``values`` complex, [x][y]/Hz or [x][y].
    """
    xa, ya = check_pair(x, y)
    check_choice(convention, "convention", ("ltpda", "scipy"))
    s = _setup(xa.size, fs, nfft, window, overlap, detrend_order, average, scaling, psll)
    _, _, pyx = _cross(xa, ya, s)
    pxy = np.conjugate(pyx) if convention == "ltpda" else pyx  # X conj(Y), as LTPDA
    vals = _average(pxy, s.average) * _scale_vector(s.nfft, s.win, s.fs, s.scaling)
    return _result(s, vals, pxy.shape[0])


def tfe(
    x: np.ndarray,
    y: np.ndarray,
    fs: float,
    nfft: int | None = None,
    *,
    window: WindowArg = "bh92",
    overlap: float | None = None,
    detrend_order: int = 0,
    average: Average = "mean",
    psll: float | None = None,
) -> SpectrumResult:
    """Transfer-function estimate from ``x`` (input) to ``y`` (output).

    :math:`\\hat H(f) = P_{{xy}}(f) / P_{{xx}}(f)` (the H1 estimator), [y]/[x];
    the scaling cancels. Its relative standard error is approximately
    :math:`\\sqrt{{(1-\\gamma^2)/(2 K \\gamma^2)}}` for coherence :math:`\\gamma^2`
    and K independent averages (Bendat & Piersol).

    Parameters
    ----------
    x, y : array_like
        Input and output series, real, finite, of equal length.
    {params}
    Returns
    -------
    SpectrumResult
        ``values`` complex, dimensionless ratio [y]/[x].
    """
    xa, ya = check_pair(x, y)
    s = _setup(xa.size, fs, nfft, window, overlap, detrend_order, average, "density", psll)
    xf, _, pxy = _cross(xa, ya, s)
    pxx = xf.real**2 + xf.imag**2
    vals = _average(pxy, s.average) / _average(pxx, s.average)
    return _result(s, vals, pxy.shape[0])


def mscohere(
    x: np.ndarray,
    y: np.ndarray,
    fs: float,
    nfft: int | None = None,
    *,
    window: WindowArg = "bh92",
    overlap: float | None = None,
    detrend_order: int = 0,
    average: Average = "mean",
    psll: float | None = None,
) -> SpectrumResult:
    """Magnitude-squared coherence :math:`|P_{{xy}}|^2 / (P_{{xx}} P_{{yy}})`, in [0, 1].

    Parameters
    ----------
    x, y : array_like
        Real, finite 1-D series of equal length.
    {params}
    Returns
    -------
    SpectrumResult
        ``values`` real, dimensionless. With one segment the coherence is 1
        identically; use several averages.
    """
    xa, ya = check_pair(x, y)
    s = _setup(xa.size, fs, nfft, window, overlap, detrend_order, average, "density", psll)
    xf, yf, pxy = _cross(xa, ya, s)
    pxx = _average(xf.real**2 + xf.imag**2, s.average)
    pyy = _average(yf.real**2 + yf.imag**2, s.average)
    pxy_avg = _average(pxy, s.average)
    vals = (pxy_avg.real**2 + pxy_avg.imag**2) / pxx / pyy
    return _result(s, vals, pxy.shape[0])


def coherency(
    x: np.ndarray,
    y: np.ndarray,
    fs: float,
    nfft: int | None = None,
    *,
    window: WindowArg = "bh92",
    overlap: float | None = None,
    detrend_order: int = 0,
    average: Average = "mean",
    psll: float | None = None,
) -> SpectrumResult:
    """Complex coherence :math:`P_{{xy}} / \\sqrt{{P_{{xx}} P_{{yy}}}}`; its squared modulus is
    :func:`mscohere`.

    Parameters
    ----------
    x, y : array_like
        Real, finite 1-D series of equal length.
    {params}
    Returns
    -------
    SpectrumResult
        ``values`` complex, dimensionless, modulus in [0, 1].
    """
    xa, ya = check_pair(x, y)
    s = _setup(xa.size, fs, nfft, window, overlap, detrend_order, average, "density", psll)
    xf, yf, pxy = _cross(xa, ya, s)
    pxx = _average(xf.real**2 + xf.imag**2, s.average)
    pyy = _average(yf.real**2 + yf.imag**2, s.average)
    vals = _average(pxy, s.average) / np.sqrt(pxx * pyy)
    return _result(s, vals, pxy.shape[0])


for _fn in (psd, cpsd, tfe, mscohere, coherency):
    _params = _DOC_PARAMS
    if _fn in (tfe, mscohere, coherency):  # these take no scaling argument
        _params = _params.replace(
            _DOC_PARAMS[_DOC_PARAMS.index("    scaling") : _DOC_PARAMS.index("    psll")], ""
        )
    _fn.__doc__ = (_fn.__doc__ or "").format(params=_params.strip("\n").lstrip())

