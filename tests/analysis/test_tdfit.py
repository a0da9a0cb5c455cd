"""tdfit and predict on a first-order model family, against independent oracles.

Oracles: scipy.optimize.curve_fit on a scipy.signal.lfilter recursion (same estimator, other
implementation), the closed-form step response and its analytic derivatives, and sampling.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import curve_fit
from scipy.signal import dlsim, lfilter

import ltpda_py as lp
from ltpda_py.analysis.tdfit import Simulator, Whitener
from ltpda_py.core.errors import ShapeError, UnitError
from ltpda_py.ssm.family import FamilyParameter, model_family
from ltpda_py.ssm.model import make_ssm


@model_family("tests.tdfit_rc", 1, (FamilyParameter("tau", 100.0, "s", 1.0, 1e5),
                                    FamilyParameter("gain", 2.0, "K / W", 0.0, 1e3)))
def rc(parameters=None, name: str = "rc"):
    p = parameters
    return make_ssm([[-1.0 / p["tau"]]], [[p["gain"] / p["tau"]]], [[1.0]], [[0.0]], None, inputs=["P"],
                    outputs=["T"], states=["T"], input_units="W", output_units="K", state_units="K", params=p,
                    name=name)


FS = 1.0
N = 3000


def square(n=N):
    t = np.arange(n) / FS
    return np.where((t % 600) < 300, 0.01, 0.0)


def response(u, tau, gain):
    """Independent oracle: the exact ZOH recursion y[k+1] = a y[k] + gain (1 - a) u[k]."""
    a = np.exp(-1.0 / (FS * tau))
    return lfilter([0.0, gain * (1 - a)], [1.0, -a], u)


def data(seed, tau=150.0, gain=3.0, sigma=2e-4):
    u = square()
    y = response(u, tau, gain) + np.random.default_rng(seed).standard_normal(N) * sigma
    return lp.TimeSeries(u, fs=FS, units="W", name="P"), lp.TimeSeries(y, fs=FS, units="K", name="T")


def test_unweighted_fit_matches_curve_fit():
    P, T = data(1)
    est = lp.analysis.tdfit(rc(), {"T": T}, {"P": P})
    popt, pcov = curve_fit(lambda _x, tau, gain: response(P.y, tau, gain), None, T.y, p0=[100.0, 2.0],
                           absolute_sigma=False, xtol=1e-12, ftol=1e-12)
    np.testing.assert_allclose(est.values, popt, rtol=1e-6)
    np.testing.assert_allclose(est.cov, pcov, rtol=2e-3)
    assert est.dof == N - 2 and est.model["covariance_scaled"] is True
    assert est.names == ("tau", "gain") and str(est.units[1]) == "K / W"


def test_whitened_fit_with_white_noise_and_no_taper_equals_the_weighted_fit():
    # with a white-noise model, no taper and the DC bin kept, the whitening is an orthogonal
    # transform (Parseval): tdfit must reproduce curve_fit with absolute sigma
    sigma = 2e-4
    P, T = data(2, sigma=sigma)
    noise = {"kind": "powerlaw", "level": 2 * sigma**2 / FS, "exponent": 0.0}
    est = lp.analysis.tdfit(rc(), {"T": T}, {"P": P}, noise=noise, taper=0.0, offsets=False)
    popt, pcov = curve_fit(lambda _x, tau, gain: response(P.y, tau, gain), None, T.y, p0=[100.0, 2.0],
                           sigma=np.full(N, sigma), absolute_sigma=True, xtol=1e-12, ftol=1e-12)
    assert est.model["whitened"] and not est.model["covariance_scaled"]
    np.testing.assert_allclose(est.values, popt, rtol=1e-6)
    np.testing.assert_allclose(est.cov, pcov, rtol=2e-3)
    r = T.y - response(P.y, *popt)
    np.testing.assert_allclose(est.chi2, np.sum((r / sigma) ** 2), rtol=1e-6)
    assert est.dof == N - 2


def test_taper_and_offsets_cost_information_but_stay_consistent():
    sigma = 2e-4
    P, T = data(2, sigma=sigma)
    noise = {"kind": "powerlaw", "level": 2 * sigma**2 / FS, "exponent": 0.0}
    exact = lp.analysis.tdfit(rc(), {"T": T}, {"P": P}, noise=noise, taper=0.0, offsets=False)
    est = lp.analysis.tdfit(rc(), {"T": T}, {"P": P}, noise=noise)
    assert est.model["offsets_marginalised"] and est.dof == (N - 1) - 2
    assert np.all(est.errors > exact.errors)  # an unknown offset and a taper lose information
    assert np.all(np.abs(est.values - exact.values) < 3 * est.errors)
    assert 0.9 < est.chi2 / est.dof < 1.1


def test_non_default_truth_far_from_start_is_recovered():
    P, T = data(3, tau=700.0, gain=0.5, sigma=1e-5)
    est = lp.analysis.tdfit(rc(), {"T": T}, {"P": P}, noise={"kind": "powerlaw", "level": 2e-10, "exponent": 0.0})
    pulls = (est.values - [700.0, 0.5]) / est.errors
    assert np.all(np.abs(pulls) < 4), pulls
    assert est.model["start"] == {"tau": 100.0, "gain": 2.0}


def test_fit_a_subset_and_start_values():
    P, T = data(4, tau=150.0, gain=2.0)
    est = lp.analysis.tdfit(rc(), {"T": T}, {"P": P}, fit=["tau"], start={"tau": 50.0})
    assert est.names == ("tau",) and est.model["fixed"] == {"gain": 2.0}
    assert abs(est.values[0] - 150.0) < 4 * est.errors[0]


def test_predict_uncertainty_matches_the_analytic_sensitivity_and_sampling():
    P, T = data(5)
    est = lp.analysis.tdfit(rc(), {"T": T}, {"P": P})
    step = lp.TimeSeries(np.ones(400), fs=FS, units="W", name="P")
    out = lp.analysis.predict(est, {"P": step}, n_samples=400, seed=3)
    tau, gain = est.values
    k = np.arange(400)
    a = np.exp(-1.0 / (FS * tau))
    np.testing.assert_allclose(out["T"].y, gain * (1 - a**k), rtol=1e-10, atol=1e-14)
    jac = np.column_stack([-gain * k * a ** np.maximum(k - 1, 0) * a / (FS * tau**2), 1 - a**k])
    dy = np.sqrt(np.einsum("ij,jk,ik->i", jac, est.cov, jac))
    np.testing.assert_allclose(out["T"].dy[1:], dy[1:], rtol=1e-4)
    mc = out["sigma_mc:T"].y[1:]
    assert np.all(np.abs(mc / dy[1:] - 1) < 0.15)


def test_predict_combinations_propagate_correlations():
    P, T = data(6)
    est = lp.analysis.tdfit(rc(), {"T": T}, {"P": P})
    out = lp.analysis.predict(est, {"P": P}, combinations={"2T": {"T": 2.0}})
    np.testing.assert_allclose(out["2T"].y, 2 * out["T"].y, rtol=1e-15)
    np.testing.assert_allclose(out["2T"].dy, 2 * out["T"].dy, rtol=1e-12)


def test_tdfit_and_predict_replay_bit_exactly(tmp_path):
    P, T = data(7)
    est = lp.analysis.tdfit(rc(), lp.Collection([T]), lp.Collection([P]), name="fit")
    pred = lp.analysis.predict(est, {"P": P}, n_samples=20, seed=1)
    assert np.array_equal(lp.replay(est).values, est.values)
    lp.save(lp.Collection([est, pred["T"].with_name("pred")]), tmp_path / "fit.nc")
    back = lp.load(tmp_path / "fit.nc")
    again = lp.replay(back["fit"])
    assert np.array_equal(again.values, est.values) and np.array_equal(again.cov, est.cov)
    assert back["fit"].model["correlation"] == est.model["correlation"]
    assert np.array_equal(lp.replay(back["pred"]).dy, pred["T"].dy)


def test_bad_inputs_are_refused_with_clear_errors():
    P, T = data(8)
    m = rc()
    with pytest.raises(ShapeError, match="no output 'X'"):
        lp.analysis.tdfit(m, {"X": T}, {"P": P})
    with pytest.raises(UnitError, match="expects"):
        lp.analysis.tdfit(m, {"T": T.to("mK") * lp.Constant(1.0, units="s")}, {"P": P})
    with pytest.raises(ShapeError, match="no parameter"):
        lp.analysis.tdfit(m, {"T": T}, {"P": P}, fit=["nope"])
    with pytest.raises(ShapeError, match="start"):
        lp.analysis.tdfit(m, {"T": T}, {"P": P}, fit=["tau"], start={"gain": 1.0})
    with pytest.raises(ShapeError, match="missing"):
        lp.analysis.tdfit(m, {"T": T}, {"Q": P})
    with pytest.raises(ShapeError, match="not a model family"):
        lp.analysis.tdfit(m.discretize(1.0), {"T": T}, {"P": P})
    with pytest.raises(ShapeError, match="samples"):
        lp.analysis.tdfit(m, {"T": lp.TimeSeries(T.y[:100], fs=FS, units="K", name="T")}, {"P": P})
    with pytest.raises(ShapeError, match="noise"):
        lp.analysis.tdfit(m, {"T": T}, {"P": P}, noise={"kind": "powerlaw", "level": 0.0})
    with pytest.raises(ShapeError, match="tdfit"):
        lp.analysis.predict(lp.dsp.fit.linfit(T), {"P": P})


def test_converted_units_give_the_same_fit():
    P, T = data(9)
    a = lp.analysis.tdfit(rc(), {"T": T}, {"P": P})
    b = lp.analysis.tdfit(rc(), {"T": T.to("mK")}, {"P": P.to("mW")})
    np.testing.assert_allclose(a.values, b.values, rtol=1e-7)


# ------------------------------------------------------------------------------ numerics
def test_modal_simulation_matches_dlsim_and_the_fallback_handles_a_jordan_block():
    rng = np.random.default_rng(0)
    u = rng.standard_normal((2, 500))
    m = lp.lpf.families.eh_thermal()
    md = m.discretize(1.0)
    sim = Simulator(m, 1.0)
    assert sim.modal
    _, y, _ = dlsim((md.A, md.B, md.C, md.D, 1.0), u.T)
    rows = [0, 5, 24]
    np.testing.assert_allclose(sim(u, rows), y.T[rows], rtol=1e-9, atol=1e-12 * np.abs(y).max())
    jordan = make_ssm([[-0.1, 1.0], [0.0, -0.1]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]], None)
    sj = Simulator(jordan, 1.0)
    assert not sj.modal
    jd = jordan  # oracle: scipy's discretisation and dlsim
    from scipy.signal import cont2discrete

    ad, bd, cd, dd, _ = cont2discrete((jd.A, jd.B, jd.C, jd.D), 1.0, method="zoh")
    _, yj, _ = dlsim((ad, bd, cd, dd, 1.0), u[:1].T)
    np.testing.assert_allclose(sj(u[:1], [0]), yj.T, rtol=1e-9, atol=1e-12)


def test_whitener_gives_unit_variance_and_ignores_offsets():
    n, fs = 4096, 2.0
    psd = {"kind": "sum", "terms": [{"kind": "powerlaw", "level": 1e-6, "exponent": 0.0},
                                    {"kind": "powerlaw", "level": 1e-9, "exponent": -1.0}]}
    w = Whitener(n, fs, psd)
    vals = []
    for seed in range(20):
        x = lp.noise.colored(fs=fs, nsecs=n / fs, psd=psd, seed=seed).y
        vals.append(w(x))
    v = np.array(vals)
    assert v.shape == (20, n - 1)
    assert abs(v.var() - 1.0) < 0.05
    np.testing.assert_allclose(w(np.full(n, 3.7)), 0.0, atol=1e-9)
    x = np.random.default_rng(1).standard_normal(n)
    np.testing.assert_allclose(w(x + 5.0), w(x), atol=1e-9)
