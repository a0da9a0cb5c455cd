"""Welch estimators against scipy.signal and analytic results."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as ss

from ltpda_py.dsp._welch import cpsd, mscohere, psd, tfe
from ltpda_py.dsp.windows import get_window


def _poly_detrend(order: int):
    """Independent per-segment detrend for scipy: numpy.polynomial least squares."""

    def detrend(seg: np.ndarray) -> np.ndarray:
        t = np.arange(seg.shape[-1], dtype=float)
        flat = seg.reshape(-1, seg.shape[-1])
        out = np.empty_like(flat)
        for i, row in enumerate(flat):
            coef = np.polynomial.polynomial.polyfit(t, row, order)
            out[i] = row - np.polynomial.polynomial.polyval(t, coef)
        return out.reshape(seg.shape)

    return detrend


SCIPY_DETREND = {-1: False, 0: "constant", 1: "linear", 2: _poly_detrend(2), 3: _poly_detrend(3)}

CASES = [
    # nfft, overlap, window, detrend order, average, scaling
    (256, 0.5, "hanning", 0, "mean", "density"),
    (1000, 0.661, "bh92", -1, "mean", "spectrum"),
    (333, 0.0, "hft95", 1, "median", "density"),
    (512, 0.75, "nuttall4b", 2, "mean", "density"),
    (127, 0.3, "rectangular", 3, "median", "spectrum"),
    (4096, 0.5, "hft248d", 1, "mean", "spectrum"),
]


@pytest.fixture(scope="module")
def data() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(42)
    n = 20000
    t = np.arange(n)
    x = rng.normal(0, 1, n) + 0.01 * t * 1e-2 + 3.0
    y = ss.lfilter([0.3, 0.2], [1.0, -0.6], x) + rng.normal(0, 0.5, n)
    return x, y


def _noverlap(ov: float, nfft: int) -> int:
    return int(np.floor(ov * nfft + 0.5))


def _assert_close(ours: np.ndarray, ref: np.ndarray, rtol: float = 1e-11) -> None:
    """Element-wise relative agreement; bins that are zero to rounding (e.g. DC
    after mean removal) are compared on the scale of the largest value."""
    np.testing.assert_allclose(ours, ref, rtol=rtol, atol=1e-13 * np.max(np.abs(ref)))


@pytest.mark.parametrize(("nfft", "ov", "win", "order", "avg", "scaling"), CASES)
def test_psd_equals_scipy_welch(data, nfft, ov, win, order, avg, scaling) -> None:
    x, _ = data
    r = psd(x, 2.5, nfft, window=win, overlap=ov, detrend_order=order, average=avg,
            scaling=scaling)  # fmt: skip
    f, p = ss.welch(x, 2.5, window=get_window(win, nfft), nperseg=nfft,
                    noverlap=_noverlap(ov, nfft), detrend=SCIPY_DETREND[order],
                    average=avg, scaling=scaling)  # fmt: skip
    np.testing.assert_allclose(r.f, f, rtol=1e-15)
    _assert_close(r.values, p)
    assert r.navs == (x.size - _noverlap(ov, nfft)) // (nfft - _noverlap(ov, nfft))
    w = get_window(win, nfft)
    assert r.enbw == pytest.approx(2.5 * np.sum(w**2) / np.sum(w) ** 2, rel=1e-14)


@pytest.mark.parametrize(("nfft", "ov", "win", "order", "avg", "scaling"), CASES)
def test_cpsd_equals_scipy_csd(data, nfft, ov, win, order, avg, scaling) -> None:
    x, y = data
    r = cpsd(x, y, 2.5, nfft, window=win, overlap=ov, detrend_order=order, average=avg,
             scaling=scaling)  # fmt: skip
    _, p = ss.csd(x, y, 2.5, window=get_window(win, nfft), nperseg=nfft,
                  noverlap=_noverlap(ov, nfft), detrend=SCIPY_DETREND[order],
                  average=avg, scaling=scaling)  # fmt: skip
    # LTPDA's convention <X conj(Y)> is the complex conjugate of scipy's <conj(X) Y>;
    # the median of real and imaginary parts separately can cancel to small values
    _assert_close(r.values, np.conjugate(p), rtol=1e-11 if avg == "mean" else 1e-9)


@pytest.mark.parametrize(("nfft", "ov", "win", "order"), [c[:4] for c in CASES[:4]])
def test_mscohere_and_tfe_equal_scipy(data, nfft, ov, win, order) -> None:
    x, y = data
    kw = dict(window=get_window(win, nfft), nperseg=nfft, noverlap=_noverlap(ov, nfft),
              detrend=SCIPY_DETREND[order])  # fmt: skip
    c = mscohere(x, y, 2.5, nfft, window=win, overlap=ov, detrend_order=order)
    _, cref = ss.coherence(x, y, 2.5, **kw)
    _assert_close(c.values, cref)
    h = tfe(x, y, 2.5, nfft, window=win, overlap=ov, detrend_order=order)
    _, pxy = ss.csd(x, y, 2.5, **kw)
    _, pxx = ss.welch(x, 2.5, **kw)
    _assert_close(h.values[1:], (pxy / pxx)[1:])


def test_default_overlap_is_window_rov_and_default_nfft_is_whole_series(data) -> None:
    x, _ = data
    r = psd(x[:4000], 1.0, 400, window="bh92")  # ROV 66.1 % -> 264 samples
    _, p = ss.welch(x[:4000], 1.0, window=get_window("bh92", 400), nperseg=400, noverlap=264)
    _assert_close(r.values, p)
    whole = psd(x[:1000], 1.0, window="hanning")
    assert whole.navs == 1 and whole.f.size == 501


@pytest.mark.parametrize("average", ["mean", "median"])
def test_white_noise_level(average: str) -> None:
    """One-sided PSD of white noise of variance sigma² is 2 sigma²/fs."""
    sigma, fs, nfft = 0.7, 50.0, 256
    x = np.random.default_rng(3).normal(0, sigma, 2**17)
    r = psd(x, fs, nfft, window="hanning", overlap=0.0, average=average)
    level = r.values[1:-1]
    # non-overlapping segments: each bin average has relative s.d. 1/sqrt(navs)
    # (median: about 1.1/sqrt(navs)); bins are nearly independent.
    rel_se = 1.2 / np.sqrt(r.navs * level.size)
    assert np.mean(level) / (2 * sigma**2 / fs) == pytest.approx(1.0, abs=5 * rel_se)


def test_parseval_rectangular_single_segment() -> None:
    x = np.random.default_rng(4).normal(0, 1, 1001)  # odd length: no Nyquist bin
    fs = 8.0
    r = psd(x, fs, window="rectangular", detrend_order=-1)
    assert np.sum(r.values) * fs / x.size == pytest.approx(np.mean(x**2), rel=1e-12)
    x2 = x[:1000]  # even length
    r2 = psd(x2, fs, window="rectangular", detrend_order=-1)
    assert np.sum(r2.values) * fs / x2.size == pytest.approx(np.mean(x2**2), rel=1e-12)


def test_parseval_windowed() -> None:
    """sum P df = sum (w x)² / sum w² for one windowed segment (density scaling)."""
    x = np.random.default_rng(5).normal(0, 2, 4096)
    w = get_window("hft90d", x.size)
    r = psd(x, 3.0, window="hft90d", detrend_order=-1)
    df = 3.0 / x.size
    assert np.sum(r.values) * df == pytest.approx(np.sum((w * x) ** 2) / np.sum(w**2), rel=1e-12)


# flat-tops whose published amplitude flatness is better than 0.0087 dB (0.1 %)
@pytest.mark.parametrize("window", ["hft90d", "hft95", "hft116d", "hft248d"])
@pytest.mark.parametrize("offset", [0.0, 0.25, 0.5])
def test_sine_amplitude_with_flat_top(window: str, offset: float) -> None:
    fs, nfft, amp = 100.0, 2000, 1.7
    f0 = (213 + offset) * fs / nfft  # off-bin by `offset` bins
    t = np.arange(20 * nfft) / fs
    x = amp * np.sin(2 * np.pi * f0 * t + 0.3)
    r = psd(x, fs, nfft, window=window, scaling="spectrum")
    amp_est = np.sqrt(2 * r.values.max())  # spectrum scaling gives rms²
    assert amp_est == pytest.approx(amp, rel=1e-3)


def test_tfe_of_iir_filter_matches_freqz() -> None:
    rng = np.random.default_rng(6)
    fs, n, nfft = 10.0, 2**16, 1024
    b, a = ss.butter(2, 1.5, fs=fs)
    x = rng.normal(0, 1, n)
    y = ss.lfilter(b, a, x) + rng.normal(0, 0.05, n)
    h = tfe(x, y, fs, nfft, window="hanning", overlap=0.5)
    coh = mscohere(x, y, fs, nfft, window="hanning", overlap=0.5)
    _, href = ss.freqz(b, a, worN=h.f, fs=fs)
    sel = (h.f > 0.05) & (h.f < 4.0)
    gamma2 = coh.values[sel]
    # Bendat & Piersol: rel. s.d. of |H| ~ sqrt((1 - g²)/(2 K g²)); leakage bias of
    # a Hann window on this smooth response is below 1e-3.
    sd = np.sqrt((1 - gamma2) / (2 * h.navs * 0.5 * gamma2))
    err = np.abs(h.values[sel] - href[sel]) / np.abs(href[sel])
    assert np.all(err < 6 * sd + 2e-3)
    assert np.median(err) < 2 * np.median(sd) + 1e-3


def test_mscohere_bounds_and_identity() -> None:
    rng = np.random.default_rng(7)
    x, z = rng.normal(size=(2, 8192))
    c = mscohere(x, 2 * x, 1.0, 256, window="hanning")
    np.testing.assert_allclose(c.values[1:], 1.0, rtol=1e-12)
    c0 = mscohere(x, z, 1.0, 256, window="hanning", overlap=0.0)
    assert np.all((c0.values >= 0) & (c0.values <= 1))
    assert np.mean(c0.values[1:-1]) == pytest.approx(1 / c0.navs, rel=0.2)  # E = 1/K


def test_cross_spectrum_of_x_with_itself_is_psd(data) -> None:
    x, _ = data
    p = psd(x, 1.0, 512, window="hanning")
    c = cpsd(x, x, 1.0, 512, window="hanning")
    np.testing.assert_allclose(c.values.real, p.values, rtol=1e-13)
    np.testing.assert_allclose(c.values.imag, 0.0, atol=1e-15 * p.values.max())


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(nfft=20001), "nfft"),
        (dict(nfft=1), "nfft"),
        (dict(nfft=256.0), "nfft"),
        (dict(nfft=256, overlap=1.0), "overlap"),
        (dict(nfft=256, overlap=-0.1), "overlap"),
        (dict(nfft=256, window="nope"), "unknown window"),
        (dict(nfft=256, window=np.ones(10)), "window"),
        (dict(nfft=256, detrend_order=10), "detrend_order"),
        (dict(nfft=256, average="mode"), "average"),
        (dict(nfft=256, scaling="psd"), "scaling"),
        (dict(nfft=256, window="kaiser"), "psll"),
    ],
)  # fmt: skip
def test_bad_parameters(data, kwargs, match) -> None:
    x, _ = data
    with pytest.raises(ValueError, match=match):
        psd(x, 1.0, **kwargs)


def test_bad_data() -> None:
    x = np.random.default_rng(0).normal(size=1000)
    for bad in (np.nan, np.inf, -np.inf):
        xb = x.copy()
        xb[10] = bad
        with pytest.raises(ValueError, match="x contains"):
            psd(xb, 1.0, 100)
        with pytest.raises(ValueError, match="y contains"):
            cpsd(x, xb, 1.0, 100)
    with pytest.raises(ValueError, match="y must have the same length"):
        cpsd(x, x[:-1], 1.0, 100)
    with pytest.raises(ValueError, match="y must have the same length"):
        tfe(x, x[:-1], 1.0, 100)
    with pytest.raises(ValueError, match="y must have the same length"):
        mscohere(x, x[:-1], 1.0, 100)
    with pytest.raises(ValueError, match="1-D"):
        psd(x.reshape(10, 100), 1.0, 10)
    with pytest.raises(ValueError, match="real"):
        psd(x + 1j, 1.0, 100)
    with pytest.raises(ValueError, match="fs"):
        psd(x, 0.0, 100)
    with pytest.raises(ValueError, match="fs"):
        psd(x, float("nan"), 100)
