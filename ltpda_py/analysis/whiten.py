"""Whitening: fit a noise model to a spectrum and build the filter that whitens it
(LTPDA ``ao/whiten1D``).

1. :func:`whiten1D` estimates the PSD of the series (Welch, non-overlapping segments, so the
   segments are independent), and fits the noise model expression with
   :func:`~ltpda_py.analysis.fdfit.fdfit` (model weights, ``variance_factor`` of the window:
   the noise-model covariance is the one tested by the fdfit pulls). The first non-zero bin is
   left out: the removal of each segment's mean leaks into it through the window.
2. :func:`whitening_filter` turns the fitted model :math:`S(f)` into a minimum-phase FIR filter
   with :math:`|H(f)|^2 = (2/f_s) / S(f)` by the cepstral method: on a dense grid the log
   magnitude :math:`\\tfrac12 \\ln((2/f_s)/S)` is transformed to the real cepstrum, folded onto
   positive quefrencies (which makes the phase minimum, hence the filter causal with its energy
   at the start), exponentiated back and truncated to ``numtaps`` taps. ``S(0)`` is taken as
   ``S`` at the first grid frequency (``1/f`` models diverge at 0 Hz). The achieved flatness
   (largest :math:`|10\\log_{10}(|H|^2 S f_s/2)|` in dB on the grid) is kept in the filter's
   ``design``.
3. The whitened series is the filtered series without its first ``numtaps - 1`` samples
   (the start-up transient of the FIR filter). For data that follow the model it is white
   with unit variance per sample, in the unit of the input (its one-sided PSD is
   :math:`2/f_s`); ``tests/analysis/test_whiten.py`` checks the flat PSD.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy.signal.windows import tukey

from ..core.ao import frozen
from ..core.collection import make_collection
from ..core.errors import ShapeError
from ..core.estimate import ParameterEstimate
from ..core.normalize import name_arg, positive_float
from ..core.registry import operation
from ..core.series import TimeSeries
from ..dsp.filters import Filter, _make_filter
from ..dsp.filters import filter as apply_filter
from ..dsp.noise import psd_model
from ..dsp.spectral import psd as welch_psd
from ..dsp.windows import get_window
from . import _estimate
from .fdfit import fdfit, window_variance_factor
from .xfit import bounds_arg, fixed_arg, p0_arg, units_map_arg

__all__ = ["whiten1D", "whitening_filter", "minimum_phase_taps", "Whitener", "DiagonalWeights", "psd_on_grid"]


def _int_arg(argument: str, lo: int, hi: int):
    def check(value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
            raise ShapeError(f"{argument}: expected an int in {lo}..{hi}, got {value!r}")
        return int(value)

    return check


def minimum_phase_taps(log_mag: np.ndarray, numtaps: int) -> np.ndarray:
    """Minimum-phase FIR taps whose log magnitude on the rfft grid is ``log_mag``.

    Parameters
    ----------
    log_mag : ndarray (nfft/2 + 1,)
        :math:`\\ln|H|` at ``k fs / nfft``, ``k = 0..nfft/2`` (``nfft`` even, ≫ numtaps).
    numtaps : int
        Number of taps kept.
    """
    nfft = 2 * (log_mag.size - 1)
    cep = np.fft.irfft(log_mag, nfft)
    fold = np.zeros(nfft)
    fold[0] = cep[0]
    fold[1 : nfft // 2] = 2.0 * cep[1 : nfft // 2]
    fold[nfft // 2] = cep[nfft // 2]
    h = np.fft.irfft(np.exp(np.fft.rfft(fold)), nfft)
    return h[:numtaps].copy()


def psd_on_grid(psd: Any, f: np.ndarray, argument: str, what: str) -> np.ndarray:
    """One-sided PSD ``psd(f)`` on a frequency grid whose first point may be 0 Hz, refused unless
    finite and > 0 at every f > 0 (the value at 0 Hz is returned as computed, possibly inf).

    The one check of every whitening in this module (:func:`whitening_filter`, :class:`Whitener`).
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        s = np.asarray(psd(f), dtype=float)
    pos = f > 0
    if not np.all(np.isfinite(s[pos])) or np.any(s[pos] <= 0):
        raise ShapeError(f"{argument}: {what} must be positive (> 0) and finite at every frequency 0 < f <= "
                         f"{float(f[-1]):g} Hz; it cannot be whitened")
    return s


class Whitener:
    """Whitening of residuals by a one-sided noise PSD in the frequency domain (used by
    :func:`~ltpda_py.analysis.tdfit.tdfit` and :func:`~ltpda_py.analysis.force_coefficients`;
    see the tdfit module notes, step 2): the DFT counterpart of :func:`whitening_filter`.

    ``Whitener(n, fs, psd, taper, offsets)(r)`` maps an array ``(..., n)`` to ``(..., n - 1)``
    numbers (``n`` with ``offsets=False``) of unit variance under the noise; ``psd=None`` is the
    identity. ``taper`` is the Tukey fraction (0: none); ``offsets=True`` removes the
    window-weighted mean and drops the DC bin (an unknown constant per channel). A window that
    is zero everywhere (a record of 2 samples with a taper) is refused.
    """

    def __init__(self, n: int, fs: float, psd: Mapping[str, Any] | None, taper: float = 0.1,
                 offsets: bool = True) -> None:
        self.psd = psd
        self.n = n
        self.offsets = bool(offsets)
        if psd is None:
            return
        if isinstance(taper, bool) or not (isinstance(taper, (int, float)) and 0.0 <= taper < 1.0):
            raise ShapeError(f"taper: expected a Tukey taper fraction in [0, 1), got {taper!r}")
        f = np.fft.rfftfreq(n, 1.0 / fs)
        s = psd_on_grid(lambda x: psd_model(dict(psd), x), f, "noise", "the PSD model")
        if not self.offsets and not (np.isfinite(s[0]) and s[0] > 0):
            raise ShapeError("offsets=False: the noise PSD model must be finite and > 0 at 0 Hz "
                             "(fit the offsets, offsets=True, for a 1/f-type model)")
        self.window = tukey(n, taper) if taper > 0 else np.ones(n)
        if not np.any(self.window):
            raise ShapeError(f"taper: a Tukey window of fraction {taper!r} over {n} samples is zero everywhere; "
                             "the record is too short to whiten (use more samples or taper=0)")
        self.wsum = self.window.sum()
        var = n * fs * s * np.mean(self.window**2) / 4.0  # variance of Re X_k, Im X_k for 0 < k < n/2
        self.nyquist = n % 2 == 0
        edge = [0] + ([n // 2] if self.nyquist else [])
        var[edge] *= 2.0  # DC and Nyquist coefficients are real, with twice that variance
        start = 1 if self.offsets else 0
        self.re = 1.0 / np.sqrt(var[start:])
        stop = n // 2 if self.nyquist else n // 2 + 1
        self.im = 1.0 / np.sqrt(var[1:stop])
        self.start, self.stop = start, stop

    @property
    def size(self) -> int:
        """Number of whitened values per channel."""
        return self.n if self.psd is None or not self.offsets else self.n - 1

    def __call__(self, r: np.ndarray) -> np.ndarray:
        if self.psd is None:
            return r
        r = np.asarray(r, dtype=float)
        if self.offsets:
            r = r - (np.einsum("...k,k->...", r, self.window) / self.wsum)[..., None]
        x = np.fft.rfft(self.window * r, axis=-1)
        return np.concatenate([x.real[..., self.start:] * self.re, x.imag[..., 1:self.stop] * self.im], axis=-1)


class DiagonalWeights:
    """Weighting of residuals by their standard uncertainties: ``DiagonalWeights(inv)(r) = r * inv``
    with ``inv = 1/dy`` of shape ``(n,)`` (one channel) or ``(channels, n)`` (all of them): the
    whitening of independent errors of known standard deviations ``dy`` (used by
    :func:`~ltpda_py.analysis.tdfit.tdfit` for data that carry ``dy``)."""

    psd = "dy"

    def __init__(self, inv: np.ndarray) -> None:
        self.inv = np.asarray(inv, dtype=float)
        self.n = self.inv.shape[-1]

    @property
    def size(self) -> int:
        """Number of weighted values per channel."""
        return self.n

    def __call__(self, r: np.ndarray) -> np.ndarray:
        return np.asarray(r, dtype=float) * self.inv


@operation("analysis.whitening_filter", 1, public_path="lp.analysis.estimators.whitening_filter",
           normalize={"fs": positive_float("fs"), "numtaps": _int_arg("numtaps", 8, 1 << 16), "name": name_arg})
def whitening_filter(noise_model: ParameterEstimate, fs: float, numtaps: int = 257, name: str = "") -> Filter:
    """Minimum-phase FIR whitening filter of a fitted noise PSD (LTPDA: the filter of ``whiten1D``).

    Parameters
    ----------
    noise_model : ParameterEstimate
        A PSD model fitted by :func:`~ltpda_py.analysis.fdfit.fdfit` or :func:`whiten1D`
        (expression in ``f``, units [x]²/Hz).
    fs : float
        Sampling frequency of the data to whiten, in Hz.
    numtaps : int
        Filter length (8..65536).
    name : str
        Filter name (default ``whiten(<model name>)``).

    Returns
    -------
    Filter
        Dimensionless FIR filter with ``|H(f)|² = (2/fs) / S(f)``; ``design`` records the
        method, grid and achieved flatness in dB.
    """
    if not isinstance(noise_model, ParameterEstimate):
        raise TypeError(f"noise_model: expected a ParameterEstimate, got {type(noise_model).__name__}")
    g = _estimate.bound_model(noise_model)
    if noise_model.model.get("variable") != "f":
        raise ShapeError("noise_model: expected a PSD model in f (from fdfit or whiten1D)")
    nfft = max(16 * numtaps, 1 << 14)
    nfft += nfft % 2
    f = np.arange(nfft // 2 + 1) * fs / nfft
    grid = np.r_[f[1], f[1:]]
    s = psd_on_grid(lambda x: np.real(g(noise_model.values, x)), grid, "noise_model",
                    f"the PSD model {noise_model.model['expr']!r}")
    target = 2.0 / fs
    taps = minimum_phase_taps(0.5 * np.log(target / s), numtaps)
    h = np.fft.rfft(taps, nfft)
    flat = 10.0 * np.log10(np.abs(h[1:]) ** 2 * s[1:] / target)
    design = {"kind": "whiten", "method": "cepstral minimum phase", "numtaps": numtaps, "grid": nfft,
              "model": noise_model.model["expr"], "flatness_db": float(np.max(np.abs(flat)))}
    return _make_filter(None, taps, fs, design, name or f"whiten({noise_model.name})")


@operation("analysis.whiten1D", 1, public_path="lp.analysis.estimators.whiten1D", multi_output=True,
           normalize={"p0": p0_arg, "units": units_map_arg, "bounds": bounds_arg, "fixed": fixed_arg,
                      "navs": _int_arg("navs", 2, 1 << 20), "numtaps": _int_arg("numtaps", 8, 1 << 16),
                      "name": name_arg})
def whiten1D(ts: TimeSeries, model: str, p0: dict[str, float], units: dict[str, str] | None = None,
             bounds: dict[str, list[float | None]] | None = None, fixed: dict[str, float] | None = None,
             navs: int = 16, window: str = "hanning", numtaps: int = 257, name: str = ""):
    """Fit a noise model to the PSD of ``ts`` and whiten it (LTPDA ``ao/whiten1D``).

    Parameters
    ----------
    ts : TimeSeries
        Real, finite noise record in [x].
    model : str
        PSD model in ``f`` [Hz] in [x]²/Hz, e.g. ``"S0*(1 + (fc/f)**2)"``.
    p0, units, bounds, fixed
        As :func:`~ltpda_py.analysis.fdfit.fdfit`.
    navs : int
        Number of non-overlapping Welch segments of the PSD estimate.
    window : str
        Welch window (LTPDA name).
    numtaps : int
        Length of the whitening FIR filter.
    name : str
        Name of the returned collection (default ``whiten1D(<ts name>)``).

    Returns
    -------
    Collection
        ``noise_model`` (ParameterEstimate of the PSD fit), ``filter`` (the whitening
        :class:`~ltpda_py.dsp.filters.Filter`) and ``whitened`` (TimeSeries, unit variance per
        sample where the model holds; starts ``(numtaps - 1)/fs`` later than ``ts``).
    """
    if not isinstance(ts, TimeSeries):
        raise TypeError(f"ts: expected a TimeSeries, got {type(ts).__name__}")
    n = len(ts)
    nfft = n // navs
    if nfft < 16 or numtaps >= n:
        raise ShapeError(f"ts: {n} samples are too few for {navs} segments and a {numtaps}-tap filter")
    spec = welch_psd(ts, nfft=nfft, window=window, overlap=0.0)
    factor = window_variance_factor(get_window(window, nfft))
    est = fdfit(spec, model, p0, units=units, bounds=bounds, fixed=fixed, fmin=1.5 * ts.fs / nfft,
                variance_factor=factor, name="noise_model")
    flt = whitening_filter(est, ts.fs, numtaps, name="filter")
    out = apply_filter(ts, flt)
    cut = numtaps - 1
    white = out._replace(y=frozen(out.y[cut:].copy()), t0=ts.t0 + cut / ts.fs, name="whitened")
    return make_collection({"noise_model": est, "filter": flt, "whitened": white},
                           name=name or f"whiten1D({ts.name})")

