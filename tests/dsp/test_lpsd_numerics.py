"""LPSD against Welch, a direct evaluation of the paper's equations, and analytic levels."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal as ss

from ltpda_py.dsp._lpsd import lcohere, lcpsd, lpsd, lpsd_frequencies, ltfe
from ltpda_py.dsp._welch import psd
from ltpda_py.dsp.windows import get_window, kaiser_alpha, kaiser_rov

FS = 4.0


@pytest.fixture(scope="module")
def noise() -> np.ndarray:
    return np.random.default_rng(11).normal(0, 1, 30000)


def _direct(x, fs, f, L, starts, window, psll, order):
    """Straightforward evaluation of Tröbs & Heinzel eqs. (5)-(8), (29): explicit
    segments, scipy detrend / numpy polyfit, explicit complex exponential."""
    w = get_window(window, L, psll=psll)
    n = np.arange(L)
    e = w * np.exp(-2j * np.pi * (f * L / fs) * n / L)
    vals = []
    for s in starts:
        seg = x[s : s + L].astype(float)
        if order == 0:
            seg = ss.detrend(seg, type="constant")
        elif order == 1:
            seg = ss.detrend(seg, type="linear")
        elif order >= 2:
            seg = seg - np.polyval(np.polyfit(n, seg, order), n)
        vals.append(abs(np.dot(e, seg)) ** 2)
    return 2 * np.mean(vals) / (fs * np.sum(w**2))


def _ltpda_starts(n: int, L: int, olap: float) -> list[int]:
    """Segment starts as in LTPDA's ltpda_dft.c: a running sum of the (non-integer)
    shift, rounded half up, in plain Python floats."""
    navg = math.floor((n - L) / (1 - olap) / L + 1 + 0.5)
    shift = 1.0 if navg == 1 else max((n - L) / (navg - 1), 1.0)
    starts, acc = [], 0.0
    for _ in range(navg):
        starts.append(math.floor(acc + 0.5))
        acc += shift
    return starts


@pytest.mark.parametrize("order", [-1, 0, 1, 2, 3])
def test_lpsd_equals_direct_evaluation(noise, order) -> None:
    x = noise[:8000] + 1e-3 * np.arange(8000) ** 1.5 / 8000  # with a trend
    r = lpsd(x, FS, detrend_order=order, Jdes=300)
    olap = kaiser_rov(kaiser_alpha(200))
    for j in np.linspace(0, r.f.size - 1, 25).astype(int):
        L = int(r.L[j])
        starts = _ltpda_starts(x.size, L, olap)
        assert r.navs[j] == len(starts)
        ref = _direct(x, FS, r.f[j], L, starts, "kaiser", 200.0, order)
        assert r.values[j] == pytest.approx(ref, rel=1e-9)


def test_paper_grid_equals_direct_evaluation(noise) -> None:
    x = noise[:6000]
    r = lpsd(x, FS, window="hanning", olap=0.5, grid="paper", Jdes=200, Kdes=50)
    for j in range(0, 200, 7):
        L = int(r.L[j])
        d = int(np.rint(0.5 * L))
        starts = np.arange((x.size - L) // d + 1) * d
        assert r.navs[j] == starts.size
        ref = _direct(x, FS, r.f[j], L, starts, "hanning", None, 0)
        assert r.values[j] == pytest.approx(ref, rel=1e-9)


def test_equals_welch_where_resolution_bandwidths_match(noise) -> None:
    """The lowest LTPDA frequencies use the whole record (r = fs/N) at integer
    bins 1, 2, ...: exactly a single-segment Welch estimate at those bins."""
    x = noise[:5000]
    r = lpsd(x, FS, window="bh92", Kdes=100)
    full = np.flatnonzero(r.L == x.size)
    assert full.size >= 2
    w = psd(x, FS, x.size, window="bh92")
    bins = np.rint(r.f[full] * x.size / FS).astype(int)
    np.testing.assert_allclose(r.f[full], w.f[bins], rtol=1e-12)
    np.testing.assert_allclose(r.values[full], w.values[bins], rtol=1e-10)
    np.testing.assert_allclose(r.enbw[full], w.enbw, rtol=1e-12)


def test_spectrum_scaling_and_enbw(noise) -> None:
    x = noise[:4000]
    d = lpsd(x, FS, window="hanning", Jdes=100)
    s = lpsd(x, FS, window="hanning", Jdes=100, scaling="spectrum")
    np.testing.assert_allclose(s.values, d.values * d.enbw, rtol=1e-12)  # S = Sxx * ENBW
    np.testing.assert_allclose(d.enbw, 1.5 * FS / d.L, rtol=1e-12)  # Hann NENBW 1.5 bins
    np.testing.assert_allclose(d.r, FS / d.L, rtol=1e-15)


def test_white_noise_level(noise) -> None:
    sigma = 1.0
    r = lpsd(noise, FS, Jdes=200)
    sel = r.navs >= 20
    ratio = r.values[sel] / (2 * sigma**2 / FS)
    assert np.mean(ratio) == pytest.approx(1.0, abs=0.05)
    # every estimate with many averages within 6 standard errors (K >= 20)
    assert np.all(np.abs(ratio - 1) < 6 / np.sqrt(r.navs[sel] * 0.5))


def test_ltpda_grid_properties() -> None:
    n, fs, olap = 100000, 10.0, 0.5
    p = lpsd_frequencies(n, fs, olap, Kdes=100, Jdes=1000, Lmin=0, bmin=1.0)
    assert p.f[0] == pytest.approx(fs / n)  # bmin * fs / N
    assert np.all(p.f < fs / 2)
    np.testing.assert_allclose(p.f[1:], p.f[:-1] + p.r[:-1], rtol=1e-12)  # f_{j+1} = f_j + r_j
    np.testing.assert_allclose(p.r, fs / p.L, rtol=1e-15)
    np.testing.assert_allclose(p.m, p.f / p.r, rtol=1e-15)
    assert np.all(p.m >= 1.0 - 1e-12) and np.all(p.L <= n)
    assert np.all(np.diff(p.L) <= 0) and np.all(np.diff(p.f) > 0)
    # at high frequency the relative resolution is (N/2)^(1/J) - 1
    hi = p.f > fs / 20
    np.testing.assert_allclose(p.r[hi] / p.f[hi], (n / 2) ** (1 / 1000) - 1, rtol=0.02)
    q = lpsd_frequencies(n, fs, olap, Lmin=5000)
    assert q.L.min() == 5000


def test_paper_grid_properties() -> None:
    n, fs, xi, jdes, kdes = 100000, 10.0, 0.5, 500, 100
    p = lpsd_frequencies(n, fs, xi, Jdes=jdes, Kdes=kdes, grid="paper")
    assert p.f.size == jdes
    assert p.f[0] == pytest.approx(fs / n) and p.f[-1] == pytest.approx(fs / 2)
    ratio = p.f[1:] / p.f[:-1]
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-12)  # eq. (13): log spacing
    g = np.log(p.f[-1] / p.f[0])
    rp = p.f * (np.exp(g / (jdes - 1)) - 1)  # eq. (15)
    ravg = fs / n * (1 + (1 - xi) * (kdes - 1))  # eq. (16)
    big = rp >= ravg
    assert np.all(np.abs(fs / rp[big] - p.L[big]) <= 0.5)  # eq. (19) rounding
    # enough resolution -> at least about Kdes averages (eq. 3 with rounding)
    assert np.all(p.K[big] >= kdes - 2)
    assert np.all(p.K >= 1) and np.all(p.L <= n)
    np.testing.assert_allclose(p.m, p.f / p.r)


def test_detrending_removes_polynomials(noise) -> None:
    x = noise[:6000]
    t = np.linspace(-1, 1, x.size)
    for order in (0, 1, 2, 3):
        trend = 50.0 * t**order + 3.0
        a = lpsd(x + trend, FS, detrend_order=order, Jdes=150)
        b = lpsd(x, FS, detrend_order=order, Jdes=150)
        np.testing.assert_allclose(a.values, b.values, rtol=1e-7)


def test_cross_estimators(noise) -> None:
    x = noise[:12000]
    z = np.random.default_rng(12).normal(0, 1, x.size)
    p = lpsd(x, FS, Jdes=150)
    c = lcpsd(x, x, FS, Jdes=150)
    np.testing.assert_allclose(c.values.real, p.values, rtol=1e-12)
    np.testing.assert_allclose(c.values.imag, 0, atol=1e-14 * p.values.max())
    np.testing.assert_allclose(ltfe(x, -2.5 * x, FS, Jdes=150).values, -2.5, rtol=1e-12)
    coh = lcohere(x, 3 * x + 1, FS, Jdes=150)
    np.testing.assert_allclose(coh.values, 1.0, rtol=1e-12)
    c0 = lcohere(x, z, FS, Jdes=150)
    many = c0.navs >= 30
    assert np.all((c0.values >= 0) & (c0.values <= 1))
    assert np.mean(c0.values[many]) < 0.1


def test_ltfe_of_iir_filter(noise) -> None:
    b, a = ss.butter(1, 0.4, fs=FS)
    x = noise
    y = ss.lfilter(b, a, x)
    h = ltfe(x, y, FS, window="hanning", Jdes=150)
    _, href = ss.freqz(b, a, worN=h.f, fs=FS)
    sel = (h.navs >= 10) & (h.f < 1.5)
    err = np.abs(h.values[sel] / href[sel] - 1)
    assert np.max(err) < 0.02  # noise-free: only window leakage and transients


def test_lcpsd_sign_convention_matches_welch_cpsd(noise) -> None:
    x = noise[:4096]
    y = np.roll(x, 3)  # y delayed by 3 samples: Y = X exp(-2 pi i f 3 / fs)
    c = lcpsd(x, y, FS, window="hanning", Jdes=100)
    sel = c.navs >= 10
    expected = np.exp(+2j * np.pi * c.f[sel] * 3 / FS)  # LTPDA: <X conj(Y)>
    np.testing.assert_allclose(c.values[sel] / np.abs(c.values[sel]), expected, atol=0.05)


def test_bad_inputs(noise) -> None:
    x = noise[:1000]
    xb = x.copy()
    xb[3] = np.nan
    with pytest.raises(ValueError, match="x contains"):
        lpsd(xb, FS)
    with pytest.raises(ValueError, match="y must have the same length"):
        lcpsd(x, x[:-2], FS)
    with pytest.raises(ValueError, match="y contains"):
        ltfe(x, xb, FS)
    with pytest.raises(ValueError, match="olap"):
        lpsd(x, FS, olap=1.0)
    with pytest.raises(ValueError, match="olap"):
        lpsd(x, FS, olap=-0.2)
    with pytest.raises(ValueError, match="Jdes"):
        lpsd(x, FS, Jdes=1)
    with pytest.raises(ValueError, match="Kdes"):
        lpsd(x, FS, Kdes=0)
    with pytest.raises(ValueError, match="Lmin"):
        lpsd(x, FS, Lmin=1001)
    with pytest.raises(ValueError, match="detrend_order"):
        lpsd(x, FS, detrend_order=10)
    with pytest.raises(ValueError, match="unknown window"):
        lpsd(x, FS, window="welch")
    with pytest.raises(ValueError, match="grid"):
        lpsd(x, FS, grid="linear")
    with pytest.raises(ValueError, match="scaling"):
        lpsd(x, FS, scaling="asd")
    with pytest.raises(ValueError, match="fmin"):
        lpsd(x, FS, grid="paper", fmin=1.0, fmax=0.5)
    with pytest.raises(ValueError, match="fs"):
        lpsd(x, -1.0)


@pytest.mark.parametrize("jdes", [2, 5, 10])
def test_coarse_grids_with_segments_shorter_than_the_overlap_factor(jdes) -> None:
    """A coarse grid (small Jdes) ends in segments of a few samples, for which LTPDA's number
    of averages exceeds the distinct starts (shift < 1): the plan ran past the data and lpsd
    failed ("segment_products: starts/cols do not fit the data"). Every start is used once now.
    Oracle: the direct evaluation of Tröbs & Heinzel over the starts 0 … n − L."""
    x = np.random.default_rng(3).normal(0, 1, 1000)
    r = lpsd(x, 1.0, Jdes=jdes)
    olap = kaiser_rov(kaiser_alpha(200))
    short = [j for j in range(r.f.size) if r.L[j] < 1 / (1 - olap)]
    assert short, "the grid must reach the clamped case"
    for j in range(r.f.size):
        L = int(r.L[j])
        starts = list(range(x.size - L + 1)) if j in short else _ltpda_starts(x.size, L, olap)
        assert r.navs[j] == len(starts)
        ref = _direct(x, 1.0, r.f[j], L, starts, "kaiser", 200.0, 0)
        assert r.values[j] == pytest.approx(ref, rel=1e-9)
