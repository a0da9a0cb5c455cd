"""Boundaries of core objects and arithmetic found by the dsp/core probe (defects 10, 11, 19,
20 and 21 of its report): each was a silently wrong number, uncertainty or lost metadata.

Oracles: Python's exact integers, analytic derivatives (``d(a**b)/db = a**b ln a``) checked
against a central finite difference, ``cmath`` for the complex branch, and the original object's
fields for the xarray round trip.
"""

from __future__ import annotations

import cmath
import math

import astropy.units as u
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ltpda_py as lp
from ltpda_py import ShapeError, UnitError


# --- 10: integer operands beyond 2**53 ---------------------------------------------------
@pytest.mark.parametrize("operand", [2**60 + 1, np.int64(2**60 + 1), np.uint64(2**64 - 1),
                                     np.array([2**60 + 1, 3], dtype=np.int64), [2**60 + 1, 3],
                                     np.longdouble("0.1")])
@pytest.mark.parametrize("op", ["add", "multiply", "power", "radd"])
def test_arithmetic_refuses_operands_float64_would_round(operand, op):
    ts = lp.TimeSeries(np.zeros(2), name="z")
    with pytest.raises(ShapeError, match="float64 cannot hold exactly"):
        if op == "add":
            ts + operand
        elif op == "multiply":
            np.multiply(ts, operand)
        elif op == "power":
            ts ** operand
        else:
            np.add(operand, ts)
    with pytest.raises(ShapeError, match="float64 cannot hold exactly"):
        lp.Constant(1.0) * operand


@settings(max_examples=60, deadline=None)
@given(st.integers(min_value=-(2**63), max_value=2**63 - 1))
def test_big_integer_operands_are_exact_or_refused(v):
    ts = lp.TimeSeries(np.zeros(3), name="z")
    exact = int(float(v)) == v  # the oracle: Python's exact integers
    for operand in (v, np.int64(v)):
        if exact:
            r = ts + operand
            assert r.y.dtype == np.float64 and all(int(x) == v for x in r.y)
        else:
            with pytest.raises(ShapeError, match="float64 cannot hold exactly"):
                ts + operand


# --- 11: a plain dy beside Quantity data converted by units= ------------------------------
_AMBIGUOUS = [
    lambda dy: lp.TimeSeries([1.0, 2.0] * u.mK, units="K", dy=dy),
    lambda dy: lp.Constant(1.0 * u.mK, units="K", dy=dy),
    lambda dy: lp.FrequencySeries([1.0, 2.0], [1.0, 2.0] * u.mK, units="K", dy=dy),
    lambda dy: lp.XYData([1.0, 2.0], [1.0, 2.0] * u.mK, units="K", dy=dy),
]


@pytest.mark.parametrize("make", _AMBIGUOUS, ids=["TimeSeries", "Constant", "FrequencySeries", "XYData"])
def test_plain_dy_beside_converted_quantity_is_refused(make):
    with pytest.raises(UnitError, match=r"dy: .*ambiguous.*\[mK\].*\[K\].*Quantity"):
        make(0.1)
    # as a Quantity it is unambiguous: 0.1 mK = 1e-4 K
    obj = make(0.1 * u.mK)
    np.testing.assert_allclose(obj.dy, 1e-4, rtol=1e-15)


def test_plain_dy_is_kept_where_it_has_one_meaning():
    # without units=, or with the Quantity's own unit (or an equal one), dy is in the data's unit
    for kwargs in ({}, {"units": "mK"}):
        ts = lp.TimeSeries([1.0, 2.0] * u.mK, dy=[0.1, 0.2], **kwargs)
        assert ts.units == u.mK and ts.dy.tolist() == [0.1, 0.2]
    ts = lp.TimeSeries([1.0, 2.0] * (u.J / u.s), units="W", dy=0.1)
    assert ts.units == u.W and ts.dy.tolist() == [0.1, 0.1]
    xy = lp.XYData([1.0, 2.0] * u.ms, [1.0, 2.0], xunits="s", dy=0.1)  # x converted; dy belongs to y
    assert xy.dy.tolist() == [0.1, 0.1] and xy.x.tolist() == [0.001, 0.002]


# --- 19: a sampling frequency whose reciprocal overflows ---------------------------------
@pytest.mark.parametrize("fs", [1e-320, 5e-324, 5e-309])
def test_subnormal_fs_is_refused(fs):
    with pytest.raises(ShapeError, match="fs"):
        lp.TimeSeries([1.0, 2.0], fs=fs)
    with pytest.raises(ShapeError, match="fs"):
        lp.FrequencySeries([0.0, 1.0], [1.0, 2.0], fs=fs)


def test_fs_whose_time_span_overflows_is_refused():
    # 1/fs is finite, but 2/fs (nsecs) is not
    with pytest.raises(ShapeError, match="fs.*infinite"):
        lp.TimeSeries([1.0, 2.0], fs=6e-309)
    with pytest.raises(ShapeError, match="fs.*infinite"):
        lp.TimeSeries([1.0, 2.0], fs=2e-308, t0=1e308)  # the span is finite, t0 + span is not


@settings(max_examples=60, deadline=None)
@given(st.floats(min_value=5e-324, max_value=1e-290), st.integers(min_value=1, max_value=5))
def test_accepted_fs_gives_finite_times(fs, n):
    try:
        ts = lp.TimeSeries(np.ones(n), fs=fs)
    except ShapeError:
        assert not (math.isfinite(1.0 / fs) and math.isfinite(n / fs))
        return
    assert np.all(np.isfinite(ts.t)) and math.isfinite(ts.nsecs)
    assert ts.nsecs == n / fs


# --- 20: FrequencySeries / XYData to_xarray keep dy and the estimator metadata ------------
def _roundtrip_equal(back, f):
    np.testing.assert_array_equal(back.f, f.f)
    np.testing.assert_array_equal(back.y, f.y)
    np.testing.assert_array_equal(back.dy, f.dy)
    for key in ("enbw", "navs"):
        a, b = getattr(back, key), getattr(f, key)
        assert type(a) is type(b)
        np.testing.assert_array_equal(a, b)
        if isinstance(b, np.ndarray):
            assert a.dtype == b.dtype
    assert back.fs == f.fs and back.units == f.units
    assert back.name == f.name and back.description == f.description


def test_psd_round_trip_through_xarray_keeps_dy_enbw_navs_fs():
    rng = np.random.default_rng(0)
    p = lp.TimeSeries(rng.normal(size=1024), fs=10.0, units="m", name="x").psd(nfft=256, window="hanning")
    assert p.dy is not None and p.navs is not None and p.enbw is not None and p.fs == 10.0
    da = p.to_xarray()
    assert da.coords["dy"].attrs["ltpda_units"] == "m2 / Hz"
    _roundtrip_equal(lp.FrequencySeries.from_xarray(da), p)


def test_per_frequency_metadata_round_trip_through_xarray():
    f = lp.FrequencySeries([0.0, 0.5, 1.0], [1.0 + 1j, 2.0, 3.0], units="K2/Hz", dy=[0.1, 0.2, 0.3],
                           enbw=[0.5, 0.25, 0.125], navs=[3, 2, 1], fs=2.0, name="p", description="a spectrum")
    da = f.to_xarray()
    _roundtrip_equal(lp.FrequencySeries.from_xarray(da), f)
    # enbw given in mHz is converted to Hz
    da2 = da.assign_coords(enbw=("f", [500.0, 250.0, 125.0], {"units": "mHz"}))
    np.testing.assert_allclose(lp.FrequencySeries.from_xarray(da2).enbw, [0.5, 0.25, 0.125], rtol=1e-15)
    with pytest.raises(ShapeError, match="enbw"):
        lp.FrequencySeries.from_xarray(da.assign_attrs(enbw=0.5))  # both a coordinate and an attribute


def test_lpsd_round_trip_through_xarray():
    rng = np.random.default_rng(1)
    lpsd = lp.TimeSeries(rng.normal(size=2048), fs=4.0, units="V", name="v").lpsd()
    assert isinstance(lpsd.enbw, np.ndarray) and isinstance(lpsd.navs, np.ndarray)
    _roundtrip_equal(lp.FrequencySeries.from_xarray(lpsd.to_xarray()), lpsd)


def test_xydata_to_xarray_keeps_dy():
    xy = lp.XYData([1.0, 2.0], [3.0, 4.0], dy=[0.1, 0.2], units="N", name="xy")
    da = xy.to_xarray()
    assert da.coords["dy"].values.tolist() == [0.1, 0.2] and da.coords["dy"].dims == ("x",)
    assert da.coords["dy"].attrs["units"] == "N"


# --- 21: power, and the exponent's uncertainty ----------------------------------------------
def _central(fn, b, h=1e-6):
    return (fn(b + h) - fn(b - h)) / (2 * h)


@pytest.mark.parametrize("base", [-2.0, -0.5, 0.0])
def test_power_refuses_an_uncertain_exponent_where_no_derivative_exists(base):
    a = lp.TimeSeries([base, 2.0], name="a")
    b = lp.TimeSeries([0.0 if base == 0 else 2.0, 2.0], dy=[0.1, 0.1], name="b")
    with pytest.raises(ShapeError, match="power: .*no derivative in b"):
        a ** b
    with pytest.raises(ShapeError, match="power: .*no derivative in b"):
        lp.Constant(base) ** lp.Constant(0.0 if base == 0 else 3.0, dy=0.01)


def test_power_exponent_uncertainty_matches_first_order_propagation():
    a_vals, b_vals = np.array([-2.0, 2.0, 0.0, 3.0]), np.array([2.0, 2.0, 2.0, 1.5])
    da, db = np.array([0.05, 0.0, 0.0, 0.1]), np.array([0.0, 0.1, 0.1, 0.1])
    r = lp.TimeSeries(a_vals, dy=da, name="a") ** lp.TimeSeries(b_vals, dy=db, name="b")
    expected = []
    for a, b, sa, sb in zip(a_vals, b_vals, da, db):
        ga = b * a ** (b - 1)  # exact exponent where db = 0 (a < 0): only the base's term
        gb = 0.0 if sb == 0 or a == 0 else _central(lambda x, a=a: a ** x, b)
        expected.append(math.hypot(ga * sa, gb * sb))
    np.testing.assert_allclose(r.dy, expected, rtol=1e-8)


def test_power_of_a_complex_base_uses_the_principal_branch():
    base = np.array([-2.0 + 0j, 1j, 0.5 - 3j])
    r = lp.TimeSeries(base, name="z") ** lp.Constant(2.0, dy=0.1)
    expected = [abs(cmath.exp(2.0 * cmath.log(z)) * cmath.log(z)) * 0.1 for z in base]
    np.testing.assert_allclose(r.dy, expected, rtol=1e-12)


def test_power_exponent_uncertainty_in_scaled_dimensionless_units():
    # 200 ± 10 % is 2 ± 0.1: d(2**b)/db · 0.1 = 4 ln 2 · 0.1
    r = lp.Constant(2.0) ** lp.Constant(200.0, units="%", dy=10.0)
    assert r.value == 4.0
    np.testing.assert_allclose(r.dy, 4 * math.log(2) * 0.1, rtol=1e-14)
