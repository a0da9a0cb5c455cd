"""Time-frequency map of a series: the periodogram of each segment (LTPDA ``ao/spectrogram``).

The series is cut exactly as :func:`~ltpda_py.dsp.spectral.psd` cuts it (``nfft`` samples,
overlap default the window's recommended one, each segment detrended and windowed) and each
segment's periodogram is kept instead of averaged. There is no 2-D analysis object: the map is
a :class:`~ltpda_py.Collection` of FrequencySeries, one per segment, made by one operation
(one history node).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.collection import make_collection
from ..core.errors import ShapeError
from ..core.registry import operation
from ..core.series import TimeSeries
from . import _welch
from ._spectral_args import _bool, _choice, _int, _opt_float, _overlap_arg, _window_arg
from ._welch import MAX_ORDER
from .spectral import _X, _call, _psd_units, _psll, _result, _series, window_skip

__all__ = ["spectrogram"]


@operation("dsp.spectrogram", 1, multi_output=True, normalize={
    "nfft": _int("nfft", 2), "window": _window_arg, "psll": _opt_float("psll"), "overlap": _overlap_arg("overlap"),
    "detrend_order": _int("detrend_order", -1, MAX_ORDER), "scaling": _choice("scaling", ("density", "spectrum")),
    "drop_window_samples": _bool("drop_window_samples")})
def spectrogram(ts: TimeSeries, nfft: int, window: Any = "bh92", psll: float | None = None,
                overlap: float | None = None, detrend_order: int = 0, scaling: str = "density",
                drop_window_samples: bool = True) -> Any:
    """Periodogram of each segment of ``ts`` (LTPDA ``ao/spectrogram``).

    Parameters
    ----------
    ts : TimeSeries
        Real, finite series in [x].
    nfft : int
        Segment length in samples (at most the series' length).
    window, psll, overlap, detrend_order, scaling, drop_window_samples
        As :func:`~ltpda_py.dsp.spectral.psd`.

    Returns
    -------
    Collection
        Members ``seg0000, seg0001, ...``: FrequencySeries in [x]²/Hz (or [x]²) with
        ``navs = 1``; each description gives its segment's centre time, ``"t = <centre> s"``.
    """
    ts = _series(ts, "ts")
    if nfft > len(ts):
        raise ShapeError(f"nfft: {nfft} is longer than the series {ts.name!r} ({len(ts)} samples)")
    psll = _psll(window, psll)
    rov = _welch._resolve_window(window, nfft, psll)[1] if isinstance(window, str) else None
    ov = overlap if overlap is not None else (0.5 if rov is None else rov)
    step = nfft - min(int(np.floor(ov * nfft + 0.5)), nfft - 1)
    skip = window_skip(window) if drop_window_samples else 0
    units = _psd_units(ts.units, scaling)
    members = []
    for k, s0 in enumerate(range(0, len(ts) - nfft + 1, step)):
        seg = _call(_welch.psd, _X(ts), ts.y[s0:s0 + nfft], ts.fs, nfft, window=window, detrend_order=detrend_order,
                    scaling=scaling, psll=psll)
        one = _result(seg, seg.values, units, ts.fs, f"seg{k:04d}", skip=skip)
        centre = ts.t0 + (s0 + nfft / 2.0) / ts.fs
        members.append(one._replace(description=f"t = {centre!r} s"))
    return make_collection(members, name=f"spectrogram({ts.name})")
