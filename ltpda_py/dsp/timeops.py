"""Time-domain operations on time series.

:func:`detrend` (polynomial of order -1..9, as LTPDA), :func:`resample` (rational factor, anti-alias FIR),
:func:`interpolate` (onto a new grid), :func:`window`, :func:`differentiate` / :func:`diff`,
:func:`integrate`, :func:`delay` (integer and fractional), :func:`timeshift`, and the
statistics :func:`mean`, :func:`std`, :func:`rms` (returning :class:`~ltpda_py.Constant`).

Uncertainties: ``dy`` is kept where the operation maps each sample to one sample
(:func:`window` scales it, :func:`timeshift` and integer :func:`delay` move it, :func:`detrend`
keeps it); the operations that mix samples (resample, interpolate, differentiate, integrate,
fractional delay) drop it rather than propagate it approximately.

Data must be finite: NaN or inf raise :class:`~ltpda_py.ShapeError`.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import astropy.units as u
import numpy as np

from ..core.ao import frozen
from ..core.constant import Constant
from ..core.errors import ShapeError
from ..core.normalize import choice as _choice
from ..core.normalize import finite_float, positive_float
from ..core.registry import operation
from ..core.series import TimeSeries, XYData
from ..core.units import unit_div, unit_mul, unit_pow
from ._args import in_unit, real_values
from ._axes import check_epochs
from ._spectral_args import _bool
from .windows import canonical_name, get_window

__all__ = ["detrend", "resample", "interpolate", "interpolate_v1", "window", "differentiate", "diff", "integrate",
           "delay", "timeshift", "mean", "std", "rms"]

_S = u.s


def _series(ts: Any, argument: str = "ts", *, real: bool = False) -> TimeSeries:
    if not isinstance(ts, TimeSeries):
        raise TypeError(f"{argument}: expected a TimeSeries, got {type(ts).__name__}")
    if len(ts) == 0:
        raise ShapeError(f"{argument}: series {ts.name!r} is empty (0 samples)")
    if not np.all(np.isfinite(ts.y)):
        bad = int(np.count_nonzero(~np.isfinite(ts.y)))
        raise ShapeError(f"{argument}: series {ts.name!r} contains {bad} non-finite value(s) (NaN or inf)")
    if real and ts.y.dtype.kind == "c":
        raise ShapeError(f"{argument}: series {ts.name!r} is complex; this operation needs real data")
    return ts


def _int_arg(argument: str, lo: int, hi: int | None = None):
    def check(value: Any) -> int:
        if (isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo
                or (hi is not None and value > hi)):
            rng = f"in {lo}..{hi}" if hi is not None else f">= {lo}"
            raise ShapeError(f"{argument}: expected an int {rng}, got {value!r}")
        return int(value)

    return check


def _fresh(y: np.ndarray) -> np.ndarray:
    return frozen(np.ascontiguousarray(y))


def _legendre(n: int, order: int) -> np.ndarray:
    t = np.linspace(-1.0, 1.0, n) if n > 1 else np.zeros(1)
    q, _ = np.linalg.qr(np.vander(t, order + 1, increasing=True))
    return q


# ----------------------------------------------------------------------------- detrend
@operation("dsp.detrend", 1, normalize={"order": _int_arg("order", -1, 9)})
def detrend(ts: TimeSeries, order: int = 1) -> TimeSeries:
    """Remove the least-squares polynomial of degree ``order`` over the series (LTPDA ``ao/detrend``).

    Parameters
    ----------
    ts : TimeSeries
        Finite series (real or complex).
    order : int
        Polynomial degree -1..9, as LTPDA: -1 removes nothing, 0 the mean, 1 a line, ...
        The series needs more than ``order + 1`` samples (a polynomial through every sample
        would leave nothing but rounding errors).

    Returns
    -------
    TimeSeries
        ``detrend(<name>)``, same grid, units and ``dy``.
    """
    ts = _series(ts)
    n = len(ts)
    if order >= 0 and n <= order + 1:  # a polynomial through every sample leaves only rounding errors
        raise ShapeError(f"order: a polynomial of degree {order} needs more than {order + 1} samples to leave "
                         f"a residual, got {n}")
    if order < 0:
        y = np.array(ts.y)
    elif order == 0:
        y = ts.y - ts.y.mean()
    else:
        q = _legendre(n, order)
        y = ts.y - q @ (q.T @ ts.y)
    return ts._replace(y=_fresh(y), name=f"detrend({ts.name})")


# ----------------------------------------------------------------------------- resample
@operation("dsp.resample", 1, normalize={"fs_new": positive_float("fs_new"), "beta": positive_float("beta"),
                                         "max_denominator": _int_arg("max_denominator", 1),
                                         "padtype": _choice("padtype", ("constant", "line", "mean", "median",
                                                                        "maximum", "minimum"))})
def resample(ts: TimeSeries, fs_new: float, beta: float = 5.0, padtype: str = "constant",
             max_denominator: int = 1000) -> TimeSeries:
    """Resample to ``fs_new`` by the rational factor ``up / down`` with anti-alias filtering.

    Polyphase FIR resampling (:func:`scipy.signal.resample_poly`): the series is upsampled by
    ``up``, low-pass filtered by a Kaiser-windowed (``beta``) FIR with cut-off at the lower of
    the two Nyquist frequencies, and downsampled by ``down``. Covers up-, down- and rational
    resampling.

    Parameters
    ----------
    ts : TimeSeries
        Finite series.
    fs_new : float
        New sampling frequency in Hz; ``fs_new / fs`` must equal ``up / down`` with
        ``down <= max_denominator`` (to 1e-9 relative).
    beta : float
        Kaiser window parameter of the anti-alias filter (scipy's default 5).
    padtype : str
        How the filter sees beyond the ends (scipy's ``padtype``): "constant" (zeros, as
        MATLAB's ``resample``), "line", "mean", "median", "maximum", "minimum".
    max_denominator : int
        Largest ``down`` accepted.

    Returns
    -------
    TimeSeries
        ``resample(<name>)`` with ``ceil(n up / down)`` samples from the same ``t0``;
        ``dy`` dropped.
    """
    from scipy.signal import resample_poly

    ts = _series(ts)
    ratio = (Fraction(fs_new) / Fraction(ts.fs)).limit_denominator(max_denominator)
    if ratio <= 0 or abs(float(ratio) * ts.fs - fs_new) > 1e-9 * fs_new:
        raise ShapeError(f"fs_new: {fs_new} Hz / {ts.fs} Hz is not a ratio up/down with down <= "
                         f"{max_denominator}")
    up, down = ratio.numerator, ratio.denominator
    if up == down:
        y = np.array(ts.y)
    else:
        y = resample_poly(ts.y, up, down, window=("kaiser", beta), padtype=padtype)
    return ts._replace(y=_fresh(y), dy=None, fs=float(fs_new), name=f"resample({ts.name})")


# ----------------------------------------------------------------------------- interpolate
_METHODS = ("linear", "nearest", "cubic", "pchip")


def _interp(x: np.ndarray, y: np.ndarray, xn: np.ndarray, method: str) -> np.ndarray:
    if y.dtype.kind == "c":
        return _interp(x, y.real, xn, method) + 1j * _interp(x, y.imag, xn, method)
    if method == "linear":
        return np.interp(xn, x, y)
    if method == "nearest":
        idx = np.clip(np.rint((xn - x[0]) / (x[1] - x[0])).astype(np.int64), 0, x.size - 1)
        return y[idx]
    from scipy.interpolate import CubicSpline, PchipInterpolator

    if x.size < 4 and method == "cubic":
        raise ShapeError("method: cubic interpolation needs at least 4 samples")
    fn = CubicSpline(x, y) if method == "cubic" else PchipInterpolator(x, y)
    return fn(xn)


_INTERP_NORM_V1 = {"fs_new": lambda v: None if v is None else positive_float("fs_new")(v),
                   "method": _choice("method", _METHODS)}
_INTERP_NORM = {**_INTERP_NORM_V1, "t": lambda v: in_unit(v, _S, "t")}


@operation("dsp.interpolate", 2, normalize=_INTERP_NORM)
def interpolate(ts: TimeSeries, fs_new: float | None = None, t: Any = None, method: str = "linear") -> Any:
    """Interpolate onto a new time grid (no extrapolation).

    Parameters
    ----------
    ts : TimeSeries
        Finite series (at least 2 samples).
    fs_new : float, optional
        New sampling frequency in Hz: the grid ``t0 + k / fs_new`` up to the last sample time.
    t : array_like or TimeSeries, optional
        New sample times in s (strictly increasing, within the series; an astropy Quantity is
        converted to s), or a TimeSeries whose grid to use. Give exactly one of ``fs_new`` and
        ``t``.
    method : {"linear", "nearest", "cubic", "pchip"}
        Linear, nearest sample, not-a-knot cubic spline, or shape-preserving cubic (PCHIP).

    Returns
    -------
    TimeSeries or XYData
        A TimeSeries for ``fs_new`` or a TimeSeries ``t`` (its fs and t0, and the epoch of
        ``ts``, or of ``t`` when ``ts`` has none, as arithmetic takes a partner's epoch); an
        XYData (x in s) for an array of times. Name ``interpolate(<name>)``; ``dy`` dropped.
    """
    return _interpolate(ts, fs_new, t, method, 2)


@operation("dsp.interpolate", 1, normalize=_INTERP_NORM_V1, public_path="lp.dsp.timeops.interpolate_v1")
def interpolate_v1(ts: TimeSeries, fs_new: float | None = None, t: Any = None, method: str = "linear") -> Any:
    """Version 1 of :func:`interpolate`, kept so that files holding it replay: onto a
    TimeSeries grid ``t`` the result kept the epoch of ``ts`` only (None when ``ts`` had none,
    even if ``t`` had one). Use :func:`interpolate`."""
    return _interpolate(ts, fs_new, t, method, 1)


def _interpolate(ts: Any, fs_new: float | None, t: Any, method: str, version: int) -> Any:
    ts = _series(ts)
    if (fs_new is None) == (t is None):
        raise ShapeError("interpolate: give exactly one of fs_new and t")
    n = len(ts)
    if n < 2:
        raise ShapeError(f"ts: interpolation needs at least 2 samples, got {n}")
    x = ts.t
    first, last = float(x[0]), float(x[-1])
    tol = 1e-9 / ts.fs
    name = f"interpolate({ts.name})"
    if fs_new is not None:
        m = int(np.floor((last - first) * fs_new + 1e-9)) + 1
        xn = first + np.arange(m) / fs_new
        xn[-1] = min(xn[-1], last)
        return ts._replace(y=_fresh(_interp(x, ts.y, xn, method)), dy=None, fs=fs_new, t0=first, name=name)
    if isinstance(t, TimeSeries):
        check_epochs([ts, t], "interpolate")  # t's times count from its epoch
        xn = t.t
    else:
        xn = real_values(t, "t", "an array of times in s or a TimeSeries", quantity_array=True)
        if xn.ndim != 1 or xn.size < 1 or not np.all(np.isfinite(xn)):
            raise ShapeError("t: expected a non-empty 1-D array of finite times in s")
        if xn.size > 1 and not np.all(np.diff(xn) > 0):
            raise ShapeError("t: times must be strictly increasing")
    if xn[0] < first - tol or xn[-1] > last + tol:
        raise ShapeError(f"t: [{xn[0]}, {xn[-1]}] s reaches outside the samples [{first}, {last}] s of "
                         f"{ts.name!r} (no extrapolation)")
    yn = _interp(x, ts.y, np.clip(xn, first, last), method)
    if isinstance(t, TimeSeries):
        epoch = ts.epoch if (version == 1 or ts.epoch is not None) else t.epoch
        return ts._replace(y=_fresh(yn), dy=None, fs=t.fs, t0=t.t0, epoch=epoch, name=name)
    return XYData._make(x=_fresh(xn.copy()), y=_fresh(yn), dy=None, xunits=_S, units=ts.units, name=name,
                        description="")


# ----------------------------------------------------------------------------- window
@operation("dsp.window", 1, normalize={"win": lambda v: _window_name(v), "psll": lambda v: v if v is None
                                       else positive_float("psll")(v), "sym": _bool("sym")})
def window(ts: TimeSeries, win: str = "hanning", psll: float | None = None, sym: bool = True) -> TimeSeries:
    """Multiply the series by an LTPDA window (taper); ``dy`` is scaled alike.

    Parameters
    ----------
    ts : TimeSeries
    win : str
        Window name (see :func:`ltpda_py.dsp.windows.window_names`).
    psll : float, optional
        Kaiser side-lobe level in dB (required for "kaiser").
    sym : bool
        Symmetric window (default, for tapering) or periodic (DFT-even); True or False only.
    """
    ts = _series(ts)
    try:
        w = get_window(win, len(ts), psll=psll, sym=bool(sym))
    except ValueError as exc:
        raise ShapeError(f"window: {exc}") from None
    dy = None if ts.dy is None else _fresh(ts.dy * w)
    return ts._replace(y=_fresh(ts.y * w), dy=dy, name=f"window({ts.name})")


def _window_name(value: Any) -> str:
    if not isinstance(value, str):
        raise ShapeError(f"win: expected a window name, got {value!r}")
    try:
        return canonical_name(value)
    except ValueError as exc:
        raise ShapeError(f"win: {exc}") from None


# ----------------------------------------------------------------------------- derivatives
@operation("dsp.differentiate", 1, normalize={"order": _int_arg("order", 1, 4),
                                              "method": _choice("method", ("central", "forward"))})
def differentiate(ts: TimeSeries, order: int = 1, method: str = "central") -> TimeSeries:
    """Numerical derivative of order ``order`` (units × s^-order).

    Parameters
    ----------
    ts : TimeSeries
    order : int
        1-4; higher orders apply the first-order stencil repeatedly.
    method : {"central", "forward"}
        "central": second-order accurate central differences with second-order one-sided
        stencils at the ends (:func:`numpy.gradient`, ``edge_order=2``), same grid.
        "forward": ``(y[k+1] - y[k]) fs`` at the mid-points ``t0 + (k + 1/2) / fs`` (one sample
        fewer and half a sample later per order; exact for the difference quotient).

    Returns
    -------
    TimeSeries
        ``diff(<name>)``; ``dy`` dropped.
    """
    ts = _series(ts)
    y = ts.y
    t0 = ts.t0
    need = 3 if method == "central" else 2
    if len(ts) < need + order - 1:
        raise ShapeError(f"ts: a derivative of order {order} ({method}) needs at least {need + order - 1} samples")
    for _ in range(order):
        if method == "central":
            y = np.gradient(y, 1.0 / ts.fs, edge_order=2)
        else:
            y = np.diff(y) * ts.fs
            t0 = t0 + 0.5 / ts.fs
    units = unit_div(ts.units, unit_pow(_S, order))
    return ts._replace(y=_fresh(y), dy=None, t0=t0, units=units, name=f"diff({ts.name})")


diff = differentiate


@operation("dsp.integrate", 1, normalize={"method": _choice("method", ("trapezoid", "rectangle")),
                                          "initial": finite_float("initial")})
def integrate(ts: TimeSeries, method: str = "trapezoid", initial: float = 0.0) -> TimeSeries:
    """Cumulative integral over time (units × s), starting from ``initial`` at the first sample.

    Parameters
    ----------
    ts : TimeSeries
    method : {"trapezoid", "rectangle"}
        ``I[k] = initial + Σ_{j<k} (y[j] + y[j+1]) / (2 fs)`` or ``initial + Σ_{j<k} y[j] / fs``.
    initial : float
        Value of the integral at the first sample, in units × s.

    Returns
    -------
    TimeSeries
        ``integrate(<name>)``, same grid; ``dy`` dropped.
    """
    ts = _series(ts)
    y = ts.y
    out = np.empty_like(y)
    out[0] = 0.0
    if method == "trapezoid":
        np.cumsum((y[1:] + y[:-1]) * (0.5 / ts.fs), out=out[1:])
    else:
        np.cumsum(y[:-1] / ts.fs, out=out[1:])
    if initial:
        out += initial
    return ts._replace(y=_fresh(out), dy=None, units=unit_mul(ts.units, _S), name=f"integrate({ts.name})")


# ----------------------------------------------------------------------------- delays
def _shift(y: np.ndarray, k: int) -> np.ndarray:
    """``y`` delayed by ``k`` whole samples (negative: advanced), zeros shifted in."""
    out = np.zeros_like(y)
    n = y.size
    if k >= 0:
        if k < n:
            out[k:] = y[: n - k]
    elif -k < n:
        out[: n + k] = y[-k:]
    return out


def _lagrange_taps(frac_delay: float, order: int) -> np.ndarray:
    """Lagrange fractional-delay FIR of ``order`` (order + 1 taps) for a delay of ``frac_delay`` samples."""
    j = np.arange(order + 1)
    h = np.ones(order + 1)
    for k in range(order + 1):
        mask = j != k
        h[mask] *= (frac_delay - k) / (j[mask] - k)
    return h


@operation("dsp.delay", 1, normalize={"seconds": finite_float("seconds"),
                                      "method": _choice("method", ("fft", "lagrange")),
                                      "order": _int_arg("order", 1, 31)})
def delay(ts: TimeSeries, seconds: float, method: str = "fft", order: int = 7) -> TimeSeries:
    """Delay the data by ``seconds`` on the same time grid: ``y_new(t) = y(t - seconds)``.

    Negative values advance the data. The time axis (``t0``) is unchanged; use
    :func:`timeshift` to move the axis instead.

    Parameters
    ----------
    ts : TimeSeries
        Finite real series.
    seconds : float
        Delay in s.
    method : {"fft", "lagrange"}
        For a fractional delay (``seconds * fs`` not a whole number, to 1e-9): "fft" multiplies
        the spectrum of the zero-padded series by ``exp(-2πi f seconds)`` (exact for a
        band-limited signal that is zero outside the record; the jumps at the record ends
        ring, Gibbs-like, over a few tens of samples); "lagrange" applies a Lagrange
        fractional-delay FIR of ``order`` (accurate well below Nyquist; centred so its
        stencil spans ``order + 1`` samples around the target time).
    order : int
        Lagrange interpolation order (1 = linear, default 7).

    A fractional delay of the whole record length or more (``|seconds| fs >= n``) gives zeros
    with "lagrange" and is refused (ShapeError) with "fft", whose result there would be only
    the wrap-around of its padding.

    Edge handling: data are taken as zero outside the record. The first ``ceil(delay fs)``
    samples (last ones for an advance) come from outside and are zero for a whole-sample
    delay; for a fractional one they carry the filter's response to the record's edge.
    A whole-sample delay is an exact shift (either method) and moves ``dy`` with the data
    (zeros shifted in get ``dy = 0``); a fractional delay drops ``dy``.

    Returns
    -------
    TimeSeries
        ``delay(<name>)``.
    """
    ts = _series(ts, real=True)
    d = seconds * ts.fs
    n = len(ts)
    name = f"delay({ts.name})"
    k = round(d)
    if abs(d - k) <= 1e-9:
        dy = None if ts.dy is None else _fresh(_shift(ts.dy, k))
        return ts._replace(y=_fresh(_shift(ts.y, k)), dy=dy, name=name)
    if method == "fft":
        import scipy.fft as sp_fft

        if abs(d) >= n:  # checked before the padded FFT (n + |d| samples) is allocated
            raise ShapeError(f"seconds: a fractional delay of {seconds!r} s ({d!r} samples) shifts the whole record "
                             f"of {n} samples out of it; the FFT method would return only the wrap-around of its "
                             "padding. Use method='lagrange' (zeros here), a whole-sample delay, or a shorter delay")

        m = sp_fft.next_fast_len(n + int(np.ceil(abs(d))) + 64, real=True)
        spec = sp_fft.rfft(ts.y, n=m)
        f = np.arange(spec.size) / m  # cycles per sample
        spec *= np.exp(-2j * np.pi * f * d)  # irfft keeps the real part of the Nyquist bin
        y = sp_fft.irfft(spec, n=m)[:n].copy()
        return ts._replace(y=_fresh(y), dy=None, name=name)
    kf = int(np.floor(d))
    frac = d - kf
    centre = int(np.floor(order / 2 - frac + 0.5))  # FIR delay centre + frac closest to order / 2
    shift = kf - centre
    if shift >= n or -shift >= n + order:  # every output sample is outside the stencil's reach: zeros
        return ts._replace(y=_fresh(np.zeros(n)), dy=None, name=name)  # (as the code below, without allocating)
    taps = _lagrange_taps(centre + frac, order)
    conv = np.convolve(ts.y, taps)  # delays by centre + frac samples
    full = np.concatenate([np.zeros(max(shift, 0)), conv])
    start = max(-shift, 0)
    y = full[start:start + n]
    if y.size < n:
        y = np.concatenate([y, np.zeros(n - y.size)])
    return ts._replace(y=_fresh(y), dy=None, name=name)


@operation("dsp.timeshift", 1, normalize={"seconds": finite_float("seconds")})
def timeshift(ts: TimeSeries, seconds: float) -> TimeSeries:
    """Move the time axis by ``seconds`` (``t0 + seconds``); the data and ``dy`` are unchanged."""
    if not isinstance(ts, TimeSeries):
        raise TypeError(f"ts: expected a TimeSeries, got {type(ts).__name__}")
    return ts._replace(t0=ts.t0 + seconds, name=f"timeshift({ts.name})")


# ----------------------------------------------------------------------------- statistics
def _constant(value: Any, dy: Any, units: u.UnitBase, name: str) -> Constant:
    val = np.array(value)
    val = val.astype(np.complex128 if val.dtype.kind == "c" else np.float64)
    val.setflags(write=False)
    d = None
    if dy is not None:
        d = np.array(dy, dtype=np.float64)
        d.setflags(write=False)
    return Constant._make(value=val, dy=d, units=units, name=name, description="")


@operation("dsp.mean", 1)
def mean(ts: TimeSeries) -> Constant:
    """Mean of the samples, with its standard uncertainty as ``dy``.

    ``dy`` is ``sqrt(Σ dy_i²) / n`` when the series carries uncertainties, else the standard
    error ``s / sqrt(n)`` (``s``: sample standard deviation, ddof 1) — which assumes
    uncorrelated samples (it underestimates the error of coloured noise). None for n = 1.
    """
    ts = _series(ts)
    n = len(ts)
    value = ts.y.mean()
    if ts.dy is not None:
        dy = float(np.sqrt(np.sum(ts.dy**2)) / n)
    elif n > 1:
        dy = float(np.std(ts.y, ddof=1) / np.sqrt(n))
    else:
        dy = None
    return _constant(value, dy, ts.units, f"mean({ts.name})")


@operation("dsp.std", 1, normalize={"ddof": _int_arg("ddof", 0)})
def std(ts: TimeSeries, ddof: int = 1) -> Constant:
    """Standard deviation of the samples (``ddof`` 1: the unbiased-variance estimate, as MATLAB)."""
    ts = _series(ts)
    if len(ts) <= ddof:
        raise ShapeError(f"ddof: need more than {ddof} samples, got {len(ts)}")
    return _constant(np.std(ts.y, ddof=ddof), None, ts.units, f"std({ts.name})")


@operation("dsp.rms", 1)
def rms(ts: TimeSeries) -> Constant:
    """Root mean square ``sqrt(mean(|y|²))`` of the samples."""
    ts = _series(ts)
    y = ts.y
    return _constant(np.sqrt(np.mean(y.real**2 + y.imag**2) if y.dtype.kind == "c" else np.mean(y * y)), None,
                     ts.units, f"rms({ts.name})")

