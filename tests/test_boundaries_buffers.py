"""Buffer ownership (issue 9, item 4): nothing outside an object can change its data.

Each case would change an object under an unchanged history id; after the fix the write either
raises or does not reach the object, and the saved file still loads (no TamperError).
"""

from __future__ import annotations

import numpy as np
import pytest

import ltpda_py as lp


def _cannot_write(arr: np.ndarray) -> None:
    view = np.asarray(arr)
    with pytest.raises(ValueError, match="WRITEABLE"):
        view.setflags(write=True)


def _objects():
    ts = lp.TimeSeries(np.arange(6.0), fs=2.0, units="K", dy=0.5, name="ts")
    yield ts
    yield ts * 2.0  # an operation's own result (locked in place, no copy)
    yield lp.TimeSeries([1, 2, 3], name="from_ints")  # converted dtype
    yield lp.FrequencySeries([0.0, 1.0], [1.0 + 1j, 2.0], enbw=[0.1, 0.2], navs=[1, 2], name="f")
    yield lp.XYData([0.0, 1.0], [2.0, 3.0], name="xy")
    yield lp.Constant([1.0, 2.0], units="m", name="c")
    yield lp.ParameterEstimate([1.0, 2.0], np.eye(2), ["a", "b"], name="p")
    yield lp.Collection([ts.with_name("member")], name="coll")["member"]


@pytest.mark.parametrize("obj", list(_objects()), ids=lambda o: o.name)
def test_no_array_of_an_object_can_be_made_writable(obj):
    for key, arr in obj._data_arrays().items():
        assert not arr.flags.writeable, key
        _cannot_write(arr)
        _cannot_write(arr[1:])  # views too


def test_history_blobs_cannot_be_made_writable():
    y = np.arange(5.0)
    ts = lp.TimeSeries(y, name="y")
    (blob,) = ts.history.node.blobs.values()
    _cannot_write(blob)


def test_read_only_view_of_a_caller_array_is_copied():
    base = np.arange(4.0)
    view = base.view()
    view.setflags(write=False)
    ts = lp.TimeSeries(view)
    base[0] = -5.0
    assert ts.y[0] == 0.0
    assert lp.replay(ts).y.tobytes() == ts.y.tobytes()


def test_caller_read_only_owner_is_copied():
    base = np.arange(4.0)
    base.setflags(write=False)  # the caller can switch it back on at any time
    ts = lp.TimeSeries(base)
    base.setflags(write=True)
    base[1] = 99.0
    assert ts.y[1] == 1.0


def test_memory_map_is_copied(tmp_path):
    path = tmp_path / "y.npy"
    np.save(path, np.arange(5.0))
    mm = np.load(path, mmap_mode="r")
    ts = lp.TimeSeries(mm, name="mm")
    del mm
    np.save(path, np.full(5, 7.0))  # rewrite the file in place
    with open(path, "r+b") as fh:  # and through the same inode as well
        fh.seek(-8, 2)
        fh.write(np.float64(-1.0).tobytes())
    np.testing.assert_array_equal(ts.y, np.arange(5.0))
    out = tmp_path / "ts.nc"
    lp.save(ts, out)
    back = lp.load(out)  # no TamperError: the data did not change under the hash
    np.testing.assert_array_equal(back.y, np.arange(5.0))


def test_unlocking_the_returned_array_is_refused_and_saved_file_stays_valid(tmp_path):
    ts = lp.TimeSeries(np.arange(3.0), units="K", name="T")
    with pytest.raises(ValueError):
        np.asarray(ts.y).setflags(write=True)
    lp.save(ts, tmp_path / "t.nc")
    assert lp.load(tmp_path / "t.nc").history.id == ts.history.id


def test_caller_array_left_writeable_and_copied_once():
    y = np.arange(1000.0)
    ts = lp.TimeSeries(y)
    assert y.flags.writeable
    assert not np.shares_memory(ts.y, y)
    (blob,) = ts.history.node.blobs.values()
    assert np.shares_memory(ts.y, blob)  # the recorded blob and the data are one copy


def test_operation_results_are_not_copied_again():
    a = lp.TimeSeries(np.arange(10.0), name="a")
    b = a * 3.0
    c = b.with_name("c")  # shares the result's buffer
    assert np.shares_memory(b.y, c.y)
    loaded_twice = lp.Collection([b.with_name("x"), b.with_name("z")])
    assert np.shares_memory(loaded_twice["x"].y, b.y)
