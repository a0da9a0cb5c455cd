"""Cross-correlation of time series (LTPDA ``ao/xcorr``, MATLAB ``xcorr``).

.. math::

    R_{xy}[m] = \\sum_n x_{n+m}\\, \\bar y_n, \\qquad m = -L..L,

with MATLAB's scalings: ``"none"`` (the raw sum), ``"biased"`` (divided by ``N``),
``"unbiased"`` (by ``N - |m|``) and ``"coeff"`` (normalised so that the autocorrelation is 1 at
zero lag). A positive lag ``m`` means ``x`` is later than ``y``: for ``x(t) = y(t - τ)`` the
peak is at ``+τ``.
"""

from __future__ import annotations

from typing import Any

import astropy.units as u
import numpy as np
from scipy import signal

from ..core.ao import frozen
from ..core.errors import ShapeError
from ..core.registry import operation
from ..core.series import TimeSeries, XYData
from ..core.units import DIMENSIONLESS, unit_mul
from ._axes import check_epochs

__all__ = ["xcorr"]

_SCALES = ("none", "biased", "unbiased", "coeff")


def _scale(value: Any) -> str:
    if value not in _SCALES:
        raise ShapeError(f"scale: expected one of {', '.join(map(repr, _SCALES))}, got {value!r}")
    return value


def _maxlag(value: Any) -> Any:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ShapeError(f"maxlag: expected an int >= 0 (samples) or None, got {value!r}")
    return int(value)


@operation("dsp.xcorr", 1, normalize={"scale": _scale, "maxlag": _maxlag})
def xcorr(x: TimeSeries, y: TimeSeries | None = None, maxlag: int | None = None, scale: str = "none") -> XYData:
    """Cross-correlation ``R_xy[m] = Σ x[n+m] conj(y[n])`` (LTPDA ``ao/xcorr``); ``y=None``: autocorrelation.

    Parameters
    ----------
    x, y : TimeSeries
        Finite series with the same fs and length (y defaults to x).
    maxlag : int, optional
        Largest lag in samples (default ``N - 1``).
    scale : {"none", "biased", "unbiased", "coeff"}
        MATLAB's scalings (module docstring).

    Returns
    -------
    XYData
        ``x``: lags in s; ``y``: the correlation in [x][y] (dimensionless for ``"coeff"``).
    """
    if not isinstance(x, TimeSeries):  # only y may be None (the autocorrelation)
        raise TypeError(f"x: expected a TimeSeries, got {type(x).__name__}")
    if y is not None and not isinstance(y, TimeSeries):
        raise TypeError(f"y: expected a TimeSeries or None, got {type(y).__name__}")
    y_ = x if y is None else y
    if x.fs != y_.fs or len(x) != len(y_):
        raise ShapeError(f"xcorr: x {x.name!r} and y {y_.name!r} need the same fs and length "
                         f"({x.fs} Hz/{len(x)} vs {y_.fs} Hz/{len(y_)})")
    if abs(x.t0 - y_.t0) * x.fs > 1e-6:  # the lags (s) count from a common start
        raise ShapeError(f"xcorr: start times differ: x {x.name!r} starts at t0={x.t0} s, y {y_.name!r} at "
                         f"t0={y_.t0} s (the lags would count from different origins)")
    check_epochs([x, y_], "xcorr")
    n = len(x)
    if n < 1 or not (np.all(np.isfinite(x.y)) and np.all(np.isfinite(y_.y))):
        raise ShapeError("xcorr: the series must be non-empty and finite")
    lag = n - 1 if maxlag is None else maxlag
    if lag > n - 1:
        raise ShapeError(f"maxlag: at most N - 1 = {n - 1} samples, got {lag}")
    full = signal.correlate(np.asarray(x.y), np.asarray(y_.y), mode="full", method="auto")  # lags -(n-1)..n-1
    lags = np.arange(-lag, lag + 1)
    r = full[lags + n - 1]
    units = unit_mul(x.units, y_.units)
    if scale == "biased":
        r = r / n
    elif scale == "unbiased":
        r = r / (n - np.abs(lags))
    elif scale == "coeff":
        norm = np.sqrt(np.sum(np.abs(x.y) ** 2) * np.sum(np.abs(y_.y) ** 2))
        if norm == 0:
            raise ShapeError("scale: 'coeff' needs series that are not identically zero")
        r = r / norm
        units = DIMENSIONLESS
    name = f"xcorr({x.name})" if y is None else f"xcorr({x.name},{y_.name})"
    return XYData._make(x=frozen(lags / x.fs), y=frozen(np.ascontiguousarray(r)), dy=None, xunits=u.s, units=units,
                        name=name, description="")
