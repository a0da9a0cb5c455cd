"""Spectral operations on TimeSeries (Welch and LPSD) as recorded analysis-object operations.

Oracles: scipy.signal.welch / csd / coherence with scipy's own window functions; the white-
noise level 2σ²/fs with its chi-square spread; Parseval's theorem written out with numpy;
the amplitude of a sine written into the data; the frequency response of a scipy-designed
IIR filter (scipy.signal.sosfreqz) with the Bendat & Piersol error of the H1 estimator; a
Welch estimate whose segments coincide with those of an LPSD frequency.
"""

from __future__ import annotations

import os

import astropy.units as u
import numpy as np
import pytest
import scipy.signal as ss

import ltpda_py as lp
from ltpda_py.dsp import spectral as sp

FS = 8.0


@pytest.fixture(scope="module")
def noise():
    return lp.noise.white(fs=FS, nsecs=8192.0, sigma=2.0, units="m", seed=42, name="x")


@pytest.fixture(scope="module")
def pair():
    x = lp.noise.white(fs=FS, nsecs=2048.0, sigma=1.0, units="V", seed=3, name="x")
    e = lp.noise.white(fs=FS, nsecs=2048.0, sigma=0.3, units="m", seed=4, name="e")
    y = (x * lp.Constant(2.0, units="m/V") + e).with_name("y")
    return x, y


def _scipy_win(name: str, n: int) -> np.ndarray:
    return {"hanning": ss.windows.hann(n, sym=False), "bh92": ss.windows.blackmanharris(n, sym=False),
            "rectangular": np.ones(n), "hamming": ss.windows.hamming(n, sym=False)}[name]


_DETREND = {-1: False, 0: "constant", 1: "linear"}


# ------------------------------------------------------------------ agreement with scipy
@pytest.mark.parametrize("window, nfft, overlap, order, average, scaling", [
    ("hanning", 256, 0.5, 0, "mean", "density"),
    ("bh92", 1024, 0.661, 1, "mean", "density"),
    ("rectangular", 500, 0.0, -1, "mean", "spectrum"),
    ("hamming", 300, 0.25, 0, "median", "density"),
    ("bh92", 2048, 0.75, 1, "median", "spectrum"),
])
def test_psd_identical_to_scipy_welch(noise, window, nfft, overlap, order, average, scaling) -> None:
    x = (noise + lp.waveform.ramp(fs=FS, nsecs=8192.0, slope=1e-3, units="m")).with_name("x")
    p = sp.psd(x, nfft=nfft, window=window, overlap=overlap, detrend_order=order, average=average,
               scaling=scaling)
    w = _scipy_win(window, nfft)
    f, ref = ss.welch(x.y, FS, window=w, nperseg=nfft, noverlap=int(np.floor(overlap * nfft + 0.5)),
                      detrend=_DETREND[order], average=average, scaling=scaling)
    skip = 4 if window == "bh92" else 0  # LTPDA's specwin.skip, dropped by 'Drop Window Samples'
    np.testing.assert_allclose(p.f, f[skip:], rtol=1e-15)
    np.testing.assert_allclose(p.y, ref[skip:], rtol=1e-11)
    step = nfft - int(np.floor(overlap * nfft + 0.5))
    assert p.navs == (len(x) - nfft) // step + 1
    assert p.enbw == pytest.approx(FS * np.sum(w**2) / np.sum(w) ** 2, rel=1e-13)
    assert p.fs == FS and p.name == "psd(x)"
    assert p.units == (u.m**2 / u.Hz if scaling == "density" else u.m**2)


def test_cross_spectra_identical_to_scipy(pair) -> None:
    x, y = pair
    kw = dict(nfft=512, window="hanning", overlap=0.5)
    w = ss.windows.hann(512, sym=False)
    _, pxy = ss.csd(x.y, y.y, FS, window=w, nperseg=512, noverlap=256)
    _, cxy = ss.coherence(x.y, y.y, FS, window=w, nperseg=512, noverlap=256)
    _, pxx = ss.welch(x.y, FS, window=w, nperseg=512, noverlap=256)
    np.testing.assert_allclose(sp.cpsd(x, y, **kw).y, np.conjugate(pxy), rtol=1e-11)  # LTPDA: <X conj(Y)>
    np.testing.assert_allclose(sp.mscohere(x, y, **kw).y, cxy, rtol=1e-11)
    np.testing.assert_allclose(sp.cohere(x, y, **kw).y, cxy, rtol=1e-11)
    np.testing.assert_allclose(np.abs(sp.cohere(x, y, kind="complex", **kw).y) ** 2, cxy, rtol=1e-11)
    np.testing.assert_allclose(sp.tfe(x, y, **kw).y, pxy / pxx, rtol=1e-11)


def test_kaiser_by_side_lobe_level_matches_numpy_kaiser(noise) -> None:
    from ltpda_py.dsp.windows import kaiser_alpha

    p = sp.psd(noise, nfft=1000, window="kaiser", psll=150.0, overlap=0.5)
    w = np.kaiser(1001, np.pi * kaiser_alpha(150.0))[:-1]  # periodic Kaiser, beta = pi alpha
    _, ref = ss.welch(noise.y, FS, window=w, nperseg=1000, noverlap=500)
    np.testing.assert_allclose(p.y, ref, rtol=1e-11)
    default = sp.psd(noise, nfft=1000, window="kaiser", overlap=0.5)  # psll 200 dB by default
    w200 = np.kaiser(1001, np.pi * kaiser_alpha(200.0))[:-1]
    assert default.enbw == pytest.approx(FS * np.sum(w200**2) / np.sum(w200) ** 2, rel=1e-12)


def test_pipeline_asd_signature(noise) -> None:
    a = lp.dsp.spectral.asd(noise, window="bh92", nfft=4096, detrend_order=1)
    p = sp.psd(noise, window="bh92", nfft=4096, detrend_order=1)
    np.testing.assert_array_equal(a.y, np.sqrt(p.y))
    assert a.units == u.m / u.Hz ** 0.5
    assert sp.asd(noise, nfft=512, scaling="spectrum").units == u.m


def test_navs_gives_the_longest_segments_with_that_many_averages(noise) -> None:
    p = sp.psd(noise, navs=10, window="hanning")
    nfft = 2 * (p.f.size - 1) + (0 if p.f[-1] == FS / 2 else 1)
    assert p.navs >= 10
    more = sp.welch_nfft(len(noise), 10, "hanning")
    assert more == nfft
    step = (nfft + 1) - int(np.floor(0.5 * (nfft + 1) + 0.5))
    assert (len(noise) - (nfft + 1)) // step + 1 < 10  # one sample longer gives fewer segments


def test_default_is_one_segment_and_window_names_are_canonical(noise) -> None:
    p = sp.psd(noise.with_name("x"), window="HANN")
    assert p.navs == 1 and p.f.size == len(noise) // 2 + 1
    q = sp.psd(noise.with_name("x"), window="hanning")
    assert p.history.id == q.history.id  # "HANN" and "hanning" are the same computation


# ------------------------------------------------------------------ physics
def test_white_noise_level_within_statistical_error(noise) -> None:
    sigma = 2.0
    p = sp.psd(noise, nfft=1024, window="hanning", overlap=0.5)
    band = p.y[1:-1]
    level = 2 * sigma**2 / FS
    # each bin: chi-square with ~2 K_eff dof; Hann at 50 % overlap: K_eff ~ navs / 1.19
    # (Welch 1967); the band mean of M bins correlated over ~1.5 bins (NENBW)
    k_eff = p.navs / 1.19
    rel_se = np.sqrt(1.5 / (k_eff * band.size))
    assert np.mean(band) / level == pytest.approx(1.0, abs=5 * rel_se)
    assert np.all(np.abs(band / level - 1) < 6 / np.sqrt(k_eff))
    wrong = sp.psd(noise, nfft=1024, window="hanning", overlap=0.5, scaling="spectrum")
    assert abs(np.mean(wrong.y[1:-1]) / level - 1) > 0.5  # the check can fail


def test_parseval(noise) -> None:
    x = noise.y
    p = sp.psd(noise, window="rectangular", detrend_order=-1)  # one segment, no window
    assert np.sum(p.y) * (FS / len(noise)) == pytest.approx(np.mean(x**2), rel=1e-12)
    h = sp.psd(noise, nfft=2048, window="hanning", overlap=0.5)
    assert np.sum(h.y) * h.f[1] == pytest.approx(np.var(x), rel=0.02)  # averaged: statistically
    s = sp.psd(noise, window="rectangular", detrend_order=-1, scaling="spectrum")
    assert np.sum(s.y) == pytest.approx(np.mean(x**2), rel=1e-12)


@pytest.mark.parametrize("window", ["hft95", "hft70", "hft90d", "hft116d", "hft144d"])
def test_sine_amplitude_with_flat_top_window(window) -> None:
    fs, nfft, amp = 100.0, 4096, 3.7
    f0 = (700 + 0.5) * fs / nfft  # half-way between two bins: worst case for scalloping
    s = lp.waveform.sine(fs=fs, nsecs=327.68, f=f0, amplitude=amp, phase=0.3, units="V")
    ps = sp.psd(s, nfft=nfft, window=window, scaling="spectrum")
    assert np.sqrt(2 * ps.y.max()) == pytest.approx(amp, rel=1e-3)
    assert sp.asd(s, nfft=nfft, window=window, scaling="spectrum").y.max() == pytest.approx(amp / np.sqrt(2), rel=1e-3)
    assert ps.units == u.V**2


def test_sine_amplitude_check_fails_without_flat_top() -> None:
    fs, nfft, amp = 100.0, 4096, 3.7
    f0 = (700 + 0.5) * fs / nfft
    s = lp.waveform.sine(fs=fs, nsecs=327.68, f=f0, amplitude=amp, units="V")
    ps = sp.psd(s, nfft=nfft, window="hanning", scaling="spectrum")
    assert abs(np.sqrt(2 * ps.y.max()) / amp - 1) > 0.1  # Hann scalloping: -1.4 dB


def test_tfe_of_iir_filter_equals_its_response_within_estimator_error() -> None:
    fs = 10.0
    x = lp.noise.white(fs=fs, nsecs=4000.0, sigma=1.0, units="V", seed=11, name="u")
    flt = lp.dsp.filters.iir(order=4, fc=1.0, fs=fs, kind="cheby1", rp=1.0)
    e = lp.noise.white(fs=fs, nsecs=4000.0, sigma=0.05, units="V", seed=12)
    y = (lp.dsp.filters.filter(x, flt) + e).with_name("y")
    nfft = 1000
    t = sp.tfe(x, y, nfft=nfft, window="bh92")
    coh = sp.mscohere(x, y, nfft=nfft, window="bh92").y
    sos = np.array(flt.sos)
    _, h = ss.sosfreqz(sos, worN=t.f, fs=fs)
    band = (t.f > 0) & (t.f < 1.6) & (coh > 0.2)
    k_eff = len(x) / nfft  # non-overlapping segments: conservative count of independent averages
    rel_err = np.sqrt((1 - coh[band]) / (2 * k_eff * coh[band]))
    err = np.abs(t.y[band] - h[band]) / np.abs(h[band])
    assert np.all(err < 5 * rel_err + 2e-3)  # + window/transient bias of a noise-free system
    assert np.median(err / rel_err) < 1.5
    assert t.units == u.dimensionless_unscaled
    # LPSD: below 0.6 Hz its resolution bandwidth (a few % of f) is narrow against the
    # variation of H, so only the statistical error remains
    lt = sp.ltfe(x, y, Jdes=200, Kdes=50, window="bh92")
    lc = sp.lcohere(x, y, Jdes=200, Kdes=50, window="bh92").y
    _, hl = ss.sosfreqz(sos, worN=lt.f, fs=fs)
    ok = (lt.f < 0.6) & (lt.navs >= 10)
    errl = np.abs(lt.y[ok] - hl[ok]) / np.abs(hl[ok])
    rel_l = np.sqrt((1 - lc[ok]) / (2 * lt.navs[ok] * (1 - 0.661) * lc[ok]))  # overlap: fewer independent
    assert np.all(errl < 5 * rel_l + 2e-3)


@pytest.mark.parametrize("fmin, window, order", [(0.048, "hanning", 0), (0.2, "bh92", 1), (0.104, "rectangular", -1)])
def test_lpsd_equals_welch_where_resolution_bandwidths_match(noise, fmin, window, order) -> None:
    """The paper grid with Jdes = 2 puts its first frequency at fmin; choose fmin so that
    L = fs / r = 1000 samples and f = m fs / L with an integer bin m. Its segments, every
    500 samples, are those of a Welch estimate with nfft = 1000 and 50 % overlap."""
    x = lp.dsp.split(noise, samples=[0, 10500])
    L = 1000
    rp = FS / L
    fmax = fmin * (1 + rp / fmin)  # r' = f (fmax / fmin - 1) = fs / L at f = fmin
    lp_ = sp.lpsd(x, grid="paper", Jdes=2, Kdes=5, fmin=fmin, fmax=fmax, window=window, olap=0.5,
                  detrend_order=order)
    w = sp.psd(x, nfft=L, window=window, overlap=0.5, detrend_order=order, drop_window_samples=False)
    m = int(round(fmin * L / FS))
    assert lp_.f[0] == pytest.approx(w.f[m], rel=1e-12)
    assert lp_.navs[0] == w.navs == 20
    assert lp_.y[0] == pytest.approx(w.y[m], rel=1e-10)
    assert lp_.enbw[0] == pytest.approx(w.enbw, rel=1e-12)


def test_lpsd_single_segment_equals_welch_of_whole_record(noise) -> None:
    x = lp.dsp.split(noise, samples=[0, 4000])
    r = sp.lpsd(x, window="bh92")
    full = np.flatnonzero(r.navs == 1)
    w = sp.psd(x, window="bh92", drop_window_samples=False)
    bins = np.rint(r.f[full] * len(x) / FS).astype(int)
    assert full.size >= 2
    np.testing.assert_allclose(r.y[full], w.y[bins], rtol=1e-10)


def test_lpsd_family_consistency_and_metadata(pair) -> None:
    x, y = pair
    kw = dict(Jdes=120, Kdes=40)
    p = sp.lpsd(x, **kw)
    np.testing.assert_array_equal(sp.lasd(x, **kw).y, np.sqrt(p.y))
    xx = sp.lcpsd(x, x, **kw)
    np.testing.assert_allclose(xx.y.real, p.y, rtol=1e-12)
    coh = sp.lcohere(x, y, **kw)
    assert np.all((coh.y >= 0) & (coh.y <= 1 + 1e-12))
    np.testing.assert_allclose(sp.ltfe(x, y, **kw).y.real[p.navs > 20], 2.0, rtol=0.2)  # noise 0.3 m: ~5 sigma
    assert isinstance(p.enbw, np.ndarray) and p.enbw.shape == p.f.shape
    assert isinstance(p.navs, np.ndarray) and p.navs.dtype == np.int64 and np.all(np.diff(p.navs) >= 0)
    assert p.fs == FS and p.name == "lpsd(x)" and not p.navs.flags.writeable
    spec = sp.lpsd(x, scaling="spectrum", **kw)
    np.testing.assert_allclose(spec.y, p.y * p.enbw, rtol=1e-12)


def test_units_of_every_result(pair) -> None:
    x, y = pair
    V, m, Hz = u.V, u.m, u.Hz
    W = dict(nfft=256)
    L = dict(Jdes=50, Kdes=20)
    expected = {
        sp.psd(x, **W): V**2 / Hz, sp.psd(x, scaling="spectrum", **W): V**2,
        sp.asd(x, **W): V / Hz**0.5, sp.asd(x, scaling="spectrum", **W): V,
        sp.cpsd(x, y, **W): V * m / Hz, sp.cpsd(x, y, scaling="spectrum", **W): V * m,
        sp.tfe(x, y, **W): m / V, sp.cohere(x, y, **W): u.dimensionless_unscaled,
        sp.mscohere(x, y, **W): u.dimensionless_unscaled,
        sp.lpsd(x, **L): V**2 / Hz, sp.lpsd(x, scaling="spectrum", **L): V**2, sp.lasd(x, **L): V / Hz**0.5,
        sp.lcpsd(x, y, **L): V * m / Hz, sp.ltfe(x, y, **L): m / V, sp.lcohere(x, y, **L): u.dimensionless_unscaled,
    }
    for res, unit in expected.items():
        assert res.units == unit, res.name
        assert isinstance(res, lp.FrequencySeries) and res.fs == FS
        assert res.history.node.op.startswith("dsp.")
    assert sp.cpsd(x, y, **W).y.dtype.kind == "c" and sp.tfe(x, y, **W).y.dtype.kind == "c"
    assert x.psd(**W).history.id == sp.psd(x, **W).history.id  # the method is the free function
    assert x.tfe(y, **W).history.id == sp.tfe(x, y, **W).history.id


# ------------------------------------------------------------------ bad input
def test_bad_inputs(pair) -> None:
    x, _ = pair
    with pytest.raises(lp.ShapeError, match="longer than the data"):
        sp.psd(x, nfft=len(x) + 1)
    for ov in (-0.1, 1.0, 1.5):
        with pytest.raises(lp.ShapeError, match="overlap"):
            sp.psd(x, nfft=256, overlap=ov)
        with pytest.raises(lp.ShapeError, match="olap"):
            sp.lpsd(x, olap=ov)
    with pytest.raises(lp.ShapeError, match="hft95.*kaiser|known windows") as exc:
        sp.psd(x, nfft=256, window="blackmann")
    assert "bh92" in str(exc.value) and "hanning" in str(exc.value)
    with pytest.raises(lp.ShapeError, match="known windows"):
        sp.lpsd(x, window="nope")
    with pytest.raises(lp.ShapeError, match="nfft, navs"):
        sp.psd(x, nfft=256, navs=4)
    with pytest.raises(lp.ShapeError, match="navs"):
        sp.psd(x, navs=len(x))
    with pytest.raises(lp.ShapeError, match="nfft"):
        sp.psd(x, nfft=256.0)
    with pytest.raises(lp.ShapeError, match="detrend_order"):
        sp.psd(x, nfft=256, detrend_order=10)
    with pytest.raises(lp.ShapeError, match="scaling"):
        sp.psd(x, nfft=256, scaling="power")
    with pytest.raises(lp.ShapeError, match="average"):
        sp.psd(x, nfft=256, average="max")
    with pytest.raises(lp.ShapeError, match="Lmin"):
        sp.lpsd(x, Lmin=len(x) + 1)
    with pytest.raises(TypeError, match="TimeSeries"):
        sp.psd(sp.psd(x, nfft=256))
    with pytest.raises(lp.ShapeError, match="complex"):
        sp.psd(lp.TimeSeries(np.ones(64) * (1 + 1j), fs=1.0))


def test_nan_is_an_error_not_an_option() -> None:
    y = np.random.default_rng(0).normal(size=512)
    y[100] = np.nan
    ts = lp.TimeSeries(y, fs=1.0, name="gappy")
    for fn in (sp.psd, sp.asd, sp.lpsd):
        with pytest.raises(lp.ShapeError, match=r"gappy.*non-finite.*no NaN option"):
            fn(ts)
    ok = lp.TimeSeries(np.ones(512), fs=1.0)
    with pytest.raises(lp.ShapeError, match="non-finite"):
        sp.cpsd(ok, ts, nfft=64)


def test_cross_spectra_need_same_fs_length_and_t0() -> None:
    a = lp.noise.white(fs=2.0, nsecs=256.0, seed=1, name="a")
    b = lp.noise.white(fs=4.0, nsecs=128.0, seed=2, name="b")  # same length, other fs
    c = lp.noise.white(fs=2.0, nsecs=200.0, seed=3, name="c")
    d = lp.noise.white(fs=2.0, nsecs=256.0, seed=4, t0=10.0, name="d")
    for fn in (sp.cpsd, sp.tfe, sp.cohere, sp.mscohere, sp.lcpsd, sp.ltfe, sp.lcohere):
        with pytest.raises(lp.ShapeError, match="sampling frequencies differ"):
            fn(a, b)
        with pytest.raises(lp.ShapeError, match="lengths differ"):
            fn(a, c)
        with pytest.raises(lp.ShapeError, match="start times differ"):
            fn(a, d)


def test_lpsd_threads_change_nothing_but_speed(pair, monkeypatch) -> None:
    x, y = pair
    one = sp.lcpsd(x, y, Jdes=200, Kdes=30)
    monkeypatch.setenv("LTPDA_NUM_THREADS", "3")
    from ltpda_py.dsp import _lpsd

    assert _lpsd._workers(one.f.size) > 1 or len(os.sched_getaffinity(0)) == 1
    three = sp.lcpsd(x, y, Jdes=200, Kdes=30)
    assert three.y.tobytes() == one.y.tobytes() and three.history.id == one.history.id
