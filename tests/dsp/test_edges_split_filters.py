"""LTPDA's split end conventions (issue 12 item 7), unstable filters and empty series (issue 9).

Oracles: LTPDA ``ao/split`` (end 0 = to the end, negative end counts from the end), numpy
slicing, the poles of the sections computed by numpy.roots, scipy.signal.sosfilt.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.signal as ss
from hypothesis import given, settings
from hypothesis import strategies as st

import ltpda_py as lp
from ltpda_py.dsp.filters import Filter, poles


@pytest.fixture
def ts():
    return lp.TimeSeries(np.arange(100.0), fs=2.0, t0=10.0, units="m", name="x")


# ------------------------------------------------------------------------ split
def test_split_end_zero_means_to_the_end(ts) -> None:
    a = lp.split(ts, times=[20.0, 0.0])  # from t = 20 s (sample 20) to the end
    np.testing.assert_array_equal(a.y, ts.y[20:])
    assert a.t0 == 20.0
    b = lp.split(ts, samples=[30, 0])
    np.testing.assert_array_equal(b.y, ts.y[30:])


def test_split_negative_end_counts_from_the_end(ts) -> None:
    a = lp.split(ts, times=[20.0, -5.0])  # data end at 60 s: to 55 s
    np.testing.assert_array_equal(a.y, ts.y[20:90])
    b = lp.split(ts, samples=[0, -10])
    np.testing.assert_array_equal(b.y, ts.y[:90])
    parts = lp.split(ts, times=[[10.0, 15.0], [50.0, 0.0]])
    np.testing.assert_array_equal(parts["x_1"].y, ts.y[80:])


def test_split_ordinary_intervals_unchanged_and_negative_times_on_negative_axis() -> None:
    neg = lp.TimeSeries(np.arange(40.0), fs=1.0, t0=-20.0, name="n")
    a = lp.split(neg, times=[-10.0, 0.0])  # an ordinary interval ending at t = 0
    np.testing.assert_array_equal(a.y, np.arange(10.0, 20.0))
    b = lp.split(neg, times=[-18.0, -2.0])
    np.testing.assert_array_equal(b.y, np.arange(2.0, 18.0))


def test_split_end_conventions_refuse_what_leaves_nothing(ts) -> None:
    with pytest.raises(lp.ShapeError):
        lp.split(ts, times=[58.0, -5.0])  # 55 s is before 58 s
    with pytest.raises(lp.ShapeError):
        lp.split(ts, samples=[95, -10])


def test_split_with_end_convention_replays(ts) -> None:
    a = lp.split(ts, times=[20.0, -5.0])
    np.testing.assert_array_equal(lp.replay(a).y, a.y)


# ------------------------------------------------------------------------ unstable filters
UNSTABLE = [[1.0, 0.0, 0.0, 1.0, -3.0, 2.25]]  # double pole at z = 1.5


def test_unstable_filter_refused_when_made() -> None:
    assert np.allclose(np.abs(poles(np.array(UNSTABLE))), 1.5)
    assert np.allclose(np.abs(np.roots([1.0, -3.0, 2.25])), 1.5)  # numpy's roots agree
    with pytest.raises(lp.ShapeError, match="unstable.*allow_unstable"):
        Filter(sos=UNSTABLE, fs=1.0)


def test_unstable_filter_allowed_explicitly_but_never_gives_silent_inf() -> None:
    flt = Filter(sos=UNSTABLE, fs=1.0, allow_unstable=True)
    short = lp.TimeSeries(np.r_[1.0, np.zeros(9)], fs=1.0, name="imp")
    y = short.filter(flt)  # grows but stays finite over 10 samples
    np.testing.assert_allclose(y.y, ss.sosfilt(np.array(UNSTABLE), short.y.copy()), rtol=1e-12)
    long = lp.TimeSeries(np.ones(5000), fs=1.0, name="x")
    with pytest.raises(lp.ShapeError, match="inf/NaN"):
        long.filter(flt)
    assert flt.design["allow_unstable"] is True
    np.testing.assert_array_equal(lp.replay(y).y, y.y)


def test_stable_and_marginal_filters_accepted() -> None:
    Filter(sos=[[1.0, 0.0, 0.0, 1.0, -1.0, 0.0]], fs=1.0)  # integrator: pole on the circle
    flt = lp.dsp.filters.iir(order=6, fc=0.1, fs=1.0)
    assert np.all(np.abs(poles(flt.sos)) < 1)
    with pytest.raises(lp.ShapeError, match="allow_unstable"):
        Filter(sos=UNSTABLE, fs=1.0, allow_unstable="yes")


# ------------------------------------------------------------------------ empty series
@pytest.mark.parametrize("call", [
    lambda e: e.mean(), lambda e: e.std(), lambda e: e.rms(), lambda e: e.detrend(),
    lambda e: e.filter(lp.dsp.filters.iir(order=2, fc=0.1, fs=1.0)),
    lambda e: e.filtfilt(lp.dsp.filters.iir(order=2, fc=0.1, fs=1.0)),
])
def test_empty_series_gives_one_clear_error(call) -> None:
    e = lp.TimeSeries(np.zeros(0), fs=1.0, name="e")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(lp.ShapeError, match="empty"):
            call(e)


# ------------------------------------------------------------------------ property: split = slicing
@settings(max_examples=60, deadline=None)
@given(n=st.integers(2, 60), i0=st.integers(0, 59), end=st.integers(-60, 60))
def test_split_samples_with_ltpda_end_conventions_is_python_slicing(n, i0, end) -> None:
    ts = lp.TimeSeries(np.arange(float(n)), fs=1.0, name="p")
    # LTPDA's rule: end <= 0 and end <= start means "from the end" (0: the end itself)
    stop = end if (end > i0 or end > 0) else n + end
    if 0 <= i0 < stop <= n:
        np.testing.assert_array_equal(lp.split(ts, samples=[i0, end]).y, np.arange(float(n))[i0:stop])
    else:
        with pytest.raises(lp.ShapeError):
            lp.split(ts, samples=[i0, end])
