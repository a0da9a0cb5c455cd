"""Boundary defects found in session 11, each exact or refused now.

Oracles: astropy's own unit algebra, Python's integer and datetime arithmetic, numpy's
datetime64 conversion where it is exact, the CF decoding of xarray, and the decimal
spelling of a date.
"""

from __future__ import annotations

import datetime as dt

import astropy.units as u
import numpy as np
import pandas as pd
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

import ltpda_py as lp
from ltpda_py.core.epoch import canonical_epoch, datetime64_ns
from ltpda_py.core.errors import ShapeError, UnitError


def _axis(n=3, **attrs):
    return {"time": ("time", np.arange(n) * 0.5, {"units": "s", **attrs})}


# ------------------------------------------------------------- logarithmic (function) units
@pytest.mark.parametrize("make", [
    lambda: lp.TimeSeries([0.0, 1.0, 2.0], units="dex(K)"),
    lambda: lp.TimeSeries([0.0, 1.0], units="dB(mW)"),
    lambda: lp.TimeSeries(u.Dex([0.0, 1.0, 2.0], u.dex(u.K))),
    lambda: lp.TimeSeries(u.Dex([0.0, 1.0, 2.0], u.dex(u.K)), units="K"),
    lambda: lp.TimeSeries(np.array([1.0, 2.0]) * u.ABmag, units="Jy"),
    lambda: lp.TimeSeries([1.0, 10.0] * u.K, units="dex(K)"),
    lambda: lp.TimeSeries([1.0, 10.0], units="K").to("dex(K)"),
    lambda: lp.TimeSeries([1.0, 2.0], fs=u.Dex(1.0, u.dex(u.Hz))),
    lambda: lp.TimeSeries.from_xarray(xr.DataArray([0.0, 1.0, 2.0], dims="time", coords=_axis(),
                                                   attrs={"units": "dex(K)"}), units="K"),
])
def test_logarithmic_units_are_refused_not_converted_as_factors(make):
    """astropy: 1 dex(K) is 10 K, 2 dex(K) is 100 K: no factor maps the values, so a factor
    (the old 10 per dex) gave 0, 10, 20 K. Refused, naming the unit."""
    assert u.Dex([1.0, 2.0], u.dex(u.K)).physical.value.tolist() == [10.0, 100.0]  # the oracle
    with pytest.raises(UnitError, match="logarithmic"):
        make()


def test_plain_logarithmic_units_still_convert_by_their_factor():
    """``dex``, ``dB`` and ``mag`` alone are ordinary units: astropy converts dex to dB by 10."""
    ts = lp.TimeSeries([1.0, 2.0], units="dex")
    assert ts.to("dB").y.tolist() == (np.array([1.0, 2.0]) * u.dex).to_value(u.dB).tolist()


# ---------------------------------------------------- a power with a scaled dimensionless exponent
@pytest.mark.parametrize("exponent", [200 * u.percent, lp.Constant(2000.0, units="mm/m")])
def test_power_units_use_the_exponents_value_not_its_number(exponent):
    T = lp.TimeSeries([2.0, 3.0], units="m")
    r = T**exponent
    assert r.units == u.m**2  # 200 % is 2: m2, not m200
    assert r.y.tolist() == [4.0, 9.0]
    assert lp.replay(r).units == u.m**2


# ------------------------------------------------------------------------ epochs and time axes
_SECONDS = st.integers(int((dt.datetime(1, 1, 1) - dt.datetime(1970, 1, 1)).total_seconds()),
                       int((dt.datetime(9999, 12, 31, 23, 59, 59) - dt.datetime(1970, 1, 1)).total_seconds()))


@settings(max_examples=200, deadline=None)
@given(_SECONDS)
def test_datetime64_epoch_of_any_year_is_exact(seconds):
    """Oracle: Python's datetime arithmetic. numpy's conversion to nanoseconds wrapped dates
    outside 1678-2262 around (2300-01-01 became 1715)."""
    want = dt.datetime(1970, 1, 1) + dt.timedelta(seconds=seconds)
    got = canonical_epoch(np.datetime64(seconds, "s"))
    assert got == (f"{want.year:04d}-{want.month:02d}-{want.day:02d}T"
                   f"{want.hour:02d}:{want.minute:02d}:{want.second:02d}Z")
    assert lp.TimeSeries([1.0], epoch=np.datetime64(seconds, "s")).epoch == got


def test_datetime64_epochs_of_other_units_and_out_of_range_refusals():
    assert canonical_epoch(np.datetime64("2300-01-01", "s")) == "2300-01-01T00:00:00Z"
    assert canonical_epoch(np.datetime64("1500-01-01", "D")) == "1500-01-01T00:00:00Z"
    assert canonical_epoch(np.datetime64("2016-03", "M")) == "2016-03-01T00:00:00Z"
    assert canonical_epoch(np.datetime64(5, "10s")) == "1970-01-01T00:00:50Z"
    assert canonical_epoch(np.datetime64(1000, "ps")) == "1970-01-01T00:00:00.000000001Z"
    with pytest.raises(ShapeError, match="below one nanosecond"):
        canonical_epoch(np.datetime64(1500, "ps"))
    with pytest.raises(ShapeError, match="epoch.*1-9999"):
        canonical_epoch(np.datetime64("10000-01-01", "D"))


def test_pandas_timestamps_keep_their_nanoseconds_and_nat_is_refused():
    """Oracle: the same instant spelt as an ISO string."""
    stamp = pd.Timestamp("2020-01-01T00:00:00.123456789")
    assert canonical_epoch(stamp) == canonical_epoch("2020-01-01T00:00:00.123456789")
    zoned = pd.Timestamp("2020-01-01T01:00:00.000000001+01:00")
    assert canonical_epoch(zoned) == "2020-01-01T00:00:00.000000001Z"
    with pytest.raises(ShapeError, match="epoch.*NaT"):
        lp.TimeSeries([1.0], epoch=pd.NaT)


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(["D", "h", "m", "s", "ms", "us"]), st.lists(st.integers(-2**62, 2**62), min_size=1, max_size=5))
def test_datetime64_arrays_are_exact_nanoseconds_or_refused(unit, steps):
    """Oracle: Python integers (steps × nanoseconds per step) and the int64 range."""
    values = np.array(steps, dtype=f"datetime64[{unit}]")
    per = {"D": 86400 * 10**9, "h": 3600 * 10**9, "m": 60 * 10**9, "s": 10**9, "ms": 10**6, "us": 10**3}[unit]
    want = [s * per for s in steps]
    if all(-(2**63) < w < 2**63 for w in want):
        assert datetime64_ns(values, "x").tolist() == want
    else:
        with pytest.raises(ShapeError, match="x: times"):
            datetime64_ns(values, "x")


def test_a_datetime_coordinate_outside_the_nanosecond_range_is_refused():
    t = np.array(["2300-01-01T00:00:00", "2300-01-01T00:00:01", "2300-01-01T00:00:02"], dtype="datetime64[s]")
    da = xr.DataArray([1.0, 2.0, 3.0], dims="time", coords={"time": t})
    with pytest.raises(ShapeError, match="outside"):
        lp.TimeSeries.from_xarray(da)
    inside = xr.DataArray([1.0, 2.0, 3.0], dims="time", coords={"time": t - np.timedelta64(300 * 365, "D")})
    ts = lp.TimeSeries.from_xarray(inside)
    assert ts.epoch == canonical_epoch(inside.time.values[0]) and ts.fs == 1.0


# ---------------------------------------------------------------------- CF packing and masking
@pytest.mark.parametrize("where", ["data", "dy", "coordinate"])
@pytest.mark.parametrize("attrs", [{"scale_factor": 0.01, "add_offset": 273.15}, {"_FillValue": -999.0},
                                   {"missing_value": -999.0}])
def test_undecoded_cf_packing_is_refused(where, attrs):
    coords = _axis(**(attrs if where == "coordinate" else {}))
    da = xr.DataArray(np.array([1.0, 2.0, 3.0]), dims="time", coords=coords,
                      attrs={"units": "K", **(attrs if where == "data" else {})})
    if where == "dy":
        ds = xr.Dataset({"y": da, "dy": xr.DataArray([0.1, 0.1, 0.1], dims="time", attrs=attrs)})
        with pytest.raises(ShapeError, match="dy.*packed or masked"):
            lp.TimeSeries.from_xarray(ds)
        return
    with pytest.raises(ShapeError, match="packed or masked"):
        lp.TimeSeries.from_xarray(da)


def test_cf_packed_data_decoded_by_xarray_are_read_with_their_values():
    """Oracle: the CF rule value = stored * scale_factor + add_offset, applied by xarray."""
    raw = xr.Dataset({"T": xr.DataArray(np.array([1, 2, 3], dtype=np.int16), dims="time",
                                        attrs={"units": "K", "scale_factor": 0.01, "add_offset": 273.15})},
                     coords=_axis())
    decoded = xr.decode_cf(raw)["T"]
    ts = lp.TimeSeries.from_xarray(decoded)
    np.testing.assert_array_equal(ts.y, decoded.values.astype(np.float64))
    np.testing.assert_allclose(ts.y, 273.15 + 0.01 * np.array([1, 2, 3]), rtol=1e-6)  # float32 decoding


def test_frequency_series_from_xarray_refuses_packing_too():
    da = xr.DataArray([1.0, 2.0], dims="f", coords={"f": ("f", [1.0, 2.0], {"units": "Hz"})},
                      attrs={"missing_value": 0.0})
    with pytest.raises(ShapeError, match="packed or masked"):
        lp.FrequencySeries.from_xarray(da)


# ------------------------------------------------------------- numbers float64 cannot hold
@settings(max_examples=300, deadline=None)
@given(st.integers(-(2**63), 2**63 - 1))
def test_int64_data_are_exact_or_refused_never_rounded(v):
    """Oracle: Python's exact comparison of an int with a float."""
    arr = np.array([v], dtype=np.int64)
    if float(v) == v:
        assert lp.TimeSeries(arr).y[0] == v
    else:
        with pytest.raises(ShapeError, match="y: values of dtype int64"):
            lp.TimeSeries(arr)


def test_uint64_data_are_exact_or_refused():
    assert lp.TimeSeries(np.array([2**63], dtype=np.uint64)).y[0] == 2.0**63
    with pytest.raises(ShapeError, match="uint64"):
        lp.TimeSeries(np.array([2**64 - 1], dtype=np.uint64))


def test_extended_precision_is_converted_when_exact_and_refused_otherwise():
    T = lp.TimeSeries([1.0, 2.0], fs=1.0)
    assert (T + np.longdouble(1)).y.tolist() == [2.0, 3.0]  # used to recurse forever
    assert (T + np.clongdouble(1 + 1j)).y.tolist() == [2 + 1j, 3 + 1j]
    assert float(lp.Constant(np.longdouble(1))) == 1.0
    out = T + np.array([1, 1], dtype=np.longdouble)
    assert out.y.dtype == np.float64 and out.y.tolist() == [2.0, 3.0]  # not a float128 series
    third = np.longdouble(1) / np.longdouble(3)
    if np.finfo(np.longdouble).nmant > np.finfo(np.float64).nmant:  # a real extended type here
        for bad in (lambda: T + third, lambda: T + np.array([third, third]),
                    lambda: lp.TimeSeries(np.array([third]))):
            with pytest.raises(ShapeError, match="float64 cannot hold exactly"):
                bad()


def test_float_of_a_complex_constant_raises_and_complex_works():
    with pytest.raises(TypeError, match="imaginary"):
        float(lp.Constant(2 + 3j))
    assert complex(lp.Constant(2 + 3j)) == 2 + 3j
    assert complex(lp.Constant(2.0)) == 2 + 0j
    assert float(lp.Constant(2.0, units="mK")) == 2.0  # in its own units, as documented


# --------------------------------------------------------------- FrequencySeries enbw and navs
@pytest.mark.parametrize("kw", [dict(navs=2.7), dict(navs=[2.7, 3.9]), dict(navs=-3), dict(navs=0),
                                dict(navs=True), dict(navs=[2**70, 1]),
                                dict(navs=np.array([2**63, 1], dtype=np.uint64)),
                                dict(enbw=-1.0), dict(enbw=0.0), dict(enbw=float("nan")), dict(enbw=float("inf")),
                                dict(enbw=1 + 2j), dict(enbw="abc"), dict(enbw=[1.0])])
def test_frequency_series_refuses_bad_enbw_and_navs_naming_them(kw):
    (name,) = kw
    with pytest.raises(ShapeError, match=f"^{name}: "):
        lp.FrequencySeries([1.0, 2.0], [1.0, 2.0], **kw)


def test_frequency_series_keeps_good_enbw_and_navs():
    fs = lp.FrequencySeries([1.0, 2.0], [1.0, 2.0], navs=[2, 3], enbw=0.5)
    assert fs.navs.tolist() == [2, 3] and fs.enbw == 0.5
    assert lp.FrequencySeries([1.0, 2.0], [1.0, 2.0], navs=3.0).navs == 3


# ------------------------------------------------------------------- axes and their units
@pytest.mark.parametrize("xunits", ["m", "ms"])
def test_xydata_arithmetic_refuses_x_axes_in_other_units(xunits):
    """The same numbers in [m] or [ms] are not the x axis in [s]; they were merged into [s]."""
    a = lp.XYData([1.0, 2.0], [1.0, 2.0], xunits="s")
    b = lp.XYData([1.0, 2.0], [1.0, 2.0], xunits=xunits)
    with pytest.raises(ShapeError, match="x axes differ"):
        a + b
    assert (a + a).y.tolist() == [2.0, 4.0] and (a + a).xunits == u.s


@pytest.mark.parametrize("calendar, ref, ok", [("noleap", "2000-01-01", False), ("360_day", "2000-01-01", False),
                                               ("julian", "2000-01-01", False), ("standard", "2000-01-01", True),
                                               ("standard", "1500-01-01", False),
                                               ("proleptic_gregorian", "1500-01-01", True)])
def test_a_numeric_time_coordinate_on_another_calendar_is_refused(calendar, ref, ok):
    """On a 360-day or Julian calendar "seconds since <date>" is not the ISO date of that name."""
    coord_attrs = {"units": f"seconds since {ref}", "calendar": calendar}
    da = xr.DataArray([1.0, 2.0, 3.0], dims="time", coords={"time": ("time", np.arange(3.0), coord_attrs)})
    if ok:
        assert lp.TimeSeries.from_xarray(da).epoch == canonical_epoch(ref)
    else:
        with pytest.raises(ShapeError, match="calendar"):
            lp.TimeSeries.from_xarray(da)


def test_frequency_series_from_xarray_reads_dy_and_metadata_and_refuses_non_real_axes():
    da = xr.DataArray([1.0, 2.0], dims="f", name="P",
                      coords={"f": ("f", [1.0, 2.0], {"units": "Hz"}), "dy": ("f", [100.0, 200.0], {"units": "mK"})},
                      attrs={"units": "K", "enbw": 0.5, "navs": 4, "fs": 10.0, "description": "d"})
    fs = lp.FrequencySeries.from_xarray(da)
    assert fs.dy.tolist() == [0.1, 0.2] and fs.enbw == 0.5 and fs.navs == 4 and fs.fs == 10.0
    assert fs.description == "d" and fs.name == "P" and fs.units == u.K
    for f in ([1 + 5j, 2 + 7j], np.array(["2020-01-01", "2020-01-02"], dtype="datetime64[ns]")):
        with pytest.raises(ShapeError, match="frequency coordinate"):
            lp.FrequencySeries.from_xarray(xr.DataArray([1.0, 2.0], dims="f", coords={"f": ("f", f, {"units": "Hz"})}))
    hz = {"f": ("f", [1.0, 2.0], {"units": "Hz"})}
    with pytest.raises(ShapeError, match="navs"):
        lp.FrequencySeries.from_xarray(xr.DataArray([1.0, 2.0], dims="f", coords=hz, attrs={"navs": 2.5}))
    with pytest.raises(ShapeError, match="DataArray"):
        lp.FrequencySeries.from_xarray(xr.Dataset({"a": ("f", [1.0, 2.0])}))


# ------------------------------------------------ the library's own errors, naming the argument
def test_inputs_that_crashed_with_raw_errors_get_the_librarys_own():
    from astropy.time import Time

    from ltpda_py.core.errors import LtpdaError

    T = lp.TimeSeries([1.0, 2.0, 3.0], fs=1.0, name="T")

    def on_axis(t):
        return lambda: lp.TimeSeries.from_xarray(xr.DataArray(np.ones(len(t)), dims="time",
                                                              coords={"time": ("time", t, {"units": "s"})}))

    cases = {
        "da: the time coordinate 'time' is not strictly increasing": on_axis([5.0, 5.0, 5.0]),
        "is not strictly increasing": on_axis([2.0, 1.0]),
        "NaN": on_axis([0.0, np.nan]),
        "fs: ": lambda: lp.TimeSeries([1.0, 2.0], fs=10**400),
        "t0": lambda: lp.TimeSeries([1.0, 2.0], fs=1.0, t0=np.timedelta64(5, "s")),
        "epoch: ": lambda: lp.TimeSeries([1.0, 2.0], epoch=Time("2020-01-01T00:00:00", scale="local")),
        "da: expected an xarray": lambda: lp.TimeSeries.from_xarray(np.array([1.0, 2.0])),
        "path: ": lambda: lp.save(T, b"x.nc"),
    }
    for expect, make in cases.items():
        with pytest.raises(LtpdaError, match=expect.replace("(", r"\(")):
            make()
    # and what is fine stays fine: a TAI epoch is converted to UTC (astropy: 37 s in 2020)
    tai = lp.TimeSeries([1.0], epoch=Time("2020-01-01T00:00:00", scale="tai")).epoch
    assert tai == canonical_epoch(Time("2020-01-01T00:00:00", scale="tai").utc.isot + "Z")


def test_names_are_kept_or_refused_not_dropped():
    da = xr.DataArray([1.0, 2.0], dims="time", coords={"time": ("time", [0.0, 1.0], {"units": "s"})}, name=5)
    with pytest.raises(ShapeError, match="name 5 is not a string"):
        lp.TimeSeries.from_xarray(da)
    assert lp.TimeSeries.from_xarray(da, name="given").name == "given"
    gt = pytest.importorskip("gwpy.timeseries")
    g = gt.TimeSeries([1.0, 2.0, 3.0], sample_rate=1.0, t0=0, channel="L1:Y")
    assert lp.TimeSeries(g).name == "L1:Y"  # GWpy's own name for it: the channel
    with pytest.raises(ShapeError, match="value: a GWpy series"):
        lp.Constant(g)


@pytest.mark.parametrize("units, values, fs", [("milliseconds since 2020-01-01", [0.0, 250.0, 500.0], 4.0),
                                               ("hours since 2020-01-01", [0.0, 1.0, 2.0], None),
                                               ("msec", [0.0, 100.0, 200.0], 10.0)])
def test_cf_time_units_other_than_seconds_are_read(units, values, fs):
    """Oracle: the same axis spelt in seconds."""
    def axis(u_, v):
        return xr.DataArray(np.ones(3), dims="time", coords={"time": ("time", v, {"units": u_})})
    ts = lp.TimeSeries.from_xarray(axis(units, values))
    factor = {"milliseconds": 1e-3, "hours": 3600.0, "msec": 1e-3}[units.split()[0]]
    ref = lp.TimeSeries.from_xarray(axis(units.replace(units.split()[0], "seconds") if "since" in units else "s",
                                         [v * factor for v in values]))
    assert ts.fs == ref.fs and ts.t0 == ref.t0 and ts.epoch == ref.epoch
    if fs is not None:
        assert ts.fs == fs


@pytest.mark.parametrize("units, step, seconds", [("days since 2020-01-01", 1, 86400),
                                                  ("minutes since 2020-01-01", 1, 60),
                                                  ("hours since 2020-01-01", 3, 10800),
                                                  ("days since 2020-01-01", 0.25, 21600)])
def test_daily_hourly_minutely_coordinates_give_fs_one_over_the_period(units, step, seconds):
    """Used to be refused ("does not determine fs"): 1/86400 Hz is no short decimal. Oracle:
    the period in seconds, by hand; 0.25 days used to give a 15-digit fs near 1/21600."""
    da = xr.DataArray(np.arange(10.0), dims="time",
                      coords={"time": ("time", step * np.arange(10.0), {"units": units})}, attrs={"units": "K"})
    ts = lp.TimeSeries.from_xarray(da)
    assert ts.fs == 1.0 / seconds and ts.t0 == 0.0 and ts.epoch == "2020-01-01T00:00:00Z"
    back = lp.TimeSeries.from_xarray(ts.to_xarray())
    assert back.fs == ts.fs and back.epoch == ts.epoch


@settings(max_examples=60, deadline=None)
@given(period=st.integers(1, 10**6), n=st.integers(2, 50))
def test_integer_second_periods_give_fs_exactly_one_over_the_period(period, n):
    da = xr.DataArray(np.zeros(n), dims="time",
                      coords={"time": ("time", period * np.arange(n, dtype=float),
                                       {"units": "seconds since 2000-01-01"})})
    assert lp.TimeSeries.from_xarray(da).fs == 1.0 / period


@settings(max_examples=80, deadline=None)
@given(scale=st.floats(min_value=1e-200, max_value=1e200, allow_nan=False),
       base=st.sampled_from([u.W, u.m / u.s**2, u.K, u.m / (u.kg * u.s**2), u.dimensionless_unscaled]))
def test_unit_strings_keep_the_exact_scale(scale, base):
    """astropy prints a scale to 6 digits: pi W was stored as '3.14159 W' and every conversion
    through it was off by 8e-7 (probe of session 12). Oracle: the float itself."""
    from ltpda_py.core.units import parse_unit, unit_str

    unit = u.CompositeUnit(scale, base.bases if hasattr(base, "bases") else [base],
                           base.powers if hasattr(base, "powers") else [1])
    back = parse_unit(unit_str(unit))
    assert back.scale == unit.scale and back.bases == unit.bases and back.powers == unit.powers


def test_a_scaled_unit_survives_save_and_load_exactly(tmp_path):
    unit = u.Unit(np.pi * u.W)
    ts = lp.TimeSeries(np.array([1.0, 2.0]), fs=1.0, units=unit, name="p")
    lp.save(ts, tmp_path / "p.nc")
    back = lp.load(tmp_path / "p.nc")
    assert back.units.scale == np.pi
    np.testing.assert_array_equal(back.to("W").y, ts.to("W").y)
    assert back.to("W").y[0] == np.pi  # 1 (pi W) is pi W, not 3.14159 W


# ------------------------------------------------ integers in mixed lists (session 13)
@settings(max_examples=60, deadline=None)
@given(k=st.integers(min_value=2**53 + 1, max_value=2**80), sign=st.sampled_from([1, -1]),
       where=st.sampled_from(["TimeSeries", "Constant", "operand"]))
def test_an_integer_float64_would_round_in_a_mixed_list_is_refused(k, sign, where):
    """``[2**60 + 1, 0.5]`` became float64 in numpy (rounded to 2**60) before any check, where an
    all-integer list is int64 and refused; now refused wherever it is not exact. Oracle:
    Python's own ``float(k) == k``."""
    values = [sign * k, 0.5]
    exact = float(sign * k) == sign * k
    make = {"TimeSeries": lambda: lp.TimeSeries(values, fs=1.0),
            "Constant": lambda: lp.Constant(values),
            "operand": lambda: lp.TimeSeries([1.0, 2.0], fs=1.0) * values}[where]
    if not -(2**63) <= sign * k < 2**64:  # beyond int64/uint64 numpy makes an object array: refused
        with pytest.raises(ShapeError, match="numeric"):
            make()
    elif exact:
        got = make()
        y = got.value if where == "Constant" else got.y
        assert float(y[0]) == sign * k
    else:
        with pytest.raises(ShapeError, match="cannot be held exactly"):
            make()


def test_nested_lists_and_numpy_integers_are_checked_too():
    with pytest.raises(ShapeError, match="cannot be held exactly"):
        lp.Constant([[0.5, 1.0], [np.int64(2**60 + 1), 2.0]])
    assert lp.Constant([[0.5, 1.0], [np.int64(2**60), 2.0]]).value[1, 0] == 2.0**60


def test_dsp_array_arguments_check_listed_integers_too():
    """dsp's array arguments (``dsp._args.real_values``) go through the same list check."""
    from ltpda_py.dsp._args import real_values

    with pytest.raises(ShapeError, match="cannot be held exactly"):
        real_values([2**60 + 1, 0.5], "t", "times in s")
    assert real_values([2**60, 0.5], "t", "times in s")[0] == 2.0**60
