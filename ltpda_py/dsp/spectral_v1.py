"""Version 1 of the spectral estimators, kept registered so that files made with it replay.

ltpda_py 0.1.0 recorded ``dsp.psd``, ``dsp.asd``, ``dsp.cpsd``, ``dsp.tfe``, ``dsp.cohere``,
``dsp.mscohere``, ``dsp.lpsd``, ``dsp.lasd``, ``dsp.lcpsd``, ``dsp.ltfe`` and ``dsp.lcohere``
at version 1. Version 2 (:mod:`ltpda_py.dsp.spectral`, issue 12) follows LTPDA and gives
different numbers; a results file that holds version 1 must still replay bit-exactly, so the
operations below re-create version 1 with the same numerical kernels as version 2, switched to
the old behaviour:

* ``navs`` → ``nfft``: counts down from ``floor(n / (navs (1 - ξ) + ξ)) + 2``
  (:func:`~ltpda_py.dsp.spectral.welch_nfft` with ``v1=True``);
* cross spectra ``⟨conj(X) Y⟩`` as :func:`scipy.signal.csd` (``convention="scipy"``), not
  LTPDA's ``⟨X conj(Y)⟩``;
* LPSD segment starts from a cumulative sum, ``round((k + 1) shift - shift)`` (``v1_starts``),
  not LTPDA's running ``start += shift``;
* every bin kept (no 'Drop Window Samples'), no ``dy``;
* ``detrend_order`` in -1..3.

Do not use these for new work: new calls of ``lp.dsp.spectral.*`` record version 2. They are
reachable as ``lp.dsp.spectral_v1.<name>_v1`` (what a script exported from an old history calls).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.registry import operation
from ..core.series import FrequencySeries, TimeSeries
from ..core.units import DIMENSIONLESS, unit_div
from . import _lpsd, _lpsd_kernel, _welch
from ._spectral_args import _choice, _int, _opt_float, _opt_int, _overlap_arg, _window_arg, _window_name
from .spectral import (
    _SCALING,
    _X,
    _XY,
    _asd_units,
    _cross_units,
    _lpsd_args,
    _pair,
    _psd_units,
    _result,
    _series,
    _welch_setup,
)
from .spectral import _call as _call_v2

__all__ = ["psd_v1", "asd_v1", "cpsd_v1", "tfe_v1", "cohere_v1", "mscohere_v1", "lpsd_v1", "lasd_v1",
           "lcpsd_v1", "ltfe_v1", "lcohere_v1"]

#: Highest detrending order of version 1.
V1_MAX_ORDER = 3

_WELCH_NORM_V1 = {
    "nfft": _opt_int("nfft", 2), "navs": _opt_int("navs", 1), "window": _window_arg,
    "psll": _opt_float("psll"), "overlap": _overlap_arg("overlap"),
    "detrend_order": _int("detrend_order", -1, V1_MAX_ORDER), "average": _choice("average", ("mean", "median")),
}
_LPSD_NORM_V1 = {
    "Kdes": _int("Kdes", 1), "Jdes": _int("Jdes", 2), "Lmin": _int("Lmin", 0), "olap": _overlap_arg("olap"),
    "detrend_order": _int("detrend_order", -1, V1_MAX_ORDER), "window": _window_name, "psll": _opt_float("psll"),
    "grid": _choice("grid", ("ltpda", "paper")), "bmin": _opt_float("bmin"), "Kmin": _int("Kmin", 1),
    "fmin": _opt_float("fmin"), "fmax": _opt_float("fmax"),
}


def _path(name: str) -> str:
    return f"lp.dsp.spectral_v1.{name}"


# ------------------------------------------------------------------------- Welch
@operation("dsp.psd", 1, normalize={**_WELCH_NORM_V1, **_SCALING}, public_path=_path("psd_v1"))
def psd_v1(ts: TimeSeries, nfft: int | None = None, navs: int | None = None, window: Any = "bh92",
           psll: float | None = None, overlap: float | None = None, detrend_order: int = 0, average: str = "mean",
           scaling: str = "density") -> FrequencySeries:
    """Version 1 of :func:`ltpda_py.dsp.spectral.psd` (replay only): old navs rule, every bin, no dy."""
    ts = _series(ts, "ts")
    nfft, psll = _welch_setup(ts, nfft, navs, window, overlap, psll, v1=True)
    res = _call(_welch.psd, _X(ts), ts.y, ts.fs, nfft, window=window, overlap=overlap, detrend_order=detrend_order,
                average=average, scaling=scaling, psll=psll, uncertainty=False)
    return _result(res, res.values, _psd_units(ts.units, scaling), ts.fs, f"psd({ts.name})")


@operation("dsp.asd", 1, normalize={**_WELCH_NORM_V1, **_SCALING}, public_path=_path("asd_v1"))
def asd_v1(ts: TimeSeries, nfft: int | None = None, navs: int | None = None, window: Any = "bh92",
           psll: float | None = None, overlap: float | None = None, detrend_order: int = 0, average: str = "mean",
           scaling: str = "density") -> FrequencySeries:
    """Version 1 of :func:`ltpda_py.dsp.spectral.asd` (replay only): the square root of :func:`psd_v1`."""
    ts = _series(ts, "ts")
    nfft, psll = _welch_setup(ts, nfft, navs, window, overlap, psll, v1=True)
    res = _call(_welch.psd, _X(ts), ts.y, ts.fs, nfft, window=window, overlap=overlap, detrend_order=detrend_order,
                average=average, scaling=scaling, psll=psll, uncertainty=False)
    return _result(res, np.sqrt(res.values), _asd_units(ts.units, scaling), ts.fs, f"asd({ts.name})")


@operation("dsp.cpsd", 1, normalize={**_WELCH_NORM_V1, **_SCALING}, public_path=_path("cpsd_v1"))
def cpsd_v1(x: TimeSeries, y: TimeSeries, nfft: int | None = None, navs: int | None = None, window: Any = "bh92",
            psll: float | None = None, overlap: float | None = None, detrend_order: int = 0, average: str = "mean",
            scaling: str = "density") -> FrequencySeries:
    """Version 1 of :func:`ltpda_py.dsp.spectral.cpsd` (replay only): ``⟨conj(X) Y⟩`` as scipy's csd,
    the complex conjugate of version 2."""
    x, y = _pair(x, y, "cpsd", epochs=False)
    nfft, psll = _welch_setup(x, nfft, navs, window, overlap, psll, v1=True)
    res = _call(_welch.cpsd, _XY(x, y), x.y, y.y, x.fs, nfft, window=window, overlap=overlap,
                detrend_order=detrend_order, average=average, scaling=scaling, psll=psll, convention="scipy")
    return _result(res, res.values, _cross_units(x, y, scaling), x.fs, f"cpsd({x.name},{y.name})")


@operation("dsp.tfe", 1, normalize=_WELCH_NORM_V1, public_path=_path("tfe_v1"))
def tfe_v1(x: TimeSeries, y: TimeSeries, nfft: int | None = None, navs: int | None = None, window: Any = "bh92",
           psll: float | None = None, overlap: float | None = None, detrend_order: int = 0,
           average: str = "mean") -> FrequencySeries:
    """Version 1 of :func:`ltpda_py.dsp.spectral.tfe` (replay only): old navs rule, every bin."""
    x, y = _pair(x, y, "tfe", epochs=False)
    nfft, psll = _welch_setup(x, nfft, navs, window, overlap, psll, v1=True)
    res = _call(_welch.tfe, _XY(x, y), x.y, y.y, x.fs, nfft, window=window, overlap=overlap,
                detrend_order=detrend_order, average=average, psll=psll)
    return _result(res, res.values, unit_div(y.units, x.units), x.fs, f"tfe({x.name},{y.name})")


@operation("dsp.cohere", 1, normalize={**_WELCH_NORM_V1, "kind": _choice("kind", ("ms", "complex"))},
           public_path=_path("cohere_v1"))
def cohere_v1(x: TimeSeries, y: TimeSeries, nfft: int | None = None, navs: int | None = None,
              window: Any = "bh92", psll: float | None = None, overlap: float | None = None, detrend_order: int = 0,
              average: str = "mean", kind: str = "ms") -> FrequencySeries:
    """Version 1 of :func:`ltpda_py.dsp.spectral.cohere` (replay only): old navs rule, every bin."""
    x, y = _pair(x, y, "cohere", epochs=False)
    nfft, psll = _welch_setup(x, nfft, navs, window, overlap, psll, v1=True)
    kernel = _welch.mscohere if kind == "ms" else _welch.coherency
    res = _call(kernel, _XY(x, y), x.y, y.y, x.fs, nfft, window=window, overlap=overlap, detrend_order=detrend_order,
                average=average, psll=psll)
    return _result(res, res.values, DIMENSIONLESS, x.fs, f"cohere({x.name},{y.name})")


@operation("dsp.mscohere", 1, normalize=_WELCH_NORM_V1, public_path=_path("mscohere_v1"))
def mscohere_v1(x: TimeSeries, y: TimeSeries, nfft: int | None = None, navs: int | None = None,
                window: Any = "bh92", psll: float | None = None, overlap: float | None = None,
                detrend_order: int = 0, average: str = "mean") -> FrequencySeries:
    """Version 1 of :func:`ltpda_py.dsp.spectral.mscohere` (replay only): old navs rule, every bin."""
    x, y = _pair(x, y, "mscohere", epochs=False)
    nfft, psll = _welch_setup(x, nfft, navs, window, overlap, psll, v1=True)
    res = _call(_welch.mscohere, _XY(x, y), x.y, y.y, x.fs, nfft, window=window, overlap=overlap,
                detrend_order=detrend_order, average=average, psll=psll)
    return _result(res, res.values, DIMENSIONLESS, x.fs, f"mscohere({x.name},{y.name})")


# ------------------------------------------------------------------------- LPSD
@operation("dsp.lpsd", 1, normalize={**_LPSD_NORM_V1, **_SCALING}, public_path=_path("lpsd_v1"))
def lpsd_v1(ts: TimeSeries, Kdes: int = 100, Jdes: int = 1000, Lmin: int = 0, olap: float | None = None,
            detrend_order: int = 0, window: str = "kaiser", psll: float | None = None, scaling: str = "density",
            grid: str = "ltpda", bmin: float = 1.0, Kmin: int = 1, fmin: float | None = None,
            fmax: float | None = None) -> FrequencySeries:
    """Version 1 of :func:`ltpda_py.dsp.spectral.lpsd` (replay only): old segment starts, no dy."""
    ts = _series(ts, "ts")
    res = _call(_lpsd.lpsd, _X(ts), ts.y, ts.fs, scaling=scaling, uncertainty=False, v1_starts=True,
                **_lpsd_args(Kdes, Jdes, Lmin, olap, detrend_order, window, psll, grid, bmin, Kmin, fmin, fmax,
                             strict=False))
    return _result(res, res.values, _psd_units(ts.units, scaling), ts.fs, f"lpsd({ts.name})")


@operation("dsp.lasd", 1, normalize={**_LPSD_NORM_V1, **_SCALING}, public_path=_path("lasd_v1"))
def lasd_v1(ts: TimeSeries, Kdes: int = 100, Jdes: int = 1000, Lmin: int = 0, olap: float | None = None,
            detrend_order: int = 0, window: str = "kaiser", psll: float | None = None, scaling: str = "density",
            grid: str = "ltpda", bmin: float = 1.0, Kmin: int = 1, fmin: float | None = None,
            fmax: float | None = None) -> FrequencySeries:
    """Version 1 of :func:`ltpda_py.dsp.spectral.lasd` (replay only): the square root of :func:`lpsd_v1`."""
    ts = _series(ts, "ts")
    res = _call(_lpsd.lpsd, _X(ts), ts.y, ts.fs, scaling=scaling, uncertainty=False, v1_starts=True,
                **_lpsd_args(Kdes, Jdes, Lmin, olap, detrend_order, window, psll, grid, bmin, Kmin, fmin, fmax,
                             strict=False))
    return _result(res, np.sqrt(res.values), _asd_units(ts.units, scaling), ts.fs, f"lasd({ts.name})")


@operation("dsp.lcpsd", 1, normalize={**_LPSD_NORM_V1, **_SCALING}, public_path=_path("lcpsd_v1"))
def lcpsd_v1(x: TimeSeries, y: TimeSeries, Kdes: int = 100, Jdes: int = 1000, Lmin: int = 0,
             olap: float | None = None, detrend_order: int = 0, window: str = "kaiser", psll: float | None = None,
             scaling: str = "density", grid: str = "ltpda", bmin: float = 1.0, Kmin: int = 1,
             fmin: float | None = None, fmax: float | None = None) -> FrequencySeries:
    """Version 1 of :func:`ltpda_py.dsp.spectral.lcpsd` (replay only): ``⟨conj(X) Y⟩``, old segment starts."""
    x, y = _pair(x, y, "lcpsd", epochs=False)
    res = _call(_lpsd.lcpsd, _XY(x, y), x.y, y.y, x.fs, scaling=scaling, convention="scipy", v1_starts=True,
                **_lpsd_args(Kdes, Jdes, Lmin, olap, detrend_order, window, psll, grid, bmin, Kmin, fmin, fmax,
                             strict=False))
    return _result(res, res.values, _cross_units(x, y, scaling), x.fs, f"lcpsd({x.name},{y.name})")


@operation("dsp.ltfe", 1, normalize=_LPSD_NORM_V1, public_path=_path("ltfe_v1"))
def ltfe_v1(x: TimeSeries, y: TimeSeries, Kdes: int = 100, Jdes: int = 1000, Lmin: int = 0,
            olap: float | None = None, detrend_order: int = 0, window: str = "kaiser", psll: float | None = None,
            grid: str = "ltpda", bmin: float = 1.0, Kmin: int = 1, fmin: float | None = None,
            fmax: float | None = None) -> FrequencySeries:
    """Version 1 of :func:`ltpda_py.dsp.spectral.ltfe` (replay only): old segment starts."""
    x, y = _pair(x, y, "ltfe", epochs=False)
    res = _call(_lpsd.ltfe, _XY(x, y), x.y, y.y, x.fs, v1_starts=True,
                **_lpsd_args(Kdes, Jdes, Lmin, olap, detrend_order, window, psll, grid, bmin, Kmin, fmin, fmax,
                             strict=False))
    return _result(res, res.values, unit_div(y.units, x.units), x.fs, f"ltfe({x.name},{y.name})")


@operation("dsp.lcohere", 1, normalize=_LPSD_NORM_V1, public_path=_path("lcohere_v1"))
def lcohere_v1(x: TimeSeries, y: TimeSeries, Kdes: int = 100, Jdes: int = 1000, Lmin: int = 0,
               olap: float | None = None, detrend_order: int = 0, window: str = "kaiser", psll: float | None = None,
               grid: str = "ltpda", bmin: float = 1.0, Kmin: int = 1, fmin: float | None = None,
               fmax: float | None = None) -> FrequencySeries:
    """Version 1 of :func:`ltpda_py.dsp.spectral.lcohere` (replay only): old segment starts."""
    x, y = _pair(x, y, "lcohere", epochs=False)
    res = _call(_lpsd.lcohere, _XY(x, y), x.y, y.y, x.fs, v1_starts=True,
                **_lpsd_args(Kdes, Jdes, Lmin, olap, detrend_order, window, psll, grid, bmin, Kmin, fmin, fmax,
                             strict=False))
    return _result(res, res.values, DIMENSIONLESS, x.fs, f"lcohere({x.name},{y.name})")


def _call(kernel: Any, labels: dict[str, str], *args: Any, **kwargs: Any) -> Any:
    """The kernel call of :func:`ltpda_py.dsp.spectral._call`, on the numpy path for the LPSD
    family (version 1's arithmetic: the compiled kernels of version 2 sum in another order)."""
    if kwargs.get("v1_starts"):
        with _lpsd_kernel.numpy_path():
            return _call_v2(kernel, labels, *args, **kwargs)
    return _call_v2(kernel, labels, *args, **kwargs)
