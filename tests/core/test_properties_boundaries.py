"""Property tests of the core boundaries (issue 9): construction, arithmetic and replay.

Random series (lengths 0-1000, units with rational powers, unicode and long names):

* construction keeps the values bit for bit, the unit exactly, the name, and owns its buffers;
  a Quantity gives the same history node as plain values with the unit's string;
* arithmetic follows numpy on the raw arrays and astropy's unit algebra (the oracles);
* random chains of scale / offset / add / multiply / to(units) / with_name replay bit-exactly,
  and re-recording gives the same node ids; the values agree with a numpy evaluation of the
  same chain on the raw arrays, with astropy's conversion factors;
* to_xarray -> from_xarray is exact; from the coordinate alone it gives a grid that reproduces
  the coordinate to its rounding precision, or refuses.
"""

from __future__ import annotations

import astropy.units as u
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import ltpda_py as lp

SETTINGS = settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# (unit, a unit convertible to it) — rational powers included
UNIT_PAIRS = [("", "%"), ("K", "mK"), ("Hz(-1/2)", "kHz(-1/2)"), ("m / (Hz(1/2) s2)", "um / (Hz(1/2) s2)"),
              ("V Hz(-1/3)", "mV Hz(-1/3)"), ("W", "kW"), ("kg m2 s-3", "g m2 s-3"), ("K2 / Hz", "mK2 / Hz")]
values = st.floats(allow_nan=False, allow_infinity=False, width=64, min_value=-1e100, max_value=1e100)
# "." and ".." are refused as names (reserved path components; tested in tests/io/test_files_boundaries.py)
names = st.one_of(st.text(st.characters(blacklist_categories=("Cs", "Cc")), max_size=8),
                  st.text(st.characters(blacklist_categories=("Cs", "Cc")), min_size=200, max_size=400)
                  ).filter(lambda s: s not in (".", ".."))


@st.composite
def raw_series(draw):
    n = draw(st.integers(0, 1000))
    y = draw(hnp.arrays(np.float64, n, elements=values))
    unit, alt = draw(st.sampled_from(UNIT_PAIRS))
    fs = draw(st.floats(1e-3, 1e5, allow_nan=False))
    return y, unit, alt, fs, draw(names)


@SETTINGS
@given(raw_series())
def test_construction_invariants(raw):
    y, unit, _, fs, name = raw
    ts = lp.TimeSeries(y, fs=fs, units=unit, name=name)
    assert ts.y.tobytes() == y.tobytes() and len(ts) == y.size
    assert ts.units == (u.Unit(unit) if unit else u.dimensionless_unscaled)
    assert ts.name == name and ts.fs == fs
    with pytest.raises(ValueError):
        np.asarray(ts.y).setflags(write=True)
    q = lp.TimeSeries(y * (u.Unit(unit) if unit else u.dimensionless_unscaled), fs=fs, name=name)
    assert q.history.id == ts.history.id and q.units == ts.units


@SETTINGS
@given(raw_series())
def test_arithmetic_follows_numpy_and_astropy(raw):
    y, unit, _, fs, name = raw
    ts = lp.TimeSeries(y, fs=fs, units=unit, name=name)
    unit_q = u.Unit(unit) if unit else u.dimensionless_unscaled
    with np.errstate(over="ignore", invalid="ignore"):
        prod, total, ratio = ts * ts, ts + ts, ts / ts
        expect_prod, expect_total = y * y, y + y
    assert prod.y.tobytes() == expect_prod.tobytes()
    assert total.y.tobytes() == expect_total.tobytes()
    assert prod.units == unit_q * unit_q and total.units == unit_q
    assert ratio.units.physical_type == "dimensionless"


# --------------------------------------------------------------------------- random chains
steps = st.lists(st.tuples(st.sampled_from(["scale", "offset", "add", "multiply", "to", "with_name"]),
                           st.floats(-1e3, 1e3, allow_nan=False), names), max_size=8)


@SETTINGS
@given(raw_series(), steps, st.integers(0, 2**32 - 1))
def test_random_chains_replay_bit_exactly(raw, chain, seed):
    y, unit, alt, fs, name = raw
    y = np.clip(y, -1e6, 1e6)  # keep the chain finite
    other = np.random.default_rng(seed).standard_normal(y.size)
    x = lp.TimeSeries(y, fs=fs, units=unit, name=name)
    partner = lp.TimeSeries(other, fs=fs, units=unit, name="partner")
    expect, expect_unit = y.copy(), u.Unit(unit) if unit else u.dimensionless_unscaled
    for kind, number, label in chain:
        if kind == "scale":
            x, expect = x * lp.Constant(number, name="k"), expect * number
        elif kind == "offset":
            x = x + lp.Constant(number, units=x.units, name="c")
            expect = expect + number
        elif kind == "add":
            if not partner.units.is_equivalent(x.units):
                with pytest.raises(lp.UnitError):
                    x + partner  # refused, not silently added
                continue
            factor = partner.units.to(x.units)  # astropy's factor, applied as the library does
            x = x + partner
            expect = expect + (other * factor if factor != 1.0 else other)
        elif kind == "multiply":
            x, expect = x * partner, expect * other
            expect_unit = expect_unit * partner.units
        elif kind == "to":
            ratio = u.Unit(alt) / u.Unit(unit) if unit else u.Unit(alt)  # e.g. mK / K, or %
            target = x.units * ratio
            factor = x.units.to(target)
            x = x.to(target)
            if factor != 1.0:
                expect = expect * factor
            expect_unit = target
        else:
            x = x.with_name(label)
    assert x.units.is_equivalent(expect_unit) and x.units.to(expect_unit) == pytest.approx(1.0, rel=1e-12)
    np.testing.assert_allclose(x.y, expect, rtol=1e-12, atol=1e-300)
    again = lp.replay(x)
    assert again.y.tobytes() == x.y.tobytes() and again.units == x.units and again.name == x.name
    assert lp.replay(x, rerecord=True).history.id == x.history.id


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(raw_series(), st.floats(-1e6, 1e6, allow_nan=False))
def test_xarray_round_trip_is_exact_or_refused(raw, t0):
    y, unit, _, fs, name = raw
    ts = lp.TimeSeries(y, fs=fs, t0=t0, units=unit, name=name)
    da = ts.to_xarray()
    back = lp.TimeSeries.from_xarray(da)  # attributes present: exact
    assert (back.fs, back.t0, back.units, back.name) == (fs, t0, ts.units, name)
    assert back.y.tobytes() == y.tobytes()
    if y.size < 2:
        return
    da.attrs = {"units": unit}  # the coordinate alone: a grid that reproduces it, or a refusal
    t = da["time"].values
    try:
        alone = lp.TimeSeries.from_xarray(da)
    except lp.ShapeError as exc:
        assert "fs" in str(exc)
        return
    grid = alone.t0 + np.arange(y.size) / alone.fs
    assert np.max(np.abs(grid - t)) <= 8 * np.finfo(float).eps * np.max(np.abs(t))
    assert alone.t0 == t[0]
