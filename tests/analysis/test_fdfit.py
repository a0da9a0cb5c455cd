"""fdfit: frequency-domain fits of PSDs and transfer functions.

Oracles: the analytic expected Welch estimate of an MA(1) process (pulls of its parameters
over 200 seeded realisations, from spectra made by lp.dsp.spectral.psd); the known 2/K bias of
data-weighted spectrum fits; the Hann-window bin-correlation factor 35/18 in the pull width;
scipy.optimize.curve_fit on the stacked real and imaginary parts of a transfer function.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import curve_fit

import ltpda_py as lp
from ltpda_py.analysis.estimators import evaluate, fdfit, window_variance_factor
from ltpda_py.core.errors import ShapeError, UnitError
from ltpda_py.dsp.windows import get_window, recommended_overlap
from ltpda_py.testing.pulls import check_pulls, pull_summary

NFFT = 256
SIGMA, A = 1e-3, 0.6
S0 = 2 * SIGMA**2  # one-sided level of the white driving noise at fs = 1 Hz
# Expected Welch estimate of the MA(1) PSD: the lag-1 covariance is weighted by the window's
# lag-1 correlation rho = sum(w_n w_{n+1}) / sum(w_n^2) (1 - 1/N for a rectangular window).
MA1 = "S0*(1 + a**2 - 2*a*rho*cos(2*pi*f*dt))"


def _kw(window: str = "rectangular") -> dict:
    w = get_window(window, NFFT)
    rho = float(np.sum(w[:-1] * w[1:]) / np.sum(w**2))
    return {"p0": {"S0": 1.5e-6, "a": 0.3}, "units": {"S0": "m2/Hz", "dt": "s"}, "fixed": {"dt": 1.0, "rho": rho}}


KW = _kw()


def _ma1(seed: int, navs: int) -> lp.TimeSeries:
    x = np.random.default_rng(seed).normal(0.0, SIGMA, NFFT * navs + 1)
    return lp.TimeSeries(x[1:] - A * x[:-1], fs=1.0, units="m", name="y")


def _pulls(navs: int, window: str = "rectangular", overlap: float = 0.0, **kw) -> np.ndarray:
    out = []
    for seed in range(200):
        spec = _ma1(seed, navs).psd(nfft=NFFT, window=window, overlap=overlap, detrend_order=-1)
        est = fdfit(spec, MA1, **_kw(window), **kw)
        out.append((est.values - [S0, A]) / est.errors)
    return np.array(out)


def test_psd_fit_pulls_model_weights() -> None:
    check_pulls(_pulls(16), label="fdfit model weights")


def test_data_weights_are_biased_low() -> None:
    p = pull_summary(_pulls(8, weights="data"))
    assert p["mean"][0] < -2.0  # S0 biased low by ~2/K relative (weights correlated with the data)


def test_hann_window_needs_the_bin_correlation_factor() -> None:
    factor = window_variance_factor(get_window("hanning", NFFT))
    assert factor == pytest.approx(35 / 18, rel=0.02)
    pulls = _pulls(16, window="hanning", variance_factor=factor)
    check_pulls(pulls, label="fdfit hann")
    # without the factor the errors are those of independent bins, too small by sqrt(factor)
    spec = _ma1(0, 16).psd(nfft=NFFT, window="hanning", overlap=0.0, detrend_order=-1)
    a, b = fdfit(spec, MA1, **_kw("hanning")), fdfit(spec, MA1, **_kw("hanning"), variance_factor=factor)
    np.testing.assert_array_equal(a.values, b.values)
    np.testing.assert_allclose(b.errors, a.errors * np.sqrt(factor), rtol=1e-12)
    assert pull_summary(pulls * np.sqrt(factor))["std"].min() > 1.2


def test_overlapping_bh92_segments_need_the_welch_factor() -> None:
    rov = recommended_overlap("bh92")
    spec = _ma1(0, 8).psd(nfft=NFFT, window="bh92", detrend_order=-1)  # default overlap: 66.1 %
    factor = window_variance_factor(get_window("bh92", NFFT), rov, int(spec.navs))
    assert spec.navs == 21 and factor > 2.5
    check_pulls(_pulls(8, window="bh92", overlap=rov, variance_factor=factor), label="fdfit bh92 overlap")


def test_dy_and_navs_give_the_same_fit() -> None:
    spec = _ma1(1, 16).psd(nfft=NFFT, window="rectangular", overlap=0.0)
    with_dy = lp.FrequencySeries(spec.f, spec.y, units=spec.units, dy=spec.y / np.sqrt(spec.navs), fs=spec.fs)
    a, b = fdfit(spec, MA1, **KW), fdfit(with_dy, MA1, **KW)
    np.testing.assert_allclose(a.values, b.values, rtol=1e-9)
    np.testing.assert_allclose(a.cov, b.cov, rtol=1e-6)
    assert a.model["n_used"] == NFFT // 2 - 1  # DC and Nyquist dropped
    curve = evaluate(a, spec)
    s0, aa, rho = a.values[0], a.values[1], KW["fixed"]["rho"]
    assert rho == pytest.approx(1 - 1 / NFFT, rel=1e-12)
    np.testing.assert_allclose(curve.y, s0 * (1 + aa**2 - 2 * aa * rho * np.cos(2 * np.pi * spec.f)), rtol=1e-12)


def _tf(seed: int):
    f = np.linspace(0.01, 2.0, 120)
    h = 3.0 / (1 + 1j * f / 0.4)
    dy = 0.05 * np.abs(h) + 0.01
    rng = np.random.default_rng(seed)
    y = h + dy / np.sqrt(2) * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size))
    return f, dy, lp.FrequencySeries(f, y, units="N/W", dy=dy, name="H")


TF = "g/(1 + 1j*f/fc)"
TFKW = {"p0": {"g": 1.0, "fc": 1.0}, "units": {"g": "N/W", "fc": "Hz"}}


def test_transfer_function_matches_curve_fit() -> None:
    f, dy, data = _tf(3)
    est = fdfit(data, TF, **TFKW)

    def stacked(ff, g, fc):
        h = g / (1 + 1j * ff[: ff.size // 2] / fc)
        return np.concatenate([h.real, h.imag])

    ff = np.concatenate([f, f])
    p, cov = curve_fit(stacked, ff, np.concatenate([data.y.real, data.y.imag]), p0=[1.0, 1.0],
                       sigma=np.concatenate([dy, dy]) / np.sqrt(2), absolute_sigma=True)
    np.testing.assert_allclose(est.values, p, rtol=1e-6)
    np.testing.assert_allclose(est.cov, cov, rtol=1e-4)
    assert est.dof == 2 * f.size - 2


def test_transfer_function_curve_uncertainty() -> None:
    _, _, data = _tf(4)
    est = fdfit(data, TF, **TFKW)
    curve = evaluate(est, data)
    g, fc = est.values
    np.testing.assert_allclose(curve.y, g / (1 + 1j * data.f / fc), rtol=1e-12)
    jac = np.array([1 / (1 + 1j * data.f / fc), g * 1j * data.f / fc**2 / (1 + 1j * data.f / fc) ** 2])
    var = sum(np.einsum("in,ij,jn->n", part, est.cov, part) for part in (jac.real, jac.imag))
    np.testing.assert_allclose(curve.dy, np.sqrt(var), rtol=1e-10)


def test_transfer_function_pulls() -> None:
    pulls = [(e.values - [3.0, 0.4]) / e.errors for e in (fdfit(_tf(100 + s)[2], TF, **TFKW) for s in range(200))]
    check_pulls(np.array(pulls), label="fdfit tf")


def test_replay_save_load(tmp_path) -> None:
    spec = _ma1(2, 8).psd(nfft=NFFT, window="rectangular", overlap=0.0)
    est = fdfit(spec, MA1, **KW, fmin=0.01, fmax=0.4)
    lp.replay(est)
    lp.save(est, tmp_path / "f.nc")
    back = lp.load(tmp_path / "f.nc")
    assert back.model == est.model
    lp.replay(back)


def test_bad_input() -> None:
    spec = _ma1(4, 8).psd(nfft=NFFT, window="rectangular", overlap=0.0)
    bare = lp.FrequencySeries(spec.f, spec.y, units=spec.units, name="bare")
    with pytest.raises(ShapeError, match="neither dy nor navs"):
        fdfit(bare, MA1, **KW)
    with pytest.raises(UnitError):
        fdfit(spec, MA1, p0=KW["p0"], units={"S0": "m2", "dt": "s"}, fixed=KW["fixed"])
    with pytest.raises(ShapeError, match="both free and fixed"):
        fdfit(spec, MA1, p0={"S0": 1e-6, "a": 0.3, "dt": 1.0}, units=KW["units"], fixed=KW["fixed"])
    neg = lp.FrequencySeries(spec.f, -spec.y, units=spec.units, navs=8, name="neg")
    with pytest.raises(ShapeError, match="<= 0"):
        fdfit(neg, MA1, **KW)
    _, _, tf = _tf(1)
    nody = lp.FrequencySeries(tf.f, tf.y, units=tf.units, name="nody")
    with pytest.raises(ShapeError, match="no dy"):
        fdfit(nody, TF, **TFKW)
    with pytest.raises(ShapeError, match="weights"):
        fdfit(tf, TF, **TFKW, weights="model")
    with pytest.raises(TypeError, match="FrequencySeries"):
        fdfit(_ma1(1, 2), MA1, **KW)
