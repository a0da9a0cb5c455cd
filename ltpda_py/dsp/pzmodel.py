"""Pole/zero models and the filters built from them (LTPDA ``pzmodel``, ``pzmodel/resp``,
``miir(pzmodel)``), impulse responses, FFT filtering and filter banks.

A pole or zero is given as LTPDA does: a real root by its frequency ``f`` [Hz]
(``s = -2π f``), a complex pair by ``[f, Q]`` (the roots of ``s² + (ω₀/Q) s + ω₀²``,
``ω₀ = 2π f``). Each factor is normalised to unit gain at DC, as in LTPDA:

.. math::

    H(s) = g \\,\\frac{\\prod_z (1 + s/\\omega_z)\\;\\prod_{z'} (1 + s/(\\omega_{z'} Q) + s^2/\\omega_{z'}^2)}
                    {\\prod_p (1 + s/\\omega_p)\\;\\prod_{p'} (1 + s/(\\omega_{p'} Q) + s^2/\\omega_{p'}^2)},

so ``gain`` is the DC gain. :func:`pzfilter` maps the model to an IIR filter by the
bilinear transform (:func:`scipy.signal.bilinear_zpk`), which is exact up to the frequency
warping :math:`f_a = (f_s/\\pi)\\tan(\\pi f/f_s)`: the digital response at ``f`` equals the
analogue one at ``f_a``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import signal

from ..core.ao import frozen
from ..core.errors import ShapeError
from ..core.normalize import name_arg, positive_float
from ..core.registry import operation
from ..core.series import FrequencySeries, TimeSeries
from ..core.units import DIMENSIONLESS
from ._args import hz_arg, real_values
from .filters import Filter, _check_pair, _finite_output, _make_filter, frequency_response

__all__ = ["pzresp", "pzfilter", "impresp", "fftfilt", "filterbank"]


def _roots_arg(argument: str):
    """A list of roots: ``f`` (real) or ``[f, Q]`` (complex pair), f > 0 Hz, Q > 0."""
    def check(value: Any) -> list[Any]:
        if value is None:
            return []
        if not isinstance(value, (list, tuple)):
            raise ShapeError(f"{argument}: expected a list of frequencies f or pairs [f, Q], got {value!r}")
        out: list[Any] = []
        for i, r in enumerate(value):
            if isinstance(r, (list, tuple)):
                if len(r) != 2:
                    raise ShapeError(f"{argument}[{i}]: expected [f, Q], got {r!r}")
                f, q = positive_float(f"{argument}[{i}] f")(r[0]), positive_float(f"{argument}[{i}] Q")(r[1])
                out.append([f, q])
            else:
                out.append(positive_float(f"{argument}[{i}]")(r))
        return out

    return check


def _analog_zpk(poles: list[Any], zeros: list[Any], gain: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Roots in s [rad/s] and the gain ``k`` of ``k Π(s - z) / Π(s - p)`` with DC gain ``gain``."""
    def roots(spec: list[Any]) -> tuple[list[complex], float]:
        rs: list[complex] = []
        scale = 1.0  # product of the normalisations so each factor is 1 at s = 0
        for r in spec:
            if isinstance(r, list):
                w0 = 2.0 * np.pi * r[0]
                rs.extend(np.roots([1.0, w0 / r[1], w0 * w0]).tolist())
                scale *= w0 * w0
            else:
                w0 = 2.0 * np.pi * r
                rs.append(-w0)
                scale *= w0
        return rs, scale

    p, sp = roots(poles)
    z, sz = roots(zeros)
    return np.asarray(z, dtype=complex), np.asarray(p, dtype=complex), gain * sp / sz


def _analog_response(poles: list[Any], zeros: list[Any], gain: float, f: np.ndarray) -> np.ndarray:
    s = 2j * np.pi * f
    h = np.full(f.shape, gain, dtype=complex)
    for spec, sign in ((zeros, 1), (poles, -1)):
        for r in spec:
            if isinstance(r, list):
                w0 = 2.0 * np.pi * r[0]
                term = 1.0 + s / (w0 * r[1]) + (s / w0) ** 2
            else:
                term = 1.0 + s / (2.0 * np.pi * r)
            h = h * term if sign > 0 else h / term
    return h


_PZ_NORM = {"poles": _roots_arg("poles"), "zeros": _roots_arg("zeros"), "gain": positive_float("gain")}


@operation("dsp.pzresp", 1, normalize={**_PZ_NORM, "f": hz_arg("f")})
def pzresp(f: Any, poles: list[Any] | None = None, zeros: list[Any] | None = None,
           gain: float = 1.0) -> FrequencySeries:
    """Complex response of an analogue pole/zero model (LTPDA ``pzmodel/resp``).

    Parameters
    ----------
    f : array_like
        Frequencies [Hz], finite, >= 0, increasing (an astropy Quantity is converted to Hz).
    poles, zeros : list
        Real roots ``f`` [Hz] and complex pairs ``[f, Q]`` (module docstring).
    gain : float
        DC gain (each factor is 1 at DC).

    Returns
    -------
    FrequencySeries
        Complex, dimensionless ``pzresp``.
    """
    freqs = real_values(f, "f", "frequencies in Hz", quantity_array=True).reshape(-1)
    if freqs.size < 1 or not np.all(np.isfinite(freqs)) or np.any(freqs < 0) or np.any(np.diff(freqs) <= 0):
        raise ShapeError("f: frequencies must be finite, >= 0 Hz and strictly increasing")
    h = _analog_response(poles, zeros, gain, freqs)
    return FrequencySeries._make(f=frozen(freqs.copy()), y=frozen(h), dy=None, units=DIMENSIONLESS, enbw=None,
                                 navs=None, fs=None, name="pzresp", description="")


@operation("dsp.pzfilter", 1, normalize={**_PZ_NORM, "fs": positive_float("fs"), "name": name_arg})
def pzfilter(poles: list[Any] | None = None, zeros: list[Any] | None = None, gain: float = 1.0, fs: float = 1.0,
             name: str = "") -> Filter:
    """IIR filter from a pole/zero model by the bilinear transform (LTPDA ``miir(pzmodel)``).

    Every root must lie below the Nyquist frequency ``fs/2``. Poles are in the left half
    plane by construction, so the filter is stable.

    Returns
    -------
    Filter
        Second-order sections; ``design`` records the model (``kind="pzmodel"``).
    """
    for label, spec in (("poles", poles), ("zeros", zeros)):
        for r in spec:
            fr = r[0] if isinstance(r, list) else r
            if fr >= fs / 2.0:
                raise ShapeError(f"{label}: {fr} Hz is not below the Nyquist frequency {fs / 2.0} Hz")
    def order(spec: list[Any]) -> int:
        return sum(2 if isinstance(r, list) else 1 for r in spec)

    if order(zeros) > order(poles):
        raise ShapeError(f"zeros: {order(zeros)} zeros but {order(poles)} poles (an improper model has no "
                         "digital filter)")
    z, p, k = _analog_zpk(poles, zeros, gain)
    zd, pd, kd = signal.bilinear_zpk(z, p, k, fs)
    sos = signal.zpk2sos(zd, pd, kd)
    design = {"kind": "pzmodel", "poles": poles, "zeros": zeros, "gain": gain}
    return _make_filter(sos, None, fs, design, name or "pzfilter")


@operation("dsp.impresp", 1, normalize={"n": lambda v: _nsamples(v)})
def impresp(flt: Filter, n: int = 1024) -> TimeSeries:
    """Impulse response: the filter's output for a unit sample at ``t = 0`` (LTPDA ``impresp``).

    Returns
    -------
    TimeSeries
        ``n`` samples at the filter's ``fs``, dimensionless (the filter maps [x] to [x]).
    """
    if not isinstance(flt, Filter):
        raise TypeError(f"flt: expected a Filter, got {type(flt).__name__}")
    x = np.zeros(n)
    x[0] = 1.0
    y = signal.lfilter(np.array(flt.b), [1.0], x) if flt.is_fir else signal.sosfilt(np.array(flt.sos), x)
    return TimeSeries._make(y=frozen(np.ascontiguousarray(y)), dy=None, fs=flt.fs, t0=0.0, units=DIMENSIONLESS,
                            epoch=None, name=f"impresp({flt.name})", description="")


def _nsamples(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= value <= 1 << 26:
        raise ShapeError(f"n: expected an int in 1..{1 << 26}, got {value!r}")
    return int(value)


def _npad(value: Any) -> Any:
    return None if value is None else _nsamples(value)


@operation("dsp.fftfilt", 1, normalize={"npad": _npad})
def fftfilt(ts: TimeSeries, flt: Filter, npad: int | None = None) -> TimeSeries:
    """Filter by multiplication in the frequency domain (LTPDA ``ao/fftfilt``).

    The series, zero-padded by ``npad`` samples (default its length), is transformed, multiplied
    by the filter's exact frequency response on the DFT grid, and transformed back. This is
    the causal, zero-initial-state filter output (:func:`~ltpda_py.dsp.filters.filter`)
    wherever the impulse response has decayed within ``npad`` samples (always for an FIR with
    ``npad >= numtaps - 1``); otherwise the tail wraps around.

    Returns
    -------
    TimeSeries
        ``fftfilt(<name>)``, same grid and units; ``dy`` dropped.
    """
    ts, flt = _check_pair(ts, flt)
    if ts.y.dtype.kind == "c":
        raise ShapeError(f"ts: series {ts.name!r} is complex; fftfilt takes real data")
    n = len(ts)
    m = n + (n if npad is None else npad)
    freqs = np.fft.rfftfreq(m, 1.0 / ts.fs)
    h = frequency_response(flt, freqs)
    y = np.fft.irfft(np.fft.rfft(np.asarray(ts.y, dtype=np.float64), m) * h, m)[:n]
    y = _finite_output(y, ts, flt)
    return ts._replace(y=frozen(np.ascontiguousarray(y)), dy=None, name=f"fftfilt({ts.name})")


@operation("dsp.filterbank", 1, normalize={"kind": lambda v: _kind(v)})
def filterbank(ts: TimeSeries, filters: list[Filter], kind: str = "parallel") -> TimeSeries:
    """Apply a bank of filters (LTPDA ``filterbank``): the sum of the outputs, or a cascade.

    Parameters
    ----------
    ts : TimeSeries
    filters : list of Filter
        All at the series' ``fs``.
    kind : {"parallel", "series"}
        ``parallel``: ``Σ_i filter(ts, f_i)`` (LTPDA's parallel bank); ``series``: the
        filters one after another.

    Returns
    -------
    TimeSeries
        ``filterbank(<name>)``; ``dy`` dropped.
    """
    if not isinstance(filters, (list, tuple)) or not filters:
        raise ShapeError("filters: expected a non-empty list of Filter objects")
    from .filters import filter as apply_filter

    for i, f in enumerate(filters):
        if not isinstance(f, Filter):
            raise TypeError(f"filters[{i}]: expected a Filter, got {type(f).__name__}")
        _check_pair(ts, f)
    if kind == "parallel":
        y = np.zeros(len(ts))
        for f in filters:
            y = y + apply_filter(ts, f).y
    else:
        cur = ts
        for f in filters:
            cur = apply_filter(cur, f)
        y = np.array(cur.y)
    return ts._replace(y=frozen(np.ascontiguousarray(y)), dy=None, name=f"filterbank({ts.name})")


def _kind(value: Any) -> str:
    if value not in ("parallel", "series"):
        raise ShapeError(f"kind: expected 'parallel' or 'series', got {value!r}")
    return value
