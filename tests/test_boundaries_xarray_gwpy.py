"""xarray and GWpy input (issue 9, item 2): the time axis is read exactly or refused.

Oracles: the known truth of each construction (10 Hz and t0 = 5 s; pandas' date_range; the
published UTC time of GPS 1126259462, GW150914) and astropy's unit conversions.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import xarray as xr

import ltpda_py as lp


@pytest.fixture
def saved(tmp_path):
    ts = lp.TimeSeries(np.arange(10.0) ** 2, fs=10.0, t0=5.0, units="K", name="T",
                       epoch="2016-03-01T00:00:00Z", dy=0.25)
    path = tmp_path / "t.nc"
    lp.save(ts, path)
    return ts, path


def _group(path):
    import h5py

    with h5py.File(path, "r") as f:
        return next(k for k in f if f[k].attrs.get("ltpda_type") is not None)


def test_saved_group_gives_the_true_axis(saved):
    ts, path = saved
    with xr.open_dataset(path, group=_group(path), engine="h5netcdf") as ds:
        back = lp.TimeSeries.from_xarray(ds)
    assert back.fs == 10.0 and back.t0 == 5.0
    assert back.epoch == "2016-03-01T00:00:00Z" and back.units == ts.units and back.name == "T"
    np.testing.assert_array_equal(back.y, ts.y)
    np.testing.assert_array_equal(back.dy, ts.dy)
    (back - ts)  # same axis: combinable


def test_saved_variable_alone_is_right_or_refused(saved):
    """The variable without its group's attributes: only a time coordinate can say the axis."""
    _, path = saved
    with xr.open_dataset(path, group=_group(path), engine="h5netcdf") as ds:
        try:
            back = lp.TimeSeries.from_xarray(ds["y"])
        except lp.ShapeError as exc:
            assert "sampling is unknown" in str(exc)
        else:  # a CF time coordinate was written: it must give the truth
            assert back.fs == 10.0
            assert back.epoch is None or back.epoch == "2016-03-01T00:00:00Z"


def test_datetime64_coordinate_gives_fs_and_epoch():
    t = pd.date_range("2016-03-01T00:00:05", periods=50, freq="100ms").values
    da = xr.DataArray(np.arange(50.0), dims=("time",), coords={"time": t}, attrs={"units": "K"})
    back = lp.TimeSeries.from_xarray(da)
    assert back.fs == 10.0 and back.t0 == 0.0
    assert back.epoch == "2016-03-01T00:00:05Z" and back.units.to_string() == "K"


def test_datetime64_with_rounded_nanoseconds_gives_exact_fs():
    k = np.arange(30)
    t = np.datetime64("2016-03-01", "ns") + np.round(k * 1e9 / 3).astype("timedelta64[ns]")
    back = lp.TimeSeries.from_xarray(xr.DataArray(np.zeros(30), dims=("t",), coords={"t": t}))
    assert back.fs == 3.0


def test_cf_seconds_since_coordinate_sets_epoch_and_t0():
    da = xr.DataArray(np.arange(4.0), dims=("t",),
                      coords={"t": ("t", 5.0 + np.arange(4) / 10.0, {"units": "seconds since 2016-03-01 00:00:00"})})
    back = lp.TimeSeries.from_xarray(da)
    assert (back.fs, back.t0, back.epoch) == (10.0, 5.0, "2016-03-01T00:00:00Z")


def test_decoded_netcdf_round_trip(tmp_path):
    ts = lp.TimeSeries(np.arange(20.0), fs=4.0, t0=2.5, epoch="2016-03-01", units="m", name="x")
    path = tmp_path / "da.nc"
    da = ts.to_xarray()
    da["time"].attrs["units"] = "seconds since 2016-03-01T00:00:00"  # CF: xarray decodes it to datetime64
    da.to_netcdf(path, engine="h5netcdf")
    with xr.open_dataarray(path, engine="h5netcdf") as back_da:
        assert back_da["time"].dtype.kind == "M"
        back = lp.TimeSeries.from_xarray(back_da)
    assert (back.fs, back.t0, back.epoch) == (4.0, 2.5, "2016-03-01T00:00:00Z")


@pytest.mark.parametrize("fs, t0", [(1.0, 0.0), (3.0, 0.0), (10.0, 1000.0), (0.1, 12345.5), (16384.0, 7.0)])
def test_in_memory_round_trip_is_exact(fs, t0):
    ts = lp.TimeSeries(np.arange(64.0), fs=fs, t0=t0, units="V", dy=0.5, name="v")
    da = ts.to_xarray()
    back = lp.TimeSeries.from_xarray(da)
    assert (back.fs, back.t0, back.units) == (fs, t0, ts.units)
    da.attrs = {"units": "V"}  # coordinate only: the shortest decimal reproducing it
    assert lp.TimeSeries.from_xarray(da).fs == fs


def test_units_argument_converts_and_incompatible_is_refused():
    da = lp.TimeSeries([1.0, 2.0], units="mK").to_xarray()
    back = lp.TimeSeries.from_xarray(da, units="K")
    np.testing.assert_allclose(back.y, [1e-3, 2e-3], rtol=1e-15)
    with pytest.raises(lp.UnitError, match="units"):
        lp.TimeSeries.from_xarray(da, units="m")
    fda = lp.FrequencySeries([0.0, 1.0], [1.0, 2.0], units="mK").to_xarray()
    np.testing.assert_allclose(lp.FrequencySeries.from_xarray(fda, units="K").y, [1e-3, 2e-3], rtol=1e-15)


@pytest.mark.parametrize("coords, attrs, word", [
    ({"t": ("t", [0.0, 1.0, 3.0], {"units": "s"})}, {}, "evenly"),
    ({"t": [0.0, 1.0, 3.0]}, {}, "evenly"),
    ({"t": [0.0, 1.0, 2.0]}, {}, "units"),
    ({"t": ("t", [0.0, 1.0, 2.0], {"units": "m"})}, {}, "not a time"),
    ({"t": ("t", [0.0, 0.1, 0.2], {"units": "s"})}, {"fs": 11.0}, "disagrees"),
    ({"t": ("t", [0.0, 0.1, 0.2], {"units": "s"})}, {"fs": 10.0, "t0": 1.0}, "disagrees"),
    ({}, {}, "sampling is unknown"),
    ({"t": ("t", 1126259462.25 + np.arange(3) / 16384, {"units": "s"})}, {}, "does not determine fs"),
])
def test_ambiguous_or_inconsistent_axes_are_refused(coords, attrs, word):
    da = xr.DataArray(np.zeros(3), dims=("t",), coords=coords, attrs=attrs)
    with pytest.raises(lp.LtpdaError, match=word):
        lp.TimeSeries.from_xarray(da)


def test_epoch_attribute_disagreeing_with_cf_reference_is_refused():
    da = xr.DataArray(np.zeros(3), dims=("t",), attrs={"epoch": "2017-01-01"},
                      coords={"t": ("t", [0.0, 1.0, 2.0], {"units": "seconds since 2016-01-01"})})
    with pytest.raises(lp.ShapeError, match="epoch"):
        lp.TimeSeries.from_xarray(da)


def test_xarray_object_passed_to_the_constructor_points_to_from_xarray():
    with pytest.raises(lp.ShapeError, match="from_xarray"):
        lp.TimeSeries(lp.TimeSeries([1.0, 2.0]).to_xarray())


@pytest.mark.parametrize("units", ["", "m"])
@pytest.mark.parametrize("op", ["add", "mul"])
def test_dataarray_and_series_in_arithmetic_point_to_from_xarray(units, op):
    """``da + ts`` crashed inside xarray ("'TimeSeries' object has no attribute 'shape'. Did
    you mean: 'phase'?", left alone in sessions 11-12); ``ts + da`` named the type only. Both
    are the library's errors now and say how to combine them; the conversion they point to
    gives the sum numpy gives (oracle)."""
    import operator

    fn = getattr(operator, op)
    ts = lp.TimeSeries(np.arange(3.0), fs=1.0, units=units, name="T")
    da = xr.DataArray(np.ones(3), dims="time", attrs={"units": units} if units else {})
    if op == "add" and units:  # numpy hands the DataArray's bare numbers: [1] + [m] is refused first
        with pytest.raises(lp.UnitError, match="not convertible"):
            fn(da, ts)
    else:
        with pytest.raises(lp.NotAnArrayError, match="from_xarray"):
            fn(da, ts)
    with pytest.raises(lp.HistoryError, match="from_xarray"):
        fn(ts, da)
    with pytest.raises(AttributeError):  # hasattr stays False, other misses unchanged
        getattr(ts, "phse")  # noqa: B009
    assert not hasattr(ts, "shape") and not hasattr(lp.Constant(1.0), "ndim")
    if op == "add" and units:  # the conversion the message points to (time axis of 1 Hz)
        da_t = da.assign_coords(time=xr.DataArray(np.arange(3.0), dims="time", attrs={"units": "s"}))
        total = lp.TimeSeries.from_xarray(da_t) + ts
        np.testing.assert_array_equal(total.y, np.ones(3) + np.arange(3.0))


# ------------------------------------------------------------------------------------ GWpy

def _fake(values, unit, rate, t0, name=None, regular=True):
    import astropy.units as u

    class Stand(u.Quantity):
        @property
        def xindex(self):
            return self._t0 + np.arange(self.size) / self._rate

        @property
        def t0(self):
            return self._t0

        @property
        def sample_rate(self):
            if not regular:
                raise AttributeError("irregular")
            return self._rate

    q = Stand(values, unit)
    q._rate, q._t0, q.name = rate, t0, name
    return q


def test_gwpy_duck_type_brings_unit_rate_and_gps_time():
    import astropy.units as u

    g = _fake(np.arange(5.0), u.m, 16 * u.Hz, 1126259462.25 * u.s, name="H1:STRAIN")
    ts = lp.TimeSeries(g)
    assert ts.units == u.m and ts.fs == 16.0 and ts.name == "H1:STRAIN"
    assert ts.epoch == "2015-09-14T09:50:45Z" and ts.t0 == 0.25
    assert lp.replay(ts).epoch == ts.epoch
    with pytest.raises(lp.ShapeError, match="irregular"):
        lp.TimeSeries(_fake(np.arange(3.0), u.m, 1 * u.Hz, 0 * u.s, regular=False))
    with pytest.raises(lp.ShapeError, match="own time axis"):
        lp.TimeSeries(g, t0=3.0)
    with pytest.raises(lp.UnsupportedError, match="lp.TimeSeries"):
        lp.TimeSeries(np.zeros(5)) + g


def test_real_gwpy_timeseries():
    gwpy_ts = pytest.importorskip("gwpy.timeseries")
    g = gwpy_ts.TimeSeries(np.arange(8.0), sample_rate=4096, t0=1126259462.5, unit="m", name="X")
    ts = lp.TimeSeries(g)
    assert ts.units.to_string() == "m" and ts.fs == 4096.0 and ts.name == "X"
    assert ts.epoch == "2015-09-14T09:50:45Z" and ts.t0 == 0.5
    np.testing.assert_array_equal(ts.y, g.value)
    mm = lp.TimeSeries(g, units="mm")
    np.testing.assert_allclose(mm.y, g.to_value("mm"), rtol=1e-15)


@pytest.mark.parametrize("description", ["", "T", "heater H1 power"])
def test_timeseries_round_trip_through_xarray_keeps_the_description(description):
    """A description equal to the name was lost (``long_name`` carries either, and the reader
    takes a long_name equal to the name as no description). Oracle: the object's own fields."""
    ts = lp.TimeSeries([1.0, 2.0, 3.0], fs=2.0, t0=0.5, units="W", name="T", description=description,
                       epoch="2016-04-01T00:00:00")
    back = lp.TimeSeries.from_xarray(ts.to_xarray())
    assert (back.name, back.description, back.fs, back.t0, back.epoch) == (
        ts.name, ts.description, ts.fs, ts.t0, ts.epoch)
    assert back.y.tobytes() == ts.y.tobytes() and back.units == ts.units
