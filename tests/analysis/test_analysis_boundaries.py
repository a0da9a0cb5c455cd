"""Boundaries of the estimators found by the analysis probe (defects 04-11, 20, 21).

Every test fails on the code before the fix. Oracles: numpy.linalg.lstsq (with an intercept
column for the static force), the likelihoods written out with numpy on data in the fit's own
units, exact fractions for unit exponents, the closed-form Cramér-Rao bound of a sinusoid's
amplitude (σ² = S(f0)/T), and the hand-written ZOH transfer function of a one-pole model.
"""

from __future__ import annotations

from fractions import Fraction

import astropy.units as u
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ltpda_py as lp
from ltpda_py.analysis import _estimate, _expression
from ltpda_py.analysis import forces as force_module
from ltpda_py.analysis.estimators import fdfit, fisher, linlsqsvd, mcmc, noise_projection, xfit
from ltpda_py.core.errors import ShapeError, UnitError
from ltpda_py.dsp import fit as dspfit
from ltpda_py.ssm.family import FamilyParameter, model_family
from ltpda_py.ssm.model import make_ssm

# ----------------------------------------------------------------------------- a fast force fit
FACETS = [f"T_{n}" for n in lp.lpf.thermal.geometry_from(None).facets().names]
MASS = 1.96


def _gains() -> tuple[np.ndarray, np.ndarray]:
    """Two fixed, separable F_x gain rows (N/K) over the facets: ±X walls and the Y walls."""
    g1 = np.array([1e-10 if n.startswith("T_EH+X") else -1e-10 if n.startswith("T_EH-X") else 0.0 for n in FACETS])
    g2 = np.array([3e-11 if n.startswith(("T_EH+X", "T_EH+Y")) else -2e-11 if n.startswith("T_EH-X") else 0.0
                   for n in FACETS])
    return g1, g2


@model_family("tests.boundaries_linear_forces", 1, (FamilyParameter("a", 1.0, "", -100.0, 100.0),
                                                     FamilyParameter("b", 1.0, "", -100.0, 100.0)))
def linear_forces(parameters=None, name: str = "lin"):
    """F_x = a g1·T + b g2·T: a linear force family without a radiosity solve."""
    g1, g2 = _gains()
    d = np.zeros((6, len(FACETS)))
    d[0] = parameters["a"] * g1 + parameters["b"] * g2
    return make_ssm(np.zeros((0, 0)), np.zeros((0, len(FACETS))), np.zeros((6, 0)), d, None, inputs=FACETS,
                    outputs=["F_x", "F_y", "F_z", "tau_x", "tau_y", "tau_z"], input_units="K",
                    output_units=["N"] * 3 + ["N m"] * 3, name=name)


@pytest.fixture(scope="module")
def force_setup():
    h = lp.lpf.heater_inputs(total=3000.0, duration=3000.0, period=1000.0)
    heaters = {"H1": h["H1"], "H2": h["H2"]}
    thermal = lp.lpf.families.eh_thermal()
    sim = lp.ssm.discretize(thermal, 1.0).simulate(heaters)  # the oracle's own simulation of the facets
    temps = np.array([np.asarray(sim[n].y) for n in FACETS])
    g1, g2 = _gains()
    regs = np.array([g1 @ temps, g2 @ temps]) / MASS
    up = [i for i, n in enumerate(FACETS) if n.startswith("T_EH+X_")]
    down = [i for i, n in enumerate(FACETS) if n.startswith("T_EH-X_")]
    dT = temps[up].mean(axis=0) - temps[down].mean(axis=0)
    signal = regs.T @ [1.25, 0.7]
    rng = np.random.default_rng(7)
    y = signal + 2e-12 + 0.05 * np.std(signal) * rng.standard_normal(signal.size)  # a static force of 2e-12
    acc = lp.TimeSeries(y, fs=1.0, units="m s-2", name="a_x")
    return heaters, thermal, linear_forces(), acc, regs, dT


def _lstsq_with_intercept(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ordinary least squares with a constant column; values and χ²/ν-scaled covariance of x's columns."""
    design = np.column_stack([x, np.ones(y.size)])
    scale = np.linalg.norm(design, axis=0)  # columns of 1e-14 and 1: equilibrate, else lstsq truncates
    q, rss, _, _ = np.linalg.lstsq(design / scale, y, rcond=None)
    p = q / scale
    dof = y.size - design.shape[1]
    ds = design / scale
    cov = np.linalg.inv(ds.T @ ds) / np.outer(scale, scale) * (rss[0] / dof)
    k = x.shape[1]
    return p[:k], cov[:k, :k]


def test_force_coefficients_without_noise_marginalise_the_static_force(force_setup):
    heaters, thermal, forces, acc, regs, dT = force_setup
    fc = lp.analysis.force_coefficients(acc, heaters, thermal, forces)
    p, cov = _lstsq_with_intercept(regs.T, np.asarray(acc.y))
    np.testing.assert_allclose(fc["effects"].values, p, rtol=1e-6)
    np.testing.assert_allclose(fc["effects"].cov, cov, rtol=1e-5)
    assert fc["effects"].dof == acc.y.size - 3
    k, ck = _lstsq_with_intercept((dT / MASS)[:, None], np.asarray(acc.y))
    np.testing.assert_allclose(fc["k_x"].values, k, rtol=1e-6)
    np.testing.assert_allclose(fc["k_x"].cov, ck, rtol=1e-5)
    # a further constant changes nothing
    shifted = lp.TimeSeries(np.asarray(acc.y) - 5e-12, fs=1.0, units="m s-2", name="a_x")
    again = lp.analysis.force_coefficients(shifted, heaters, thermal, forces)
    np.testing.assert_allclose(again["effects"].values, p, rtol=1e-6)
    assert fc["effects"].history.node.version == 2 and fc["effects"].model["static_force_marginalised"]
    # the likelihood of mcmc rebuilds the same fit from the same arguments
    loglike = _estimate.LIKELIHOODS["force_coefficients"](fc["effects"], [acc, heaters, thermal, forces])
    assert np.isfinite(loglike(np.asarray(fc["effects"].values)[None, :])[0])


def test_force_coefficients_version_1_is_kept_for_replay(force_setup):
    heaters, thermal, forces, acc, regs, _ = force_setup
    old = force_module.force_coefficients_v1(acc, heaters, thermal, forces)
    assert old["effects"].history.node.version == 1 and "static_force_marginalised" not in old["effects"].model
    # version 1: a plain fit without the constant (what it computed before)
    scale = np.linalg.norm(regs, axis=1)
    p = np.linalg.lstsq(regs.T / scale, np.asarray(acc.y), rcond=None)[0] / scale
    np.testing.assert_allclose(old["effects"].values, p, rtol=1e-6)
    again = lp.replay(old["effects"])
    assert np.array_equal(again.values, old["effects"].values) and np.array_equal(again.cov, old["effects"].cov)
    new = lp.analysis.force_coefficients(acc, heaters, thermal, forces)
    assert np.array_equal(lp.replay(new["effects"]).cov, new["effects"].cov)
    # with a noise model both versions are the same fit
    psd = lp.lpf.acceleration_noise_psd()
    a1 = force_module.force_coefficients_v1(acc, heaters, thermal, forces, noise=psd)["effects"]
    a2 = lp.analysis.force_coefficients(acc, heaters, thermal, forces, noise=psd)["effects"]
    assert np.array_equal(a1.values, a2.values) and np.array_equal(a1.cov, a2.cov)


def test_force_coefficients_refuse_an_acceleration_off_the_heaters_time_axis(force_setup):
    heaters, thermal, forces, acc, *_ = force_setup
    late = lp.TimeSeries(np.asarray(acc.y), fs=1.0, t0=500.0, units="m s-2", name="a_x")
    with pytest.raises(ShapeError, match=r"acceleration: .*t0 = 500.0 s.*500 s apart"):
        lp.analysis.force_coefficients(late, heaters, thermal, forces)
    day = {k: lp.TimeSeries(np.asarray(v.y), fs=1.0, units="W", name=k, epoch="2016-03-01") for k, v in heaters.items()}
    next_day = lp.TimeSeries(np.asarray(acc.y), fs=1.0, units="m s-2", name="a_x", epoch="2016-03-02")
    with pytest.raises(ShapeError, match="acceleration: .*86400 s apart"):
        lp.analysis.force_coefficients(next_day, day, thermal, forces)
    # the same absolute start written with another epoch is the same time axis
    same = lp.TimeSeries(np.asarray(acc.y), fs=1.0, t0=-86400.0, units="m s-2", name="a_x", epoch="2016-03-02")
    ref = lp.analysis.force_coefficients(acc, heaters, thermal, forces)["effects"]
    np.testing.assert_array_equal(lp.analysis.force_coefficients(same, day, thermal, forces)["effects"].values,
                                  ref.values)


def test_force_coefficients_refuse_nan_and_non_bool_propagate(force_setup):
    heaters, thermal, forces, acc, *_ = force_setup
    bad = lp.TimeSeries(np.r_[np.nan, np.asarray(acc.y)[1:]], fs=1.0, units="m s-2", name="a_x")
    with pytest.raises(ShapeError, match="acceleration: series 'a_x' must be real and finite"):
        lp.analysis.force_coefficients(bad, heaters, thermal, forces)
    with pytest.raises(ShapeError, match="propagate"):
        lp.analysis.force_coefficients(acc, heaters, thermal, forces, propagate="no")


# ----------------------------------------------------------------------------- likelihoods of mcmc
def _linear_data():
    rng = np.random.default_rng(3)
    x = rng.standard_normal(200)
    T = lp.TimeSeries(x, fs=1.0, units="K", name="T")
    y = lp.TimeSeries(2.5 * x + 0.1 * rng.standard_normal(x.size), fs=1.0, units="m", dy=0.1, name="y")
    return x, T, y


@pytest.mark.parametrize("fitter", ["linlsqsvd", "lscov"])
def test_linear_fit_likelihood_converts_units_and_checks_the_data(fitter):
    x, T, y = _linear_data()
    fit = linlsqsvd(y, [T]) if fitter == "linlsqsvd" else dspfit.lscov(y, [T])
    build = _estimate.LIKELIHOODS["lscov"]
    P = np.array([[2.4], [2.5], [2.6]])
    oracle = -0.5 * np.sum(((np.asarray(y.y) - P * x) / 0.1) ** 2, axis=1)  # the data in m and K
    np.testing.assert_allclose(build(fit, [y, T.to("mK")])(P), oracle, rtol=1e-10)
    np.testing.assert_allclose(build(fit, [y.to("mm"), T])(P), oracle, rtol=1e-10)
    with pytest.raises(UnitError, match=r"data\[1\]"):
        build(fit, [y, lp.TimeSeries(x, fs=1.0, units="W", name="T")])
    other = lp.TimeSeries(np.asarray(y.y) + 1.0, fs=1.0, units="m", dy=0.1, name="y")
    with pytest.raises(ShapeError, match="not the data the fit was made from"):
        build(fit, [other, T])
    with pytest.raises(ShapeError, match=r"data\[1\]"):
        build(fit, [y, lp.TimeSeries(x, fs=1.0, t0=3.0, units="K", name="T")])
    with pytest.raises(ShapeError, match="points"):
        build(fit, [lp.TimeSeries(np.asarray(y.y)[:50], fs=1.0, units="m", dy=0.1, name="y"),
                    lp.TimeSeries(x[:50], fs=1.0, units="K", name="T")])


def test_mcmc_of_a_linear_fit_with_a_regressor_in_mk():
    _, T, y = _linear_data()
    fit = linlsqsvd(y, [T])
    post = mcmc(fit, [y, T.to("mK")], nwalkers=4, nsteps=300, seed=1)["posterior"]
    assert abs(post.values[0] - fit.values[0]) < 0.5 * fit.errors[0]


def test_the_data_check_also_holds_for_an_mcmc_posterior():
    _, T, y = _linear_data()
    post = mcmc(linlsqsvd(y, [T]), [y, T], nwalkers=4, nsteps=40, seed=2)["posterior"]
    again = mcmc(post, [y, T.to("mK")], nwalkers=4, nsteps=40, seed=2)["posterior"]  # its best sample is checked
    assert abs(again.values[0] - post.values[0]) < 5 * post.errors[0]
    with pytest.raises(ShapeError, match="not the data"):
        mcmc(post, [lp.TimeSeries(np.asarray(y.y) * 1.1, fs=1.0, units="m", dy=0.1, name="y"), T], nsteps=40)


def _decay():
    t = np.arange(200.0)
    y = 2.0 * np.exp(-t / 20.0) + 0.5 + np.random.default_rng(1).normal(0.0, 0.01, t.size)
    ts = lp.TimeSeries(y, fs=1.0, units="K", dy=0.01, name="decay")
    fit = xfit(ts, "A*exp(-t/tau) + c", p0={"A": 1, "tau": 10, "c": 0}, units={"A": "K", "tau": "s", "c": "K"})
    return t, y, ts, fit


def test_xfit_likelihood_converts_units_and_checks_the_data():
    t, y, ts, fit = _decay()
    build = _estimate.LIKELIHOODS["xfit"]
    P = np.array(fit.values)[None, :] + np.array([[0.0, 0.0, 0.0], [0.01, 0.5, -0.01]])
    model = P[:, :1] * np.exp(-t / P[:, 1:2]) + P[:, 2:3]
    oracle = -0.5 * np.sum(((y - model) / 0.01) ** 2, axis=1)
    np.testing.assert_allclose(build(fit, [ts.to("mK")])(P), oracle, rtol=1e-9)
    with pytest.raises(UnitError, match="data"):
        build(fit, [lp.TimeSeries(y, fs=1.0, units="W", dy=0.01, name="decay")])
    with pytest.raises(ShapeError, match="points"):
        build(fit, [lp.TimeSeries(y[:50] + 5.0, fs=1.0, units="K", dy=0.01, name="other")])
    with pytest.raises(ShapeError, match="not the data the fit was made from"):
        build(fit, [lp.TimeSeries(y[::-1], fs=1.0, units="K", dy=0.01, name="other")])
    xy = lp.XYData(t * 1e3, y, xunits="ms", units="K", dy=0.01, name="decay")  # the axis in ms is converted
    np.testing.assert_allclose(build(fit, [xy])(P), oracle, rtol=1e-9)


def test_fdfit_likelihood_converts_units_and_checks_the_data():
    x = np.random.default_rng(5).normal(0, 1e-3, 128 * 33)
    ts = lp.TimeSeries(x, fs=1.0, units="K", name="n")
    spec = ts.psd(nfft=128, window="rectangular", overlap=0.0, detrend_order=-1)
    fit = fdfit(spec, "S0", p0={"S0": 1e-6}, units={"S0": "K2/Hz"})
    build = _estimate.LIKELIHOODS["fdfit"]
    keep = (np.asarray(spec.f) > 0) & (np.asarray(spec.f) < 0.5)
    kk, sh = float(spec.navs), np.asarray(spec.y)[keep]
    P = np.array([[1.9e-6], [2e-6], [2.1e-6]])
    oracle = -np.sum(kk * (np.log(P) + sh / P), axis=1)  # Whittle, the spectrum in K²/Hz
    np.testing.assert_allclose(build(fit, [spec])(P), oracle, rtol=1e-12)
    milli = spec.to("mK2/Hz")
    np.testing.assert_allclose(build(fit, [milli])(P), oracle, rtol=1e-12)
    with pytest.raises(ShapeError, match="not the data the fit was made from"):
        build(fit, [spec * 2.0])


# ----------------------------------------------------------------------------- unit exponents
@settings(max_examples=60, deadline=None)
@given(st.integers(-3000, 3000), st.integers(1, 1000))
def test_a_simple_fraction_exponent_gives_its_exact_unit(num, den):
    q = Fraction(num, den)
    expr = _expression.parse(f"A*t**({float(q)!r})", "t")
    got = expr.units({"A": u.dimensionless_unscaled}, u.s)
    assert got == u.s ** q if q else got == u.dimensionless_unscaled


@settings(max_examples=60, deadline=None)
@given(st.floats(0.01, 5.0, allow_nan=False))
def test_an_exponent_that_is_no_simple_fraction_is_refused(p):
    q = Fraction(p).limit_denominator(1000)
    if q == Fraction(p) or float(q) == p:
        return  # a simple fraction (checked above)
    with pytest.raises(UnitError, match="fraction"):
        _expression.parse(f"A*t**{p!r}", "t").units({"A": u.dimensionless_unscaled}, u.s)


def test_xfit_refuses_a_rounded_exponent():
    t = np.arange(1.0, 101.0)
    ts = lp.TimeSeries(0.3 * t**1.0004, fs=1.0, t0=1.0, units="K", dy=1e-3, name="ramp")
    with pytest.raises(UnitError, match="1.0004"):
        xfit(ts, "A*t**1.0004", p0={"A": 1.0}, units={"A": "K / s"})
    fit = xfit(lp.TimeSeries(0.3 * t**0.5, fs=1.0, t0=1.0, units="K", dy=1e-3, name="r"), "A*t**0.5",
               p0={"A": 1.0}, units={"A": "K s(-1/2)"})
    assert fit.units[0] == u.K * u.s ** Fraction(-1, 2)


# ----------------------------------------------------------------------------- max_nfev
@pytest.mark.parametrize("bad", ["10", 0, -3, 2.5, True, np.float64(3.0)])
def test_max_nfev_is_validated(bad):
    ts = lp.TimeSeries(0.3 * np.arange(100.0) + 0.1, fs=1.0, units="K", name="r")
    with pytest.raises(ShapeError, match="max_nfev"):
        xfit(ts, "a*t+b", p0={"a": 1.0, "b": 0.0}, units={"a": "K/s", "b": "K"}, max_nfev=bad)
    spec = lp.FrequencySeries(np.linspace(0.01, 0.4, 40), np.full(40, 2.0), units="K2/Hz", navs=10, name="s")
    with pytest.raises(ShapeError, match="max_nfev"):
        fdfit(spec, "S0", p0={"S0": 1.0}, units={"S0": "K2/Hz"}, max_nfev=bad)


def test_max_nfev_accepts_ints():
    ts = lp.TimeSeries(0.3 * np.arange(100.0) + 0.1, fs=1.0, units="K", name="r")
    fit = xfit(ts, "a*t+b", p0={"a": 1.0, "b": 0.0}, units={"a": "K/s", "b": "K"}, max_nfev=np.int64(50))
    np.testing.assert_allclose(fit.values, [0.3, 0.1], rtol=1e-8)


# ----------------------------------------------------------------------------- fisher
def test_fisher_refuses_to_extrapolate_a_psd_table():
    n = 1000
    design = lp.TimeSeries(np.zeros(n), fs=1.0, units="m", name="design")
    kw = {"params": {"A": 1.0}, "fixed": {"f0": 0.3}, "units": {"A": "m", "f0": "Hz"}}

    def true_psd(f):
        return 1e-2 * (f / 0.01) ** 2

    narrow = np.linspace(0.01, 0.02, 11)
    table = lp.FrequencySeries(narrow, true_psd(narrow), units="m2/Hz", name="S_n")
    with pytest.raises(ShapeError, match=r"noise: .*0.01\.\.0.02 Hz.*fmin/fmax"):
        fisher(design, "A*sin(2*pi*f0*t)", noise=table, fmin=0.001, **kw)
    # inside the table: the closed form sigma_A^2 = S(f0)/T
    wide = np.linspace(0.2, 0.4, 201)
    table = lp.FrequencySeries(wide, true_psd(wide), units="m2/Hz", name="S_n")
    res = fisher(design, "A*sin(2*pi*f0*t)", noise=table, fmin=0.25, fmax=0.35, **kw)
    np.testing.assert_allclose(np.sqrt(res.cov[0, 0]), np.sqrt(true_psd(0.3) / n), rtol=1e-9)


# ----------------------------------------------------------------------------- epochs of linear fits
def test_linear_fits_compare_absolute_start_times():
    rng = np.random.default_rng(0)
    x = rng.standard_normal(50)
    yv = 2 * x + 0.1 * rng.standard_normal(50)
    y = lp.TimeSeries(yv, fs=1.0, units="m", name="y", epoch="2016-03-01T00:00:00")
    later = lp.TimeSeries(x, fs=1.0, units="K", name="x", epoch="2016-03-02T00:00:00")
    for fitter in (linlsqsvd, dspfit.lscov):
        with pytest.raises(ShapeError, match=r"regressors\[0\]: .*not simultaneous"):
            fitter(y, [later])
    p = np.linalg.lstsq(x[:, None], yv, rcond=None)[0]
    same = lp.TimeSeries(x, fs=1.0, t0=-86400.0, units="K", name="x", epoch="2016-03-02T00:00:00")
    relative = lp.TimeSeries(x, fs=1.0, units="K", name="x")  # no epoch: takes y's
    for r in (same, relative):
        np.testing.assert_allclose(linlsqsvd(y, [r]).values, p, rtol=1e-10)


# ----------------------------------------------------------------------------- noise projection
def test_noise_projection_of_a_discrete_model_stops_at_nyquist():
    m = lp.StateSpaceModel([[-0.1]], [[0.1]], [[1.0]], [[0.0]], dt=None, inputs=["u"], outputs=["y"],
                           states=["x"], input_units=["W"], output_units=["K"], state_units=["K"], name="m")
    md = lp.ssm.discretize(m, 1.0)
    f = np.array([1e-3, 0.1, 0.3, 0.5])
    out = noise_projection(md, {"u": lp.FrequencySeries(f, np.full(f.size, 1e-6), units="W2/Hz", name="S")})["y"]
    a = np.exp(-0.1)
    h = (1.0 - a) / (np.exp(2j * np.pi * f) - a)  # ZOH: b = (1 - a) * gain, gain 1 K/W
    np.testing.assert_allclose(out.y, np.abs(h) ** 2 * 1e-6, rtol=1e-10)
    high = np.array([0.1, 0.9, 1.0])
    with pytest.raises(ShapeError, match="Nyquist"):
        noise_projection(md, {"u": lp.FrequencySeries(high, np.full(3, 1e-6), units="W2/Hz", name="S")})
    # a continuous model has no Nyquist frequency
    cont = noise_projection(m, {"u": lp.FrequencySeries(high, np.full(3, 1e-6), units="W2/Hz", name="S")})["y"]
    np.testing.assert_allclose(cont.y, 1e-6 * np.abs(0.1 / (2j * np.pi * high + 0.1)) ** 2, rtol=1e-10)
