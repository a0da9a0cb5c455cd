"""Discrete transfer-function estimate: the ratio of two windowed DFTs (LTPDA ``ao/dtfe``).

Both series are detrended (polynomial of ``detrend_order`` over the whole record), multiplied
by the same window, and their DFTs are evaluated at the requested frequencies,
:math:`X(f) = \\sum_n w_n \\tilde x_n e^{-2\\pi i f n / f_s}`. The estimate is
:math:`T(f) = Y(f) / X(f)` in [y]/[x]. It uses one record and no averaging: it suits
deterministic, high-SNR signals (an injected sine, a step); for noisy data use
:func:`~ltpda_py.dsp.spectral.tfe`.
"""

from __future__ import annotations

from typing import Any

import astropy.units as u
import numpy as np

from ..core.ao import frozen
from ..core.errors import ShapeError
from ..core.registry import operation
from ..core.series import FrequencySeries, TimeSeries
from ..core.units import unit_div
from ._args import in_unit, real_values
from ._spectral_args import _int, _window_name
from ._welch import MAX_ORDER, detrend_segments
from .spectral import _pair, _psll
from .windows import get_window

__all__ = ["dtfe"]


def _freqs(value: Any) -> list[float]:
    """Frequencies in Hz as a list; a Quantity is converted to Hz (and recorded as plain numbers)."""
    arr = real_values(in_unit(value, u.Hz, "f"), "f", "frequencies in Hz", quantity_array=True).reshape(-1)
    if arr.size < 1 or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ShapeError("f: frequencies must be finite and >= 0 Hz")
    if arr.size > 1 and np.any(np.diff(arr) <= 0):
        raise ShapeError("f: frequencies must be strictly increasing")
    return arr.tolist()


@operation("dsp.dtfe", 1, normalize={"f": _freqs, "window": _window_name,
                                     "detrend_order": _int("detrend_order", -1, MAX_ORDER)})
def dtfe(x: TimeSeries, y: TimeSeries, f: Any, window: str = "bh92", detrend_order: int = 0) -> FrequencySeries:
    """Transfer function from ``x`` to ``y`` as the ratio of their windowed DFTs (LTPDA ``ao/dtfe``).

    Parameters
    ----------
    x, y : TimeSeries
        Input and output, real, finite, same fs, length and t0.
    f : array_like
        Frequencies in Hz (>= 0, increasing; below fs/2 for a meaningful estimate); an astropy
        Quantity is converted to Hz.
    window : str, default "bh92"
        LTPDA window name (symmetric role for both series; it cancels in the ratio for a
        linear system).
    detrend_order : int, default 0
        Polynomial removed from each whole series first: -1 none, 0 mean, ... 9.

    Returns
    -------
    FrequencySeries
        Complex ``dtfe(<x>,<y>)`` in [y]/[x] at ``f``.
    """
    x, y = _pair(x, y, "dtfe")
    n = len(x)
    if detrend_order >= 0 and n <= detrend_order + 1:  # a polynomial through every sample leaves nothing
        raise ShapeError(f"detrend_order: a polynomial of degree {detrend_order} needs more than "
                         f"{detrend_order + 1} samples to leave a residual, got {n}")
    w = get_window(window, n, psll=_psll(window, None))
    xd = detrend_segments(np.asarray(x.y, dtype=np.float64)[None, :], detrend_order)[0] * w
    yd = detrend_segments(np.asarray(y.y, dtype=np.float64)[None, :], detrend_order)[0] * w
    freqs = np.asarray(f, dtype=np.float64)
    phase = np.exp(-2j * np.pi * np.outer(freqs, np.arange(n)) / x.fs) if n * freqs.size <= 1 << 24 else None
    if phase is not None:
        X, Y = phase @ xd, phase @ yd
    else:
        X = np.array([np.sum(xd * np.exp(-2j * np.pi * fk * np.arange(n) / x.fs)) for fk in freqs])
        Y = np.array([np.sum(yd * np.exp(-2j * np.pi * fk * np.arange(n) / x.fs)) for fk in freqs])
    if np.any(X == 0):
        raise ShapeError(f"x: the DFT of {x.name!r} is zero at some of f; the ratio is undefined there")
    return FrequencySeries._make(f=frozen(freqs.copy()), y=frozen(np.ascontiguousarray(Y / X)), dy=None,
                                 units=unit_div(y.units, x.units), enbw=None, navs=None, fs=float(x.fs),
                                 name=f"dtfe({x.name},{y.name})", description="")
