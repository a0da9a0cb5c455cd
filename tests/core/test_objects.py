"""Analysis objects: construction, validation, immutability, units, xarray interop.

Oracles: numpy arrays built here, astropy units constructed directly, and the contract of
DESIGN.md ("arrays copied in and read-only; every change returns a new object with a new
history node").
"""

from __future__ import annotations

from fractions import Fraction

import astropy.units as u
import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.core.units import parse_unit, unit_str

# ---------------------------------------------------------------------------- construction


def test_timeseries_fields_and_time_axis():
    y = np.array([1.0, -2.0, 3.5, 4.0])
    ts = lp.TimeSeries(y, fs=4.0, t0=2.0, units="K", name="T", description="temp")
    assert ts.name == "T" and ts.description == "temp"
    assert ts.fs == 4.0 and ts.t0 == 2.0 and ts.units == u.K
    assert len(ts) == 4 and ts.nsecs == 1.0
    np.testing.assert_array_equal(ts.y, y)
    np.testing.assert_array_equal(ts.t, [2.0, 2.25, 2.5, 2.75])
    assert ts.dy is None
    assert ts.history.op == "TimeSeries"


@pytest.mark.parametrize(
    "data, dtype",
    [
        ([1, 2, 3], np.float64),
        (np.arange(3, dtype=np.int32), np.float64),
        ([1.0, 2.0], np.float64),
        (np.array([1 + 2j, 3j]), np.complex128),
        (np.array([1.0, 2.0], dtype=np.float32), np.float64),
    ],
)
def test_data_dtype_normalised(data, dtype):
    ts = lp.TimeSeries(data, fs=1.0)
    assert ts.y.dtype == dtype
    np.testing.assert_array_equal(ts.y, np.asarray(data).astype(dtype))


def test_scalar_dy_broadcast_and_array_dy():
    ts = lp.TimeSeries([1.0, 2.0, 3.0], dy=0.5)
    np.testing.assert_array_equal(ts.dy, [0.5, 0.5, 0.5])
    ts2 = lp.TimeSeries([1.0, 2.0], dy=[0.1, 0.2])
    np.testing.assert_array_equal(ts2.dy, [0.1, 0.2])


def test_frequencyseries_xydata_constant_collection():
    fsr = lp.FrequencySeries(
        [0.0, 1.0, 2.0], [1 + 1j, 2.0, 3.0], units="K2/Hz", enbw=0.5, navs=4, fs=10.0, name="p"
    )
    assert fsr.y.dtype == np.complex128 and fsr.enbw == 0.5 and fsr.navs == 4 and fsr.fs == 10.0
    assert fsr.units == u.K**2 / u.Hz
    xy = lp.XYData([0.0, 1.0, 5.0], [2.0, 3.0, 4.0], xunits="m", units="N", name="xy")
    assert xy.xunits == u.m and xy.units == u.N
    c = lp.Constant([[1.0, 2.0], [3.0, 4.0]], units="m", name="c")
    assert c.value.shape == (2, 2) and c.units == u.m
    assert float(lp.Constant(2.5)) == 2.5
    coll = lp.Collection([fsr, xy, c], name="all")
    assert coll.names == ("p", "xy", "c")
    assert coll["xy"] is not None and coll[1].name == "xy" and len(coll) == 3 and "c" in coll
    assert [o.name for o in coll] == ["p", "xy", "c"]


@pytest.mark.parametrize(
    "kwargs, exc, word",
    [
        ({"y": [[1.0, 2.0]]}, lp.ShapeError, "y"),
        ({"y": ["a", "b"]}, lp.ShapeError, "y"),
        ({"y": [1.0, 2.0], "fs": 0.0}, lp.ShapeError, "fs"),
        ({"y": [1.0, 2.0], "fs": -1.0}, lp.ShapeError, "fs"),
        ({"y": [1.0, 2.0], "fs": float("nan")}, lp.ShapeError, "fs"),
        ({"y": [1.0, 2.0], "t0": float("inf")}, lp.ShapeError, "t0"),
        ({"y": [1.0, 2.0], "units": "not_a_unit"}, lp.UnitError, "units"),
        ({"y": [1.0, 2.0], "dy": [0.1, 0.2, 0.3]}, lp.ShapeError, "dy"),
        ({"y": [1.0, 2.0], "dy": -1.0}, lp.ShapeError, "dy"),
        ({"y": [1.0, 2.0], "epoch": 12}, lp.ShapeError, "epoch"),
    ],
)
def test_bad_construction_names_argument(kwargs, exc, word):
    with pytest.raises(exc, match=word):
        lp.TimeSeries(**kwargs)


def test_unknown_keyword_is_an_error():
    with pytest.raises(TypeError, match="TimeSeries"):
        lp.TimeSeries([1.0], sampling_rate=1.0)
    with pytest.raises(TypeError, match=r"waveform\.square"):
        lp.waveform.square(fs=1.0, nsecs=10, period=2, amplitud=1.0)


def test_frequency_axis_validation():
    with pytest.raises(lp.ShapeError, match="increasing"):
        lp.FrequencySeries([0.0, 2.0, 1.0], [1.0, 2.0, 3.0])
    with pytest.raises(lp.ShapeError, match=">= 0"):
        lp.FrequencySeries([-1.0, 2.0], [1.0, 2.0])
    with pytest.raises(lp.ShapeError, match="length"):
        lp.FrequencySeries([0.0, 1.0], [1.0, 2.0, 3.0])


def test_collection_rejects_duplicates_and_unnamed():
    a = lp.Constant(1.0, name="a")
    with pytest.raises(lp.ShapeError, match="duplicate"):
        lp.Collection([a, a])
    with pytest.raises(lp.ShapeError, match="name"):
        lp.Collection([lp.Constant(1.0)])
    with pytest.raises(lp.ShapeError):
        lp.Collection([a, 3.0])


def test_classes_cannot_be_built_without_a_constructor():
    with pytest.raises(TypeError):
        lp.AnalysisObject()


# ---------------------------------------------------------------------------- immutability


def test_input_array_is_copied_and_user_array_left_writeable():
    y = np.array([1.0, 2.0, 3.0])
    ts = lp.TimeSeries(y, fs=1.0)
    assert y.flags.writeable, "constructing an AO must not freeze the caller's array"
    y[0] = 99.0
    assert ts.y[0] == 1.0
    assert not np.shares_memory(ts.y, y)


def test_arrays_read_only():
    ts = lp.TimeSeries([1.0, 2.0], dy=0.1)
    for arr in (ts.y, ts.dy):
        assert not arr.flags.writeable
        with pytest.raises(ValueError):
            arr[0] = 5.0
    c = lp.Constant([1.0, 2.0])
    with pytest.raises(ValueError):
        c.value[0] = 3.0
    f = lp.FrequencySeries([0.0, 1.0], [1.0, 2.0])
    with pytest.raises(ValueError):
        f.f[0] = 3.0
    # derived objects are frozen too
    for derived in (
        ts * 2,
        ts + 1,
        ts.with_name("z"),
        np.sqrt(abs(ts)),
        lp.split(ts, samples=[0, 1]),
    ):
        assert not derived.y.flags.writeable


@pytest.mark.parametrize(
    "attr", ["y", "fs", "t0", "name", "units", "history", "_y", "new_attribute"]
)
def test_attribute_assignment_raises(attr):
    ts = lp.TimeSeries([1.0, 2.0], name="T")
    with pytest.raises(AttributeError):
        setattr(ts, attr, 1.0)
    with pytest.raises(AttributeError):
        delattr(ts, "name")
    assert ts.name == "T"


def test_history_and_node_are_immutable():
    ts = lp.TimeSeries([1.0, 2.0])
    with pytest.raises(AttributeError):
        ts.history.node = None
    with pytest.raises(AttributeError):
        ts.history.node.op = "x"


def test_pickle_refused_copy_is_identity():
    import copy
    import pickle

    ts = lp.TimeSeries([1.0])
    with pytest.raises(TypeError):
        pickle.dumps(ts)
    assert copy.copy(ts) is ts and copy.deepcopy(ts) is ts


@pytest.mark.parametrize(
    "change",
    [
        lambda o: o.with_name("renamed"),
        lambda o: o.with_description("described"),
        lambda o: o.to("mK"),
        lambda o: o * 1.0,
        lambda o: o + o,
        lambda o: -o,
        lambda o: abs(o),
        lambda o: np.negative(o),
    ],
)
def test_every_change_returns_new_object_with_new_node(change):
    ts = lp.TimeSeries([1.0, -2.0, 3.0], fs=2.0, units="K", name="T", dy=0.1)
    before_y = ts.y.copy()
    new = change(ts)
    assert new is not ts
    assert new.history.id != ts.history.id
    assert new.history.node.inputs[0][0] is ts.history.node
    # the original object is unchanged
    assert ts.name == "T" and ts.description == "" and ts.units == u.K
    np.testing.assert_array_equal(ts.y, before_y)
    assert ts.history.op == "TimeSeries"


def test_with_name_description_values():
    ts = lp.TimeSeries([1.0, 2.0], units="K", name="T")
    a = ts.with_name("A").with_description("hello")
    assert (a.name, a.description) == ("A", "hello")
    np.testing.assert_array_equal(a.y, ts.y)
    assert a.history.op == "core.with_description"
    with pytest.raises(TypeError, match="description"):
        ts.with_description(3)


def test_to_converts_values_and_uncertainty():
    ts = lp.TimeSeries([1.0, 2.5], units="K", dy=[0.1, 0.2])
    mk = ts.to("mK")
    assert mk.units == u.mK
    np.testing.assert_allclose(mk.y, [1000.0, 2500.0], rtol=1e-15)
    np.testing.assert_allclose(mk.dy, [100.0, 200.0], rtol=1e-15)
    c = lp.Constant(1.0, units="km").to("m")
    assert float(c) == 1000.0 and c.units == u.m
    with pytest.raises(lp.UnitError, match="to"):
        ts.to("W")


# ---------------------------------------------------------------------------- units


def test_exact_rational_unit_powers():
    asd = parse_unit("Hz(-1/2)")
    assert asd == u.Hz ** Fraction(-1, 2)
    # astropy keeps dyadic fractions as exact floats; the value must be exactly -1/2
    assert [Fraction(p) for p in asd.powers] == [Fraction(-1, 2)]
    ts = lp.TimeSeries([1.0, 4.0], units="K2/Hz")
    a = np.sqrt(ts)
    assert a.units == u.K / u.Hz ** Fraction(1, 2)
    assert sorted(Fraction(p) for p in a.units.powers) == [Fraction(-1, 2), Fraction(1)]
    third = lp.TimeSeries([8.0], units="m") ** (1 / 3)
    assert third.units.powers == [Fraction(1, 3)] and isinstance(third.units.powers[0], Fraction)
    assert np.cbrt(lp.TimeSeries([8.0], units="m")).units == third.units
    assert (ts**0.5).units == a.units
    # round trip of the power stays exact: (x^(1/3))^3 is x, not x^0.999...
    c = lp.TimeSeries([8.0], units="m")
    assert ((c ** (1 / 3)) ** 3).units == u.m
    assert (np.sqrt(c) * np.sqrt(c)).units == u.m
    # the canonical string parses back to the same unit
    assert parse_unit(unit_str(a.units)) == a.units
    assert lp.TimeSeries([1.0], units="m Hz(-1/2)").units == u.m * u.Hz ** Fraction(-1, 2)


def test_units_accept_astropy_objects_and_dimensionless():
    assert lp.TimeSeries([1.0], units=u.W).units == u.W
    assert lp.TimeSeries([1.0], units="").units == u.dimensionless_unscaled
    assert lp.TimeSeries([1.0], units=None).units == u.dimensionless_unscaled
    # same unit written two ways -> same recorded parameter -> same id
    assert (
        lp.TimeSeries([1.0], units="m/s").history.id
        == lp.TimeSeries([1.0], units=u.m / u.s).history.id
    )


# ---------------------------------------------------------------------------- xarray


def test_timeseries_to_xarray():
    ts = lp.TimeSeries(
        [1.0, 2.0, 3.0], fs=4.0, t0=1.0, units="K", name="T", description="temperature"
    )
    da = ts.to_xarray()
    np.testing.assert_array_equal(da.values, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(da["time"].values, 1.0 + np.arange(3) / 4.0)
    assert da.attrs["units"] == "K" and da.attrs["long_name"] == "temperature" and da.name == "T"
    assert da["time"].attrs["units"] == "s"
    da.values[0] = 100.0  # the DataArray is a copy; the AO is untouched
    assert ts.y[0] == 1.0


@pytest.mark.parametrize("fs, t0", [(1.0, 0.0), (3.0, 0.0), (10.0, 1000.0), (0.1, 12345.5)])
def test_timeseries_xarray_round_trip(fs, t0):
    ts = lp.TimeSeries(np.arange(6.0) ** 2, fs=fs, t0=t0, units="m s-2", name="acc")
    back = lp.TimeSeries.from_xarray(ts.to_xarray())
    np.testing.assert_array_equal(back.y, ts.y)
    assert back.units == ts.units and back.name == ts.name
    assert back.t0 == ts.t0
    # the sampling frequency must survive the round trip exactly, or the result cannot be
    # combined with the original (time axes would differ)
    assert back.fs == ts.fs
    (back - ts)


def test_frequencyseries_xydata_constant_to_xarray_round_trip():
    f = lp.FrequencySeries([0.0, 0.5, 1.0], [1.0 + 1j, 2.0, 3.0], units="K2/Hz", name="p")
    back = lp.FrequencySeries.from_xarray(f.to_xarray())
    np.testing.assert_array_equal(back.f, f.f)
    np.testing.assert_array_equal(back.y, f.y)
    assert back.units == f.units and back.name == "p"
    xy = lp.XYData([0.0, 2.0], [1.0, 2.0], xunits="m", units="N").to_xarray()
    assert xy.attrs["units"] == "N" and xy["x"].attrs["units"] == "m"
    c = lp.Constant([1.0, 2.0], units="m").to_xarray()
    assert c.attrs["units"] == "m"


def test_from_xarray_rejects_uneven_and_2d():
    import xarray as xr

    uneven = xr.DataArray([1.0, 2.0, 3.0], dims=("t",), coords={"t": [0.0, 1.0, 3.0]})
    with pytest.raises(lp.ShapeError, match="evenly"):
        lp.TimeSeries.from_xarray(uneven)
    with pytest.raises(lp.ShapeError):
        lp.TimeSeries.from_xarray(xr.DataArray(np.zeros((2, 2)), dims=("a", "b")))


def test_from_xarray_is_a_new_leaf():
    ts = lp.TimeSeries([1.0, 2.0], fs=1.0, units="K", name="T")
    back = lp.TimeSeries.from_xarray(ts.to_xarray())
    assert back.history.op == "TimeSeries" and len(back.history) == 1
