"""Digital filters as analysis objects: design (:func:`iir`, :func:`fir`), response, filtering.

A :class:`Filter` holds an IIR filter as second-order sections (``sos``, rows
``[b0, b1, b2, 1, a1, a2]``) or an FIR filter as taps ``b``, at a sampling frequency ``fs``,
with the parameters it was designed from. It is dimensionless (it maps [x] to [x]). Filters
are made by recorded operations, so a filtered series' history includes the filter design;
they save and load like any other analysis object.

.. math::

    H(z) = \\prod_s \\frac{b_{0s} + b_{1s} z^{-1} + b_{2s} z^{-2}}{1 + a_{1s} z^{-1} + a_{2s} z^{-2}}
    \\quad\\text{(IIR)}, \\qquad H(z) = \\sum_k b_k z^{-k} \\quad\\text{(FIR)},
    \\qquad z = e^{2\\pi i f / f_s}.
"""

from __future__ import annotations

from typing import Any

import astropy.units as u
import numpy as np

from ..core.ao import AnalysisObject, frozen
from ..core.errors import ShapeError
from ..core.normalize import choice as _choice
from ..core.normalize import name_arg, positive_float
from ..core.registry import operation
from ..core.series import FrequencySeries, TimeSeries
from ..core.units import DIMENSIONLESS
from ._args import hz_arg, in_unit, real_values
from .windows import canonical_name, get_window

__all__ = ["Filter", "iir", "fir", "response", "filter", "filtfilt", "poles", "check_stable"]

_IIR_KINDS = ("butter", "cheby1", "cheby2", "ellip", "bessel")
_BTYPES = ("lowpass", "highpass", "bandpass", "bandstop")


class Filter(AnalysisObject):
    """A digital filter: IIR second-order sections or FIR taps, at sampling frequency ``fs``.

    Made by :func:`iir`, :func:`fir`, or from coefficients with
    ``lp.dsp.filters.Filter(sos=..., fs=...)`` / ``Filter(b=..., fs=...)`` (a history leaf).
    Sections with a pole outside the unit circle are refused (they turn any data into inf or
    NaN) unless ``allow_unstable=True`` is given; filtering never returns non-finite values
    silently.

    Examples
    --------
    >>> import ltpda_py as lp
    >>> lpf = lp.dsp.filters.iir(order=4, fc=0.1, fs=1.0)
    >>> lpf.ftype, lpf.sos.shape
    ('iir', (2, 6))
    """

    __slots__ = ("_b", "_design", "_fs", "_ftype", "_sos")
    _fields = ("sos", "b", "fs", "ftype", "design")

    sos = property(lambda self: self._sos, doc="Second-order sections (n, 6) of an IIR filter, else None.")
    b = property(lambda self: self._b, doc="Taps of an FIR filter, else None.")
    fs = property(lambda self: self._fs, doc="Sampling frequency in Hz.")
    ftype = property(lambda self: self._ftype, doc='"iir" or "fir".')
    design = property(lambda self: dict(self._design), doc="Design parameters (kind, order, fc, ...).")

    @property
    def is_fir(self) -> bool:
        """True for an FIR filter."""
        return self._ftype == "fir"

    @property
    def order(self) -> int:
        """Filter order: number of poles (IIR) or taps - 1 (FIR)."""
        if self.is_fir:
            return int(self._b.size - 1)
        first = (self._sos[:, 2] == 0) & (self._sos[:, 5] == 0)  # first-order sections
        return int(2 * self._sos.shape[0] - np.count_nonzero(first))

    def response(self, f: Any = None) -> FrequencySeries:
        """Complex frequency response at ``f`` (recorded); see :func:`response`."""
        return response(self, f)

    def _summary(self) -> str:
        d = self._design
        kind = d.get("kind", "")
        btype = d.get("btype", "")
        return " ".join(p for p in (self._ftype, kind, btype, f"order={self.order}", f"fs={self._fs:g} Hz") if p)

    def _data_arrays(self) -> dict[str, np.ndarray]:
        return {"b": self._b} if self.is_fir else {"sos": self._sos}

    def _meta(self) -> dict[str, Any]:
        return {"fs": self._fs, "ftype": self._ftype, "design": dict(self._design)}

    @classmethod
    def _from_stored(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any], units: str, name: str,
                     description: str) -> Filter:
        return cls._make(sos=arrays.get("sos"), b=arrays.get("b"), fs=meta["fs"], ftype=meta["ftype"],
                         design=dict(meta["design"]), name=name, description=description)


def _make_filter(sos: np.ndarray | None, b: np.ndarray | None, fs: float, design: dict[str, Any],
                 name: str, description: str = "") -> Filter:
    if sos is not None:
        sos = frozen(np.ascontiguousarray(sos, dtype=np.float64))
    if b is not None:
        b = frozen(np.ascontiguousarray(b, dtype=np.float64))
    return Filter._make(sos=sos, b=b, fs=float(fs), ftype="fir" if b is not None else "iir", design=design,
                        name=name, description=description)


# ------------------------------------------------------------------------- literal constructor
def poles(sos: np.ndarray) -> np.ndarray:
    """Poles (complex z) of second-order sections ``[b0, b1, b2, 1, a1, a2]``."""
    out = []
    for _, _, _, a0, a1, a2 in np.asarray(sos, dtype=np.float64):
        den = np.trim_zeros(np.array([a0, a1, a2]), "b")
        out.extend(np.roots(den) if den.size > 1 else [])
    return np.asarray(out, dtype=np.complex128)


#: A pole is outside the unit circle when ``|z| > 1 + _STABILITY_TOL`` (a pole on the circle,
#: an integrator, is marginally stable and accepted).
_STABILITY_TOL = 1e-12


def check_stable(sos: np.ndarray, where: str) -> None:
    """Refuse second-order sections with a pole outside the unit circle (ShapeError)."""
    p = poles(sos)
    bad = p[np.abs(p) > 1.0 + _STABILITY_TOL]
    if bad.size:
        mags = ", ".join(f"{abs(z):.6g}" for z in bad[:4])
        raise ShapeError(f"{where}: the filter is unstable: {bad.size} pole(s) outside the unit circle "
                         f"(|z| = {mags}); it would turn data into inf/NaN. Pass allow_unstable=True to make it "
                         "anyway")


def _bool_arg(argument: str):
    def check(value: Any) -> bool:
        if not isinstance(value, (bool, np.bool_)):
            raise ShapeError(f"{argument}: expected True or False, got {value!r}")
        return bool(value)

    return check


@operation("Filter", 1, public_path="lp.dsp.filters.Filter",
           normalize={"fs": positive_float("fs"), "name": name_arg, "allow_unstable": _bool_arg("allow_unstable")})
def _filter_literal(sos: Any = None, b: Any = None, fs: float = 1.0, name: str = "",
                    description: str = "", allow_unstable: bool = False) -> Filter:
    if (sos is None) == (b is None):
        raise ShapeError("Filter: give exactly one of sos (IIR second-order sections) and b (FIR taps)")
    if sos is not None:
        arr = np.array(sos, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 6 or arr.shape[0] < 1:
            raise ShapeError(f"sos: expected an (n, 6) array of second-order sections, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ShapeError("sos: coefficients must be finite")
        if np.any(arr[:, 3] == 0):
            raise ShapeError("sos: a0 (column 3) must be non-zero in every section")
        arr = arr / arr[:, 3:4]
        if not allow_unstable:
            check_stable(arr, "sos")
        design = {"kind": "literal", "allow_unstable": True} if allow_unstable else {"kind": "literal"}
        return _make_filter(arr, None, fs, design, name, description)
    taps = np.array(b, dtype=np.float64)
    if taps.ndim != 1 or taps.size < 1 or not np.all(np.isfinite(taps)):
        raise ShapeError("b: expected a non-empty 1-D array of finite FIR taps")
    return _make_filter(None, taps, fs, {"kind": "literal"}, name, description)


Filter._constructor = _filter_literal


# ------------------------------------------------------------------------- design
def _fc_arg(value: Any) -> Any:
    """A cut-off in Hz or a pair of band edges; a Quantity is converted to Hz (recorded as the
    plain number, so ``10 * u.mHz`` records and replays as ``0.01``)."""
    value = in_unit(value, u.Hz, "fc")
    if isinstance(value, (list, tuple, np.ndarray)):
        arr = real_values(value, "fc", "a cut-off frequency in Hz or a pair [f1, f2]", quantity_array=True)
        vals = [float(v) for v in arr.ravel()]
        return vals[0] if len(vals) == 1 else vals
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ShapeError(f"fc: expected a cut-off frequency in Hz or a pair [f1, f2], got {value!r}")
    return float(value)


def _check_fc(fc: Any, btype: str, fs: float) -> list[float]:
    edges = [fc] if isinstance(fc, float) else list(fc)
    want = 2 if btype in ("bandpass", "bandstop") else 1
    if len(edges) != want:
        raise ShapeError(f"fc: a {btype} filter needs {'a pair [f1, f2]' if want == 2 else 'one frequency'} "
                         f"in Hz, got {fc!r}")
    nyq = fs / 2.0
    if not all(np.isfinite(e) and 0.0 < e < nyq for e in edges):
        raise ShapeError(f"fc: cut-off frequencies must lie in (0, fs/2) = (0, {nyq}) Hz, got {fc!r}")
    if want == 2 and not edges[0] < edges[1]:
        raise ShapeError(f"fc: band edges must be increasing, got {fc!r}")
    return edges


def _order_arg(argument: str, lo: int, hi: int):
    def check(value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
            raise ShapeError(f"{argument}: expected an int in {lo}..{hi}, got {value!r}")
        return int(value)

    return check


def _opt_db(argument: str):
    def check(value: Any) -> float | None:
        if value is None:
            return None
        return positive_float(argument)(value)

    return check


@operation("dsp.iir", 1, normalize={"order": _order_arg("order", 1, 40), "fc": _fc_arg, "fs": positive_float("fs"),
                                    "kind": _choice("kind", _IIR_KINDS), "btype": _choice("btype", _BTYPES),
                                    "rp": _opt_db("rp"), "rs": _opt_db("rs"), "name": name_arg})
def iir(order: int, fc: Any, fs: float, kind: str = "butter", btype: str = "lowpass", rp: float | None = None,
        rs: float | None = None, name: str = "") -> Filter:
    """Design an IIR filter (LTPDA ``miir``) in second-order sections.

    Parameters
    ----------
    order : int
        Filter order (band filters have ``2 order`` poles), 1-40.
    fc : float or [f1, f2]
        Cut-off frequency in Hz (-3 dB for Butterworth; edge of the ripple band for
        Chebyshev I and elliptic; start of the stop band for Chebyshev II), or band edges.
        An astropy Quantity is converted to Hz (``10 * u.mHz`` is 0.01 Hz).
    fs : float
        Sampling frequency in Hz.
    kind : {"butter", "cheby1", "cheby2", "ellip", "bessel"}
        Butterworth, Chebyshev I (needs ``rp``), Chebyshev II (needs ``rs``), elliptic (needs
        both), Bessel (phase-normalised).
    btype : {"lowpass", "highpass", "bandpass", "bandstop"}
    rp : float, optional
        Pass-band ripple in dB.
    rs : float, optional
        Stop-band attenuation in dB.
    name : str
        Filter name (default ``<kind>_<btype>``).

    Returns
    -------
    Filter
        IIR filter designed by :func:`scipy.signal.iirfilter` (bilinear transform, ``output="sos"``).
    """
    from scipy.signal import iirfilter

    edges = _check_fc(fc, btype, fs)
    if kind in ("cheby1", "ellip") and rp is None:
        raise ShapeError(f"rp: a {kind} filter needs the pass-band ripple in dB")
    if kind in ("cheby2", "ellip") and rs is None:
        raise ShapeError(f"rs: a {kind} filter needs the stop-band attenuation in dB")
    if kind in ("butter", "bessel") and (rp is not None or rs is not None):
        raise ShapeError(f"rp, rs: not used by a {kind} filter (give None)")
    if kind == "cheby1" and rs is not None:
        raise ShapeError("rs: not used by a cheby1 filter (give None)")
    if kind == "cheby2" and rp is not None:
        raise ShapeError("rp: not used by a cheby2 filter (give None)")
    wn = edges[0] if len(edges) == 1 else edges
    sos = iirfilter(order, wn, rp=rp, rs=rs, btype=btype, ftype=kind, output="sos", fs=fs)
    design = {"kind": kind, "order": order, "fc": fc, "btype": btype, "rp": rp, "rs": rs}
    return _make_filter(sos, None, fs, design, name or f"{kind}_{btype}")


def _window_arg(value: Any) -> str:
    if not isinstance(value, str):
        raise ShapeError(f"window: expected a window name, got {value!r}")
    try:
        return canonical_name(value)
    except ValueError as exc:
        raise ShapeError(f"window: {exc}") from None


def _fir_taps(numtaps: int, edges: list[float], btype: str, fs: float, win: np.ndarray) -> np.ndarray:
    """Windowed-sinc FIR (the method of :func:`scipy.signal.firwin`), unit gain at the centre of
    the first pass band (DC for low-pass and band-stop, Nyquist for high-pass)."""
    c = [e / (fs / 2.0) for e in edges]
    pass_zero = btype in ("lowpass", "bandstop")
    pass_nyquist = (len(c) % 2 == 1) != pass_zero
    if pass_nyquist and numtaps % 2 == 0:
        raise ShapeError(f"numtaps: a {btype} FIR filter passes the Nyquist frequency and needs an odd "
                         f"number of taps, got {numtaps}")
    bands = ([0.0] if pass_zero else []) + c + ([1.0] if pass_nyquist else [])
    pairs = np.asarray(bands).reshape(-1, 2)
    m = np.arange(numtaps) - 0.5 * (numtaps - 1)
    h = np.zeros(numtaps)
    for left, right in pairs:
        h += right * np.sinc(right * m) - left * np.sinc(left * m)
    h *= win
    left, right = pairs[0]
    scale_f = 0.0 if left == 0 else (1.0 if right == 1 else 0.5 * (left + right))
    h /= np.sum(h * np.cos(np.pi * m * scale_f))
    return h


@operation("dsp.fir", 1, normalize={"numtaps": _order_arg("numtaps", 2, 1 << 20), "fc": _fc_arg,
                                    "fs": positive_float("fs"), "btype": _choice("btype", _BTYPES),
                                    "window": _window_arg, "psll": _opt_db("psll"), "name": name_arg})
def fir(numtaps: int, fc: Any, fs: float, btype: str = "lowpass", window: str = "hamming",
        psll: float | None = None, name: str = "") -> Filter:
    """Design a linear-phase FIR filter by the window method (LTPDA ``mfir``).

    Parameters
    ----------
    numtaps : int
        Number of taps (filter length); odd for high-pass and band-stop filters.
    fc : float or [f1, f2]
        Cut-off frequency in Hz (-6 dB point), or band edges. An astropy Quantity is
        converted to Hz.
    fs : float
        Sampling frequency in Hz.
    btype : {"lowpass", "highpass", "bandpass", "bandstop"}
    window : str
        LTPDA window (symmetric form), e.g. "hamming" (as :func:`scipy.signal.firwin`), "bh92",
        "kaiser" (with ``psll``).
    psll : float, optional
        Kaiser side-lobe level in dB.
    name : str
        Filter name (default ``fir_<btype>``).

    Returns
    -------
    Filter
        FIR filter; delay ``(numtaps - 1) / 2`` samples.
    """
    edges = _check_fc(fc, btype, fs)
    try:
        win = get_window(window, numtaps, psll=psll, sym=True)
    except ValueError as exc:
        raise ShapeError(f"window: {exc}") from None
    taps = _fir_taps(numtaps, edges, btype, fs, win)
    design = {"kind": "window", "numtaps": numtaps, "fc": fc, "btype": btype, "window": window, "psll": psll}
    return _make_filter(None, taps, fs, design, name or f"fir_{btype}")


# ------------------------------------------------------------------------- response
def _freqs(f: Any, fs: float) -> np.ndarray:
    if f is None:
        return np.linspace(0.0, fs / 2.0, 1024)
    if isinstance(f, FrequencySeries):
        return np.array(f.f)
    if isinstance(f, (int, np.integer)) and not isinstance(f, bool):
        if f < 2:
            raise ShapeError(f"f: expected at least 2 frequencies, got {f}")
        return np.linspace(0.0, fs / 2.0, int(f))
    arr = np.array(real_values(f, "f", "frequencies in Hz, a count, or a FrequencySeries",
                               quantity_array=True)).reshape(-1)
    if arr.size < 1 or not np.all(np.isfinite(arr)) or np.any(arr < 0) or np.any(np.diff(arr) <= 0):
        raise ShapeError("f: frequencies must be finite, >= 0 Hz and strictly increasing")
    return arr


def frequency_response(flt: Filter, f: np.ndarray) -> np.ndarray:
    """``H(e^{2πi f/fs})`` of ``flt`` at frequencies ``f`` [Hz] (plain array; no history)."""
    zi = np.exp(-2j * np.pi * np.asarray(f, dtype=np.float64) / flt.fs)  # z^-1
    if flt.is_fir:
        return np.polynomial.polynomial.polyval(zi, flt.b)
    h = np.ones(zi.shape, dtype=np.complex128)
    for b0, b1, b2, a0, a1, a2 in flt.sos:
        h *= (b0 + zi * (b1 + zi * b2)) / (a0 + zi * (a1 + zi * a2))
    return h


@operation("dsp.response", 1, normalize={"f": hz_arg("f")})
def response(flt: Filter, f: Any = None) -> FrequencySeries:
    """Complex frequency response of a filter.

    Parameters
    ----------
    flt : Filter
    f : array_like, int, FrequencySeries or None
        Frequencies in Hz (an astropy Quantity is converted to Hz); a count ``n`` (``n``
        points from 0 to fs/2); a FrequencySeries (its frequencies); None: 1024 points from 0
        to fs/2.

    Returns
    -------
    FrequencySeries
        Complex, dimensionless ``response(<name>)`` with ``fs`` of the filter.
    """
    if not isinstance(flt, Filter):
        raise TypeError(f"flt: expected a Filter, got {type(flt).__name__}")
    freqs = _freqs(f, flt.fs)
    h = frequency_response(flt, freqs)
    return FrequencySeries._make(f=frozen(freqs), y=frozen(np.ascontiguousarray(h)), dy=None, units=DIMENSIONLESS,
                                 enbw=None, navs=None, fs=flt.fs, name=f"response({flt.name})", description="")


# ------------------------------------------------------------------------- filtering
def _check_pair(ts: Any, flt: Any) -> tuple[TimeSeries, Filter]:
    if not isinstance(ts, TimeSeries):
        raise TypeError(f"ts: expected a TimeSeries, got {type(ts).__name__}")
    if not isinstance(flt, Filter):
        raise TypeError(f"flt: expected a Filter, got {type(flt).__name__}")
    if abs(ts.fs - flt.fs) > 1e-12 * ts.fs:
        raise ShapeError(f"filter {flt.name!r} is designed for fs = {flt.fs} Hz but series {ts.name!r} is sampled "
                         f"at {ts.fs} Hz (design it for {ts.fs} Hz or resample the series)")
    if len(ts) == 0:
        raise ShapeError(f"ts: series {ts.name!r} is empty; there is nothing to filter")
    if not np.all(np.isfinite(ts.y)):
        raise ShapeError(f"ts: series {ts.name!r} contains NaN or inf; filters need finite data")
    return ts, flt


def _finite_output(y: np.ndarray, ts: TimeSeries, flt: Filter) -> np.ndarray:
    if not np.all(np.isfinite(y)):
        raise ShapeError(f"filter {flt.name!r} turned series {ts.name!r} into inf/NaN (an unstable or overflowing "
                         "filter); check its poles (lp.dsp.filters.poles(flt.sos))")
    return y


@operation("dsp.filter", 1, normalize={"initial": _choice("initial", ("zero", "steady"))})
def filter(ts: TimeSeries, flt: Filter, initial: str = "zero") -> TimeSeries:
    """Filter a series causally (``scipy.signal.sosfilt`` / ``lfilter``).

    Parameters
    ----------
    ts : TimeSeries
        Finite series at the filter's ``fs``.
    flt : Filter
    initial : {"zero", "steady"}
        Zero initial state, or the steady state of a constant input equal to the first sample
        (no start-up transient for a series that starts at an offset).

    Returns
    -------
    TimeSeries
        ``filter(<name>)``, same grid and units; ``dy`` dropped.
    """
    from scipy import signal

    ts, flt = _check_pair(ts, flt)
    y0 = ts.y[0] if len(ts) else 0.0
    x = np.array(ts.y)  # scipy's filters want writeable buffers
    if flt.is_fir:
        b = np.array(flt.b)
        if initial == "steady":
            zi = signal.lfilter_zi(b, [1.0]) * y0
            y, _ = signal.lfilter(b, [1.0], x, zi=zi)
        else:
            y = signal.lfilter(b, [1.0], x)
    else:
        sos = np.array(flt.sos)
        if initial == "steady":
            y, _ = signal.sosfilt(sos, x, zi=signal.sosfilt_zi(sos) * y0)
        else:
            y = signal.sosfilt(sos, x)
    y = _finite_output(y, ts, flt)
    return ts._replace(y=frozen(np.ascontiguousarray(y)), dy=None, name=f"filter({ts.name})")


@operation("dsp.filtfilt", 1, normalize={"padtype": lambda v: v if v is None else
                                         _choice("padtype", ("odd", "even", "constant"))(v)})
def filtfilt(ts: TimeSeries, flt: Filter, padtype: str | None = "odd", padlen: int | None = None) -> TimeSeries:
    """Zero-phase filtering: forward and backward (``scipy.signal.sosfiltfilt`` / ``filtfilt``).

    The response is ``|H(f)|²`` with no phase shift. The ends are extended by ``padlen``
    samples (scipy's default ``3 * (2 * sections + 1)`` for IIR, ``3 * numtaps`` for FIR) of
    odd, even or constant extension (``padtype``; None for no extension).

    Returns
    -------
    TimeSeries
        ``filtfilt(<name>)``, same grid and units; ``dy`` dropped.
    """
    from scipy import signal

    ts, flt = _check_pair(ts, flt)
    if padlen is not None and (isinstance(padlen, bool) or not isinstance(padlen, (int, np.integer)) or padlen < 0):
        raise ShapeError(f"padlen: expected an int >= 0 or None, got {padlen!r}")
    try:
        x = np.array(ts.y)  # scipy's filters want writeable buffers
        if flt.is_fir:
            y = signal.filtfilt(np.array(flt.b), [1.0], x, padtype=padtype, padlen=padlen)
        else:
            y = signal.sosfiltfilt(np.array(flt.sos), x, padtype=padtype, padlen=padlen)
    except ValueError as exc:
        raise ShapeError(f"filtfilt: series {ts.name!r} ({len(ts)} samples): {exc}") from None
    y = _finite_output(y, ts, flt)
    return ts._replace(y=frozen(np.ascontiguousarray(y)), dy=None, name=f"filtfilt({ts.name})")
