"""Epochs (issue 9, item 3): validated, one canonical spelling, never silently mixed.

Oracles: the calendar itself (Python's datetime arithmetic, numpy datetime64) and the known
UTC time of GPS second 1126259462 (GW150914: 2015-09-14 09:50:45 UTC, GPS-UTC = 17 s).
"""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

import ltpda_py as lp


@pytest.mark.parametrize("given, canonical", [
    ("2016-03-01", "2016-03-01T00:00:00Z"),
    ("2016-03-01T00:00:00", "2016-03-01T00:00:00Z"),
    ("2016-03-01T00:00:00Z", "2016-03-01T00:00:00Z"),
    ("2016-03-01 00:00:00.000Z", "2016-03-01T00:00:00Z"),
    ("2016-03-01T02:30:00+02:30", "2016-03-01T00:00:00Z"),
    ("2016-02-29T22:00:00-02:00", "2016-03-01T00:00:00Z"),
    ("2016-03-01T00:00:00.250Z", "2016-03-01T00:00:00.25Z"),
    ("2016-03-01T00:00:00.000000001Z", "2016-03-01T00:00:00.000000001Z"),
    (dt.datetime(2016, 3, 1, 1, tzinfo=dt.timezone(dt.timedelta(hours=1))), "2016-03-01T00:00:00Z"),
    (dt.datetime(2016, 3, 1, 0, 0, 0, 500000), "2016-03-01T00:00:00.5Z"),
    (np.datetime64("2016-03-01T00:00:00.123456789"), "2016-03-01T00:00:00.123456789Z"),
])
def test_epochs_are_normalised_to_one_spelling(given, canonical):
    ts = lp.TimeSeries([1.0], epoch=given)
    assert ts.epoch == canonical
    # the same instant always gives the same history node
    assert ts.history.id == lp.TimeSeries([1.0], epoch=canonical).history.id


def test_astropy_time_epoch_gps():
    from astropy.time import Time

    ts = lp.TimeSeries([1.0], epoch=Time(1126259462, format="gps"))
    assert ts.epoch == "2015-09-14T09:50:45Z"


@pytest.mark.parametrize("bad", ["not a date", "2016-02-30", "2016-13-01", "2016-03-01T25:00:00",
                                 "2016-12-31T23:59:60Z", "2016-03-01T00:00:00.0000000001Z", "20160301",
                                 "2016-03-01T00:00:00+24:00", 12, 1.5e9, np.datetime64("NaT")])
def test_invalid_epochs_are_refused_naming_the_argument(bad):
    with pytest.raises(lp.ShapeError, match="epoch"):
        lp.TimeSeries([1.0], epoch=bad)


def test_series_with_different_epochs_are_not_added():
    a = lp.TimeSeries([1.0, 2.0], epoch="2016-01-01T00:00:00Z", name="a")
    b = lp.TimeSeries([1.0, 2.0], epoch="2020-01-01T00:00:00Z", name="b")
    for op in (lambda: a + b, lambda: a * b, lambda: b - a, lambda: np.hypot(a, b)):
        with pytest.raises(lp.ShapeError, match="epochs differ"):
            op()


def test_same_instant_in_another_spelling_combines():
    a = lp.TimeSeries([1.0, 2.0], epoch="2016-01-01T01:00:00+01:00", name="a")
    b = lp.TimeSeries([3.0, 4.0], epoch="2016-01-01", name="b")
    out = a + b
    assert out.epoch == "2016-01-01T00:00:00Z"
    np.testing.assert_array_equal(out.y, [4.0, 6.0])


@pytest.mark.parametrize("order", ["epoch_first", "epoch_second"])
def test_a_series_without_epoch_takes_its_partners(order):
    a = lp.TimeSeries([1.0, 2.0], epoch="2016-01-01", name="a")
    rel = lp.TimeSeries([3.0, 4.0], name="rel")
    out = a + rel if order == "epoch_first" else rel + a
    assert out.epoch == "2016-01-01T00:00:00Z"
    assert lp.replay(out).epoch == out.epoch


def test_epoch_survives_save_load_and_replay(tmp_path):
    ts = lp.TimeSeries(np.arange(4.0), fs=2.0, t0=1.5, epoch="2016-03-01T12:00:00.5+00:00", units="K", name="T")
    lp.save(ts, tmp_path / "e.nc")
    back = lp.load(tmp_path / "e.nc")
    assert back.epoch == "2016-03-01T12:00:00.5Z"
    assert lp.replay(back).epoch == back.epoch
