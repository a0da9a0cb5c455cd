"""fisher: Fisher information and Cramér-Rao bounds.

Oracles: the closed-form straight-line covariance (and dsp.fit.linfit's); Parseval (the
frequency-domain information with a flat PSD 2σ²/fs equals the time-domain one); the
amplitude bound σ_A² = S(f0)/T of a sinusoid in coloured noise; and the empirical scatter of
xfit estimates (white noise) and of the matched-filter amplitude estimate (coloured noise
from lp.noise.colored) over 200 seeded realisations, normalised by the bound.
"""

from __future__ import annotations

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.analysis.estimators import fisher, xfit
from ltpda_py.core.errors import ShapeError, UnitError
from ltpda_py.testing.pulls import check_pulls

SIG = 0.05


def _design(n=150, fs=1.0, dy=None):
    return lp.TimeSeries(np.zeros(n), fs=fs, units="K", dy=dy, name="design")


def test_straight_line_closed_form() -> None:
    d = _design(80)
    crb = fisher(d, "a*t + b", params={"a": 0.01, "b": 2.0}, units={"a": "K/s", "b": "K"}, sigma=SIG)
    t = d.t
    stt = np.sum((t - t.mean()) ** 2)
    expect = SIG**2 * np.array([[1 / stt, -t.mean() / stt], [-t.mean() / stt, 1 / t.size + t.mean() ** 2 / stt]])
    np.testing.assert_allclose(crb.cov, expect, rtol=1e-10)
    line = lp.TimeSeries(0.01 * t + 2.0, fs=1.0, units="K", dy=SIG, name="line")
    np.testing.assert_allclose(lp.dsp.fit.linfit(line).cov, crb.cov, rtol=1e-9)
    assert crb.chi2 is None and crb.dof == 78 and np.array(crb.model["fisher"]).shape == (2, 2)
    same = fisher(_design(80, dy=SIG), "a*t + b", params={"a": 0.01, "b": 2.0}, units={"a": "K/s", "b": "K"})
    np.testing.assert_array_equal(same.cov, crb.cov)
    mk = fisher(d, "a*t + b", params={"a": 0.01, "b": 2.0}, units={"a": "K/s", "b": "K"},
                sigma=lp.Constant(SIG * 1e3, units="mK"))
    np.testing.assert_allclose(mk.cov, crb.cov, rtol=1e-12)


MODEL = "A*exp(-t/tau) + c"
UNITS = {"A": "K", "tau": "s", "c": "K"}
TRUE = {"A": 2.0, "tau": 40.0, "c": 0.3}


def test_parseval_white_equals_coloured() -> None:
    for n in (150, 151):
        d = _design(n, fs=2.0)
        white = fisher(d, MODEL, params=TRUE, units=UNITS, sigma=SIG)
        f = np.fft.rfftfreq(n, 0.5)
        flat = lp.FrequencySeries(f, np.full(f.size, 2 * SIG**2 / 2.0), units="K2/Hz", name="flat")
        col = fisher(d, MODEL, params=TRUE, units=UNITS, noise=flat)
        np.testing.assert_allclose(col.model["fisher"], white.model["fisher"], rtol=1e-10)
        np.testing.assert_allclose(col.cov, white.cov, rtol=1e-8)


def test_bound_matches_xfit_scatter() -> None:
    d = _design()
    crb = fisher(d, MODEL, params=TRUE, units=UNITS, sigma=SIG)
    rng_truth = np.array(list(TRUE.values()))
    pulls = []
    for seed in range(200):
        y = TRUE["A"] * np.exp(-d.t / TRUE["tau"]) + TRUE["c"] + np.random.default_rng(seed).normal(0, SIG, d.t.size)
        est = xfit(lp.TimeSeries(y, fs=1.0, units="K", dy=SIG), MODEL, p0={"A": 1.0, "tau": 20.0, "c": 0.0},
                   units=UNITS)
        pulls.append((est.values - rng_truth) / crb.errors)
    check_pulls(np.array(pulls), label="xfit / CRB")


def test_sinusoid_in_coloured_noise() -> None:
    fs, n, k0 = 1.0, 1024, 205
    f0 = k0 * fs / n
    s0, fc = 1e-4, 0.01
    psd_model = {"kind": "sum", "terms": [{"kind": "powerlaw", "level": s0},
                                          {"kind": "powerlaw", "level": s0 * fc**2, "exponent": -2.0}]}
    f = np.fft.rfftfreq(n, 1 / fs)
    table = lp.FrequencySeries(f[1:], s0 * (1 + (fc / f[1:]) ** 2), units="K2/Hz", name="S")
    model = "A*sin(2*pi*f0*t) + B*cos(2*pi*f0*t)"
    kw = {"params": {"A": 0.01, "B": 0.0}, "units": {"A": "K", "B": "K", "f0": "Hz"}, "fixed": {"f0": f0}}
    crb = fisher(_design(n, fs), model, noise=table, fmin=0.5 * fs / n, **kw)
    s_f0 = s0 * (1 + (fc / f0) ** 2)
    np.testing.assert_allclose(crb.errors, np.sqrt(s_f0 / (n / fs)), rtol=1e-9)
    assert abs(crb.cov[0, 1]) < 1e-12 * crb.cov[0, 0]
    # the matched filter at bin k0 attains the bound
    t = np.arange(n) / fs
    pulls = []
    for seed in range(200):
        noise = lp.noise.colored(fs=fs, nsecs=n / fs, psd=psd_model, units="K", seed=seed)
        y = 0.01 * np.sin(2 * np.pi * f0 * t) + noise.y
        a_hat = 2.0 / n * np.sum(y * np.sin(2 * np.pi * f0 * t))
        b_hat = 2.0 / n * np.sum(y * np.cos(2 * np.pi * f0 * t))
        pulls.append(((a_hat - 0.01) / crb.errors[0], b_hat / crb.errors[1]))
    check_pulls(np.array(pulls), label="matched filter / CRB")


def test_replay_save_load(tmp_path) -> None:
    crb = fisher(_design(), MODEL, params=TRUE, units=UNITS, sigma=SIG)
    lp.replay(crb)
    lp.save(crb, tmp_path / "c.nc")
    back = lp.load(tmp_path / "c.nc")
    assert back.model == crb.model
    lp.replay(back)


def test_bad_input() -> None:
    d = _design()
    with pytest.raises(ShapeError, match="degenerate"):
        fisher(d, "a*b*t", params={"a": 1.0, "b": 1.0}, units={"a": "K/s"}, sigma=SIG)
    with pytest.raises(ShapeError, match="sigma"):
        fisher(d, MODEL, params=TRUE, units=UNITS)
    with pytest.raises(ShapeError, match="not both"):
        fisher(d, MODEL, params=TRUE, units=UNITS, sigma=SIG, noise=lp.FrequencySeries([1.0, 2.0], [1.0, 1.0]))
    with pytest.raises(ShapeError, match="missing"):
        fisher(d, MODEL, params={"A": 1.0}, units=UNITS, sigma=SIG)
    f = np.fft.rfftfreq(len(d), 1.0)
    red = lp.FrequencySeries(f[1:], 1 / f[1:] ** 2, units="K2/Hz", name="red")
    with pytest.raises(ShapeError, match=r"constrain parameter\(s\) \['c'\]"):  # a constant lives in the DC bin
        fisher(d, MODEL, params=TRUE, units=UNITS, noise=red, fmin=0.001)
    fisher(d, "A*exp(-t/tau)", params={"A": 2.0, "tau": 40.0}, units={"A": "K", "tau": "s"}, noise=red, fmin=0.001)
    with pytest.raises(UnitError):
        fisher(d, MODEL, params=TRUE, units=UNITS, noise=lp.FrequencySeries(f[1:], 1 / f[1:], units="W2/Hz"))
    with pytest.raises(ShapeError, match="positive"):
        fisher(d, MODEL, params=TRUE, units=UNITS, noise=lp.FrequencySeries(f, np.r_[0.0, 1 / f[1:]], units="K2/Hz"))
