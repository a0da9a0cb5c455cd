"""Operations on the time grid of series: decimation, zero insertion and padding, a common grid,
linear combinations and heterodyning (LTPDA ``downsample``, ``upsample``, ``zeropad``,
``fixfs``, ``consolidate``, ``lincom``, ``heterodyne``).

Every series here is evenly sampled, so LTPDA's ``fixfs`` reduces to interpolation onto the
grid ``t0 + k/fs`` and ``consolidate`` to interpolation onto one grid over the common span.
Unlike LTPDA, nothing is silently truncated or resampled elsewhere: operations that need a
common grid refuse series that lack one (``lincom``) and say how to get it (``consolidate``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.ao import frozen
from ..core.collection import make_collection
from ..core.constant import Constant
from ..core.errors import ShapeError, UnitError
from ..core.normalize import choice as _choice
from ..core.normalize import finite_float, positive_float
from ..core.registry import operation
from ..core.series import TimeSeries
from ..core.units import DIMENSIONLESS, conversion_factor, unit_mul
from ._axes import check_epochs
from .timeops import _METHODS, _interp, _series

__all__ = ["downsample", "upsample", "zeropad", "fixfs", "consolidate", "lincom", "lincom_v1", "heterodyne"]


def _fresh(y: np.ndarray) -> np.ndarray:
    return frozen(np.ascontiguousarray(y))


def _int(argument: str, lo: int):
    def check(value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
            raise ShapeError(f"{argument}: expected an int >= {lo}, got {value!r}")
        return int(value)

    return check


def _opt_int(argument: str, lo: int):
    base = _int(argument, lo)
    return lambda v: None if v is None else base(v)


# ----------------------------------------------------------------------------- decimation
@operation("dsp.downsample", 1, normalize={"factor": _int("factor", 1), "offset": _int("offset", 0)})
def downsample(ts: TimeSeries, factor: int, offset: int = 0) -> TimeSeries:
    """Keep every ``factor``-th sample from ``offset`` on (LTPDA ``ao/downsample``).

    No anti-alias filter is applied, exactly as LTPDA (use
    :func:`ltpda_py.dsp.timeops.resample` for filtered decimation). ``fs / factor``,
    ``t0 + offset / fs``; ``dy`` is decimated alike.
    """
    ts = _series(ts)
    if offset >= factor or offset >= len(ts):
        raise ShapeError(f"offset: expected 0 <= offset < factor ({factor}) and < the {len(ts)} samples, got {offset}")
    sl = slice(offset, None, factor)
    dy = None if ts.dy is None else _fresh(ts.dy[sl])
    return ts._replace(y=_fresh(ts.y[sl]), dy=dy, fs=ts.fs / factor, t0=ts.t0 + offset / ts.fs,
                       name=f"downsample({ts.name})")


@operation("dsp.upsample", 1, normalize={"factor": _int("factor", 1), "phase": _int("phase", 0)})
def upsample(ts: TimeSeries, factor: int, phase: int = 0) -> TimeSeries:
    """Insert ``factor - 1`` zeros after each sample (LTPDA ``ao/upsample``, MATLAB ``upsample``).

    Sample ``k`` lands at index ``k factor + phase``; ``fs * factor``, and ``t0`` moves back by
    ``phase`` new samples so every original sample keeps its time. ``dy`` is dropped.
    """
    ts = _series(ts)
    if phase >= factor:
        raise ShapeError(f"phase: expected 0 <= phase < factor ({factor}), got {phase}")
    n = len(ts)
    y = np.zeros(n * factor, dtype=ts.y.dtype)
    y[phase::factor] = ts.y
    fs_new = ts.fs * factor
    return ts._replace(y=_fresh(y), dy=None, fs=fs_new, t0=ts.t0 - phase / fs_new, name=f"upsample({ts.name})")


@operation("dsp.zeropad", 1, normalize={"n": _opt_int("n", 0), "factor": lambda v: None if v is None else
                                        positive_float("factor")(v),
                                        "position": _choice("position", ("post", "pre"))})
def zeropad(ts: TimeSeries, n: int | None = None, factor: float | None = None, position: str = "post") -> TimeSeries:
    """Append (or prepend) zeros (LTPDA ``ao/zeropad``).

    Parameters
    ----------
    ts : TimeSeries
    n : int, optional
        Number of zeros to add.
    factor : float, optional
        Or pad to ``round(factor * N)`` samples in total (``factor >= 1``). Give one of ``n``
        and ``factor``.
    position : {"post", "pre"}
        After the data, or before it (``t0`` moves back by ``n / fs``).

    Returns
    -------
    TimeSeries
        ``zeropad(<name>)``; the padded samples have ``dy = 0`` where the series has ``dy``.
    """
    ts = _series(ts)
    if (n is None) == (factor is None):
        raise ShapeError("zeropad: give exactly one of n (samples to add) and factor (total / original length)")
    if factor is not None:
        if factor < 1:
            raise ShapeError(f"factor: expected >= 1 (the padded length over the original), got {factor}")
        n = int(np.floor(factor * len(ts) + 0.5)) - len(ts)
    pad = np.zeros(n, dtype=ts.y.dtype)
    parts = (pad, ts.y) if position == "pre" else (ts.y, pad)
    dy = None
    if ts.dy is not None:
        dparts = (np.zeros(n), ts.dy) if position == "pre" else (ts.dy, np.zeros(n))
        dy = _fresh(np.concatenate(dparts))
    t0 = ts.t0 - n / ts.fs if position == "pre" else ts.t0
    return ts._replace(y=_fresh(np.concatenate(parts)), dy=dy, t0=t0, name=f"zeropad({ts.name})")


# ----------------------------------------------------------------------------- common grids
@operation("dsp.fixfs", 1, normalize={"fs": positive_float("fs"), "method": _choice("method", _METHODS)})
def fixfs(ts: TimeSeries, fs: float, method: str = "linear") -> TimeSeries:
    """Interpolate onto the grid ``t0 + k / fs`` over the series' span (LTPDA ``ao/fixfs``).

    ``method`` as :func:`ltpda_py.dsp.timeops.interpolate`. No anti-alias filter: when
    ``fs`` is lower than the series' rate, low-pass filter first or use
    :func:`~ltpda_py.dsp.timeops.resample`. ``dy`` is dropped.
    """
    ts = _series(ts)
    if len(ts) < 2:
        raise ShapeError(f"ts: fixfs needs at least 2 samples, got {len(ts)}")
    x = ts.t
    m = int(np.floor((x[-1] - x[0]) * fs + 1e-9)) + 1
    xn = np.minimum(x[0] + np.arange(m) / fs, x[-1])
    return ts._replace(y=_fresh(_interp(x, ts.y, xn, method)), dy=None, fs=float(fs), t0=float(x[0]),
                       name=f"fixfs({ts.name})")


@operation("dsp.consolidate", 1, multi_output=True,
           normalize={"fs": lambda v: None if v is None else positive_float("fs")(v),
                      "method": _choice("method", _METHODS)})
def consolidate(series: list[TimeSeries], fs: float | None = None, method: str = "linear") -> Any:
    """Bring several series onto one time grid over their common span (LTPDA ``ao/consolidate``).

    Parameters
    ----------
    series : list of TimeSeries
        Two or more series with the same ``epoch`` (units may differ).
    fs : float, optional
        Common sampling frequency; default the highest of the inputs, as LTPDA.
    method : {"linear", "nearest", "cubic", "pchip"}
        Interpolation onto the grid (a series already on it is copied exactly).

    Returns
    -------
    Collection
        One member per input, named as the inputs, all with the same ``fs``, ``t0`` and length:
        ``t0 = max(t0_i)`` and the grid ends at or before the earliest last sample. ``dy`` is
        kept for a series whose samples are all on the grid, dropped otherwise.
    """
    if not isinstance(series, (list, tuple)) or len(series) < 2:
        raise ShapeError("series: expected a list of at least two TimeSeries")
    for i, s in enumerate(series):
        _series(s, f"series[{i}]")
    epochs = {s.epoch for s in series}
    if len(epochs) > 1:
        raise ShapeError(f"series: epochs differ ({sorted(map(str, epochs))}); align them first")
    names = [s.name for s in series]
    if len(set(names)) != len(names):
        raise ShapeError(f"series: names must differ to name the members, got {names}")
    fs_c = float(fs) if fs is not None else float(np.max([s.fs for s in series]))
    start = float(np.max([s.t0 for s in series]))
    stop = float(np.min([s.t[-1] for s in series]))
    if stop < start:
        raise ShapeError(f"series: the series do not overlap in time (latest start {start} s, earliest end {stop} s)")
    m = int(np.floor((stop - start) * fs_c + 1e-9)) + 1
    grid = start + np.arange(m) / fs_c
    out = []
    for s in series:
        k = (grid - s.t0) * s.fs
        idx = np.rint(k).astype(np.int64)
        on_grid = np.all(np.abs(k - idx) < 1e-9) and idx[0] >= 0 and idx[-1] < len(s)
        if on_grid:
            y, dy = s.y[idx], None if s.dy is None else _fresh(s.dy[idx])
        else:
            y, dy = _interp(s.t, s.y, np.clip(grid, s.t[0], s.t[-1]), method), None
        out.append(s._replace(y=_fresh(y), dy=dy, fs=fs_c, t0=start, name=s.name))
    return make_collection(out, name="consolidate")


# ----------------------------------------------------------------------------- combinations
def _coef(c: Any, i: int) -> tuple[complex | float, Any, float | None]:
    """Value, units and standard uncertainty (None: exact) of coefficient ``i``."""
    if isinstance(c, Constant):
        if np.ndim(c.value) != 0:
            raise ShapeError(f"coefficients[{i}]: expected a scalar Constant, got shape {np.shape(c.value)}")
        dc = None if c.dy is None else float(np.asarray(c.dy).reshape(-1)[0])
        return c.value[()], c.units, dc
    if isinstance(c, bool) or not isinstance(c, (int, float, complex, np.number)):
        raise ShapeError(f"coefficients[{i}]: expected a number or a scalar Constant, got {type(c).__name__}")
    if not np.isfinite(c):
        raise ShapeError(f"coefficients[{i}]: expected a finite number, got {c!r}")
    return c, DIMENSIONLESS, None


def _lincom(series: Any, coefficients: Any, version: int) -> TimeSeries:
    if not isinstance(series, (list, tuple)) or not series:
        raise ShapeError("series: expected a non-empty list of TimeSeries")
    if not isinstance(coefficients, (list, tuple)) or len(coefficients) != len(series):
        raise ShapeError(f"coefficients: expected one per series ({len(series)}), got {coefficients!r}")
    first = _series(series[0], "series[0]")
    check_epochs(series, "lincom")
    y = None
    var = np.zeros(len(first))
    uncertain = False  # version 2: some series or coefficient has an uncertainty
    units = None
    for i, (s, c) in enumerate(zip(series, coefficients)):
        s = _series(s, f"series[{i}]")
        if s.fs != first.fs or len(s) != len(first) or abs(s.t0 - first.t0) * s.fs > 1e-6:
            raise ShapeError(f"series[{i}]: {s.name!r} is not on the grid of {first.name!r} (fs, t0, length); "
                             "use dsp.consolidate first")
        value, cu, dc = _coef(c, i)
        term_units = unit_mul(cu, s.units)
        if units is None:
            units, factor = term_units, 1.0
        else:
            try:
                factor = conversion_factor(term_units, units)
            except UnitError:
                raise UnitError(f"coefficients[{i}] * series[{i}] is [{term_units}], not convertible to the first "
                                f"term's [{units}]") from None
        term = (value * factor) * s.y
        y = term if y is None else y + term
        if version == 1:  # dy only when every series has one; coefficients exact
            if s.dy is not None and var is not None:
                var = var + (abs(value * factor) * s.dy) ** 2
            else:
                var = None
            continue
        if s.dy is not None:  # first order: (c dx)² + (x dc)², a missing uncertainty is 0 (as arithmetic)
            var = var + (abs(value * factor) * s.dy) ** 2
            uncertain = True
        if dc is not None:
            var = var + (np.abs(s.y) * (abs(factor) * dc)) ** 2
            uncertain = True
    if version != 1 and not uncertain:
        var = None
    dy = None if var is None else _fresh(np.sqrt(var))
    label = ",".join(s.name for s in series)
    if version == 1:  # the epoch of the first series only
        return first._replace(y=_fresh(y), dy=dy, units=units, name=f"lincom({label})")
    epoch = next((s.epoch for s in series if s.epoch is not None), None)
    return first._replace(y=_fresh(y), dy=dy, units=units, epoch=epoch, name=f"lincom({label})")


@operation("dsp.lincom", 2)
def lincom(series: list[TimeSeries], coefficients: list[Any]) -> TimeSeries:
    """Linear combination ``Σ c_i x_i`` (LTPDA ``ao/lincom``).

    Parameters
    ----------
    series : list of TimeSeries
        Series on one grid (same fs, t0 and length; see :func:`consolidate`). Epochs follow
        arithmetic: series with epochs must name the same instant, and a series without one
        takes its partners' (the result has the epoch of any series that has one).
    coefficients : list of numbers or Constants
        One per series; Constants carry units and may carry an uncertainty ``dy``. Every term
        ``c_i x_i`` must be convertible to the units of the first term (the result's units).

    Returns
    -------
    TimeSeries
        ``lincom(<names>)`` with the first-order uncertainty of uncorrelated errors,
        ``dy = sqrt(Σ (c_i dy_i)² + (x_i dc_i)²)``, as arithmetic propagates it (a series or
        coefficient without an uncertainty counts as exact); None when neither any series
        nor any coefficient has one.
    """
    return _lincom(series, coefficients, 2)


@operation("dsp.lincom", 1, public_path="lp.dsp.timegrid.lincom_v1")
def lincom_v1(series: list[TimeSeries], coefficients: list[Any]) -> TimeSeries:
    """Version 1 of :func:`lincom`, kept so that files holding it replay: the uncertainty of a
    Constant coefficient was ignored, ``dy`` was None unless every series had one, and the
    result had the epoch of the first series only. Use :func:`lincom`."""
    return _lincom(series, coefficients, 1)


@operation("dsp.heterodyne", 1, normalize={"f0": finite_float("f0"), "phase": finite_float("phase")})
def heterodyne(ts: TimeSeries, f0: float, phase: float = 0.0) -> TimeSeries:
    """Mix down at ``f0``: ``y(t) exp(-i (2π f0 t + phase))`` (LTPDA ``ao/heterodyne``).

    ``t`` is the series' own time axis (``t0 + k/fs``), so heterodyning pieces of one series
    gives pieces of one result. A component ``A cos(2π f0 t + φ)`` becomes
    ``A/2 exp(i(φ - phase))`` plus a term at ``-2 f0``: low-pass filter (or
    :func:`~ltpda_py.dsp.timeops.resample`) the complex result to keep the band around DC,
    as LTPDA's optional filter and downsampling do. ``dy`` is kept (``|exp| = 1``).
    """
    ts = _series(ts)
    y = ts.y * np.exp(-1j * (2.0 * np.pi * f0 * ts.t + phase))
    return ts._replace(y=_fresh(y), name=f"heterodyne({ts.name})")
