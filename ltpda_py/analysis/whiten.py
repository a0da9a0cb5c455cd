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

from typing import Any

import numpy as np

from ..core.ao import frozen
from ..core.collection import make_collection
from ..core.errors import ShapeError
from ..core.estimate import ParameterEstimate
from ..core.normalize import name_arg, positive_float
from ..core.registry import operation
from ..core.series import TimeSeries
from ..dsp.filters import Filter, _make_filter
from ..dsp.filters import filter as apply_filter
from ..dsp.spectral import psd as welch_psd
from ..dsp.windows import get_window
from . import _estimate
from .fdfit import fdfit, window_variance_factor
from .xfit import bounds_arg, fixed_arg, p0_arg, units_map_arg

__all__ = ["whiten1D", "whitening_filter", "minimum_phase_taps"]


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
    with np.errstate(all="ignore"):
        s = np.real(g(noise_model.values, np.r_[f[1], f[1:]]))
    if not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise ShapeError(f"noise_model: the PSD model {noise_model.model['expr']!r} is not positive and finite on "
                         f"(0, fs/2] = (0, {fs / 2}] Hz; it cannot be whitened")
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

