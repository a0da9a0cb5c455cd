"""LTPDA conformance of the spectral estimators (issue 12, items 3-6).

Oracles: LTPDA's documented rules transcribed literally from its source
(``utils.helper.process_spectral_options`` for navs, ``ltpda_dft.c`` for the LPSD segment
starts, ``specwin.skip`` for 'Drop Window Samples'), hand computations of the segment DFTs with
numpy, and scipy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal as ss

import ltpda_py as lp
from ltpda_py.dsp import spectral as sp
from ltpda_py.dsp._lpsd import _segment_starts, lpsd_frequencies
from ltpda_py.dsp.windows import get_window, kaiser_alpha, kaiser_rov, recommended_overlap

FS = 10.0


def _matlab_round(v: float) -> int:
    return int(math.floor(abs(v) + 0.5)) * (1 if v >= 0 else -1)


def _ltpda_navs_nfft(m: int, navs: int, olap: float) -> int:
    """LTPDA process_spectral_options: L = round(M/(navs(1-ov)+ov)); count down."""
    L = _matlab_round(m / (navs * (1 - olap) + olap))
    while math.trunc((m - _matlab_round(L * olap)) / (L - _matlab_round(L * olap))) < navs:
        L -= 1
    return L


# ------------------------------------------------------------------------ item 3: navs
def test_navs_rule_gives_ltpda_nfft_for_the_reported_case() -> None:
    # the reported case: N = 1234, navs = 5 at 76.6 % overlap; the old rule gave 638
    assert sp.welch_nfft(1234, 5, "hanning", overlap=0.766) == 637 == _ltpda_navs_nfft(1234, 5, 0.766)
    # and at windows' own recommended overlaps (the old rule gave 625 and 542)
    assert sp.welch_nfft(1234, 5, "hft95") == 624 == _ltpda_navs_nfft(1234, 5, 0.756)
    assert sp.welch_nfft(1234, 5, "nuttall4a") == 541 == _ltpda_navs_nfft(1234, 5, 0.68)


@pytest.mark.parametrize("window", ["bh92", "hanning", "hft95", "nuttall4a", "fthp", "rectangular"])
@pytest.mark.parametrize("n, navs", [(1234, 5), (1000, 3), (4096, 10), (777, 2), (20000, 37), (5001, 16)])
def test_navs_rule_matches_ltpda_transcription(n, navs, window) -> None:
    ov = recommended_overlap(window)
    assert sp.welch_nfft(n, navs, window) == _ltpda_navs_nfft(n, navs, ov)


def test_psd_with_navs_uses_ltpda_nfft() -> None:
    x = lp.noise.white(fs=FS, nsecs=123.4, sigma=1.0, units="m", seed=3, name="x")
    p = x.psd(navs=5, window="hft95")
    assert p.f.size == 624 // 2 + 1 and p.navs == 5


# ------------------------------------------------------------------------ item 4: cpsd
def test_cpsd_is_mean_of_x_times_conj_y_as_ltpda() -> None:
    x = lp.noise.white(fs=FS, nsecs=409.6, sigma=1.0, units="m", seed=4, name="x")
    y = lp.TimeSeries(np.roll(x.y, 3), fs=FS, units="m", name="y")  # y(t) = x(t - 3 samples), circularly
    c = sp.cpsd(x, y, nfft=512, window="hanning", overlap=0.5)
    # hand computation: segments of 512, hop 256, mean removed, Hann, <X conj(Y)>
    w = get_window("hanning", 512)
    acc = np.zeros(257, dtype=complex)
    starts = range(0, len(x) - 512 + 1, 256)
    for s in starts:
        xs = x.y[s:s + 512] - x.y[s:s + 512].mean()
        ys = y.y[s:s + 512] - y.y[s:s + 512].mean()
        acc += np.fft.rfft(w * xs) * np.conjugate(np.fft.rfft(w * ys))
    ref = acc / len(starts) / (FS * np.sum(w**2))
    ref[1:-1] *= 2
    np.testing.assert_allclose(c.y, ref, rtol=1e-10, atol=1e-14 * np.max(np.abs(ref)))
    # x leads y by 3 samples: the cross-spectrum phase is +2 pi f 3/fs (scipy's csd has -)
    band = (c.f > 0.05) & (c.f < 1.5)  # phase below pi
    phase = np.angle(c.y[band])
    np.testing.assert_allclose(phase, 2 * np.pi * c.f[band] * 3 / FS, atol=0.05)
    _, scipy_csd = ss.csd(x.y, y.y, FS, window=w, nperseg=512, noverlap=256)
    np.testing.assert_allclose(c.y, np.conjugate(scipy_csd), rtol=1e-10, atol=1e-14 * np.max(np.abs(ref)))


def test_tfe_unchanged_by_cpsd_convention() -> None:
    x = lp.noise.white(fs=FS, nsecs=409.6, sigma=1.0, units="m", seed=5, name="x")
    y = lp.TimeSeries(2.0 * np.roll(x.y, 2), fs=FS, units="m", name="y")
    h = sp.tfe(x, y, nfft=512, window="hanning")
    band = (h.f > 0.05) & (h.f < 2.0)
    np.testing.assert_allclose(h.y[band], 2.0 * np.exp(-2j * np.pi * h.f[band] * 2 / FS), atol=0.05)
    c = sp.cpsd(x, y, nfft=512, window="hanning")
    p = sp.psd(x, nfft=512, window="hanning")
    np.testing.assert_allclose(h.y, np.conjugate(c.y) / p.y, rtol=1e-10)


def test_lcpsd_is_ltpda_convention() -> None:
    x = lp.noise.white(fs=FS, nsecs=400.0, sigma=1.0, units="m", seed=6, name="x")
    y = lp.TimeSeries(np.roll(x.y, 3), fs=FS, units="m", name="y")
    c = sp.lcpsd(x, y, window="hanning", Jdes=100)
    sel = (c.navs >= 10) & (c.f < 1.5)
    np.testing.assert_allclose(np.angle(c.y[sel]), 2 * np.pi * c.f[sel] * 3 / FS, atol=0.05)


# ------------------------------------------------------------------------ item 5: LPSD starts
def _ltpda_starts(n: int, length: int, olap: float) -> list[int]:
    """ltpda_dft.c: navg = round((n - L) / (1 - olap) / L + 1); start += shift."""
    ovfact = 1.0 / (1.0 - olap)
    navg = int(math.floor((n - length) * ovfact / length + 1.0 + 0.5))
    shift = 1.0 if navg == 1 else (n - length) / (navg - 1)
    shift = max(shift, 1.0)
    out, start = [], 0.0
    for _ in range(navg):
        out.append(int(math.floor(start + 0.5)))
        start += shift
    return out


def test_lpsd_segment_starts_follow_ltpda_running_sum() -> None:
    olap = kaiser_rov(kaiser_alpha(200.0))
    plan = lpsd_frequencies(20000, FS, olap)
    for length in np.unique(plan.L):
        assert _segment_starts(20000, int(length), olap, "ltpda").tolist() == _ltpda_starts(20000, int(length), olap)
    # the reported case: a start on half a sample (7629.5 by cumsum - shift) is 7630 in LTPDA
    assert _segment_starts(20000, 4741, olap, "ltpda")[7] == _ltpda_starts(20000, 4741, olap)[7] == 7630


def test_lpsd_bin_equals_hand_computed_dft_with_ltpda_starts() -> None:
    x = lp.noise.white(fs=FS, nsecs=2000.0, sigma=1.0, units="m", seed=7, name="wn")
    p = x.lpsd()
    olap = kaiser_rov(kaiser_alpha(200.0))
    plan = lpsd_frequencies(len(x), FS, olap)
    j = int(np.flatnonzero(plan.L == 4741)[0])
    length, m = int(plan.L[j]), float(plan.m[j])
    w = get_window("kaiser", length, psll=200.0)
    e = np.exp(-2j * np.pi * m * np.arange(length) / length)
    vals = []
    for s in _ltpda_starts(len(x), length, olap):
        seg = x.y[s:s + length] - x.y[s:s + length].mean()
        vals.append(abs(np.sum(w * seg * e)) ** 2)
    ref = 2.0 * np.mean(vals) / (FS * np.sum(w**2))
    assert p.y[j] == pytest.approx(ref, rel=1e-10)


# ------------------------------------------------------------------------ item 6: drop window samples
def test_drop_window_samples_default_follows_ltpda_specwin_skip() -> None:
    x = lp.noise.white(fs=FS, nsecs=409.6, sigma=1.0, units="m", seed=8, name="x")
    full = x.psd(nfft=512, drop_window_samples=False)
    dropped = x.psd(nfft=512)  # BH92: LTPDA's specwin.skip = 4
    assert dropped.f[0] == pytest.approx(4 * FS / 512, rel=1e-15)
    np.testing.assert_array_equal(dropped.y, full.y[4:])
    np.testing.assert_array_equal(dropped.dy, full.dy[4:])
    hann = x.psd(nfft=512, window="hanning")  # skip = 0 for every other window
    assert hann.f[0] == 0.0 and hann.f.size == 257
    assert sp.window_skip("bh92") == 4 and sp.window_skip("kaiser") == 0
    for op in (sp.cpsd, sp.tfe, sp.mscohere, sp.cohere):
        assert op(x, x, nfft=512).f[0] == pytest.approx(4 * FS / 512)
    with pytest.raises(lp.ShapeError, match="drop_window_samples"):
        x.psd(nfft=6)
    with pytest.raises(lp.ShapeError, match="drop_window_samples"):
        x.psd(nfft=512, drop_window_samples="yes")


def test_new_versions_replay_bit_exact(tmp_path) -> None:
    x = lp.noise.white(fs=FS, nsecs=409.6, sigma=1.0, units="m", seed=9, name="x")
    y = lp.noise.white(fs=FS, nsecs=409.6, sigma=1.0, units="m", seed=10, name="y")
    objs = [x.psd(navs=5), x.asd(nfft=512), sp.cpsd(x, y, nfft=512), x.lpsd(Jdes=100), x.lasd(Jdes=100)]
    for obj in objs:
        again = lp.replay(obj)
        np.testing.assert_array_equal(again.y, obj.y)
        np.testing.assert_array_equal(again.dy, obj.dy) if obj.dy is not None else None
        lp.save(obj, tmp_path / "o.nc")
        back = lp.load(tmp_path / "o.nc")
        assert back.history.node.id == obj.history.node.id
        np.testing.assert_array_equal(lp.replay(back).y, obj.y)
