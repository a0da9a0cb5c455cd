"""Plots of series and collections (views: nothing is recorded).

Oracles: the matplotlib objects themselves (scales, labels, line data, number of axes) and
the PNG signature of the saved file.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.dsp.plot import plot


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def objs():
    x = lp.noise.white(fs=10.0, nsecs=100.0, sigma=1.0, units="m", seed=1, name="x")
    y = lp.waveform.sine(fs=10.0, nsecs=100.0, f=0.2, units="m", name="y")
    p = lp.dsp.spectral.psd(x, nfft=256)
    r = lp.dsp.filters.iir(order=4, fc=1.0, fs=10.0).response(np.logspace(-2, 0.6, 50))
    return x, y, p, r


def test_time_series_on_one_axis_with_units(objs) -> None:
    x, y, _, _ = objs
    fig = x.plot(y)
    (ax,) = fig.axes
    assert ax.get_xlabel() == "Time [s]" and "m" in ax.get_ylabel()
    lines = ax.get_lines()
    assert [ln.get_label() for ln in lines] == ["x", "y"]
    np.testing.assert_array_equal(lines[0].get_xdata(), x.t)
    np.testing.assert_array_equal(lines[1].get_ydata(), y.y)
    assert ax.get_xscale() == "linear"


def test_spectrum_is_log_log_and_drops_dc(objs) -> None:
    _, _, p, _ = objs
    fig = p.plot()
    (ax,) = fig.axes
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    assert ax.get_xlabel() == "Frequency [Hz]"
    assert "Hz" in ax.get_ylabel()
    line = ax.get_lines()[0]
    assert line.get_xdata()[0] > 0 and line.get_xdata().size == np.count_nonzero(p.f > 0)


def test_complex_response_gets_magnitude_and_phase(objs) -> None:
    _, _, _, r = objs
    fig = r.plot()
    mag, ph = fig.axes
    assert mag.get_yscale() == "log" and mag.get_xscale() == "log"
    assert ph.get_ylabel() == "Phase [deg]"
    np.testing.assert_allclose(mag.get_lines()[0].get_ydata(), np.abs(r.y))
    np.testing.assert_allclose(ph.get_lines()[0].get_ydata(), np.degrees(np.angle(r.y)))


def test_collection_mixed_kinds_get_panels_and_save_png(objs, tmp_path) -> None:
    x, y, p, r = objs
    col = lp.Collection([x, y, p, r, lp.Constant(1.0, name="k")])
    path = tmp_path / "fig.png"
    fig = col.plot(save=path, title="all")
    assert len(fig.axes) == 4  # time, spectrum, magnitude, phase; the Constant is skipped
    assert fig.axes[0].get_title() == "all"
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_given_axes_and_options(objs) -> None:
    _, _, p, _ = objs
    fig, ax = plt.subplots()
    out = plot(p, ax=ax, logy=False, lw=3)
    assert out is fig and ax.get_yscale() == "linear" and ax.get_lines()[0].get_linewidth() == 3
    dy = lp.TimeSeries(np.ones(10), fs=1.0, dy=0.1, name="d")
    fig2 = dy.plot()
    assert fig2.axes[0].collections  # y ± dy band


def test_plot_errors_and_no_history(objs) -> None:
    x, _, _, r = objs
    with pytest.raises(TypeError, match="cannot plot"):
        plot(lp.Constant(1.0))
    with pytest.raises(ValueError, match="nothing to plot"):
        plot()
    _, ax = plt.subplots()
    with pytest.raises(ValueError, match="2 axes"):
        plot(r, ax=ax)
    before = x.history.id
    x.plot()
    assert x.history.id == before


def test_xydata_axis_carries_its_units() -> None:
    xy = lp.XYData([1.0, 2.0, 3.0], [2.0, 4.0, 5.0], xunits="K", units="W", name="P(T)")
    fig = xy.plot()
    ax = fig.axes[0]
    assert "K" in ax.get_xlabel() and "W" in ax.get_ylabel()
    assert [ln.get_label() for ln in ax.get_lines()] == ["P(T)"]
