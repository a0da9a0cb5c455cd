"""Data cleaning: smoothing, spike removal and gap filling (LTPDA ``ao/smoother``,
``ao/spikecleaning``, ``ao/gapfilling``).

* :func:`smooth`: centred running mean or median over ``width`` samples; at the ends the
  window shrinks to the samples available (no padding is invented).
* :func:`spikecleaning`: a sample is a spike when it departs from the running median by more
  than ``kspike`` noise standard deviations; the noise level is estimated robustly from the
  second differences (``1.4826 × MAD / sqrt(6)``, insensitive to a smooth signal and to a few
  spikes). Spikes are replaced by linear interpolation between the nearest good samples.
* :func:`gapfill`: samples marked NaN (gaps) are filled by linear or shape-preserving cubic
  interpolation from the good samples around them. LTPDA's ``gapfilling`` fills the gap
  between two series; here a gap is a run of NaN inside one series (``join`` two pieces with
  NaN between them first). A gap at either end cannot be interpolated and is refused.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.interpolate import PchipInterpolator

from ..core.ao import frozen
from ..core.errors import ShapeError
from ..core.normalize import choice as _choice
from ..core.normalize import positive_float
from ..core.registry import operation
from ..core.series import TimeSeries
from .timeops import _series

__all__ = ["smooth", "spikecleaning", "gapfill"]

_MAD_TO_SIGMA = 1.482602218505602  # 1 / Φ⁻¹(3/4): MAD of a Gaussian in standard deviations


def _fresh(y: np.ndarray) -> np.ndarray:
    return frozen(np.ascontiguousarray(y))


def _width(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1 or value % 2 == 0:
        raise ShapeError(f"width: expected an odd int >= 1 (samples in the centred window), got {value!r}")
    return int(value)


def _running(y: np.ndarray, width: int, method: str) -> np.ndarray:
    """Centred running mean/median; the window shrinks at the ends."""
    n = y.size
    h = width // 2
    if method == "mean":
        c = np.concatenate([[0.0], np.cumsum(y)])
        lo = np.clip(np.arange(n) - h, 0, n)
        hi = np.clip(np.arange(n) + h + 1, 0, n)
        return (c[hi] - c[lo]) / (hi - lo)
    out = np.empty(n)
    if n > 2 * h:
        win = np.lib.stride_tricks.sliding_window_view(y, width)
        out[h:n - h] = np.median(win, axis=1)
        edges = list(range(h)) + list(range(n - h, n))
    else:
        edges = list(range(n))
    for i in edges:
        out[i] = np.median(y[max(0, i - h):min(n, i + h + 1)])
    return out


@operation("dsp.smooth", 1, normalize={"width": _width, "method": _choice("method", ("mean", "median"))})
def smooth(ts: TimeSeries, width: int, method: str = "median") -> TimeSeries:
    """Centred running mean or median over ``width`` (odd) samples (LTPDA ``ao/smoother``).

    Returns
    -------
    TimeSeries
        ``smooth(<name>)``, same grid and units; ``dy`` dropped (neighbouring values are
        correlated after smoothing).
    """
    ts = _series(ts, real=True)
    return ts._replace(y=_fresh(_running(np.asarray(ts.y, dtype=np.float64), width, method)), dy=None,
                       name=f"smooth({ts.name})")


def _fill(t: np.ndarray, y: np.ndarray, bad: np.ndarray, method: str) -> np.ndarray:
    good = ~bad
    out = np.array(y, dtype=np.float64)
    if method == "linear":
        out[bad] = np.interp(t[bad], t[good], y[good])
    else:
        out[bad] = PchipInterpolator(t[good], y[good])(t[bad])
    return out


@operation("dsp.spikecleaning", 1, normalize={"kspike": positive_float("kspike"), "width": _width})
def spikecleaning(ts: TimeSeries, kspike: float = 3.3, width: int = 11) -> TimeSeries:
    """Replace spikes by linear interpolation (LTPDA ``ao/spikecleaning``).

    Parameters
    ----------
    ts : TimeSeries
        Real, finite series.
    kspike : float, default 3.3
        Threshold, in noise standard deviations, on the departure from the running median
        (LTPDA's default ``kspike`` is 3.3).
    width : int, default 11
        Odd width in samples of the running median that defines the baseline.

    Returns
    -------
    TimeSeries
        ``spikecleaning(<name>)``: the spike samples replaced; ``dy`` kept for the others and
        set to the threshold ``kspike σ`` for the replaced ones.
    """
    ts = _series(ts, real=True)
    y = np.asarray(ts.y, dtype=np.float64)
    if y.size < 3:
        raise ShapeError(f"ts: spikecleaning needs at least 3 samples, got {y.size}")
    res = y - _running(y, width, "median")
    d2 = y[2:] - 2.0 * y[1:-1] + y[:-2]  # white noise: var(d2) = 6 sigma^2; smooth signals ~ 0
    sigma = _MAD_TO_SIGMA * np.median(np.abs(d2 - np.median(d2))) / np.sqrt(6.0)
    if sigma == 0:
        return ts._replace(name=f"spikecleaning({ts.name})")
    bad = np.abs(res) > kspike * sigma
    if np.all(bad):
        raise ShapeError(f"ts: every sample of {ts.name!r} is beyond {kspike} sigma; nothing to interpolate from")
    out = _fill(ts.t, y, bad, "linear") if np.any(bad) else y
    dy = None
    if ts.dy is not None:
        d = np.array(ts.dy)
        d[bad] = kspike * sigma
        dy = _fresh(d)
    return ts._replace(y=_fresh(out), dy=dy, name=f"spikecleaning({ts.name})")


@operation("dsp.gapfill", 1, normalize={"method": _choice("method", ("linear", "pchip"))})
def gapfill(ts: TimeSeries, method: str = "linear") -> TimeSeries:
    """Fill gaps (NaN samples) by interpolation (LTPDA ``ao/gapfilling``).

    Parameters
    ----------
    ts : TimeSeries
        Real series whose gaps are NaN; inf is refused (not a gap marker).
    method : {"linear", "pchip"}
        Straight line, or shape-preserving cubic (PCHIP), through the good samples.

    Returns
    -------
    TimeSeries
        ``gapfill(<name>)``: finite everywhere; ``dy`` dropped (the filled values have no
        measured uncertainty).
    """
    if not isinstance(ts, TimeSeries):
        raise TypeError(f"ts: expected a TimeSeries, got {type(ts).__name__}")
    if ts.y.dtype.kind == "c":
        raise ShapeError(f"ts: series {ts.name!r} is complex; gapfill needs real data")
    y = np.asarray(ts.y, dtype=np.float64)
    if np.any(np.isinf(y)):
        raise ShapeError(f"ts: series {ts.name!r} contains inf; gaps must be marked with NaN")
    bad = np.isnan(y)
    if not np.any(bad):
        return ts._replace(name=f"gapfill({ts.name})")
    if bad[0] or bad[-1]:
        raise ShapeError(f"ts: series {ts.name!r} starts or ends in a gap; cut it off (dsp.split) first — "
                         "there is nothing to interpolate from on that side")
    if np.count_nonzero(~bad) < 2:
        raise ShapeError(f"ts: series {ts.name!r} has fewer than 2 good samples")
    return ts._replace(y=_fresh(_fill(ts.t, y, bad, method)), dy=None, name=f"gapfill({ts.name})")
