"""Conversions to xarray, pandas, astropy and GWpy keep units and axes (issue 13)."""

from __future__ import annotations

import astropy.units as u
import numpy as np
import pytest

import ltpda_py as lp


def _ts(**kw):
    kw.setdefault("units", "m s-2")
    return lp.TimeSeries(np.linspace(-1, 1, 50), fs=10.0, t0=5.0, name="a_x", **kw)


def test_to_quantity_exact_units():
    q = _ts().to_quantity()
    assert q.unit == u.Unit("m s-2")
    np.testing.assert_array_equal(q.value, np.linspace(-1, 1, 50))
    q.value[0] = 99.0  # a copy: the object is untouched
    assert _ts().y[0] == -1.0
    assert lp.Constant(3.0, units="Hz(-1/2)").to_quantity().unit == u.Unit("Hz(-1/2)")


def test_to_pandas_index_is_the_time_axis():
    s = _ts().to_pandas()
    assert s.index.name == "time"
    np.testing.assert_array_equal(s.index.values, 5.0 + np.arange(50) / 10.0)
    assert s.attrs["units"] == "m / s2" and s.attrs["axis_units"] == "s"
    df = lp.TimeSeries([1.0, 2.0], fs=1.0, units="K", dy=[0.1, 0.2]).to_pandas()
    assert list(df.columns) == ["y", "dy"] and df["dy"].tolist() == [0.1, 0.2]
    f = lp.FrequencySeries([0.0, 1.0, 3.0], [1.0, 2.0, 3.0], units="K2 / Hz").to_pandas()
    assert f.index.name == "f" and f.index.tolist() == [0.0, 1.0, 3.0]


def test_to_gwpy_timeseries_units_and_times():
    gwpy = pytest.importorskip("gwpy.timeseries")
    g = _ts().to_gwpy()
    assert isinstance(g, gwpy.TimeSeries)
    assert g.unit == u.Unit("m s-2")
    assert g.t0.value == 5.0 and g.sample_rate.value == 10.0
    np.testing.assert_array_equal(g.value, np.linspace(-1, 1, 50))
    from astropy.time import Time

    e = lp.TimeSeries([0.0, 1.0], fs=1.0, t0=2.5, units="m", epoch="2016-03-01T12:00:00")
    assert e.to_gwpy().t0.value == pytest.approx(Time("2016-03-01T12:00:00", scale="utc").gps + 2.5, abs=1e-6)


def test_to_gwpy_frequencyseries_and_refusal_of_uneven_axes():
    pytest.importorskip("gwpy.frequencyseries")
    fs = lp.FrequencySeries([0.0, 0.5, 1.0], [1.0, 4.0, 9.0], units="m2 / Hz")
    g = fs.to_gwpy()
    assert g.f0.value == 0.0 and g.df.value == 0.5 and g.unit == u.Unit("m2 / Hz")
    with pytest.raises(lp.ShapeError, match="evenly spaced"):
        lp.FrequencySeries([0.0, 1.0, 3.0], [1.0, 2.0, 3.0]).to_gwpy()


def test_estimate_and_collection_to_xarray():
    x = np.arange(20.0)
    fit = lp.TimeSeries(3.0 * x + 1.0 + np.cos(x), fs=1.0, units="m").linfit()
    ds = fit.to_xarray()
    assert list(ds["param"].values) == list(fit.names)
    np.testing.assert_array_equal(ds["value"].values, fit.values)
    np.testing.assert_allclose(ds["corr"].values.diagonal(), 1.0)
    np.testing.assert_allclose(ds["error"].values ** 2, np.diag(fit.cov))
    tree = lp.Collection([_ts(), lp.Constant(2.0, units="s", name="c")]).to_xarray()
    assert set(tree.children) == {"a_x", "c"}
    assert tree["c"].dataset["c"].attrs["units"] == "s"


def test_ssm_to_xarray_labels_matrices_by_port():
    A = np.array([[-1.0, 0.5], [0.0, -2.0]])
    B = np.array([[1.0], [0.0]])
    C = np.array([[0.0, 3.0]])
    m = lp.StateSpaceModel(A, B, C, np.zeros((1, 1)), dt=0.5, inputs=["P"], outputs=["T"], states=["a", "b"],
                           input_units=["W"], output_units=["K"], state_units=["K", "K"])
    ds = m.to_xarray()
    assert float(ds["A"].sel(state_to="a", state="b")) == 0.5
    assert float(ds["C"].sel(output="T", state="b")) == 3.0
    np.testing.assert_array_equal(ds["B"].values, B)
    assert list(ds["input_units"].values) == ["W"] and ds.attrs["dt"] == 0.5
