"""noise_projection (LTPDA ssm/psd).

Oracles: hand-derived spectra (first-order low-pass S/(1+(2πfτ)²); y = u1 + u2 with
u2 = a·u1 + n correlated inputs, S_y = (1+a)² S + N; the output cross spectrum of two
outputs), and simulation of the discretised model with seeded white noise followed by
Welch (lp.dsp.spectral.psd), tested with a χ² per bin with the estimator's error.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

import ltpda_py as lp
from ltpda_py.analysis.estimators import noise_projection, window_variance_factor
from ltpda_py.core.errors import ShapeError, UnitError
from ltpda_py.dsp.windows import get_window

TAU = 20.0
F = np.linspace(0.001, 0.5, 300)


def _lowpass():
    return lp.StateSpaceModel([[-1 / TAU]], [[1 / TAU]], [[1.0]], [[0.0]], inputs=["P"], outputs=["T"],
                              states=["T"], input_units="W", output_units="K", state_units="K", name="lp")


def test_siso_first_order_lowpass() -> None:
    s = 1e-6 * (1 + (0.01 / F) ** 2)
    out = noise_projection(_lowpass(), {"P": lp.FrequencySeries(F, s, units="W2/Hz", name="SP")})
    np.testing.assert_allclose(out["T"].y, s / (1 + (2 * np.pi * F * TAU) ** 2), rtol=1e-12)
    assert str(out["T"].units) == "K2 / Hz"
    # a unit that converts is converted: mW²/Hz
    out2 = noise_projection(_lowpass(), {"P": lp.FrequencySeries(F, s * 1e6, units="mW2/Hz", name="SP")})
    np.testing.assert_allclose(out2["T"].y, out["T"].y, rtol=1e-12)


def _adder():
    return lp.StateSpaceModel(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), [[1.0, 1.0], [1.0, -2.0]],
                              inputs=["u1", "u2"], outputs=["y", "z"], input_units="m", output_units="m",
                              name="adder")


def test_correlated_inputs_hand_derived() -> None:
    a = 0.7
    s = np.full(F.size, 2e-3)
    nn = np.full(F.size, 5e-4)
    inputs = {"u1": lp.FrequencySeries(F, s, units="m2/Hz", name="S1"),
              "u2": lp.FrequencySeries(F, a**2 * s + nn, units="m2/Hz", name="S2")}
    cross = {"u1,u2": lp.FrequencySeries(F, a * s + 0j, units="m2/Hz", name="S12")}
    out = noise_projection(_adder(), inputs, cross=cross, output_cross=True)
    np.testing.assert_allclose(out["y"].y, (1 + a) ** 2 * s + nn, rtol=1e-12)
    np.testing.assert_allclose(out["z"].y, (1 - 2 * a) ** 2 * s + 4 * nn, rtol=1e-12)
    # <conj(y) z> with y = (1+a)u1 + n, z = (1-2a)u1 - 2n
    np.testing.assert_allclose(out["y,z"].y, (1 + a) * (1 - 2 * a) * s - 2 * nn, rtol=1e-12)
    uncorrelated = noise_projection(_adder(), inputs)
    np.testing.assert_allclose(uncorrelated["y"].y, s + a**2 * s + nn, rtol=1e-12)


def test_against_simulation_and_welch() -> None:
    fs, nfft, navs = 1.0, 256, 64
    cont = lp.StateSpaceModel([[-1 / TAU, 0.0], [1 / 50.0, -1 / 50.0]], [[1 / TAU, 0.0], [0.0, 0.02]],
                              [[0.0, 1.0]], [[0.0, 0.0]], inputs=["P", "Q"], outputs=["T"], states=["x1", "x2"],
                              input_units="W", output_units="K", state_units="K", name="net")
    disc = cont.discretize(dt=1.0 / fs)
    sig_p, sig_q = 2.0, 0.5
    n = nfft * navs
    wp = lp.noise.white(fs=fs, nsecs=n / fs, sigma=sig_p, units="W", seed=11, name="P")
    wq = lp.noise.white(fs=fs, nsecs=n / fs, sigma=sig_q, units="W", seed=12, name="Q")
    sim = disc.simulate({"P": wp, "Q": wq})["T"]
    est = sim.psd(nfft=nfft, window="hanning", overlap=0.0)
    f = np.asarray(est.f)
    inputs = {"P": lp.FrequencySeries(f, np.full(f.size, 2 * sig_p**2 / fs), units="W2/Hz", name="SP"),
              "Q": lp.FrequencySeries(f, np.full(f.size, 2 * sig_q**2 / fs), units="W2/Hz", name="SQ")}
    proj = noise_projection(disc, inputs)["T"]
    band = (f > 2 * fs / nfft) & (f < 0.45 * fs)
    rel = (est.y[band] / proj.y[band] - 1.0) * np.sqrt(navs)
    chi2 = np.sum(rel**2) / window_variance_factor(get_window("hanning", nfft))
    assert stats.chi2.sf(chi2, band.sum()) > 1e-3
    assert abs(rel.mean()) < 4 * np.sqrt(window_variance_factor(get_window("hanning", nfft)) / band.sum())
    # the continuous model is a different (unsampled) system: its projection differs at high f
    proj_c = noise_projection(cont, inputs)["T"]
    assert proj_c.y[-1] / proj.y[-1] < 0.8


def test_replay_save_load(tmp_path) -> None:
    s = lp.FrequencySeries(F, np.full(F.size, 1e-6), units="W2/Hz", name="SP")
    out = noise_projection(_lowpass(), {"P": s}, name="proj")
    lp.replay(out["T"])
    lp.save(out, tmp_path / "p.nc")
    back = lp.load(tmp_path / "p.nc")
    assert np.array_equal(back["T"].y, out["T"].y)
    lp.replay(back["T"])


def test_bad_input() -> None:
    s = lp.FrequencySeries(F, np.full(F.size, 1e-6), units="W2/Hz", name="SP")
    with pytest.raises(KeyError, match="no input"):
        noise_projection(_lowpass(), {"Q": s})
    with pytest.raises(UnitError, match="expected"):
        noise_projection(_lowpass(), {"P": lp.FrequencySeries(F, s.y, units="K2/Hz", name="bad")})
    with pytest.raises(ShapeError, match=">= 0"):
        noise_projection(_lowpass(), {"P": lp.FrequencySeries(F, -s.y, units="W2/Hz", name="neg")})
    other = lp.FrequencySeries(F * 2, s.y, units="m2/Hz", name="o")
    ok = lp.FrequencySeries(F, s.y, units="m2/Hz", name="ok")
    with pytest.raises(ShapeError, match="grid"):
        noise_projection(_adder(), {"u1": ok, "u2": other})
    big = lp.FrequencySeries(F, s.y * 10 + 0j, units="m2/Hz", name="big")
    with pytest.raises(ShapeError, match="coherence above 1"):
        noise_projection(_adder(), {"u1": ok, "u2": ok}, cross={"u1,u2": big})
    with pytest.raises(ShapeError, match="both have a PSD"):
        noise_projection(_adder(), {"u1": ok}, cross={"u1,u2": big})
    with pytest.raises(KeyError, match="no output"):
        noise_projection(_lowpass(), {"P": s}, outputs=["X"])
    with pytest.raises(ShapeError, match="list of output names"):
        noise_projection(_lowpass(), {"P": s}, outputs="T")


def test_complex_cross_spectra_from_cpsd_go_straight_in_and_out() -> None:
    """Version 2 takes ``cpsd(a, b)`` as it comes (⟨A conj(B)⟩, LTPDA's convention) and its
    ``"y,z"`` is what ``cpsd(y, z)`` of the simulated outputs estimates. Oracle: simulation of
    the model with b = a delayed by 3 samples (a complex cross spectrum) and Welch on the
    outputs. Version 1 read the cross spectrum conjugated: PSD errors of 95 % (median)."""
    from ltpda_py.analysis.estimators import noise_projection_v1
    from ltpda_py.dsp.spectral import cpsd, psd

    rng = np.random.default_rng(5)
    w = rng.normal(size=200_003)
    a = lp.TimeSeries(w[3:], fs=1.0, units="N", name="a")
    b = lp.TimeSeries(w[:-3], fs=1.0, units="N", name="b")  # a delayed by 3 samples
    m = lp.StateSpaceModel([[0.5]], [[0.0, 1.0]], [[1.0], [1.0]], [[1.0, 0.0], [0.0, 2.0]], dt=1.0,
                           inputs=["a", "b"], outputs=["y", "z"], states=["x"], input_units="N",
                           output_units="m", state_units="m", name="mix")
    out = m.simulate({"a": a, "b": b})
    kw = {"nfft": 1000, "window": "hanning"}
    spectra = {"a": psd(a, **kw), "b": psd(b, **kw)}
    cross = {"a,b": cpsd(a, b, **kw)}
    proj = noise_projection(m, spectra, cross=cross, output_cross=True)
    for o in ("y", "z"):
        est = psd(out[o], **kw).y
        assert np.median(np.abs(proj[o].y / est - 1)) < 0.02
    est_yz = cpsd(out["y"], out["z"], **kw).y
    assert np.median(np.abs(proj["y,z"].y - est_yz) / np.abs(est_yz)) < 0.02
    # version 1 (replay only) is the conjugate convention: given cpsd's output it is wrong
    old = noise_projection_v1(m, spectra, cross=cross)
    assert np.median(np.abs(old["y"].y / psd(out["y"], **kw).y - 1)) > 0.2
    assert lp.replay(proj["y"]).y.tobytes() == proj["y"].y.tobytes()
    assert lp.replay(old["y"]).y.tobytes() == old["y"].y.tobytes()
