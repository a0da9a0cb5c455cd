"""What leaves the library for xarray, pandas and GWpy keeps its metadata, or says where it goes
(defects of the export probe of session 13).

Oracles: the exported objects' own attributes and coordinates, the source object's fields,
astropy's UTC/GPS conversion (leap seconds), and xarray's name rules.
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

import ltpda_py as lp
from ltpda_py.io.interop import collection_to_xarray, to_gwpy, to_pandas


@pytest.mark.parametrize("value, dy", [(2.0, 0.1), ([1.0, 2.0], [0.1, 0.2]), ([1.0, 2.0], 0.3)])
def test_constant_to_xarray_keeps_dy_and_the_description(value, dy):
    c = lp.Constant(value, units="s", dy=dy, name="c", description="clock offset")
    da = c.to_xarray()
    np.testing.assert_array_equal(da.values, np.asarray(value))
    np.testing.assert_array_equal(da.coords["dy"].values, np.broadcast_to(dy, np.shape(value)))
    assert da.coords["dy"].attrs["units"] == "s"
    assert da.attrs["description"] == "clock offset" and da.attrs["long_name"] == "clock offset"
    tree = lp.Collection([c]).to_xarray()
    assert float(tree["c"].dataset.coords["dy"].values.ravel()[0]) == float(np.ravel(dy)[0])


def test_xydata_to_xarray_keeps_the_description():
    xy = lp.XYData([1.0, 2.0], [3.0, 4.0], xunits="m", units="N", name="xy", description="force vs position")
    assert xy.to_xarray().attrs["description"] == "force vs position"
    assert xy.to_xarray().attrs["long_name"] == "force vs position"


def test_to_pandas_keeps_the_axis_metadata_the_index_cannot_hold():
    ts = lp.TimeSeries([1.0, 2.0, 3.0], fs=1.0, t0=0.5, units="K", name="T",
                       epoch="2020-01-01T00:00:00.123456789Z")
    s = to_pandas(ts)
    assert (s.attrs["epoch"], s.attrs["t0"], s.attrs["fs"]) == (ts.epoch, 0.5, 1.0)
    np.testing.assert_array_equal(s.index.values, ts.t)
    psd = lp.noise.white(fs=8.0, nsecs=64, sigma=1.0, seed=1).psd(nfft=64)
    p = to_pandas(psd)
    assert (p.attrs["fs"], p.attrs["enbw"], p.attrs["navs"]) == (psd.fs, psd.enbw, psd.navs)
    lpsd = lp.spectral.lpsd(lp.noise.white(fs=1.0, nsecs=400, sigma=1.0, seed=2), Jdes=20)
    q = to_pandas(lpsd)
    np.testing.assert_array_equal(q.attrs["enbw"], lpsd.enbw)
    np.testing.assert_array_equal(q.attrs["navs"], lpsd.navs)


def test_a_gwpy_frequencyseries_is_read_by_the_frequencyseries_constructor():
    f = lp.FrequencySeries([0.0, 1.0, 2.0], [1.0, 2.0, 3.0], units="m", name="F")
    g = to_gwpy(f)
    back = lp.FrequencySeries(g)
    np.testing.assert_array_equal(back.f, f.f)
    np.testing.assert_array_equal(back.y, f.y)
    assert back.units == f.units and back.name == "F"
    with pytest.raises(lp.ShapeError, match="pass it alone"):
        lp.FrequencySeries(g, [1.0, 2.0, 3.0])
    with pytest.raises(lp.ShapeError, match="GWpy TimeSeries"):
        lp.FrequencySeries(to_gwpy(lp.TimeSeries([1.0, 2.0], fs=1.0)))


def test_a_series_starting_in_a_leap_second_survives_the_gwpy_round_trip():
    """GPS 1167264017 is 2016-12-31T23:59:60 UTC, which no epoch label can hold: the import
    takes the next second's label with t0 = -1 (the same instant on the continuous axis)."""
    from astropy.time import Time

    ts = lp.TimeSeries([1.0, 2.0, 3.0], fs=4.0, t0=1.25, units="m", epoch="2016-12-31T23:59:59Z")
    g = to_gwpy(ts)
    assert Time(float(g.t0.value) - 0.25, format="gps").utc.ymdhms.second == 60  # inside the leap second
    back = lp.TimeSeries(g)
    assert back.epoch == "2017-01-01T00:00:00Z" and back.t0 == pytest.approx(-0.75, abs=1e-6)
    assert float(Time(back.epoch, scale="utc").gps) + back.t0 == pytest.approx(float(g.t0.value), abs=1e-6)


def test_collection_to_xarray_encodes_member_names_as_the_files_do():
    coll = lp.Collection([lp.TimeSeries([1.0, 2.0], fs=1.0, name="a/b"), lp.TimeSeries([3.0], fs=1.0, name="a%2Fb")])
    tree = collection_to_xarray(coll)
    assert sorted(tree.children) == ["a%252Fb", "a%2Fb"]
    assert isinstance(tree, xr.DataTree)
