"""Boundaries of the signal-processing operations, found by a probe of dsp (session 13).

Silently wrong before: a Quantity cut-off or frequency axis lost its unit (10 mHz was used as
10 Hz); ``join``, ``lincom`` and ``interpolate`` onto a grid dropped a partner's epoch;
``lincom`` ignored a Constant coefficient's uncertainty; ``window(sym="False")`` gave the
symmetric window; a polynomial detrend through every sample (``detrend``, ``dtfe``, the Welch
and LPSD segments) returned rounding noise (a PSD of 1e-32); complex or Quantity window
arrays were cast. Raw Python errors before: ``xcorr(None)``, non-numeric ``fc``, table models,
``sine`` and ``pzresp`` input, ``join(name=5)`` (then ``lp.save`` crashed), and a fractional
``delay`` beyond the record (a 75 GiB allocation).

Oracles: astropy's ``to_value`` for conversions, the rule of arithmetic for epochs and
first-order propagation (``c * a`` with uncertainties), scipy (welch, windows), numpy's
polynomial fit, an explicit Lagrange interpolation formula, and ``lp.replay`` for bit-exact
replays of the converted parameters.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile

import astropy.units as u
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import signal

import ltpda_py as lp
from ltpda_py.core.errors import ShapeError, UnitError
from ltpda_py.core.registry import registered
from ltpda_py.dsp import filters, select, spectral, timegrid, timeops
from ltpda_py.dsp.correlation import xcorr
from ltpda_py.dsp.dtfe import dtfe
from ltpda_py.dsp.pzmodel import pzresp
from ltpda_py.dsp.select import join
from ltpda_py.dsp.spectrogram import spectrogram
from ltpda_py.dsp.timegrid import lincom
from ltpda_py.dsp.timeops import delay, detrend, interpolate, window

E = "2020-01-01T00:00:00Z"
R = np.random.default_rng(13)
X = R.standard_normal(512)


def _ts(y, *, epoch=None, t0=0.0, fs=1.0, dy=None, units="m", name="s"):
    return lp.TimeSeries(y, fs=fs, t0=t0, units=units, epoch=epoch, dy=dy, name=name)


# ----------------------------------------------------------------------- Quantity parameters
@settings(max_examples=25, deadline=None)
@given(st.floats(1.0, 4000.0))
def test_iir_and_fir_convert_a_quantity_cutoff_to_hz(mhz):
    q = mhz * u.mHz
    hz = q.to_value(u.Hz)
    a, b = filters.iir(order=2, fc=q, fs=10.0), filters.iir(order=2, fc=hz, fs=10.0)
    assert a.history.node.params["fc"] == hz and type(a.history.node.params["fc"]) is float
    assert np.array_equal(a.sos, b.sos) and a.history.node.id == b.history.node.id
    g = filters.fir(numtaps=11, fc=np.array([mhz]) * u.mHz, fs=10.0)
    assert np.array_equal(g.b, filters.fir(numtaps=11, fc=hz, fs=10.0).b)


def test_quantity_cutoff_replays_bit_for_bit_and_band_edges_convert():
    flt = filters.iir(order=3, fc=[10.0, 200.0] * u.mHz, fs=1.0, btype="bandpass")
    assert flt.design["fc"] == [0.01, 0.2]
    y = lp.dsp.filters.filter(_ts(X), flt)
    again = lp.replay(y, rerecord=True)
    assert again.y.tobytes() == y.y.tobytes()
    with pytest.raises(UnitError, match="^fc: "):
        filters.iir(order=2, fc=10 * u.s, fs=1.0)
    with pytest.raises(UnitError, match="^fc: "):  # angular frequency: no silent 2π
        filters.iir(order=2, fc=0.1 * u.rad / u.s, fs=1.0)


@pytest.mark.parametrize("fc, error", [([10 * u.mHz], UnitError), (["a"], ShapeError), ([0.1, "b"], ShapeError),
                                       (np.array([0.1 + 1j]), ShapeError), ([[0.1], [0.2, 0.3]], ShapeError)])
def test_bad_cutoff_lists_are_the_librarys_errors(fc, error):
    with pytest.raises(error, match="^fc: "):
        filters.iir(order=2, fc=fc, fs=1.0)


def test_dtfe_response_pzresp_sine_interpolate_convert_quantities():
    t = np.arange(2000.0)
    x = _ts(np.sin(2 * np.pi * 0.1 * t), units="W", name="x")
    y = _ts(2 * np.sin(2 * np.pi * 0.1 * t), units="K", name="y")
    fq = np.array([100.0, 200.0]) * u.mHz
    r = dtfe(x, y, f=fq)
    assert np.array_equal(r.f, fq.to_value(u.Hz)) and np.array_equal(r.y, dtfe(x, y, f=[0.1, 0.2]).y)
    assert lp.replay(r, rerecord=True).y.tobytes() == r.y.tobytes()
    flt = filters.iir(order=2, fc=0.1, fs=1.0)
    assert np.array_equal(filters.response(flt, fq).f, [0.1, 0.2])
    assert np.array_equal(pzresp(fq, poles=[0.05]).y, pzresp([0.1, 0.2], poles=[0.05]).y)
    s = lp.waveform.sine(fs=10.0, nsecs=10.0, f=500 * u.mHz)
    assert np.array_equal(s.y, lp.waveform.sine(fs=10.0, nsecs=10.0, f=0.5).y)
    np.testing.assert_allclose(s.y, np.sin(2 * np.pi * 0.5 * np.arange(100) / 10.0), rtol=0, atol=1e-13)
    ip = interpolate(_ts(np.arange(10.0)), t=[1500.0, 2500.0] * u.ms)
    assert np.array_equal(ip.x, [1.5, 2.5]) and np.array_equal(ip.y, [1.5, 2.5])
    with pytest.raises(UnitError, match="^f: "):
        dtfe(x, y, f=[1.0, 2.0] * u.m)


@pytest.mark.parametrize("call, argument", [
    (lambda: lp.waveform.sine(fs=1.0, nsecs=10.0, f="x"), "f"),
    (lambda: lp.waveform.sine(fs=1.0, nsecs=10.0, f=0.1, amplitude=["a"]), "amplitude"),
    (lambda: lp.waveform.sine(fs=1.0, nsecs=10.0, f=0.1, amplitude=[1 + 1j]), "amplitude"),
    (lambda: pzresp(["a"], poles=[1.0]), "f"),
    (lambda: pzresp([[1.0, 2.0], [3.0]], poles=[1.0]), "f"),
    (lambda: dtfe(_ts(X), _ts(X), f=["a"]), "f"),
])
def test_non_numeric_frequencies_and_amplitudes_are_shape_errors(call, argument):
    with pytest.raises(ShapeError, match=f"^{argument}: "):
        call()


# ----------------------------------------------------------------------- noise table models
def test_colored_table_model_converts_quantity_frequencies_and_refuses_the_rest():
    model = {"kind": "table", "f": np.array([10.0, 200.0]) * u.mHz, "psd": [1.0, 2.0]}
    a = lp.noise.colored(fs=1.0, nsecs=64.0, psd=model, seed=1)
    b = lp.noise.colored(fs=1.0, nsecs=64.0, psd={"kind": "table", "f": [0.01, 0.2], "psd": [1.0, 2.0]}, seed=1)
    assert a.history.node.id == b.history.node.id and np.array_equal(a.y, b.y)
    p = lp.noise.colored(fs=1.0, nsecs=64.0, psd={"kind": "powerlaw", "level": 1.0, "f0": 5 * u.mHz}, seed=1)
    assert p.history.node.params["psd"]["f0"] == (5 * u.mHz).to_value(u.Hz)
    bad = [({"kind": "table", "f": ["a", "b"], "psd": [1.0, 1.0]}, ShapeError, r"psd\['f'\]"),
           ({"kind": "table", "f": [1.0, 2.0], "psd": None}, ShapeError, r"psd\['psd'\]"),
           ({"kind": "table", "f": [1.0, 2.0], "psd": [1.0, 2.0] * u.m**2 / u.Hz}, UnitError, r"psd\['psd'\]"),
           ({"kind": "table", "f": [1 * u.Hz, 2 * u.Hz], "psd": [1.0, 1.0]}, UnitError, r"psd\['f'\]"),
           ({"kind": "table", "f": [1.0, 2.0] * u.s, "psd": [1.0, 1.0]}, UnitError, r"psd\['f'\]"),
           ({"kind": "powerlaw", "level": 1.0 * u.m**2 / u.Hz}, UnitError, r"psd\['level'\]"),
           ({"kind": ["table"]}, ShapeError, "psd: unknown model kind")]
    for m, error, match in bad:
        with pytest.raises(error, match=f"^{match}"):
            lp.noise.colored(fs=1.0, nsecs=10.0, psd=m, seed=1)


# ----------------------------------------------------------------------- epochs
def test_join_lincom_interpolate_take_a_partners_epoch_as_arithmetic_does():
    a = _ts(np.ones(10), name="a")  # relative axis
    b = _ts(np.ones(10), t0=10.0, epoch=E, name="b")
    c = _ts(2 * np.ones(10), epoch=E, name="c")
    rule = (a + c).epoch  # the oracle: arithmetic
    assert rule == E
    assert join([a, b]).epoch == join([b, a]).epoch == rule
    assert lincom([a, c], [1, 1]).epoch == lincom([c, a], [1, 1]).epoch == rule
    grid = _ts(np.zeros(10), fs=2.0, t0=3.0, epoch=E, name="grid")
    r = interpolate(_ts(np.arange(20.0), name="rel"), t=grid)
    assert (r.fs, r.t0, r.epoch) == (2.0, 3.0, E)
    assert interpolate(_ts(np.arange(20.0), epoch=E), t=_ts(np.zeros(10), fs=2.0, t0=3.0)).epoch == E
    for obj in (join([a, b]), lincom([a, c], [1, 1]), r):
        assert lp.replay(obj).epoch == E


def test_version_1_of_join_lincom_interpolate_is_kept_for_replay():
    ops = registered()
    for op in ("dsp.join", "dsp.lincom", "dsp.interpolate"):
        assert ops[op] == [1, 2]
    a, b = _ts(np.ones(10), name="a", dy=0.1), _ts(np.ones(10), t0=10.0, epoch=E, name="b")
    old = [select.join_v1([a, b]), timegrid.lincom_v1([a], [lp.Constant(2.0, dy=0.5)]),
           timeops.interpolate_v1(_ts(np.arange(20.0)), t=_ts(np.zeros(10), fs=2.0, epoch=E))]
    assert old[0].epoch is None and old[2].epoch is None and np.allclose(old[1].dy, 0.2)
    for obj in old:
        assert obj.history.node.version == 1
        lp.replay(obj, rerecord=True)


# ----------------------------------------------------------------------- lincom uncertainties
@settings(max_examples=30, deadline=None)
@given(st.floats(-5, 5), st.floats(0, 2), st.floats(-5, 5), st.floats(0, 2), st.booleans())
def test_lincom_propagates_coefficient_uncertainties_to_first_order(c1, dc1, c2, dc2, with_dy):
    a = _ts(R.standard_normal(6), dy=0.1 if with_dy else None, name="a")
    b = _ts(R.standard_normal(6), units="mm", dy=0.3, name="b")
    k1, k2 = lp.Constant(c1, dy=dc1), lp.Constant(c2, units="", dy=dc2)
    got = lincom([a, b], [k1, k2])
    oracle = k1 * a + k2 * b  # arithmetic: first-order propagation, b converted to m
    assert got.units == oracle.units
    np.testing.assert_allclose(got.y, oracle.y, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(got.dy, oracle.dy, rtol=1e-12, atol=1e-15)
    var = (c1 * (0.1 if with_dy else 0.0)) ** 2 + (a.y * dc1) ** 2 + (1e-3 * c2 * 0.3) ** 2 + (1e-3 * b.y * dc2) ** 2
    np.testing.assert_allclose(got.dy, np.sqrt(var), rtol=1e-12, atol=1e-15)


def test_lincom_without_any_uncertainty_has_none_and_a_coefficient_dy_alone_counts():
    b = _ts(np.ones(4), name="b")
    assert lincom([b], [2.0]).dy is None
    np.testing.assert_allclose(lincom([b], [lp.Constant(2.0, dy=0.5)]).dy, 0.5)


# ----------------------------------------------------------------------- window(sym=)
@pytest.mark.parametrize("sym", ["False", 2, 0, None])
def test_window_sym_must_be_a_bool(sym):
    with pytest.raises(ShapeError, match="^sym: expected True or False"):
        window(_ts(np.ones(8)), sym=sym)


def test_window_sym_false_is_the_periodic_window():
    w = window(_ts(np.ones(8)), win="hanning", sym=np.bool_(False)).y
    np.testing.assert_allclose(w, signal.get_window("hann", 8, fftbins=True), atol=1e-15)


# ----------------------------------------------------------------------- detrend orders
@pytest.mark.parametrize("order", [0, 1, 3, 9])
def test_detrend_needs_more_than_order_plus_one_samples(order):
    with pytest.raises(ShapeError, match="^order: a polynomial of degree"):
        detrend(_ts(R.standard_normal(order + 1)), order=order)
    y = R.standard_normal(order + 2)
    got = detrend(_ts(y), order=order).y
    k = np.arange(order + 2.0)
    fit = np.polynomial.polynomial.polyval(k, np.polynomial.polynomial.polyfit(k, y, order))
    np.testing.assert_allclose(got, y - fit, atol=1e-9)


def test_dtfe_refuses_a_detrend_through_every_sample():
    with pytest.raises(ShapeError, match="^detrend_order: "):
        dtfe(_ts(X[:4]), _ts(X[4:8]), f=[0.1], detrend_order=3)


@pytest.mark.parametrize("call", [
    lambda ts: ts.psd(nfft=10, window="hanning", detrend_order=9),
    lambda ts: ts.psd(nfft=8, window="hanning", detrend_order=9),
    lambda ts: ts.asd(nfft=2, detrend_order=1),
    lambda ts: spectral.tfe(ts, ts, nfft=4, detrend_order=3),
    lambda ts: spectrogram(ts, nfft=8, window="hanning", detrend_order=9),
    lambda ts: ts.lpsd(Jdes=30, detrend_order=9),
])
def test_welch_and_lpsd_refuse_segments_a_detrend_fits_exactly(call):
    ts = _ts(R.standard_normal(1000), fs=10.0)
    with pytest.raises(ShapeError, match="^detrend_order: a polynomial of degree"):
        call(ts)


def test_welch_with_one_sample_more_than_the_fit_agrees_with_scipy():
    ts = _ts(X, fs=10.0)
    p = ts.psd(nfft=3, window="rectangular", overlap=0.0, detrend_order=1)
    f, ref = signal.welch(X, fs=10.0, window="boxcar", nperseg=3, noverlap=0, detrend="linear")
    np.testing.assert_allclose(p.f, f)
    np.testing.assert_allclose(p.y, ref, rtol=1e-12, atol=1e-14 * ref.max())  # (DC: rounding of 0)


# ----------------------------------------------------------------------- window arrays
def test_psd_window_arrays_must_be_real_plain_weights():
    ts = _ts(X)
    w = np.hanning(512)
    for bad in (w * (1 + 3j), w * 1j):
        with pytest.raises(ShapeError, match="^window: .*complex"):
            ts.psd(window=bad)
    with pytest.raises(UnitError, match=r"^window: .*\[m\]"):
        ts.psd(window=w * u.m)
    with pytest.raises(ShapeError, match="^window: "):
        ts.psd(window=["a"] * 512)
    p = ts.psd(window=list(w))  # real arrays and lists as before: scipy's welch with that window
    _, ref = signal.welch(X, fs=1.0, window=w, nperseg=512, detrend="constant")
    np.testing.assert_allclose(p.y, ref, rtol=1e-12)


# ----------------------------------------------------------------------- xcorr, join(name=)
def test_xcorr_x_none_is_a_type_error_naming_x():
    for bad in (None, np.arange(4.0)):
        with pytest.raises(TypeError, match="^x: expected a TimeSeries"):
            xcorr(bad)
    with pytest.raises(TypeError, match="^y: "):
        xcorr(_ts(X), np.arange(4.0))


def test_join_name_is_checked_like_every_name():
    a, b = _ts(np.ones(3), name="a"), _ts(np.ones(3), t0=3.0, name="b")
    for bad in (5, ".."):
        with pytest.raises(ShapeError, match="^name: "):
            join([a, b], name=bad)
    j = join([a, b], name="ab")
    assert j.name == "ab" and join([a, b]).name == "a"
    with tempfile.TemporaryDirectory() as d:
        lp.save(j, os.path.join(d, "j.nc"))


# ----------------------------------------------------------------------- fractional delays
@contextlib.contextmanager
def _address_space_headroom(extra: int = 2 << 30):
    """Cap the process's address space at its current size + ``extra`` (so that a huge
    allocation fails at once instead of swapping the machine); restored afterwards."""
    resource = pytest.importorskip("resource")
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    with open("/proc/self/status") as fh:
        vm = next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmSize:"))
    limit = vm + extra if hard == resource.RLIM_INFINITY else min(vm + extra, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs /proc (Linux)")
def test_delay_far_beyond_the_record_does_not_allocate_it():
    ts = _ts(np.arange(100.0))
    with _address_space_headroom():
        for d in (1e10 + 0.5, -1e10 - 0.5):
            r = delay(ts, d, method="lagrange")
            assert np.array_equal(r.y, np.zeros(100)) and not np.signbit(r.y).any()
            with pytest.raises(ShapeError, match="^seconds: a fractional delay"):
                delay(ts, d, method="fft")


def test_fft_delay_within_the_record_is_still_computed():
    ts = _ts(X[:100])
    assert np.any(delay(ts, 99.5).y != 0)
    with pytest.raises(ShapeError, match="^seconds: "):
        delay(ts, 100.5)


def _lagrange_oracle(y: np.ndarray, d: float, order: int) -> np.ndarray:
    """Lagrange interpolation of the zero-extended record at ``k - d`` over the ``order + 1``
    samples centred on it (explicit basis polynomials)."""
    n = y.size
    out = np.zeros(n)
    for k in range(n):
        t = k - d
        j0 = math.floor(t - order / 2 + 0.5)
        for m in range(order + 1):
            if 0 <= j0 + m < n:
                w = 1.0
                for q in range(order + 1):
                    if q != m:
                        w *= (t - (j0 + q)) / (m - q)
                out[k] += y[j0 + m] * w
    return out


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 24), st.integers(1, 7), st.floats(-40.0, 40.0), st.data())
def test_lagrange_delay_matches_the_interpolation_formula_inside_and_beyond_the_record(n, order, d, data):
    if abs(d - round(d)) < 1e-6:
        d += 0.25
    y = np.array(data.draw(st.lists(st.floats(-1, 1), min_size=n, max_size=n)))
    got = delay(_ts(y), d, method="lagrange", order=order).y
    ref = _lagrange_oracle(y, d, order)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    if abs(d) > n + order:
        assert np.array_equal(got, np.zeros(n))
