"""Discrete Fourier transforms of series with physical units (LTPDA ``ao/fft``, ``ao/ifft``).

:func:`fft` approximates the continuous Fourier transform
:math:`X(f) = \\int x(t) e^{-2\\pi i f t} dt` by :math:`X_k = \\Delta t \\sum_n x_n
e^{-2\\pi i k n/N}`, so its units are [x]·s = [x]/Hz, Parseval's theorem reads
:math:`\\sum |x_n|^2 \\Delta t = \\sum_k |X_k|^2 \\Delta f` (two-sided), and
:func:`ifft` (:math:`x_n = \\Delta f \\sum_k X_k e^{2\\pi i k n/N}`, units [X]·Hz) inverts it
exactly. The phase is referred to the first sample (``t0`` is not folded in).

LTPDA's ``ao/fft`` returns the plain sum :math:`\\sum_n x_n e^{-2\\pi i k n/N}` in the units of
the data; multiply by ``fs`` to get it from :func:`fft`. This is a deliberate departure
(docs/ltpda-users.md): with the ``Δt`` factor the spectrum of a series sampled at any rate has
the same values and the units are right.

``kind="one"`` (default) keeps the non-negative frequencies of real data (``rfft``);
``kind="plain"`` keeps all ``N`` bins at ``f = k fs / N``, ``k = 0..N-1`` (any data).
"""

from __future__ import annotations

import astropy.units as u
import numpy as np
import scipy.fft as sp_fft

from ..core.ao import frozen
from ..core.errors import ShapeError
from ..core.normalize import choice as _choice
from ..core.registry import operation
from ..core.series import FrequencySeries, TimeSeries
from ..core.units import unit_div, unit_mul

__all__ = ["fft", "ifft"]


@operation("dsp.fft", 1, normalize={"kind": _choice("kind", ("one", "plain"))})
def fft(ts: TimeSeries, kind: str = "one") -> FrequencySeries:
    """Fourier transform of a time series, ``X_k = Δt Σ x_n exp(-2πi k n / N)`` (LTPDA ``ao/fft``).

    Parameters
    ----------
    ts : TimeSeries
        Finite series in [x] (real for ``kind="one"``).
    kind : {"one", "plain"}
        Non-negative frequencies of real data (``N//2 + 1`` bins), or all ``N`` bins.

    Returns
    -------
    FrequencySeries
        Complex ``fft(<name>)`` in [x]/Hz at ``f = k fs / N``, with ``fs``; ``dy`` dropped.
    """
    if not isinstance(ts, TimeSeries):
        raise TypeError(f"ts: expected a TimeSeries, got {type(ts).__name__}")
    n = len(ts)
    if n < 2:
        raise ShapeError(f"ts: series {ts.name!r} needs at least 2 samples for an fft, got {n}")
    if not np.all(np.isfinite(ts.y)):
        raise ShapeError(f"ts: series {ts.name!r} contains NaN or inf")
    dt = 1.0 / ts.fs
    if kind == "one":
        if ts.y.dtype.kind == "c":
            raise ShapeError(f"ts: series {ts.name!r} is complex; use kind='plain' for all N bins")
        y = sp_fft.rfft(np.asarray(ts.y, dtype=np.float64)) * dt
        f = sp_fft.rfftfreq(n, dt)
    else:
        y = sp_fft.fft(np.asarray(ts.y)) * dt
        f = np.arange(n) * (ts.fs / n)
    return FrequencySeries._make(f=frozen(np.ascontiguousarray(f)), y=frozen(np.ascontiguousarray(y)), dy=None,
                                 units=unit_mul(ts.units, u.s), enbw=None, navs=None, fs=float(ts.fs),
                                 name=f"fft({ts.name})", description="")


@operation("dsp.ifft", 1)
def ifft(fs_series: FrequencySeries) -> TimeSeries:
    """Inverse of :func:`fft`: ``x_n = Δf Σ X_k exp(2πi k n / N)`` (LTPDA ``ao/ifft``).

    Parameters
    ----------
    fs_series : FrequencySeries
        A spectrum on the DFT grid ``f = k fs / N`` from ``f = 0``, with ``fs``: the
        non-negative half (``N//2 + 1`` bins; the result is real) or all ``N`` bins.

    Returns
    -------
    TimeSeries
        ``ifft(<name>)`` in [X]·Hz at the spectrum's ``fs``, ``t0 = 0``.
    """
    if not isinstance(fs_series, FrequencySeries):
        raise TypeError(f"fs_series: expected a FrequencySeries, got {type(fs_series).__name__}")
    fs = fs_series.fs
    f = fs_series.f
    if fs is None or f.size < 2 or f[0] != 0.0:
        raise ShapeError(f"fs_series: {fs_series.name!r} is not a DFT spectrum (it needs fs and a grid "
                         "f = k fs / N starting at 0, as fft makes)")
    df = f[1] - f[0]
    n = int(round(fs / df))
    if not np.allclose(f, np.arange(f.size) * (fs / n), rtol=1e-9, atol=1e-12 * fs):
        raise ShapeError(f"fs_series: the frequencies of {fs_series.name!r} are not the grid k fs / N")
    if not np.all(np.isfinite(fs_series.y)):
        raise ShapeError(f"fs_series: {fs_series.name!r} contains NaN or inf")
    if f.size == n:
        y = sp_fft.ifft(np.asarray(fs_series.y)) * (fs)
    elif f.size == n // 2 + 1:
        y = sp_fft.irfft(np.asarray(fs_series.y, dtype=np.complex128), n) * fs
    else:
        raise ShapeError(f"fs_series: {f.size} bins are neither N = {n} nor N/2 + 1 of a {n}-point DFT")
    return TimeSeries._make(y=frozen(np.ascontiguousarray(y)), dy=None, fs=float(fs), t0=0.0,
                            units=unit_div(fs_series.units, u.s), epoch=None, name=f"ifft({fs_series.name})",
                            description="")
