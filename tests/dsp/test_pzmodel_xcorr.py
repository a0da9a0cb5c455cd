"""Pole/zero filters, impulse responses, FFT filtering, filter banks and xcorr (issue 12).

Oracles: the exact frequency warping of the bilinear transform (the digital response at f is
the analogue one at (fs/pi) tan(pi f / fs)), the analogue response written out by hand and by
scipy.signal.freqs_zpk, the closed-form impulse response of a one-pole filter, scipy.signal
lfilter/sosfilt, numpy.correlate.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

import ltpda_py as lp
from ltpda_py.dsp import pzmodel as pz
from ltpda_py.dsp.correlation import xcorr
from ltpda_py.dsp.filters import frequency_response, poles

FS = 10.0
POLES = [0.1, [1.0, 5.0]]
ZEROS = [0.5]


def test_pzresp_matches_hand_formula_and_scipy() -> None:
    f = np.logspace(-3, 0.5, 200)
    r = pz.pzresp(f, poles=POLES, zeros=ZEROS, gain=3.0)
    s = 2j * np.pi * f
    w1, w2, wz = 2 * np.pi * 0.1, 2 * np.pi * 1.0, 2 * np.pi * 0.5
    hand = 3.0 * (1 + s / wz) / ((1 + s / w1) * (1 + s / (w2 * 5.0) + (s / w2) ** 2))
    np.testing.assert_allclose(r.y, hand, rtol=1e-12)
    z, p, k = pz._analog_zpk(POLES, ZEROS, 3.0)
    _, hs = signal.freqs_zpk(z, p, k, worN=2 * np.pi * f)
    np.testing.assert_allclose(r.y, hs, rtol=1e-10)
    assert abs(r.y[0]) == pytest.approx(3.0, rel=1e-4)  # DC gain
    peak = f[np.argmax(np.abs(r.y))]
    assert peak == pytest.approx(1.0, rel=0.05)  # Q = 5 resonance at 1 Hz


def test_pzfilter_is_the_bilinear_transform_with_its_warping(tmp_path) -> None:
    flt = pz.pzfilter(poles=POLES, zeros=ZEROS, gain=3.0, fs=FS)
    assert np.all(np.abs(poles(flt.sos)) < 1)
    f = np.linspace(0.0, 4.0, 300)
    fa = FS / np.pi * np.tan(np.pi * f / FS)
    s = 2j * np.pi * fa
    w1, w2, wz = 2 * np.pi * 0.1, 2 * np.pi * 1.0, 2 * np.pi * 0.5
    analog = 3.0 * (1 + s / wz) / ((1 + s / w1) * (1 + s / (w2 * 5.0) + (s / w2) ** 2))
    np.testing.assert_allclose(frequency_response(flt, f), analog, rtol=1e-9, atol=1e-12)
    again = lp.replay(flt)
    np.testing.assert_array_equal(again.sos, flt.sos)
    lp.save(flt, tmp_path / "f.nc")
    assert lp.load(tmp_path / "f.nc").history.node.id == flt.history.node.id


def test_pzfilter_refuses_bad_models() -> None:
    with pytest.raises(lp.ShapeError, match="Nyquist"):
        pz.pzfilter(poles=[6.0], fs=FS)
    with pytest.raises(lp.ShapeError, match="improper"):
        pz.pzfilter(poles=[0.1], zeros=[0.2, 0.3], fs=FS)
    with pytest.raises(lp.ShapeError, match="poles"):
        pz.pzfilter(poles=[-1.0], fs=FS)
    with pytest.raises(lp.ShapeError, match="Q"):
        pz.pzfilter(poles=[[1.0, 0.0]], fs=FS)


def test_impresp_of_one_pole_filter_is_geometric() -> None:
    a = 0.9
    flt = lp.dsp.filters.Filter(sos=[[1 - a, 0.0, 0.0, 1.0, -a, 0.0]], fs=2.0, name="ema")
    h = flt.impresp(50)
    np.testing.assert_allclose(h.y, (1 - a) * a ** np.arange(50), rtol=1e-12)
    assert h.fs == 2.0 and h.units == lp.Constant(1.0).units
    np.testing.assert_array_equal(lp.replay(h).y, h.y)


def test_fftfilt_equals_causal_filtering() -> None:
    x = lp.noise.white(fs=FS, nsecs=200.0, sigma=1.0, units="m", seed=4, name="x")
    fir = lp.dsp.filters.fir(numtaps=31, fc=1.0, fs=FS)
    np.testing.assert_allclose(x.fftfilt(fir).y, signal.lfilter(np.array(fir.b), [1.0], x.y.copy()),
                               rtol=1e-10, atol=1e-12)
    iir = lp.dsp.filters.iir(order=4, fc=1.0, fs=FS)  # decays well within N samples
    y = x.fftfilt(iir)
    np.testing.assert_allclose(y.y, signal.sosfilt(np.array(iir.sos), x.y.copy()), rtol=1e-9, atol=1e-11)
    assert y.units == x.units
    np.testing.assert_array_equal(lp.replay(y).y, y.y)


def test_filterbank_parallel_sums_and_series_cascades() -> None:
    x = lp.noise.white(fs=FS, nsecs=100.0, sigma=1.0, units="m", seed=5, name="x")
    f1 = lp.dsp.filters.iir(order=2, fc=1.0, fs=FS)
    f2 = lp.dsp.filters.iir(order=2, fc=2.0, fs=FS, btype="highpass")
    par = x.filterbank([f1, f2])
    ref = signal.sosfilt(np.array(f1.sos), x.y.copy()) + signal.sosfilt(np.array(f2.sos), x.y.copy())
    np.testing.assert_allclose(par.y, ref, rtol=1e-12, atol=1e-14)
    ser = x.filterbank([f1, f2], kind="series")
    ref2 = signal.sosfilt(np.array(f2.sos), signal.sosfilt(np.array(f1.sos), x.y.copy()))
    np.testing.assert_allclose(ser.y, ref2, rtol=1e-12, atol=1e-14)
    assert len(par.history.node.inputs) == 3  # the series and both filters, one node
    np.testing.assert_array_equal(lp.replay(ser).y, ser.y)
    with pytest.raises(lp.ShapeError, match="kind"):
        x.filterbank([f1], kind="tree")
    with pytest.raises(lp.ShapeError, match="designed for"):
        x.filterbank([lp.dsp.filters.iir(order=2, fc=1.0, fs=20.0)])


def test_xcorr_against_numpy_and_lag_sign(tmp_path) -> None:
    rng = np.random.default_rng(8)
    base = rng.normal(size=500)
    y = lp.TimeSeries(base, fs=FS, units="m", name="y")
    x = lp.TimeSeries(np.roll(base, 7), fs=FS, units="V", name="x")  # x(t) = y(t - 0.7 s)
    r = xcorr(x, y)
    np.testing.assert_allclose(r.y, np.correlate(x.y, y.y, mode="full"), rtol=1e-10, atol=1e-10)
    assert r.x[np.argmax(r.y)] == pytest.approx(0.7)
    assert str(r.units) in ("m V", "V m")
    c = x.xcorr(None, maxlag=20, scale="coeff")
    assert c.y[20] == pytest.approx(1.0) and c.x[0] == pytest.approx(-2.0) and c.units == lp.Constant(1.0).units
    ub = xcorr(x, y, maxlag=3, scale="unbiased")
    full = np.correlate(x.y, y.y, mode="full")[499 - 3:499 + 4]
    np.testing.assert_allclose(ub.y, full / (500 - np.abs(np.arange(-3, 4))), rtol=1e-10)
    np.testing.assert_array_equal(lp.replay(ub).y, ub.y)
    with pytest.raises(lp.ShapeError, match="maxlag"):
        xcorr(x, y, maxlag=500)
    with pytest.raises(lp.ShapeError, match="scale"):
        xcorr(x, y, scale="norm")


def test_dtfe_shift_theorem_and_direct_sum(tmp_path) -> None:
    from ltpda_py.dsp.dtfe import dtfe

    rng = np.random.default_rng(9)
    base = rng.normal(size=400)
    x = lp.TimeSeries(base, fs=FS, units="V", name="x")
    y = lp.TimeSeries(2.0 * np.roll(base, 3), fs=FS, units="m", name="y")
    fk = np.arange(1, 150) * FS / 400  # DFT bins: a circular shift is exactly a phase factor
    t = dtfe(x, y, fk, window="rectangular", detrend_order=-1)
    np.testing.assert_allclose(t.y, 2.0 * np.exp(-2j * np.pi * fk * 3 / FS), rtol=1e-9)
    assert t.units == lp.TimeSeries([1.0], units="m").units / x.units
    f2 = [0.123, 1.7]  # off-bin, BH92 and mean removal: a direct sum as oracle
    w = lp.dsp.windows.get_window("bh92", 400)
    n = np.arange(400)
    X = [np.sum(w * (x.y - x.y.mean()) * np.exp(-2j * np.pi * f * n / FS)) for f in f2]
    Y = [np.sum(w * (y.y - y.y.mean()) * np.exp(-2j * np.pi * f * n / FS)) for f in f2]
    np.testing.assert_allclose(x.dtfe(y, f2).y, np.array(Y) / np.array(X), rtol=1e-10)
    np.testing.assert_array_equal(lp.replay(t).y, t.y)
    with pytest.raises(lp.ShapeError, match="f"):
        dtfe(x, y, [1.0, 0.5])
