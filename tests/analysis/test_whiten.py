"""whiten1D / whitening_filter.

Oracles: the true PSD of the synthesised noise (|H|² S_true must be the flat target 2/fs);
the Welch PSD of the whitened series tested for flatness by a χ² against the constant 2/fs
with the Hann-window variance factor; unit variance; a hand-made minimum-phase check (all
zeros of the FIR inside the unit circle) and scipy.signal.freqz for the response.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal, stats

import ltpda_py as lp
from ltpda_py.analysis.estimators import fdfit, whiten1D, whitening_filter, window_variance_factor
from ltpda_py.core.errors import ShapeError
from ltpda_py.dsp.windows import get_window

S0, FC = 1e-4, 0.02
MODEL = "S0*(1 + (fc/f)**2)"
KW = {"p0": {"S0": 2e-4, "fc": 0.05}, "units": {"S0": "m2/Hz", "fc": "Hz"}}
PSD = {"kind": "sum", "terms": [{"kind": "powerlaw", "level": S0},
                                {"kind": "powerlaw", "level": S0 * FC**2, "exponent": -2.0}]}


@pytest.fixture(scope="module")
def result():
    ts = lp.noise.colored(fs=1.0, nsecs=2**15, psd=PSD, units="m", seed=3, name="n")
    return ts, whiten1D(ts, MODEL, **KW)


def test_filter_inverts_the_true_psd(result) -> None:
    _, c = result
    flt = c["filter"]
    f = np.linspace(0.01, 0.5, 200)
    _, h = signal.freqz(flt.b, 1, worN=f, fs=1.0)
    s_true = S0 * (1 + (FC / f) ** 2)
    ratio = np.abs(h) ** 2 * s_true / 2.0
    np.testing.assert_allclose(ratio, 1.0, atol=0.06)  # fit accuracy (~1 %) and 257 taps
    zeros = np.roots(flt.b)
    assert np.all(np.abs(zeros) < 1.0)  # minimum phase
    assert flt.design["kind"] == "whiten" and flt.fs == 1.0


def test_whitened_psd_is_flat(result) -> None:
    ts, c = result
    w = c["whitened"]
    assert w.units == ts.units and w.t0 == pytest.approx(256.0) and len(w) == len(ts) - 256
    assert w.y.var() == pytest.approx(1.0, abs=0.05)
    nfft = 512
    p = w.psd(nfft=nfft, window="hanning", overlap=0.0)
    band = (p.f > 2.0 / nfft) & (p.f < 0.5)
    k = p.navs
    # χ² of the whitened spectrum against the flat level 2/fs, bins correlated by the window
    rel = (p.y[band] - 2.0) / (2.0 / np.sqrt(k))
    chi2 = np.sum(rel**2) / window_variance_factor(get_window("hanning", nfft))
    dof = band.sum()
    assert stats.chi2.sf(chi2, dof) > 1e-3, (chi2, dof)
    low, high = p.y[band & (p.f < 0.05)].mean(), p.y[band & (p.f > 0.25)].mean()
    assert low / high == pytest.approx(1.0, abs=0.15)


def test_unwhitened_is_not_flat(result) -> None:
    ts, _ = result  # the same χ² test rejects the raw (red) series, so the test has power
    p = (ts / lp.Constant(np.sqrt(ts.y.var()), units="")).psd(nfft=512, window="hanning", overlap=0.0)
    band = (p.f > 2.0 / 512) & (p.f < 0.5)
    rel = (p.y[band] - 2.0) / (2.0 / np.sqrt(p.navs))
    assert stats.chi2.sf(np.sum(rel**2) / 2.0, band.sum()) < 1e-6


def test_noise_model_is_the_fdfit_of_the_psd(result) -> None:
    ts, c = result
    est = c["noise_model"]
    spec = ts.psd(nfft=len(ts) // 16, window="hanning", overlap=0.0)
    ref = fdfit(spec, MODEL, **KW, fmin=1.5 / (len(ts) // 16),
                variance_factor=window_variance_factor(get_window("hanning", len(ts) // 16)))
    np.testing.assert_array_equal(est.values, ref.values)
    assert abs(est["fc"][0] - FC) < 4 * est["fc"][1] and abs(est["S0"][0] - S0) < 4 * est["S0"][1]


def test_replay_save_load(result, tmp_path) -> None:
    _, c = result
    lp.replay(c["whitened"])
    lp.save(c, tmp_path / "w.nc")
    back = lp.load(tmp_path / "w.nc")
    assert np.array_equal(back["filter"].b, c["filter"].b)
    lp.replay(back["filter"])


def test_bad_input(result) -> None:
    ts, c = result
    with pytest.raises(ShapeError, match="too few"):
        whiten1D(ts, MODEL, **KW, navs=4096)
    f = np.linspace(0.001, 0.39, 100)
    falling = lp.FrequencySeries(f, 1e-4 * (1 - f / 0.4), units="m2/Hz", navs=10, name="falling")
    neg = fdfit(falling, "S0*(1 - f/fx)", p0={"S0": 2e-4, "fx": 1.0}, units={"S0": "m2/Hz", "fx": "Hz"})
    assert neg["fx"][0] == pytest.approx(0.4, rel=1e-6)  # negative above 0.4 Hz < fs/2
    with pytest.raises(ShapeError, match="positive"):
        whitening_filter(neg, 1.0)
    with pytest.raises(ShapeError, match="numtaps"):
        whitening_filter(c["noise_model"], 1.0, numtaps=2)
    with pytest.raises(TypeError):
        whitening_filter(ts, 1.0)
