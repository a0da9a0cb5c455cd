"""Spectral estimation on time series: Welch (WOSA) and log-frequency (LPSD) estimators.

Welch estimators (:func:`psd`, :func:`asd`, :func:`cpsd`, :func:`tfe`, :func:`cohere`,
:func:`mscohere`; LTPDA ``ao/psd``, ``ao/cpsd``... through ``ao/xspec``) cut the series into
segments of ``nfft`` samples (or as many samples as give
``navs`` segments) overlapping by a fraction ``overlap`` (default: the window's recommended
overlap), remove a polynomial of order ``detrend_order`` from each segment, apply an LTPDA
window, and average the modified periodograms (mean, or bias-corrected median). Scalings are
those of :func:`scipy.signal.welch`; the cross spectrum is LTPDA's ``⟨X conj(Y)⟩``, the complex
conjugate of :func:`scipy.signal.csd`. As in LTPDA, the bins a BH92 window corrupts are dropped
by default (``drop_window_samples``). psd/asd/lpsd/lasd carry ``dy``, the standard error of the
estimate (:mod:`ltpda_py.dsp._uncertainty`). The numerics live in :mod:`ltpda_py.dsp._welch`.

LPSD estimators (:func:`lpsd`, :func:`lasd`, :func:`lcpsd`, :func:`ltfe`, :func:`lcohere`)
follow Tröbs & Heinzel (2006) and LTPDA's frequency plan (``Kdes``, ``Jdes``, ``Lmin``,
``olap``); numerics in :mod:`ltpda_py.dsp._lpsd`. Their ``enbw`` and ``navs`` are
per-frequency arrays.

Every result is a :class:`~ltpda_py.FrequencySeries` with ``fs`` of the data and units

=================  ====================================  ===========================
estimator          density (default)                     ``scaling="spectrum"``
=================  ====================================  ===========================
psd, lpsd          [x]² / Hz                             [x]²
asd, lasd          [x] / Hz^(1/2)                        [x]  (rms amplitude)
cpsd, lcpsd        [x][y] / Hz  (complex, ⟨X Ȳ⟩, LTPDA)    [x][y]
tfe, ltfe          [y] / [x]  (complex, P_xy / P_xx)
cohere, mscohere,  dimensionless
lcohere
=================  ====================================  ===========================

Data must be real and finite: there is **no NaN option** — an estimator given NaN or inf
raises :class:`~ltpda_py.ShapeError`; cut the gaps out (``dsp.split``) or fill them first.
Cross estimators need series with the same ``fs``, length and ``t0``.
"""

from __future__ import annotations

from collections.abc import Callable
from fractions import Fraction
from typing import Any

import astropy.units as u
import numpy as np

from ..core.ao import frozen
from ..core.errors import ShapeError
from ..core.registry import operation
from ..core.series import FrequencySeries, TimeSeries
from ..core.units import DIMENSIONLESS, unit_div, unit_mul, unit_pow
from . import _lpsd, _welch
from ._axes import check_epochs
from ._spectral_args import _bool, _choice, _int, _opt_float, _opt_int, _overlap_arg, _window_arg, _window_name
from ._welch import MAX_ORDER
from .windows import recommended_overlap

__all__ = ["psd", "asd", "cpsd", "tfe", "cohere", "mscohere", "lpsd", "lasd", "lcpsd", "ltfe", "lcohere",
           "welch_nfft", "window_skip"]

_HZ = u.Hz
_SQRT_HZ = unit_pow(u.Hz, Fraction(1, 2))
_KAISER_PSLL = 200.0  # dB, LTPDA's default side-lobe level for the Kaiser window


_WELCH_NORM = {
    "nfft": _opt_int("nfft", 2), "navs": _opt_int("navs", 1), "window": _window_arg,
    "psll": _opt_float("psll"), "overlap": _overlap_arg("overlap"),
    "detrend_order": _int("detrend_order", -1, MAX_ORDER), "average": _choice("average", ("mean", "median")),
    "drop_window_samples": _bool("drop_window_samples"),
}
_SCALING = {"scaling": _choice("scaling", ("density", "spectrum"))}
_LPSD_NORM = {
    "Kdes": _int("Kdes", 1), "Jdes": _int("Jdes", 2), "Lmin": _int("Lmin", 0), "olap": _overlap_arg("olap"),
    "detrend_order": _int("detrend_order", -1, MAX_ORDER), "window": _window_name, "psll": _opt_float("psll"),
    "grid": _choice("grid", ("ltpda", "paper")), "bmin": _opt_float("bmin"), "Kmin": _int("Kmin", 1),
    "fmin": _opt_float("fmin"), "fmax": _opt_float("fmax"),
}


# ------------------------------------------------------------------------- helpers
def _series(value: Any, argument: str) -> TimeSeries:
    if not isinstance(value, TimeSeries):
        raise TypeError(f"{argument}: expected a TimeSeries, got {type(value).__name__}")
    if value.y.dtype.kind == "c":
        raise ShapeError(f"{argument}: series {value.name!r} is complex; the estimators take real data")
    return value


def _pair(x: Any, y: Any, op: str, *, epochs: bool = True) -> tuple[TimeSeries, TimeSeries]:
    """The two series of a cross estimate, checked: same fs, length, t0 and (``epochs``) epoch.
    Version 1 of the estimators (replay only) did not check the epochs and passes False."""
    x = _series(x, "x")
    y = _series(y, "y")
    if epochs:
        check_epochs([x, y], op)
    if x.fs != y.fs:
        raise ShapeError(f"{op}: sampling frequencies differ: x {x.name!r} has {x.fs} Hz, y {y.name!r} has "
                         f"{y.fs} Hz (resample one of them first)")
    if len(x) != len(y):
        raise ShapeError(f"{op}: lengths differ: x {x.name!r} has {len(x)} samples, y {y.name!r} has {len(y)} "
                         "(split both to a common interval first)")
    if abs(x.t0 - y.t0) * x.fs > 1e-6:
        raise ShapeError(f"{op}: start times differ: x {x.name!r} starts at t0={x.t0} s, y {y.name!r} at "
                         f"t0={y.t0} s (the series must cover the same interval)")
    return x, y


def _call(kernel: Callable[..., Any], labels: dict[str, str], *args: Any, **kwargs: Any) -> Any:
    """Run a numerical kernel; its ValueErrors become ShapeErrors that name the series."""
    try:
        return kernel(*args, **kwargs)
    except ValueError as exc:
        msg = str(exc)
        head, _, rest = msg.partition(" ")
        if head in labels:
            msg = f"{labels[head]} {rest}"
        if "non-finite" in msg:
            msg += ("; the spectral estimators have no NaN option: cut the gaps out (dsp.split) or fill "
                    "them (dsp.interpolate) first")
        raise ShapeError(msg) from None


def _psll(window: Any, psll: float | None) -> float | None:
    return _KAISER_PSLL if (isinstance(window, str) and window == "kaiser" and psll is None) else psll


def welch_nfft(n: int, navs: int, window: Any = "bh92", overlap: float | None = None,
               psll: float | None = None, v1: bool = False) -> int:
    """Segment length that gives ``navs`` Welch segments of ``n`` samples (LTPDA's rule).

    As LTPDA's ``process_spectral_options``: start at ``round(n / (navs (1 - ξ) + ξ))``
    (ξ: the overlap, default the window's recommended one) and count down until
    ``floor((n - nfft) / (nfft - round(ξ nfft))) + 1 >= navs``. For ``n = 1234``,
    ``navs = 5`` and the Kaiser window (200 dB, ξ = 0.766) this gives 637 (version 1: 638);
    with BH92 (ξ = 0.661) both give 523.

    ``v1=True``: the rule of version 1 of the Welch operations (kept to replay old files),
    which counts down from ``floor(n / (navs (1 - ξ) + ξ)) + 2`` instead.

    Raises
    ------
    ShapeError
        If ``n`` samples cannot hold ``navs`` segments of at least 2 samples.
    """
    if isinstance(window, str):
        ov = overlap if overlap is not None else recommended_overlap(window, _psll(window, psll))
    else:
        ov = overlap if overlap is not None else 0.5

    def count(m: int) -> int:
        nov = min(int(np.floor(ov * m + 0.5)), m - 1)
        return (n - m) // (m - nov) + 1

    if v1:
        m = min(n, int(n / (navs * (1.0 - ov) + ov)) + 2)
    else:
        m = min(n, int(np.floor(n / (navs * (1.0 - ov) + ov) + 0.5)))  # LTPDA: round, then count down
    while m >= 2 and count(m) < navs:
        m -= 1
    if m < 2:
        raise ShapeError(f"navs: {n} samples cannot hold {navs} segments (overlap {ov:.3f}) of >= 2 samples")
    return m


def _welch_setup(ts: TimeSeries, nfft: int | None, navs: int | None, window: Any, overlap: float | None,
                 psll: float | None, v1: bool = False) -> tuple[int | None, float | None]:
    psll = _psll(window, psll)
    if nfft is not None and navs is not None:
        raise ShapeError("nfft, navs: give the segment length or the number of averages, not both")
    if isinstance(window, np.ndarray):
        if navs is not None:
            raise ShapeError("navs: cannot be used with a window array (its length fixes nfft)")
        nfft = window.size if nfft is None else nfft
    elif navs is not None:
        try:
            nfft = welch_nfft(len(ts), navs, window, overlap, psll, v1)
        except ValueError as exc:
            raise ShapeError(str(exc)) from None
    return nfft, psll


#: Bins that a window's bandwidth corrupts at the start of a spectrum (LTPDA's ``specwin.skip``,
#: dropped by 'Drop Window Samples'): 4 for BH92, 0 for every other LTPDA window.
_WINDOW_SKIP = {"bh92": 4}


def window_skip(window: Any) -> int:
    """Number of leading bins LTPDA drops for ``window`` ('Drop Window Samples'); 0 for an array."""
    return _WINDOW_SKIP.get(window, 0) if isinstance(window, str) else 0


def _dy(res: Any, y: np.ndarray, kind: str) -> np.ndarray | None:
    """Standard error of a psd (``kind="psd"``) or of its square root (``"asd"``)."""
    relvar = getattr(res, "relvar", None)
    if relvar is None:
        return None
    rel = np.sqrt(relvar)
    return y * rel if kind == "psd" else y * (0.5 * rel)  # d sqrt(S) = dS / (2 sqrt(S))


def _result(res: Any, y: np.ndarray, units: u.UnitBase, fs: float, name: str, dy: np.ndarray | None = None,
            skip: int = 0) -> FrequencySeries:
    enbw, navs = res.enbw, res.navs
    if isinstance(enbw, np.ndarray):
        enbw = frozen(np.ascontiguousarray(enbw, dtype=np.float64))
        navs = frozen(np.ascontiguousarray(navs, dtype=np.int64))
    else:
        enbw, navs = float(enbw), int(navs)
    f = res.f
    if skip:
        if skip >= f.size:
            raise ShapeError(f"drop_window_samples: the window's first {skip} bins are all {f.size} bins of the "
                             "spectrum; use a longer nfft or drop_window_samples=False")
        f, y = f[skip:], y[skip:]
        dy = None if dy is None else dy[skip:]
    if dy is not None:
        dy = frozen(np.ascontiguousarray(dy, dtype=np.float64))
    return FrequencySeries._make(f=frozen(np.ascontiguousarray(f, dtype=np.float64)),
                                 y=frozen(np.ascontiguousarray(y)), dy=dy, units=units, enbw=enbw, navs=navs,
                                 fs=float(fs), name=name, description="")


def _psd_units(units: u.UnitBase, scaling: str) -> u.UnitBase:
    sq = unit_pow(units, 2)
    return unit_div(sq, _HZ) if scaling == "density" else sq


def _asd_units(units: u.UnitBase, scaling: str) -> u.UnitBase:
    return unit_div(units, _SQRT_HZ) if scaling == "density" else units


def _cross_units(x: TimeSeries, y: TimeSeries, scaling: str) -> u.UnitBase:
    xy = unit_mul(x.units, y.units)
    return unit_div(xy, _HZ) if scaling == "density" else xy


def _X(ts: TimeSeries) -> dict[str, str]:  # labels of the kernels' data arguments
    return {"x": f"ts ({ts.name!r})"}


def _XY(x: TimeSeries, y: TimeSeries) -> dict[str, str]:
    return {"x": f"x ({x.name!r})", "y": f"y ({y.name!r})"}

_WELCH_DOC = """
    nfft : int, optional
        Segment (and DFT) length in samples. Default: the whole series (one segment), or the
        length giving ``navs`` segments.
    navs : int, optional
        Number of segments to average instead of ``nfft`` (see :func:`welch_nfft`); the
        result's ``navs`` is the number actually used. Give at most one of nfft and navs.
    window : str or array, default "bh92"
        LTPDA window (case-insensitive; an unknown name raises an error listing the known
        ones: rectangular, hanning, hamming, bh92, nuttall3..4c, ftni, fthp, ftsrs, hft70..hft248d,
        kaiser) or the window samples (length nfft).
    psll : float, optional
        Kaiser peak side-lobe level in dB (default 200 for ``window="kaiser"``).
    overlap : float, optional
        Segment overlap fraction in [0, 1); default the window's recommended overlap (ROV).
    detrend_order : int, default 0
        Polynomial removed from each segment: -1 none, 0 mean, 1 linear, ..., 9 (as LTPDA);
        the segments need more than ``detrend_order + 1`` samples (refused otherwise: the
        fit would leave only rounding noise).
    average : {"mean", "median"}
        Mean of the periodograms, or their median corrected for its bias.
    drop_window_samples : bool, default True
        Drop the first bins that the window's bandwidth corrupts, as LTPDA's 'Drop Window
        Samples' (default true there too): the first 4 bins (DC to 3 fs/nfft) for BH92, none
        for the other windows (see :func:`window_skip`)."""


# ------------------------------------------------------------------------- Welch
@operation("dsp.psd", 2, normalize={**_WELCH_NORM, **_SCALING})
def psd(ts: TimeSeries, nfft: int | None = None, navs: int | None = None, window: Any = "bh92",
        psll: float | None = None, overlap: float | None = None, detrend_order: int = 0, average: str = "mean",
        scaling: str = "density", drop_window_samples: bool = True) -> FrequencySeries:
    """One-sided power spectral density by Welch's method (LTPDA ``ao/psd``).

    Parameters
    ----------
    ts : TimeSeries
        Real, finite series in units [x].
    {welch}
    scaling : {{"density", "spectrum"}}
        Power spectral density [x]²/Hz, or power spectrum [x]² (a sine of amplitude A gives a
        peak A²/2 with a flat-top window).

    Returns
    -------
    FrequencySeries
        ``psd(<name>)`` at ``f = k fs / nfft`` (from ``k = 4`` for BH92 with
        ``drop_window_samples``), with ``enbw`` [Hz], ``navs`` and ``fs``. ``dy`` is the
        standard error ``S / sqrt(K_eff)`` for Gaussian noise, ``K_eff`` the number of
        averages corrected for the segments' overlap (:mod:`ltpda_py.dsp._uncertainty`);
        None for ``average="median"``.

    Examples
    --------
    >>> import ltpda_py as lp
    >>> n = lp.noise.white(fs=10.0, nsecs=100.0, sigma=1.0, units="m", seed=1)
    >>> p = lp.dsp.spectral.psd(n, nfft=100, window="hann")
    >>> p.units, p.navs
    (Unit("m2 / Hz"), 19)
    """
    ts = _series(ts, "ts")
    nfft, psll = _welch_setup(ts, nfft, navs, window, overlap, psll)
    res = _call(_welch.psd, _X(ts), ts.y, ts.fs, nfft, window=window, overlap=overlap, detrend_order=detrend_order,
                average=average, scaling=scaling, psll=psll)
    return _result(res, res.values, _psd_units(ts.units, scaling), ts.fs, f"psd({ts.name})",
                   _dy(res, res.values, "psd"), window_skip(window) if drop_window_samples else 0)


@operation("dsp.asd", 2, normalize={**_WELCH_NORM, **_SCALING})
def asd(ts: TimeSeries, nfft: int | None = None, navs: int | None = None, window: Any = "bh92",
        psll: float | None = None, overlap: float | None = None, detrend_order: int = 0, average: str = "mean",
        scaling: str = "density", drop_window_samples: bool = True) -> FrequencySeries:
    """Amplitude spectral density: the square root of :func:`psd` (LTPDA ``ao/psd`` with scale 'ASD').

    Parameters as :func:`psd`. Units [x]/Hz^(1/2) (density) or [x] (spectrum: rms amplitude
    per bin). Name ``asd(<name>)``. ``dy`` is the psd's standard error propagated to first
    order, ``dS / (2 sqrt(S))``.
    """
    ts = _series(ts, "ts")
    nfft, psll = _welch_setup(ts, nfft, navs, window, overlap, psll)
    res = _call(_welch.psd, _X(ts), ts.y, ts.fs, nfft, window=window, overlap=overlap, detrend_order=detrend_order,
                average=average, scaling=scaling, psll=psll)
    y = np.sqrt(res.values)
    return _result(res, y, _asd_units(ts.units, scaling), ts.fs, f"asd({ts.name})", _dy(res, y, "asd"),
                   window_skip(window) if drop_window_samples else 0)


@operation("dsp.cpsd", 2, normalize={**_WELCH_NORM, **_SCALING})
def cpsd(x: TimeSeries, y: TimeSeries, nfft: int | None = None, navs: int | None = None, window: Any = "bh92",
         psll: float | None = None, overlap: float | None = None, detrend_order: int = 0, average: str = "mean",
         scaling: str = "density", drop_window_samples: bool = True) -> FrequencySeries:
    """Cross spectral density ``⟨X conj(Y)⟩`` (complex), LTPDA ``ao/cpsd``'s convention.

    LTPDA (m-code and C core) averages ``X conj(Y)``; :func:`scipy.signal.csd` returns the
    complex conjugate, ``⟨conj(X) Y⟩``. So the phase of ``cpsd(x, y)`` is the phase of x
    relative to y: for ``y`` a delayed copy of ``x`` it is ``+2π f τ``. :func:`tfe` is
    ``conj(cpsd(x, y)) / psd(x)``.

    Parameters
    ----------
    x, y : TimeSeries
        Real, finite series with the same fs, length and t0.
    {welch}
    scaling : {{"density", "spectrum"}}
        [x][y]/Hz or [x][y].

    Returns
    -------
    FrequencySeries
        Complex ``cpsd(<x>,<y>)``.
    """
    x, y = _pair(x, y, "cpsd")
    nfft, psll = _welch_setup(x, nfft, navs, window, overlap, psll)
    res = _call(_welch.cpsd, _XY(x, y), x.y, y.y, x.fs, nfft, window=window, overlap=overlap,
                detrend_order=detrend_order, average=average, scaling=scaling, psll=psll)
    return _result(res, res.values, _cross_units(x, y, scaling), x.fs, f"cpsd({x.name},{y.name})",
                   skip=window_skip(window) if drop_window_samples else 0)


@operation("dsp.tfe", 2, normalize=_WELCH_NORM)
def tfe(x: TimeSeries, y: TimeSeries, nfft: int | None = None, navs: int | None = None, window: Any = "bh92",
        psll: float | None = None, overlap: float | None = None, detrend_order: int = 0,
        average: str = "mean", drop_window_samples: bool = True) -> FrequencySeries:
    """Transfer-function estimate from input ``x`` to output ``y``: ``P_xy / P_xx`` (H1).

    Parameters
    ----------
    x, y : TimeSeries
        Input and output, real, finite, with the same fs, length and t0.
    {welch}

    Returns
    -------
    FrequencySeries
        Complex ``tfe(<x>,<y>)`` in [y]/[x]. Its relative standard error is about
        ``sqrt((1 - γ²) / (2 navs γ²))`` for coherence γ² (Bendat & Piersol).
    """
    x, y = _pair(x, y, "tfe")
    nfft, psll = _welch_setup(x, nfft, navs, window, overlap, psll)
    res = _call(_welch.tfe, _XY(x, y), x.y, y.y, x.fs, nfft, window=window, overlap=overlap,
                detrend_order=detrend_order, average=average, psll=psll)
    return _result(res, res.values, unit_div(y.units, x.units), x.fs, f"tfe({x.name},{y.name})",
                   skip=window_skip(window) if drop_window_samples else 0)


@operation("dsp.cohere", 2, normalize={**_WELCH_NORM, "kind": _choice("kind", ("ms", "complex"))})
def cohere(x: TimeSeries, y: TimeSeries, nfft: int | None = None, navs: int | None = None, window: Any = "bh92",
           psll: float | None = None, overlap: float | None = None, detrend_order: int = 0,
           average: str = "mean", kind: str = "ms", drop_window_samples: bool = True) -> FrequencySeries:
    """Coherence of ``x`` and ``y`` (LTPDA ``ao/cohere``).

    Parameters
    ----------
    x, y : TimeSeries
        Real, finite series with the same fs, length and t0.
    {welch}
    kind : {{"ms", "complex"}}
        Magnitude-squared ``|P_xy|² / (P_xx P_yy)`` in [0, 1], or complex
        ``P_xy / sqrt(P_xx P_yy)``.

    Returns
    -------
    FrequencySeries
        Dimensionless ``cohere(<x>,<y>)``. With a single segment it is 1 identically: average
        several (``navs``).
    """
    x, y = _pair(x, y, "cohere")
    nfft, psll = _welch_setup(x, nfft, navs, window, overlap, psll)
    kernel = _welch.mscohere if kind == "ms" else _welch.coherency
    res = _call(kernel, _XY(x, y), x.y, y.y, x.fs, nfft, window=window, overlap=overlap, detrend_order=detrend_order,
                average=average, psll=psll)
    return _result(res, res.values, DIMENSIONLESS, x.fs, f"cohere({x.name},{y.name})",
                   skip=window_skip(window) if drop_window_samples else 0)


@operation("dsp.mscohere", 2, normalize=_WELCH_NORM)
def mscohere(x: TimeSeries, y: TimeSeries, nfft: int | None = None, navs: int | None = None,
             window: Any = "bh92", psll: float | None = None, overlap: float | None = None, detrend_order: int = 0,
             average: str = "mean", drop_window_samples: bool = True) -> FrequencySeries:
    """Magnitude-squared coherence ``|P_xy|² / (P_xx P_yy)`` (as :func:`scipy.signal.coherence`).

    Parameters as :func:`cohere`. Dimensionless ``mscohere(<x>,<y>)`` in [0, 1].
    """
    x, y = _pair(x, y, "mscohere")
    nfft, psll = _welch_setup(x, nfft, navs, window, overlap, psll)
    res = _call(_welch.mscohere, _XY(x, y), x.y, y.y, x.fs, nfft, window=window, overlap=overlap,
                detrend_order=detrend_order, average=average, psll=psll)
    return _result(res, res.values, DIMENSIONLESS, x.fs, f"mscohere({x.name},{y.name})",
                   skip=window_skip(window) if drop_window_samples else 0)


# ------------------------------------------------------------------------- LPSD
_LPSD_DOC = """
    Kdes : int, default 100
        Desired number of averages.
    Jdes : int, default 1000
        Desired number of frequencies (LTPDA's plan gives fewer where it widens the
        resolution to reach Kdes averages).
    Lmin : int, default 0
        Minimum segment length in samples.
    olap : float, optional
        Segment overlap fraction in [0, 1); default the window's recommended overlap.
    detrend_order : int, default 0
        Polynomial removed from each segment: -1 none, 0 mean, 1..9 (as LTPDA); every
        segment of the plan needs more than ``detrend_order + 1`` samples.
    window : str, default "kaiser"
        LTPDA window name.
    psll : float, optional
        Kaiser peak side-lobe level in dB (default 200).
    grid : {"ltpda", "paper"}
        LTPDA's frequency plan (default; as LTPDA and the ``lpsd`` package), or the exactly
        logarithmic plan of Tröbs & Heinzel (2006), eqs. (12)-(20).
    bmin : float, default 1
        First frequency ``bmin fs / N`` (``grid="ltpda"``).
    Kmin : int, default 1
        Minimum number of averages (``grid="paper"``).
    fmin, fmax : float, optional
        Frequency range in Hz (``grid="paper"``)."""


def _lpsd_args(Kdes: int, Jdes: int, Lmin: int, olap: float | None, detrend_order: int, window: str,
               psll: float | None, grid: str, bmin: float | None, Kmin: int, fmin: float | None,
               fmax: float | None, *, strict: bool = True) -> dict[str, Any]:
    """The kernel's arguments. ``strict`` (version 2): a parameter of the other ``grid`` is
    refused, not ignored (version 1, replay only, ignored them and passes False)."""
    if strict:
        unused = ([k for k, v, d in (("Kmin", Kmin, 1), ("fmin", fmin, None), ("fmax", fmax, None)) if v != d]
                  if grid == "ltpda" else (["bmin"] if bmin not in (None, 1.0) else []))
        if unused:
            need = "paper" if grid == "ltpda" else "ltpda"
            raise ShapeError(f"{', '.join(unused)}: used only with grid={need!r}; with grid={grid!r} "
                             f"{'it is' if len(unused) == 1 else 'they are'} not applied")
    return dict(window=window, psll=_psll(window, psll), olap=olap, detrend_order=detrend_order, Kdes=Kdes,
                Jdes=Jdes, Lmin=Lmin, bmin=1.0 if bmin is None else bmin, grid=grid, Kmin=Kmin, fmin=fmin,
                fmax=fmax)


@operation("dsp.lpsd", 2, normalize={**_LPSD_NORM, **_SCALING})
def lpsd(ts: TimeSeries, Kdes: int = 100, Jdes: int = 1000, Lmin: int = 0, olap: float | None = None,
         detrend_order: int = 0, window: str = "kaiser", psll: float | None = None, scaling: str = "density",
         grid: str = "ltpda", bmin: float = 1.0, Kmin: int = 1, fmin: float | None = None,
         fmax: float | None = None) -> FrequencySeries:
    """Power spectral density on a logarithmic frequency axis (LPSD; LTPDA ``ao/lpsd``).

    Parameters
    ----------
    ts : TimeSeries
        Real, finite series in units [x].
    {lpsd}
    scaling : {{"density", "spectrum"}}
        [x]²/Hz or [x]².

    Returns
    -------
    FrequencySeries
        ``lpsd(<name>)`` with per-frequency ``enbw`` [Hz] and ``navs`` arrays, and ``dy``: the
        standard error of each bin for Gaussian noise, from its own window, detrending and
        segment overlaps (:func:`ltpda_py.dsp._uncertainty.lpsd_relvar`).
    """
    ts = _series(ts, "ts")
    res = _call(_lpsd.lpsd, _X(ts), ts.y, ts.fs, scaling=scaling,
                **_lpsd_args(Kdes, Jdes, Lmin, olap, detrend_order, window, psll, grid, bmin, Kmin, fmin, fmax))
    return _result(res, res.values, _psd_units(ts.units, scaling), ts.fs, f"lpsd({ts.name})",
                   _dy(res, res.values, "psd"))


@operation("dsp.lasd", 2, normalize={**_LPSD_NORM, **_SCALING})
def lasd(ts: TimeSeries, Kdes: int = 100, Jdes: int = 1000, Lmin: int = 0, olap: float | None = None,
         detrend_order: int = 0, window: str = "kaiser", psll: float | None = None, scaling: str = "density",
         grid: str = "ltpda", bmin: float = 1.0, Kmin: int = 1, fmin: float | None = None,
         fmax: float | None = None) -> FrequencySeries:
    """Amplitude spectral density on a log axis: the square root of :func:`lpsd`.

    Parameters as :func:`lpsd`; units [x]/Hz^(1/2) (density) or [x] (spectrum).
    """
    ts = _series(ts, "ts")
    res = _call(_lpsd.lpsd, _X(ts), ts.y, ts.fs, scaling=scaling,
                **_lpsd_args(Kdes, Jdes, Lmin, olap, detrend_order, window, psll, grid, bmin, Kmin, fmin, fmax))
    y = np.sqrt(res.values)
    return _result(res, y, _asd_units(ts.units, scaling), ts.fs, f"lasd({ts.name})", _dy(res, y, "asd"))


@operation("dsp.lcpsd", 2, normalize={**_LPSD_NORM, **_SCALING})
def lcpsd(x: TimeSeries, y: TimeSeries, Kdes: int = 100, Jdes: int = 1000, Lmin: int = 0,
          olap: float | None = None, detrend_order: int = 0, window: str = "kaiser", psll: float | None = None,
          scaling: str = "density", grid: str = "ltpda", bmin: float = 1.0, Kmin: int = 1,
          fmin: float | None = None, fmax: float | None = None) -> FrequencySeries:
    """Cross spectral density ``⟨X conj(Y)⟩`` on a log axis (LTPDA ``ao/lcpsd``; complex, [x][y]/Hz or [x][y]).

    Parameters as :func:`lpsd`, with two series of the same fs, length and t0.
    """
    x, y = _pair(x, y, "lcpsd")
    res = _call(_lpsd.lcpsd, _XY(x, y), x.y, y.y, x.fs, scaling=scaling,
                **_lpsd_args(Kdes, Jdes, Lmin, olap, detrend_order, window, psll, grid, bmin, Kmin, fmin, fmax))
    return _result(res, res.values, _cross_units(x, y, scaling), x.fs, f"lcpsd({x.name},{y.name})")


@operation("dsp.ltfe", 2, normalize=_LPSD_NORM)
def ltfe(x: TimeSeries, y: TimeSeries, Kdes: int = 100, Jdes: int = 1000, Lmin: int = 0,
         olap: float | None = None, detrend_order: int = 0, window: str = "kaiser", psll: float | None = None,
         grid: str = "ltpda", bmin: float = 1.0, Kmin: int = 1, fmin: float | None = None,
         fmax: float | None = None) -> FrequencySeries:
    """Transfer function ``P_xy / P_xx`` from ``x`` to ``y`` on a log axis (complex, [y]/[x]).

    Parameters as :func:`lpsd`, with two series of the same fs, length and t0.
    """
    x, y = _pair(x, y, "ltfe")
    res = _call(_lpsd.ltfe, _XY(x, y), x.y, y.y, x.fs,
                **_lpsd_args(Kdes, Jdes, Lmin, olap, detrend_order, window, psll, grid, bmin, Kmin, fmin, fmax))
    return _result(res, res.values, unit_div(y.units, x.units), x.fs, f"ltfe({x.name},{y.name})")


@operation("dsp.lcohere", 2, normalize=_LPSD_NORM)
def lcohere(x: TimeSeries, y: TimeSeries, Kdes: int = 100, Jdes: int = 1000, Lmin: int = 0,
            olap: float | None = None, detrend_order: int = 0, window: str = "kaiser", psll: float | None = None,
            grid: str = "ltpda", bmin: float = 1.0, Kmin: int = 1, fmin: float | None = None,
            fmax: float | None = None) -> FrequencySeries:
    """Magnitude-squared coherence on a log axis (dimensionless, in [0, 1]; 1 where navs = 1).

    Parameters as :func:`lpsd`, with two series of the same fs, length and t0.
    """
    x, y = _pair(x, y, "lcohere")
    res = _call(_lpsd.lcohere, _XY(x, y), x.y, y.y, x.fs,
                **_lpsd_args(Kdes, Jdes, Lmin, olap, detrend_order, window, psll, grid, bmin, Kmin, fmin, fmax))
    return _result(res, res.values, DIMENSIONLESS, x.fs, f"lcohere({x.name},{y.name})")


for _op in (psd, cpsd, tfe, cohere):
    _op.__doc__ = _op.__doc__.format(welch=_WELCH_DOC.strip("\n").lstrip())
_op = lpsd
_op.__doc__ = _op.__doc__.format(lpsd=_LPSD_DOC.strip("\n").lstrip())
del _op

