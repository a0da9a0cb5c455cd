"""numpy functions and bad uncertainty types (issue 9, item 9, core part).

``np.mean(ts)`` and ``np.std(ts)`` call recorded operations (numpy's own numbers are the
oracle); everything else is one clear UnsupportedError that points to ``.y``.
"""

from __future__ import annotations

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.core.methods import numpy_functions


@pytest.fixture
def ts():
    return lp.TimeSeries([1.0, 2.0, 4.0, 8.0], fs=2.0, units="K", name="T")


def test_np_mean_is_the_recorded_mean(ts):
    m = np.mean(ts)
    assert isinstance(m, lp.Constant) and m.units == ts.units
    assert float(m) == np.mean([1.0, 2.0, 4.0, 8.0])
    assert m.history.op == "dsp.mean"
    assert lp.replay(m).value.tobytes() == m.value.tobytes()


def test_np_std_keeps_numpys_ddof(ts):
    raw = np.array([1.0, 2.0, 4.0, 8.0])
    assert float(np.std(ts)) == np.std(raw)  # numpy's default ddof=0
    assert float(np.std(ts, ddof=1)) == np.std(raw, ddof=1)
    assert np.std(ts).history.op == "dsp.std"


@pytest.mark.parametrize("call", [
    lambda ts: np.fft.fft(ts), lambda ts: np.sum(ts), lambda ts: np.concatenate([ts, ts]),
    lambda ts: np.cumsum(ts), lambda ts: np.allclose(ts, ts), lambda ts: np.mean(ts, axis=0),
    lambda ts: np.asarray(ts), lambda ts: np.array(ts), lambda ts: np.mean(lp.Constant(2.0)),
])
def test_everything_else_is_one_clear_error(ts, call):
    with pytest.raises(lp.UnsupportedError, match=r"\.y|not supported") as info:
        call(ts)
    assert isinstance(info.value, TypeError) and isinstance(info.value, lp.LtpdaError)
    assert "Traceback" not in str(info.value) and len(str(info.value).splitlines()) == 1


def test_error_names_the_raw_route_and_the_recorded_alternatives(ts):
    with pytest.raises(lp.UnsupportedError) as info:
        np.fft.fft(ts)
    text = str(info.value)
    assert "np.fft.fft" in text and "use .y" in text and "[K]" in text and "psd" in text
    assert {"np.mean", "np.std"} <= set(numpy_functions(lp.TimeSeries))


def test_raw_numpy_on_y_still_works(ts):
    np.testing.assert_array_equal(np.fft.fft(ts.y), np.fft.fft([1.0, 2.0, 4.0, 8.0]))


@pytest.mark.parametrize("dy", ["abc", b"x", 1 + 2j, [1j, 2j, 0, 0], {"a": 1}, [[1.0, 2.0]], True,
                                np.array(["a", "b", "c", "d"])])
def test_wrong_dy_gives_the_librarys_error_naming_dy(dy):
    with pytest.raises(lp.LtpdaError, match="dy"):
        lp.TimeSeries([1.0, 2.0, 3.0, 4.0], dy=dy)


def test_unrecordable_dy_names_dy():
    with pytest.raises(lp.LtpdaError, match="dy"):
        lp.TimeSeries([1.0, 2.0], dy=object())
