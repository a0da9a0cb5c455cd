"""xfit: nonlinear least squares of an expression model.

Oracles: scipy.optimize.curve_fit (values and covariance, absolute and scaled sigma), a
finite-difference delta method for the model curve's uncertainty, pulls over 200 seeded
realisations, and the safe-expression language refusing code.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import curve_fit

import ltpda_py as lp
from ltpda_py.analysis import _expression
from ltpda_py.analysis.estimators import correlation, evaluate, xfit
from ltpda_py.core.errors import ShapeError, UnitError
from ltpda_py.testing.pulls import check_pulls

MODEL = "A*exp(-t/tau) + c"
UNITS = {"A": "K", "tau": "s", "c": "K"}
TRUE = {"A": 2.0, "tau": 40.0, "c": 0.3}
P0 = {"A": 1.0, "tau": 20.0, "c": 0.0}
T = np.arange(150) / 1.0


def _decay(t, A, tau, c):
    return A * np.exp(-t / tau) + c


def _data(seed: int, sigma: float = 0.05, dy: bool = True):
    rng = np.random.default_rng(seed)
    y = _decay(T, **TRUE) + rng.normal(0.0, sigma, T.size)
    return lp.TimeSeries(y, fs=1.0, units="K", dy=sigma if dy else None, name="T")


@pytest.mark.parametrize("weighted", [True, False])
def test_matches_curve_fit(weighted) -> None:
    ts = _data(3, dy=weighted)
    est = xfit(ts, MODEL, p0=P0, units=UNITS)
    sigma = np.full(T.size, 0.05) if weighted else None
    p, cov = curve_fit(_decay, T, ts.y, p0=[1.0, 20.0, 0.0], sigma=sigma, absolute_sigma=weighted)
    np.testing.assert_allclose(est.values, p, rtol=1e-6)
    np.testing.assert_allclose(est.cov, cov, rtol=1e-4)
    assert est.names == ("A", "tau", "c") and est.dof == T.size - 3
    assert [str(x) for x in est.units] == ["K", "s", "K"]
    corr = np.array(est.model["correlation"], dtype=float)
    np.testing.assert_allclose(corr, cov / np.sqrt(np.outer(np.diag(cov), np.diag(cov))), rtol=1e-4)
    np.testing.assert_allclose(correlation(est), corr, rtol=1e-12)
    resid = (ts.y - _decay(T, *p)) / (0.05 if weighted else 1.0)
    assert est.chi2 == pytest.approx(resid @ resid, rel=1e-8)


def test_pulls_unit_normal() -> None:
    pulls = []
    truth = np.array([TRUE["A"], TRUE["tau"], TRUE["c"]])
    for seed in range(200):
        est = xfit(_data(1000 + seed), MODEL, p0=P0, units=UNITS)
        pulls.append((est.values - truth) / est.errors)
    check_pulls(np.array(pulls), label="xfit")


def test_unweighted_pulls_use_scaled_covariance() -> None:
    pulls = []
    truth = np.array([TRUE["A"], TRUE["tau"], TRUE["c"]])
    for seed in range(200):
        est = xfit(_data(5000 + seed, sigma=0.08, dy=False), MODEL, p0=P0, units=UNITS)
        pulls.append((est.values - truth) / est.errors)
        assert est.model["noise_scale"] == pytest.approx(0.08, rel=0.3)
    check_pulls(np.array(pulls), label="xfit unweighted")


def test_evaluate_delta_method() -> None:
    ts = _data(4)
    est = xfit(ts, MODEL, p0=P0, units=UNITS)
    curve = evaluate(est, ts)
    assert curve.units == ts.units and curve.fs == ts.fs
    p = est.values
    np.testing.assert_allclose(curve.y, _decay(T, *p), rtol=1e-13)
    h = 1e-6 * np.maximum(np.abs(p), 1.0)
    jac = np.array([(_decay(T, *(p + h[i] * np.eye(3)[i])) - _decay(T, *(p - h[i] * np.eye(3)[i]))) / (2 * h[i])
                    for i in range(3)])
    np.testing.assert_allclose(curve.dy, np.sqrt(np.einsum("in,ij,jn->n", jac, est.cov, jac)), rtol=1e-5)


def test_replay_and_save_load(tmp_path) -> None:
    est = xfit(_data(5), MODEL, p0=P0, units=UNITS, bounds={"tau": [1.0, None]})
    again = lp.replay(est)
    assert again.values.tobytes() == est.values.tobytes() and again.cov.tobytes() == est.cov.tobytes()
    lp.save(est, tmp_path / "x.nc")
    back = lp.load(tmp_path / "x.nc")
    assert back.history.id == est.history.id and back.model == est.model
    lp.replay(back)
    curve = evaluate(back, _data(5))
    lp.replay(curve)


def test_exported_script_rebuilds_the_fit() -> None:
    est = xfit(_data(8), MODEL, p0=P0, units=UNITS, fixed=None)
    ns: dict = {}
    exec(est.history.to_script(), ns)  # the script calls lp.analysis.estimators.xfit with the model text
    assert ns["result"].values.tobytes() == est.values.tobytes()
    assert ns["result"].history.id == est.history.id


def test_units_are_checked() -> None:
    ts = _data(6)
    with pytest.raises(UnitError, match="dimensionless"):
        xfit(ts, MODEL, p0=P0, units={"A": "K", "tau": "ms", "c": "K"})
    with pytest.raises(UnitError, match="data are in"):
        xfit(ts, "A*exp(-t/tau)", p0={"A": 1.0, "tau": 20.0}, units={"tau": "s"})
    with pytest.raises(UnitError, match="cannot add"):
        xfit(ts, MODEL, p0=P0, units={"A": "K", "tau": "s", "c": "W"})
    with pytest.raises(UnitError, match="no parameter"):
        xfit(ts, MODEL, p0=P0, units={**UNITS, "B": "K"})


def test_bad_input_refused() -> None:
    ts = _data(7)
    with pytest.raises(ShapeError, match="missing"):
        xfit(ts, MODEL, p0={"A": 1.0, "tau": 20.0}, units=UNITS)
    with pytest.raises(ShapeError, match="degenerate"):
        xfit(ts, "a*b*exp(-t/tau)", p0={"a": 1.0, "b": 1.0, "tau": 20.0}, units={"a": "K", "tau": "s"})
    with pytest.raises(ShapeError, match="outside"):
        xfit(ts, MODEL, p0=P0, units=UNITS, bounds={"tau": [30.0, 50.0]})
    with pytest.raises(ShapeError, match="unknown function"):
        xfit(ts, "__import__('os').getcwd()", p0={"a": 1.0})
    nan = lp.TimeSeries(np.r_[np.nan, ts.y[1:]], fs=1.0, units="K", name="bad")
    with pytest.raises(ShapeError, match="NaN"):
        xfit(nan, MODEL, p0=P0, units=UNITS)
    cplx = lp.TimeSeries(ts.y + 0j, fs=1.0, units="K", name="c")
    with pytest.raises(ShapeError, match="complex"):
        xfit(cplx, MODEL, p0=P0, units=UNITS)


@pytest.mark.parametrize("text", ["a.b", "a[0]", "lambda: 1", "a if b else c", "open('f')", "a < b", "f(x=1)",
                                  "exp(a, b)", "'s'", "exp"])
def test_expression_language_refuses(text) -> None:
    with pytest.raises(ShapeError):
        _expression.parse(text, "t")


@settings(max_examples=200, deadline=None)
@given(st.text(alphabet="abt()+-*/.0123456789 ej_[]'\"", max_size=30))
def test_expression_parse_never_crashes(text) -> None:
    try:
        expr = _expression.parse(text, "t")
    except ShapeError:
        return
    vals = {p: 1.5 for p in expr.params}
    v, j = expr.evaluate(vals, np.linspace(0.1, 2.0, 5), jacobian=True)
    assert v.shape == (5,) and j.shape == (len(expr.params), 5)


_NUM = st.one_of(st.floats(-1e3, 1e3), st.sampled_from([np.nan, np.inf, -np.inf]), st.integers(-5, 100),
                 st.booleans(), st.text(max_size=3), st.none())


@settings(max_examples=100, deadline=None)
@given(st.dictionaries(st.sampled_from(["A", "tau", "c", "z"]), _NUM, max_size=4),
       st.dictionaries(st.sampled_from(["A", "tau", "c", "z"]), st.lists(_NUM, max_size=3), max_size=3))
def test_start_values_and_bounds_are_checked(p0, bounds) -> None:
    ts = _data(9)
    try:
        est = xfit(ts, MODEL, p0=p0, units=UNITS, bounds=bounds, max_nfev=50)
    except ShapeError:
        return  # refused with the library's error (never a bare numpy/scipy exception)
    assert set(p0) == {"A", "tau", "c"} and np.all(np.isfinite(est.values))


def test_expression_jacobian_matches_finite_differences() -> None:
    expr = _expression.parse("a*sin(w*t)**2/sqrt(1 + (t/b)**c) + log(abs(a - t)) + tanh(t/b)", "t")
    x = np.linspace(0.3, 3.0, 20)
    vals = {"a": 1.3, "w": 0.7, "b": 2.1, "c": 1.7}
    _, jac = expr.evaluate(vals, x, jacobian=True)
    for i, p in enumerate(expr.params):
        h = 1e-6
        up, dn = dict(vals), dict(vals)
        up[p] += h
        dn[p] -= h
        np.testing.assert_allclose(jac[i], (expr.evaluate(up, x) - expr.evaluate(dn, x)) / (2 * h), rtol=1e-6,
                                   atol=1e-9)


def test_other_axes_and_methods() -> None:
    rng = np.random.default_rng(12)
    x = np.linspace(0.5, 3.0, 60)
    xy = lp.XYData(x, 1.5 * x**2 + rng.normal(0, 0.01, x.size), xunits="m", units="N", dy=0.01, name="xy")
    est = xfit(xy, "k*x**2", p0={"k": 1.0}, units={"k": "N/m2"}, method="lm")
    p, cov = curve_fit(lambda xx, k: k * xx**2, x, xy.y, p0=[1.0], sigma=np.full(x.size, 0.01), absolute_sigma=True)
    np.testing.assert_allclose(est.values, p, rtol=1e-8)
    np.testing.assert_allclose(est.cov, cov, rtol=1e-5)
    assert str(est.units[0]) == "N / m2"
    curve = evaluate(est, xy)
    assert isinstance(curve, lp.XYData) and curve.xunits == xy.xunits
    f = np.linspace(1e-3, 1.0, 50)
    fsr = lp.FrequencySeries(f, 2.0 * f + rng.normal(0, 0.01, f.size), units="V", dy=0.01, name="fs")
    est_f = xfit(fsr, "g*f", p0={"g": 1.0}, units={"g": "V s"})
    assert est_f["g"][0] == pytest.approx(2.0, abs=5 * est_f["g"][1])
    with pytest.raises(ShapeError, match="lm"):
        xfit(xy, "k*x**2", p0={"k": 1.0}, units={"k": "N/m2"}, method="lm", bounds={"k": [0.0, None]})
    hit = xfit(xy, "k*x**2", p0={"k": 1.0}, units={"k": "N/m2"}, bounds={"k": [0.0, 1.2]})
    assert hit.model["at_bound"] == ["k"]
    with pytest.raises(UnitError, match="axis"):
        evaluate(est, _data(1))
