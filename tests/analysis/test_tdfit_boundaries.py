"""tdfit and predict at their boundaries: convergence, degeneracy, family bounds, the noise PSD's
unit, the data's dy, option checks and tiny records.

Oracles: scipy.optimize.curve_fit on a scipy.signal.lfilter recursion (with ``sigma=dy,
absolute_sigma=True`` for data with dy), closed-form linear least squares, numpy
finite-difference Jacobians of that recursion, and seeded pull studies (a sigma wrong by a
factor 1.5 fails their width bounds).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import curve_fit
from scipy.signal import lfilter

import ltpda_py as lp
from ltpda_py.analysis import _estimate
from ltpda_py.analysis.whiten import Whitener
from ltpda_py.core.errors import ShapeError, UnitError
from ltpda_py.core.registry import lookup
from ltpda_py.ssm.family import FamilyParameter, model_family
from ltpda_py.ssm.model import make_ssm


def _first_order(tau, gain, name, outputs=("T",)):
    c = [[1.0]] + [[2.0]] * (len(outputs) - 1)
    return make_ssm([[-1.0 / tau]], [[gain / tau]], c, [[0.0]] * len(outputs), None, inputs=["P"],
                    outputs=list(outputs), states=["T"], input_units="W", output_units="K", state_units="K",
                    name=name)


@model_family("tests.tdfit_bnd_rc", 1, (FamilyParameter("tau", 100.0, "s", 1.0, 1e5),
                                        FamilyParameter("gain", 2.0, "K / W", 0.0, 1e3)))
def rc(parameters=None, name: str = "rc"):
    return _first_order(parameters["tau"], parameters["gain"], name)


@model_family("tests.tdfit_bnd_rc2", 1, (FamilyParameter("tau", 100.0, "s", 1.0, 1e5),
                                         FamilyParameter("gain", 2.0, "K / W", 0.0, 1e3)))
def rc2(parameters=None, name: str = "rc2"):
    """Two outputs: T and 2 T."""
    return _first_order(parameters["tau"], parameters["gain"], name, ("T", "T2"))


@model_family("tests.tdfit_bnd_rcps", 1, (FamilyParameter("tau", 1e14, "ps", 1e12, 1e18),
                                          FamilyParameter("gain", 2.0, "K / W", 0.0, 1e3)))
def rcps(parameters=None, name: str = "rcps"):
    """tau in picoseconds: the Jacobian's columns differ by ~1e14 in scale."""
    return _first_order(parameters["tau"] * 1e-12, parameters["gain"], name)


@model_family("tests.tdfit_bnd_prod", 1, (FamilyParameter("a", 1.0, "", 0.01, 100.0),
                                          FamilyParameter("b", 1.0, "", 0.01, 100.0)))
def prod(parameters=None, name: str = "prod"):
    """Static y = a b u: only the product is determined."""
    p = parameters
    return make_ssm(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[p["a"] * p["b"]]], None,
                    inputs=["P"], outputs=["T"], states=[], input_units="W", output_units="K", name=name)


def square(n, period=600):
    return np.where((np.arange(n) % period) < period // 2, 0.01, 0.0)


def response(u, tau, gain):
    """Independent oracle: the exact ZOH recursion y[k+1] = a y[k] + gain (1 - a) u[k] (fs = 1 Hz)."""
    a = np.exp(-1.0 / tau)
    return lfilter([0.0, gain * (1 - a)], [1.0, -a], u)


def series(y, units="K", name="T", dy=None):
    return lp.TimeSeries(y, fs=1.0, units=units, dy=dy, name=name)


def data(seed, n=1500, tau=150.0, gain=3.0, sigma=2e-4):
    u = square(n)
    y = response(u, tau, gain) + np.random.default_rng(seed).standard_normal(n) * sigma
    return series(u, "W", "P"), series(y)


def heteroscedastic(n=400):
    return np.where(np.arange(n) < n // 2, 1e-4, 2e-3)


WHITE = {"kind": "powerlaw", "level": 8e-8, "exponent": 0.0}  # 2 sigma² at 1 Hz, sigma = 2e-4 K
P0, T0 = data(0)


# ------------------------------------------------------------------------------ 01 convergence
def test_a_fit_stopped_by_max_nfev_is_refused():
    with pytest.raises(ShapeError, match="max_nfev: the fit did not converge"):
        lp.analysis.tdfit(rc(), {"T": T0}, {"P": P0}, max_nfev=2)
    est = lp.analysis.tdfit(rc(), {"T": T0}, {"P": P0})
    assert est.model["status"] > 0


# ------------------------------------------------------------------------------ 02 degeneracy
def test_exactly_degenerate_parameters_are_refused_naming_the_combination():
    rng = np.random.default_rng(0)
    u = rng.standard_normal(500)
    y = 3.0 * u + rng.standard_normal(u.size) * 0.01
    with pytest.raises(ShapeError, match=r"fit: degenerate fit: .*combination .*a.*b"):
        lp.analysis.tdfit(prod(), {"T": series(y)}, {"P": series(u, "W", "P")}, start={"a": 1.5, "b": 1.5},
                          noise={"kind": "powerlaw", "level": 2e-4, "exponent": 0.0}, taper=0.0, offsets=False)


def test_parameters_of_very_different_scales_get_the_full_covariance():
    # tau in ps: the unscaled Jacobian spans ~1e14, which a truncated pseudo-inverse would cut
    u = square(600, 200)
    y = response(u, 150.0, 3.0) + np.random.default_rng(1).standard_normal(u.size) * 2e-4
    est = lp.analysis.tdfit(rcps(), {"T": series(y)}, {"P": series(u, "W", "P")})
    popt, pcov = curve_fit(lambda _x, tau, g: response(u, tau, g), None, y, p0=[100.0, 2.0])
    np.testing.assert_allclose(est.values * [1e-12, 1.0], popt, rtol=1e-6)
    np.testing.assert_allclose(est.cov * np.outer([1e-12, 1.0], [1e-12, 1.0]), pcov, rtol=2e-3)


def test_pulls_of_parameters_of_very_different_scales():
    u = square(300, 100)
    clean = response(u, 40.0, 3.0)
    P = series(u, "W", "P")
    pulls = []
    for seed in range(120):
        y = clean + np.random.default_rng(seed).standard_normal(u.size) * 2e-4
        est = lp.analysis.tdfit(rcps(), {"T": series(y)}, {"P": P}, start={"tau": 4e13, "gain": 3.0})
        pulls.append((est.values - [4e13, 3.0]) / est.errors)
    width = np.std(pulls, axis=0, ddof=1)
    assert np.all((width > 0.8) & (width < 1.22)), width  # a sigma off by 1.5 gives 0.67 or 1.5


# ------------------------------------------------------------------------------ 03 bounds
def test_a_fit_ending_on_a_family_bound_is_flagged_and_its_covariance_computed_inside():
    P, T = data(2, tau=0.5)  # tau below the family's lower bound 1 s
    est = lp.analysis.tdfit(rc(), {"T": T}, {"P": P})
    tau = est.values[0]
    assert est.model["at_bound"] == ["tau"] and 1.0 <= tau < 1.0 + 1e-12
    x = response(P.y, tau, 1.0)  # oracle: gain by linear least squares at tau on the bound
    g = x @ T.y / (x @ x)
    np.testing.assert_allclose(est.values[1], g, rtol=1e-6)
    h = 1e-6  # numpy Jacobian at the bound: forward in tau, central in gain
    jac = np.column_stack([(response(P.y, tau + h, g) - response(P.y, tau, g)) / h,
                           (response(P.y, tau, g + h) - response(P.y, tau, g - h)) / (2 * h)])
    r = T.y - g * x
    cov = np.linalg.inv(jac.T @ jac) * (r @ r) / (len(r) - 2)
    np.testing.assert_allclose(est.cov, cov, rtol=1e-3)


def test_an_optimum_on_a_bound_that_leaves_a_parameter_unconstrained_names_both():
    P, T = data(1, gain=-0.5)  # the fit runs into gain = 0, where tau does not matter
    with pytest.raises(ShapeError, match=r"do not constrain .*'tau'.*bound of gain"):
        lp.analysis.tdfit(rc(), {"T": T}, {"P": P})


# ------------------------------------------------------------------------------ 12 the PSD's unit
def test_the_noise_psd_unit_is_converted_or_the_ambiguity_refused():
    ref = lp.analysis.tdfit(rc(), {"T": T0}, {"P": P0}, noise=WHITE)
    in_mk = {"kind": "powerlaw", "level": 8e-8 * 1e6, "exponent": 0.0, "units": "mK2 / Hz"}
    for data_T, noise in ((T0.to("mK"), in_mk), (T0, in_mk), (T0.to("mK"), {"T": dict(WHITE, units="K2/Hz")})):
        est = lp.analysis.tdfit(rc(), {"T": data_T}, {"P": P0}, noise=noise)
        np.testing.assert_allclose(est.values, ref.values, rtol=1e-9)
        np.testing.assert_allclose(est.cov, ref.cov, rtol=1e-6)
        assert est.model["noise_units"] == {"T": "K2 / Hz"}
        np.testing.assert_allclose(est.model["noise"]["T"]["level"], 8e-8, rtol=1e-15)
        _estimate.LIKELIHOODS["tdfit"](est, [{"T": data_T}, {"P": P0}])  # rebuilt: reproduces chi2
    with pytest.raises(UnitError, match=r"noise: .*no 'units'.*\[mK\]"):
        lp.analysis.tdfit(rc(), {"T": T0.to("mK")}, {"P": P0}, noise=dict(WHITE, level=8e-2))
    with pytest.raises(UnitError, match=r"noise\['units'\]"):
        lp.analysis.tdfit(rc(), {"T": T0}, {"P": P0}, noise=dict(WHITE, units="m2 / Hz"))


# ------------------------------------------------------------------------------ 16 combinations
@pytest.mark.parametrize("weight", [float("nan"), float("inf"), "2", True, None, 1j])
def test_predict_refuses_a_combination_weight_that_is_not_a_finite_real(weight):
    est = lp.analysis.tdfit(rc(), {"T": T0}, {"P": P0})
    with pytest.raises(ShapeError, match=r"combinations\['c'\]\['T'\]: expected a finite real"):
        lp.analysis.predict(est, {"P": P0}, combinations={"c": {"T": weight}})


# ------------------------------------------------------------------------------ 17 options
@settings(max_examples=40, deadline=None)
@given(st.sampled_from(["xtol", "ftol"]),
       st.one_of(st.booleans(), st.floats(min_value=1.0), st.floats(max_value=0.0), st.just(float("nan")),
                 st.text(max_size=4), st.none()))
def test_tolerances_outside_zero_one_are_refused(key, value):
    with pytest.raises(ShapeError, match=f"{key}: expected a tolerance in"):
        lp.analysis.tdfit(rc(), {"T": T0}, {"P": P0}, **{key: value})


@pytest.mark.parametrize("value", ["False", 0, 1.0, "yes"])
def test_scale_covariance_must_be_a_bool_or_none(value):
    with pytest.raises(ShapeError, match="scale_covariance: expected True, False or None"):
        lp.analysis.tdfit(rc(), {"T": T0}, {"P": P0}, scale_covariance=value)


# ------------------------------------------------------------------------------ 18 tiny records
def test_a_record_too_short_for_the_whitening_is_refused_before_the_optimiser():
    T, P = series(T0.y[:2]), series(P0.y[:2], "W", "P")
    with pytest.raises(ShapeError, match=r"data: 1 residuals \(2 samples per output, less the DC bin"):
        lp.analysis.tdfit(rc(), {"T": T}, {"P": P}, noise=WHITE)
    with pytest.raises(ShapeError, match="taper: a Tukey window .* is zero everywhere"):
        Whitener(2, 1.0, WHITE, 0.1)


# ------------------------------------------------------------------------------ 19 dy
def _dy_data(seed, n=400):
    u = square(n, 200)
    dy = heteroscedastic(n)
    y = response(u, 150.0, 3.0) + np.random.default_rng(seed).standard_normal(n) * dy
    return u, y, dy


def test_data_with_dy_are_weighted_like_curve_fit_with_absolute_sigma():
    u, y, dy = _dy_data(3)
    P = series(u, "W", "P")
    est = lp.analysis.tdfit(rc(), {"T": series(y, dy=dy)}, {"P": P})
    popt, pcov = curve_fit(lambda _x, tau, g: response(u, tau, g), None, y, p0=[100.0, 2.0], sigma=dy,
                           absolute_sigma=True, xtol=1e-12, ftol=1e-12)
    np.testing.assert_allclose(est.values, popt, rtol=1e-6)
    np.testing.assert_allclose(est.cov, pcov, rtol=2e-3)
    np.testing.assert_allclose(est.chi2, np.sum(((y - response(u, *popt)) / dy) ** 2), rtol=1e-6)
    info = est.model
    assert info["weights"] == "dy" and info["whitened"] and not info["covariance_scaled"] and est.dof == len(y) - 2
    in_mk = lp.analysis.tdfit(rc(), {"T": series(y * 1e3, "mK", dy=dy * 1e3)}, {"P": P})
    np.testing.assert_allclose(in_mk.values, est.values, rtol=1e-8)
    assert np.array_equal(lp.replay(est).cov, est.cov)
    loglike = _estimate.LIKELIHOODS["tdfit"](est, [{"T": series(y, dy=dy)}, {"P": P}])
    np.testing.assert_allclose(loglike(est.values), -0.5 * est.chi2, rtol=1e-10)


def test_pulls_of_a_fit_weighted_by_dy():
    pulls = []
    for seed in range(120):
        u, y, dy = _dy_data(seed)
        est = lp.analysis.tdfit(rc(), {"T": series(y, dy=dy)}, {"P": series(u, "W", "P")})
        pulls.append((est.values - [150.0, 3.0]) / est.errors)
    width = np.std(pulls, axis=0, ddof=1)
    assert np.all((width > 0.8) & (width < 1.22)), width  # a sigma off by 1.5 gives 0.67 or 1.5


def test_version_1_ignores_dy_and_is_kept_for_replay():
    u, y, dy = _dy_data(4)
    P = series(u, "W", "P")
    old = lp.analysis.tdfit.v1(rc(), {"T": series(y, dy=dy)}, {"P": P})
    plain = lp.analysis.tdfit(rc(), {"T": series(y)}, {"P": P})
    assert lookup("analysis.tdfit", 1).wrapper is lp.analysis.tdfit.v1
    assert old.history.node.version == 1 and plain.history.node.version == 2
    assert np.array_equal(old.values, plain.values) and np.array_equal(old.cov, plain.cov)
    assert "weights" not in old.model and np.array_equal(lp.replay(old).cov, old.cov)


def test_dy_on_some_outputs_only_or_dy_zero_is_refused():
    u, y, dy = _dy_data(5)
    P = series(u, "W", "P")
    with pytest.raises(ShapeError, match=r"data: \['T'\] carry dy but \['T2'\] do not"):
        lp.analysis.tdfit(rc2(), {"T": series(y, dy=dy), "T2": series(2 * y, name="T2")}, {"P": P})
    with pytest.raises(ShapeError, match=r"data\['T'\]: .*dy <= 0"):
        lp.analysis.tdfit(rc(), {"T": series(y, dy=np.where(np.arange(len(y)) == 7, 0.0, dy))}, {"P": P})
    est = lp.analysis.tdfit(rc(), {"T": series(y, dy=dy)}, {"P": P}, noise=dict(WHITE, level=2 * 2e-3**2))
    assert est.model["weights"] == "noise PSD" and est.model["dy_unused"] == ["T"]


# ------------------------------------------------------------------------------ epochs (probe 11)
def test_data_recorded_on_another_day_than_the_inputs_are_refused():
    """tdfit compared only t0: data one day after the inputs (same t0, other epoch) were fitted
    sample by sample against them. What counts is the absolute start ``epoch + t0``; a series
    without an epoch takes its partner's (as in arithmetic). Oracle: the calendar."""
    day1, day2 = "2016-04-01T00:00:00", "2016-04-02T00:00:00"
    P = lp.TimeSeries(P0.y, fs=1.0, units="W", name="P", epoch=day1)
    on_day2 = lp.TimeSeries(T0.y, fs=1.0, units="K", name="T", epoch=day2)
    with pytest.raises(ShapeError, match="2016-04-02"):
        lp.analysis.tdfit(rc(), {"T": on_day2}, {"P": P})
    same_day = lp.TimeSeries(T0.y, fs=1.0, units="K", name="T", epoch=day1)
    est = lp.analysis.tdfit(rc(), {"T": same_day}, {"P": P})
    plain = lp.analysis.tdfit(rc(), {"T": T0}, {"P": P0})
    np.testing.assert_array_equal(est.values, plain.values)
    relative = lp.analysis.tdfit(rc(), {"T": T0}, {"P": P})  # no epoch: takes the partner's
    np.testing.assert_array_equal(relative.values, plain.values)


# ------------------------------------------------------------------------------ likelihood scale
@pytest.mark.parametrize("scale_covariance", [False, True])
def test_the_mcmc_likelihood_has_the_curvature_of_the_quoted_covariance(scale_covariance):
    """With a noise model and ``scale_covariance=True`` the estimate quotes C scaled by χ²/ν, but
    the mcmc likelihood was not scaled, so the posterior was narrower than the covariance (noted
    by the tdfit fix in session 13). Oracle: for a near-linear model, ln L at θ̂ + C e_i/√C_ii
    is ½ below its maximum (δᵀ C⁻¹ δ = 1) when L and C agree."""
    from ltpda_py.analysis.likelihoods import tdfit_likelihood

    noise = {"kind": "powerlaw", "level": 8e-8 * 9.0, "exponent": 0.0}  # 3 sigma: chi2/nu ~ 1/9
    est = lp.analysis.tdfit(rc(), {"T": T0}, {"P": P0}, noise=noise, scale_covariance=scale_covariance)
    assert est.model["covariance_scaled"] is scale_covariance
    like = tdfit_likelihood(est, [{"T": T0}, {"P": P0}])
    theta = np.asarray(est.values, dtype=float)
    C = np.asarray(est.cov, dtype=float)
    top = like(theta)[0]
    for i in range(theta.size):
        step = C[:, i] / np.sqrt(C[i, i])
        for sign in (1.0, -1.0):
            assert top - like(theta + sign * step)[0] == pytest.approx(0.5, rel=0.02)
