"""Waveform generators (LTPDA ``ao`` plist 'waveform'): each is a recorded history leaf.

Every generator samples ``t = t0 + k / fs`` for ``k = 0 .. n-1`` with ``n = fs * nsecs``
(which must be a whole number of samples) and returns a :class:`~ltpda_py.TimeSeries`.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import ShapeError
from ..core.normalize import finite_float, name_arg, positive_float, units_arg
from ..core.registry import operation
from ..core.series import TimeSeries
from ..core.units import parse_unit
from ._args import hz_arg, real_values

__all__ = ["square", "sine", "chirp", "step", "ramp", "sawtooth", "gaussian_pulse", "zeros", "ones", "impulse",
           "time_axis"]

_BASE_NORM = {"fs": positive_float("fs"), "nsecs": positive_float("nsecs"), "t0": finite_float("t0"),
              "units": units_arg, "name": name_arg}


def time_axis(fs: float, nsecs: float, t0: float) -> np.ndarray:
    """Sample times ``t0 + k / fs`` in s; ``fs * nsecs`` must be a whole number of samples."""
    n_float = fs * nsecs
    n = int(round(n_float))
    if n < 1 or abs(n - n_float) > 1e-9 * max(1.0, n_float):
        raise ShapeError(f"nsecs: fs * nsecs = {n_float!r} is not a whole number of samples >= 1")
    return t0 + np.arange(n) / fs


def _series(y: np.ndarray, fs: float, t0: float, units: str, name: str, description: str) -> TimeSeries:
    y = np.ascontiguousarray(y, dtype=np.float64)
    y.setflags(write=False)
    return TimeSeries._make(y=y, dy=None, fs=fs, t0=t0, units=parse_unit(units), epoch=None,
                            name=name, description=description)


def _eps(fs: float) -> float:
    """Time tolerance (s) for switching instants: 1e-6 of a sample, absorbs decimal rounding."""
    return 1e-6 / fs


def _window(t: np.ndarray, start: float, duration: float | None, eps: float) -> np.ndarray:
    if duration is not None and not duration > 0:
        raise ShapeError(f"duration: expected a positive duration in s or None, got {duration!r}")
    stop = np.inf if duration is None else start + duration
    return (t >= start - eps) & (t < stop - eps)


@operation("waveform.square", 1, normalize={**_BASE_NORM, "period": positive_float("period")})
def square(
    fs: float,
    nsecs: float,
    period: float,
    duty: float = 0.5,
    amplitude: float = 1.0,
    low: float = 0.0,
    units: str = "",
    start: float = 0.0,
    duration: float | None = None,
    delay: float = 0.0,
    t0: float = 0.0,
    name: str = "square",
    description: str = "",
) -> TimeSeries:
    """Square wave: ``amplitude`` for a fraction ``duty`` of each period, ``low`` otherwise.

    The heater pattern of the LPF thermal experiments: switched on at ``start + delay``, on for
    ``duty * period`` s, off for the rest of the period, repeated until ``start + duration``
    (then ``low`` for good; 0 before ``start``).

    Parameters
    ----------
    fs : float
        Sampling frequency in Hz.
    nsecs : float
        Length in s.
    period : float
        Period in s.
    duty : float
        Fraction of the period spent at ``amplitude``, in [0, 1].
    amplitude, low : float
        Levels in ``units`` when on and off (e.g. 0.01 W and 0 W).
    units : str
        Units of the levels.
    start : float
        Time in s at which the pattern starts (value 0 before).
    duration : float or None
        Length in s of the active pattern (None: to the end).
    delay : float
        Extra delay in s of the first on-phase after ``start`` (e.g. half a period for the
        second of two alternating heaters).
    t0 : float
        Time of the first sample in s.
    """
    if not 0.0 <= duty <= 1.0:
        raise ShapeError(f"duty: expected a fraction in [0, 1], got {duty!r}")
    t = time_axis(fs, nsecs, t0)
    eps = _eps(fs)
    active = _window(t, start, duration, eps)
    tau = t - start - delay
    phase = np.mod(tau + eps, period) - eps  # a phase within eps below a period boundary is 0
    on = (tau >= -eps) & (phase < duty * period - eps) & active
    y = np.where(on, float(amplitude), np.where(active, float(low), 0.0))
    return _series(y, fs, t0, units, name, description)


@operation("waveform.sine", 1, normalize={**_BASE_NORM, "f": hz_arg("f")})
def sine(
    fs: float,
    nsecs: float,
    f: float | list[float],
    amplitude: float | list[float] = 1.0,
    phase: float | list[float] = 0.0,
    units: str = "",
    start: float = 0.0,
    duration: float | None = None,
    t0: float = 0.0,
    name: str = "sine",
    description: str = "",
) -> TimeSeries:
    """Sum of sinusoids ``Σ A_i sin(2π f_i (t - start) + φ_i)`` (zero outside the active window).

    ``f`` (Hz), ``amplitude`` and ``phase`` (rad) may be scalars or equal-length lists; ``f``
    may be an astropy Quantity (converted to Hz).
    """
    fr, amp, ph = (np.atleast_1d(real_values(v, arg, what)) for v, arg, what in (
        (f, "f", "frequencies in Hz"), (amplitude, "amplitude", "amplitudes"),
        (phase, "phase", "phases in rad")))
    try:
        fr, amp, ph = np.broadcast_arrays(fr, amp, ph)
    except ValueError:
        raise ShapeError("f, amplitude, phase: expected scalars or lists of equal length") from None
    if np.any(fr < 0) or not np.all(np.isfinite(fr)):
        raise ShapeError("f: frequencies must be finite and >= 0 Hz")
    t = time_axis(fs, nsecs, t0)
    active = _window(t, start, duration, _eps(fs))
    y = np.zeros_like(t)
    for fi, ai, pi in zip(fr, amp, ph):
        y += ai * np.sin(2 * np.pi * fi * (t - start) + pi)
    return _series(np.where(active, y, 0.0), fs, t0, units, name, description)


@operation("waveform.chirp", 1, normalize=_BASE_NORM)
def chirp(fs: float, nsecs: float, f0: float, f1: float, t1: float | None = None, amplitude: float = 1.0,
          method: str = "linear", units: str = "", t0: float = 0.0, name: str = "chirp",
          description: str = "") -> TimeSeries:
    """Swept sine from ``f0`` to ``f1`` Hz at time ``t1`` s (default: the end), scipy's chirp."""
    from scipy.signal import chirp as _chirp

    if method not in ("linear", "quadratic", "logarithmic", "hyperbolic"):
        raise ShapeError(f"method: expected linear, quadratic, logarithmic or hyperbolic, got {method!r}")
    t = time_axis(fs, nsecs, t0)
    y = amplitude * _chirp(t - t0, f0, t1 if t1 is not None else nsecs, f1, method=method)
    return _series(y, fs, t0, units, name, description)


@operation("waveform.step", 1, normalize=_BASE_NORM)
def step(fs: float, nsecs: float, at: float = 0.0, amplitude: float = 1.0, units: str = "", t0: float = 0.0,
         name: str = "step", description: str = "") -> TimeSeries:
    """Step: 0 before ``at`` s, ``amplitude`` from ``at`` on."""
    t = time_axis(fs, nsecs, t0)
    return _series(np.where(t >= at - _eps(fs), float(amplitude), 0.0), fs, t0, units, name, description)


@operation("waveform.ramp", 1, normalize=_BASE_NORM)
def ramp(fs: float, nsecs: float, slope: float = 1.0, offset: float = 0.0, units: str = "", t0: float = 0.0,
         name: str = "ramp", description: str = "") -> TimeSeries:
    """Ramp ``offset + slope * t`` (slope in units per s)."""
    t = time_axis(fs, nsecs, t0)
    return _series(offset + slope * t, fs, t0, units, name, description)


@operation("waveform.sawtooth", 1, normalize={**_BASE_NORM, "period": positive_float("period")})
def sawtooth(fs: float, nsecs: float, period: float, amplitude: float = 1.0, width: float = 1.0, units: str = "",
             t0: float = 0.0, name: str = "sawtooth", description: str = "") -> TimeSeries:
    """Sawtooth/triangle of ``period`` s between ±amplitude (scipy's ``sawtooth``, ``width``)."""
    from scipy.signal import sawtooth as _saw

    if not 0.0 <= width <= 1.0:
        raise ShapeError(f"width: expected a fraction in [0, 1], got {width!r}")
    t = time_axis(fs, nsecs, t0)
    return _series(amplitude * _saw(2 * np.pi * t / period, width), fs, t0, units, name, description)


@operation("waveform.gaussian_pulse", 1, normalize=_BASE_NORM)
def gaussian_pulse(fs: float, nsecs: float, at: float, width: float, amplitude: float = 1.0,
                   units: str = "", t0: float = 0.0, name: str = "gaussian_pulse",
                   description: str = "") -> TimeSeries:
    """Gaussian pulse ``A exp(-(t - at)² / (2 width²))`` (width: standard deviation in s)."""
    if not width > 0:
        raise ShapeError(f"width: expected a positive width in s, got {width!r}")
    t = time_axis(fs, nsecs, t0)
    return _series(amplitude * np.exp(-0.5 * ((t - at) / width) ** 2), fs, t0, units, name, description)


@operation("waveform.zeros", 1, normalize=_BASE_NORM)
def zeros(fs: float, nsecs: float, units: str = "", t0: float = 0.0, name: str = "zeros",
          description: str = "") -> TimeSeries:
    """All-zero series."""
    t = time_axis(fs, nsecs, t0)
    return _series(np.zeros_like(t), fs, t0, units, name, description)


@operation("waveform.ones", 1, normalize=_BASE_NORM)
def ones(fs: float, nsecs: float, units: str = "", t0: float = 0.0, name: str = "ones",
         description: str = "") -> TimeSeries:
    """All-one series."""
    t = time_axis(fs, nsecs, t0)
    return _series(np.ones_like(t), fs, t0, units, name, description)


@operation("waveform.impulse", 1, normalize=_BASE_NORM)
def impulse(fs: float, nsecs: float, at: float = 0.0, amplitude: float = 1.0, units: str = "", t0: float = 0.0,
            name: str = "impulse", description: str = "") -> TimeSeries:
    """Unit-sample impulse: ``amplitude`` at the sample at time ``at`` s, 0 elsewhere.

    ``at`` must fall on a sample (``(at - t0) * fs`` a whole number, to 1e-6 of a sample).
    Filtering it gives the impulse response of a filter.
    """
    t = time_axis(fs, nsecs, t0)
    k_float = (at - t0) * fs
    k = round(k_float)
    if abs(k - k_float) > 1e-6 or not 0 <= k < t.size:
        raise ShapeError(f"at: {at!r} s is not the time of a sample of [{t0}, {t0 + t.size / fs}) s at {fs} Hz")
    y = np.zeros_like(t)
    y[k] = amplitude
    return _series(y, fs, t0, units, name, description)
