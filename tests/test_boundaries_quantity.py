"""astropy Quantity input (issue 9, item 1): units are carried, converted or refused, never dropped.

Oracle: astropy's own conversion (``Quantity.to_value``) and unit algebra.
"""

from __future__ import annotations

import astropy.units as u
import numpy as np
import pytest

import ltpda_py as lp


@pytest.fixture
def q_mk():
    return np.array([1.0, -2.5, 3.25]) * u.mK


def test_quantity_data_keep_their_unit_and_values_exactly(q_mk):
    ts = lp.TimeSeries(q_mk, fs=2.0, name="T")
    assert ts.units == u.mK
    assert ts.y.tobytes() == q_mk.value.tobytes()
    # the history is canonical: the same node as plain values with a unit string
    plain = lp.TimeSeries(q_mk.value, fs=2.0, units="mK", name="T")
    assert ts.history.id == plain.history.id
    assert lp.replay(ts).y.tobytes() == ts.y.tobytes()


def test_quantity_data_are_converted_to_the_units_argument(q_mk):
    ts = lp.TimeSeries(q_mk, units="K")
    assert ts.units == u.K
    np.testing.assert_allclose(ts.y, q_mk.to_value(u.K), rtol=1e-15, atol=0)
    np.testing.assert_allclose(ts.y, [1e-3, -2.5e-3, 3.25e-3], rtol=1e-15)
    again = lp.replay(ts)
    assert again.y.tobytes() == ts.y.tobytes() and again.units == u.K


def test_incompatible_units_argument_is_refused_naming_it(q_mk):
    with pytest.raises(lp.UnitError, match="units") as info:
        lp.TimeSeries(q_mk, units="m")
    assert "mK" in str(info.value)


def test_uncertainty_as_quantity_is_converted_to_the_data_units():
    ts = lp.TimeSeries([1.0, 2.0], units="K", dy=[3.0, 4.0] * u.mK)
    np.testing.assert_allclose(ts.dy, [3e-3, 4e-3], rtol=1e-15)
    scalar = lp.TimeSeries(np.array([1.0, 2.0]) * u.K, dy=5 * u.mK)
    np.testing.assert_allclose(scalar.dy, [5e-3, 5e-3], rtol=1e-15)
    with pytest.raises(lp.UnitError, match="dy"):
        lp.TimeSeries([1.0, 2.0], units="K", dy=0.1 * u.m)
    with pytest.raises(lp.UnitError, match="dy"):
        lp.TimeSeries([1.0, 2.0], dy=0.1 * u.K)  # dimensionless data, uncertainty in K


def test_constant_and_other_constructors_accept_quantities():
    c = lp.Constant(2 * u.s)
    assert c.units == u.s and float(c) == 2.0
    assert lp.Constant(1500 * u.ms, units="s").value == pytest.approx(1.5, rel=1e-15)
    f = lp.FrequencySeries(np.array([0.0, 1.0, 2.0]) * u.kHz, np.ones(3) * u.m / u.Hz ** 0.5)
    np.testing.assert_array_equal(f.f, [0.0, 1000.0, 2000.0])
    assert f.units == u.m / u.Hz ** 0.5
    xy = lp.XYData(np.array([1.0, 2.0]) * u.cm, np.array([3.0, 4.0]) * u.N, xunits="m")
    np.testing.assert_allclose(xy.x, [0.01, 0.02], rtol=1e-15)
    assert xy.xunits == u.m and xy.units == u.N
    ts = lp.TimeSeries([1.0, 2.0], fs=10 * u.Hz, t0=2 * u.min)
    assert ts.fs == 10.0 and ts.t0 == 120.0
    with pytest.raises(lp.UnitError, match="fs"):
        lp.TimeSeries([1.0, 2.0], fs=10 * u.m)


@pytest.mark.parametrize("make", [
    lambda ts, q: ts * q, lambda ts, q: q * ts, lambda ts, q: np.multiply(ts, q),
    lambda ts, q: ts / q, lambda ts, q: q / ts,
])
def test_quantity_operands_multiply_with_exact_units(make):
    ts = lp.TimeSeries([1.0, 2.0, 4.0], units="K", name="T")
    q = 2 * u.s
    out = make(ts, q)
    oracle = make(np.array([1.0, 2.0, 4.0]) * u.K, q)  # astropy's algebra
    assert out.units == oracle.unit
    np.testing.assert_array_equal(out.y, oracle.value)
    back = lp.replay(out)
    assert back.y.tobytes() == out.y.tobytes() and back.units == out.units


def test_quantity_operands_add_after_conversion():
    ts = lp.TimeSeries([1.0, 2.0], units="K", name="T")
    out = ts + 500 * u.mK
    np.testing.assert_allclose(out.y, [1.5, 2.5], rtol=1e-15)
    assert out.units == u.K
    assert lp.replay(out).y.tobytes() == out.y.tobytes()
    with pytest.raises(lp.UnitError, match="not convertible"):
        ts + 1 * u.m
    right = (500 * u.mK) + ts  # the left operand's units, as for two series
    assert right.units == u.mK
    np.testing.assert_allclose(right.y, [1500.0, 2500.0], rtol=1e-15)


def test_quantity_where_plain_numbers_are_recorded_is_refused():
    ts = lp.TimeSeries(np.arange(8.0), fs=1.0, units="K")
    with pytest.raises(lp.UnitError, match="Quantity"):
        lp.apply_ufunc("add", ts, np.ones(8) * u.K)  # a parameter, not an operator: no silent strip
    with pytest.raises(lp.UnitError, match="Quantity"):
        lp.ParameterEstimate(np.array([1.0]) * u.m, [[1.0]], ["a"])


def test_masked_array_is_refused():
    y = np.ma.masked_array([1.0, 2.0, 3.0], mask=[False, True, False])
    with pytest.raises(lp.ShapeError, match="mask"):
        lp.TimeSeries(y)
