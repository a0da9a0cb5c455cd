"""MCMC of the EH1-loop estimates (tdfit, force_coefficients) against analytic posteriors.

Oracles: for a model linear in its parameter with white Gaussian noise the posterior is
analytic (mean = the weighted least-squares solution from an independent ``lfilter``
recursion, variance = σ²/Σs²); for the force coefficients (a linear-Gaussian problem) the
posterior is exactly N(p̂, C). The compiled modal recursion is checked against
``scipy.signal.dlsim``. Replay is bit-exact, the same seed gives the same chain.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import cont2discrete, dlsim, lfilter

import ltpda_py as lp
from ltpda_py.analysis import likelihoods
from ltpda_py.analysis.tdfit import Simulator
from ltpda_py.core.errors import ShapeError
from ltpda_py.lpf.telemetry import acceleration_noise_psd
from ltpda_py.ssm.family import FamilyParameter, model_family
from ltpda_py.ssm.model import make_ssm

FS, N, TAU, SIGMA = 1.0, 3000, 150.0, 2e-4


@model_family("tests.mcmc_rc", 1, (FamilyParameter("tau", 100.0, "s", 1.0, 1e5),
                                   FamilyParameter("gain", 2.0, "K / W", 0.0, 1e3)))
def rc(parameters=None, name: str = "rc"):
    p = parameters
    return make_ssm([[-1.0 / p["tau"]]], [[p["gain"] / p["tau"]]], [[1.0]], [[0.0]], None, inputs=["P"],
                    outputs=["T"], states=["T"], input_units="W", output_units="K", state_units="K", params=p,
                    name=name)


def _unit_response(u):
    a = np.exp(-1.0 / (FS * TAU))
    return lfilter([0.0, 1.0 - a], [1.0, -a], u)


@pytest.fixture(scope="module")
def linear():
    t = np.arange(N) / FS
    u = np.where((t % 600) < 300, 0.01, 0.0)
    s = _unit_response(u)
    y = 3.0 * s + np.random.default_rng(4).standard_normal(N) * SIGMA
    P = lp.TimeSeries(u, fs=FS, units="W", name="P")
    T = lp.TimeSeries(y, fs=FS, units="K", name="T")
    noise = {"kind": "powerlaw", "level": 2 * SIGMA**2 / FS, "exponent": 0.0}
    model = rc({"tau": TAU})
    fit = lp.analysis.tdfit(model, {"T": T}, {"P": P}, fit=["gain"], noise=noise, taper=0.0, offsets=False)
    res = lp.analysis.estimators.mcmc(fit, [{"T": T}, {"P": P}], nwalkers=8, nsteps=1000, seed=3)
    return s, y, P, T, fit, res


def test_linear_tdfit_posterior_is_analytic(linear):
    s, y, _, _, fit, res = linear
    mean = float(s @ y / (s @ s))  # weighted least squares, independent of tdfit
    sd = SIGMA / np.sqrt(s @ s)
    post = res["posterior"]
    n_eff = float(post.model["n_effective"][0])
    assert n_eff > 200
    assert abs(post.values[0] - mean) < 5 * sd / np.sqrt(n_eff)
    assert abs(post.errors[0] / sd - 1.0) < 5 / np.sqrt(2 * n_eff)
    np.testing.assert_allclose(fit.values[0], mean, rtol=1e-8)  # the fit is that solution too
    assert 0.3 < post.model["acceptance_fraction"] < 0.9
    assert res["chain:gain"].value.shape == (1000, 8)


def test_tdfit_likelihood_is_the_fit_objective(linear):
    s, y, P, T, fit, _ = linear
    ll = likelihoods.tdfit_likelihood(fit, [{"T": T}, {"P": P}])
    g = np.array([[fit.values[0]], [fit.values[0] + 1e-3], [-1.0]])
    v = ll(g)
    chi2 = [np.sum(((y - gi * s) / SIGMA) ** 2) for gi in g[:2, 0]]
    np.testing.assert_allclose(-2 * v[:2], chi2, rtol=1e-9)
    assert v[2] == -np.inf  # outside the family's bounds (gain >= 0)
    with pytest.raises(ShapeError, match="not the data"):
        likelihoods.tdfit_likelihood(fit, [{"T": T * lp.Constant(1.01)}, {"P": P}])
    with pytest.raises(ShapeError, match=r"\[data, inputs\]"):
        likelihoods.tdfit_likelihood(fit, [{"T": T}])


def test_tdfit_mcmc_replays_bit_exactly(linear, tmp_path):
    _, _, P, T, fit, _ = linear
    res = lp.analysis.estimators.mcmc(fit, [{"T": T}, {"P": P}], nwalkers=8, nsteps=60, seed=3)
    again = lp.replay(res["chain:gain"])
    assert again.value.tobytes() == res["chain:gain"].value.tobytes()
    lp.save(res, tmp_path / "m.nc")
    back = lp.load(tmp_path / "m.nc")
    assert lp.replay(back["log_prob"]).value.tobytes() == res["log_prob"].value.tobytes()
    other = lp.analysis.estimators.mcmc(fit, [{"T": T}, {"P": P}], nwalkers=8, nsteps=60, seed=4)
    assert other["chain:gain"].value.tobytes() != res["chain:gain"].value.tobytes()


def test_compiled_modal_response_matches_dlsim():
    a = np.array([[-0.02, 0.01, 0.0], [0.01, -0.03, 0.005], [0.0, 0.005, -0.001]])
    b = np.array([[1.0, 0.0], [0.0, 0.5], [0.2, 0.0]])
    c = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    d = np.array([[0.0, 0.1], [0.0, 0.0]])
    m = make_ssm(a, b, c, d, None, inputs=["u1", "u2"], outputs=["y1", "y2"], states=["x1", "x2", "x3"])
    u = np.random.default_rng(1).standard_normal((2, 500))
    ad, bd, cd, dd, _ = cont2discrete((a, b, c, d), 1.0, method="zoh")
    _, ref, _ = dlsim((ad, bd, cd, dd, 1.0), u.T)
    sim = Simulator(m, 1.0)
    assert sim.modal
    got = likelihoods.modal_response(sim, u, [0, 1])
    np.testing.assert_allclose(got, ref.T, rtol=1e-10, atol=1e-12 * np.abs(ref).max())
    np.testing.assert_allclose(likelihoods.modal_response(sim, u, [1]), ref.T[1:], rtol=1e-10,
                               atol=1e-12 * np.abs(ref).max())


MESH = 0.046
NOISE = acceleration_noise_psd()


@pytest.fixture(scope="module")
def forces_fit():
    h = lp.lpf.heater_inputs(total=8000.0)
    heaters = {"H1": h["H1"], "H2": h["H2"]}
    thermal = lp.lpf.families.eh_thermal({"heat_capacity_scale": 0.9})
    forces = lp.lpf.families.force_effects(mesh=MESH)
    clean = lp.lpf.telemetry(heaters, truth={"heat_capacity_scale": 0.9, "rp_scale": 1.2, "rm_scale": 0.8}, seed=0,
                             mesh=MESH, sensor_noise={"level": 0.0}, acceleration_noise={"level": 0.0})
    a = clean["a_x"] + lp.noise.colored(fs=1.0, nsecs=len(clean["a_x"]), psd=NOISE, units="m s-2", seed=5)
    fc = lp.analysis.force_coefficients(a, heaters, thermal, forces, noise=NOISE)
    return a, heaters, thermal, forces, fc["effects"]


def test_force_posterior_is_the_gaussian_of_the_linear_fit(forces_fit):
    a, heaters, thermal, forces, eff = forces_fit
    res = lp.analysis.estimators.mcmc(eff, [a, heaters, thermal, forces], nwalkers=32, nsteps=2000, seed=2)
    post = res["posterior"]
    n_eff = np.array(post.model["n_effective"], dtype=float)
    assert np.all(n_eff > 1000), n_eff
    # the degenerate pair: mean and covariance along the principal axes of the exact posterior
    w, v = np.linalg.eigh(eff.cov)
    d_mean = v.T @ (post.values - eff.values) / np.sqrt(w)
    assert np.all(np.abs(d_mean) < 5 / np.sqrt(n_eff.min())), d_mean
    ratio = np.diag(v.T @ post.cov @ v) / w
    np.testing.assert_allclose(ratio, 1.0, atol=5 / np.sqrt(2 * n_eff.min()))
    assert lp.replay(res["chain:rp_scale"]).value.tobytes() == res["chain:rp_scale"].value.tobytes()


def test_force_likelihood_is_the_chi2_of_the_data(forces_fit):
    a, heaters, thermal, forces, eff = forces_fit
    ll = likelihoods.force_likelihood(eff, [a, heaters, thermal, forces])
    assert ll(eff.values[None, :])[0] == pytest.approx(-0.5 * eff.chi2, rel=1e-12)
    with pytest.raises(ShapeError, match="does not reproduce"):
        likelihoods.force_likelihood(eff, [a * lp.Constant(1.1), heaters, thermal, forces])
    with pytest.raises(ShapeError, match="acceleration, heaters, thermal, forces"):
        likelihoods.force_likelihood(eff, [a, heaters])
