"""mcmc: emcee posterior sampling of the package's fits.

Oracles: for a linear-Gaussian model with a flat prior the posterior is exactly Gaussian with
the least-squares mean and covariance (dsp.fit.lscov, independent QR code), compared within
Monte-Carlo standard errors from the chain's own autocorrelation time; pulls of the posterior
mean with the posterior width over 100 seeded data sets; an xfit and a Whittle-likelihood
fdfit posterior against their fits; bit-exact replay and seed dependence.
"""

from __future__ import annotations

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.analysis.estimators import corner_plot, fdfit, fisher, linlsqsvd, mcmc, xfit
from ltpda_py.core.errors import ShapeError
from ltpda_py.dsp import fit as dspfit
from ltpda_py.testing.pulls import check_pulls

T = np.arange(120.0)
REG = lp.TimeSeries(np.sin(T / 7.0), fs=1.0, units="W", name="P")
TRUTH = np.array([2.0, 0.5])


def _y(seed: int, sigma: float = 0.1) -> lp.TimeSeries:
    y = TRUTH[0] * REG.y + TRUTH[1] + np.random.default_rng(seed).normal(0, sigma, T.size)
    return lp.TimeSeries(y, fs=1.0, units="K", dy=sigma, name="T")


@pytest.fixture(scope="module")
def linear():
    y = _y(1)
    fit = linlsqsvd(y, [REG], constant=True)
    return y, fit, mcmc(fit, [y, REG], nwalkers=16, nsteps=1500, seed=7)


def test_linear_gaussian_posterior_is_the_lsq_solution(linear) -> None:
    y, _, res = linear
    post = res["posterior"]
    ref = dspfit.lscov(y, [REG], constant=True)
    m = post.model
    n_eff = np.array(m["n_effective"], dtype=float)
    assert np.all(n_eff > 200), n_eff
    mcse = ref.errors / np.sqrt(n_eff)
    assert np.all(np.abs(post.values - ref.values) < 5 * mcse)
    # sample standard deviation: relative standard error ~ 1/sqrt(2 n_eff)
    np.testing.assert_allclose(post.errors / ref.errors, 1.0, atol=5 / np.sqrt(2 * n_eff.min()))
    assert 0.3 < m["acceptance_fraction"] < 0.9
    assert len(m["acceptance_per_walker"]) == 16 and m["burn"] == 1500 // 4
    assert post.names == ("P", "const") and [str(x) for x in post.units] == ["K / W", "K"]
    chain = res["chain:P"]
    assert chain.value.shape == (1500, 16) and str(chain.units) == "K / W"
    assert res["log_prob"].value.shape == (1500, 16)
    q16, _, q84 = np.array(m["quantiles_16_50_84"])
    np.testing.assert_allclose((q84 - q16) / 2, ref.errors, rtol=0.15)


def test_posterior_pulls() -> None:
    pulls = []
    for seed in range(60):
        y = _y(300 + seed)
        fit = linlsqsvd(y, [REG], constant=True)
        post = mcmc(fit, [y, REG], nwalkers=8, nsteps=120, burn=30, seed=seed)["posterior"]
        pulls.append((post.values - TRUTH) / post.errors)
    check_pulls(np.array(pulls), label="mcmc posterior mean")


def test_replay_is_bit_exact_and_seeded(linear, tmp_path) -> None:
    y, fit, _ = linear
    res = mcmc(fit, [y, REG], nwalkers=8, nsteps=200, seed=7)
    again = lp.replay(res["chain:P"])
    assert again.value.tobytes() == res["chain:P"].value.tobytes()
    same = mcmc(fit, [y, REG], nwalkers=8, nsteps=200, seed=7)
    assert same["chain:const"].value.tobytes() == res["chain:const"].value.tobytes()
    other = mcmc(fit, [y, REG], nwalkers=8, nsteps=200, seed=8)
    assert other["chain:const"].value.tobytes() != res["chain:const"].value.tobytes()
    lp.save(res, tmp_path / "m.nc")
    back = lp.load(tmp_path / "m.nc")
    assert back["posterior"].model == res["posterior"].model
    lp.replay(back["posterior"])
    drawn = mcmc(fit, [y, REG], nwalkers=8, nsteps=20, burn=5)  # seed drawn and recorded
    lp.replay(drawn["posterior"])


def test_xfit_posterior() -> None:
    rng = np.random.default_rng(2)
    y = 2.0 * np.exp(-T / 30.0) + 0.3 + rng.normal(0, 0.05, T.size)
    ts = lp.TimeSeries(y, fs=1.0, units="K", dy=0.05, name="d")
    fit = xfit(ts, "A*exp(-t/tau) + c", p0={"A": 1.0, "tau": 10.0, "c": 0.0}, units={"A": "K", "tau": "s", "c": "K"})
    post = mcmc(fit, ts, nwalkers=12, nsteps=1000, seed=1, bounds={"tau": [0.0, None]})["posterior"]
    assert np.all(np.abs(post.values - fit.values) < 0.25 * fit.errors)  # mildly non-Gaussian posterior
    np.testing.assert_allclose(post.errors / fit.errors, 1.0, atol=0.15)
    assert post.model["expr"] == fit.model["expr"]


def test_whittle_posterior_of_a_psd_fit() -> None:
    x = np.random.default_rng(5).normal(0, 1e-3, 128 * 33)
    ts = lp.TimeSeries(x[1:] - 0.6 * x[:-1], fs=1.0, units="m", name="ma1")
    spec = ts.psd(nfft=128, window="rectangular", overlap=0.0, detrend_order=-1)
    kw = {"p0": {"S0": 1e-6, "a": 0.3}, "units": {"S0": "m2/Hz", "dt": "s"},
          "fixed": {"dt": 1.0, "rho": 1 - 1 / 128}}
    fit = fdfit(spec, "S0*(1 + a**2 - 2*a*rho*cos(2*pi*f*dt))", **kw)
    post = mcmc(fit, spec, nwalkers=8, nsteps=800, seed=3)["posterior"]
    assert post.chi2 is None and post.model["weights"] == "model"
    assert np.all(np.abs(post.values - fit.values) < 0.3 * fit.errors)
    np.testing.assert_allclose(post.errors / fit.errors, 1.0, atol=0.2)  # Whittle Fisher = posterior width


def test_dsp_lscov_fit_and_unweighted_data() -> None:
    y = _y(9)
    bare = lp.TimeSeries(y.y, fs=1.0, units="K", name="T")  # no dy: σ² = χ²/ν of the fit
    fit = dspfit.lscov(bare, [REG], constant=True)
    post = mcmc(fit, [bare, REG], nwalkers=8, nsteps=600, seed=4)["posterior"]
    np.testing.assert_allclose(post.errors / fit.errors, 1.0, atol=0.25)
    assert np.all(np.abs(post.values - fit.values) < 0.5 * fit.errors)
    with pytest.raises(ShapeError, match="no dy"):
        mcmc(linlsqsvd(y, [REG], constant=True), [bare, REG], nsteps=20)


def test_corner_plot(linear) -> None:
    import matplotlib.pyplot as plt

    fig = corner_plot(linear[2], truths={"P": 2.0, "const": 0.5})
    assert len([a for a in fig.axes if a.get_visible()]) == 3
    plt.close(fig)


def test_bad_input(linear) -> None:
    y, fit, _ = linear
    with pytest.raises(ShapeError, match="no likelihood"):
        mcmc(fisher(y, "a*t", params={"a": 1.0}, units={"a": "K/s"}, sigma=0.1), y)
    with pytest.raises(ShapeError, match="walkers"):
        mcmc(fit, [y, REG], nwalkers=3)
    with pytest.raises(ShapeError, match="regressors"):
        mcmc(fit, [y], nsteps=20)
    with pytest.raises(ShapeError, match="burn"):
        mcmc(fit, [y, REG], nsteps=20, burn=20)
    with pytest.raises(ShapeError, match="outside"):
        mcmc(fit, [y, REG], nsteps=20, bounds={"P": [5.0, 6.0]})
    with pytest.raises(ShapeError, match="seed"):
        mcmc(fit, [y, REG], nsteps=20, seed=-1)
