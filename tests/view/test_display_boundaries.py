"""Plots and notebook displays at their boundaries: complex data, epochs, units, labels, log axes,
and the digits/units shown in reprs and HTML.

Oracles: the objects' own fields (y, epoch, units, dy, x, t0, input_units), read back from the
matplotlib objects (labels, line and band data) and from the HTML (html.parser).
"""

from __future__ import annotations

from html.parser import HTMLParser

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.core.errors import ShapeError
from ltpda_py.core.estimate import make_estimate
from ltpda_py.dsp.plot import plot


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _legend(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


class _Rows(HTMLParser):
    """The <th>/<td> pairs of an HTML table, as text."""

    def __init__(self) -> None:
        super().__init__()
        self.cells: list[tuple[str, str]] = []
        self._tag: str | None = None

    def handle_starttag(self, tag, attrs):
        self._tag = tag if tag in ("th", "td") else None
        if tag in ("th", "td"):
            self.cells.append((tag, ""))

    def handle_endtag(self, tag):
        self._tag = None

    def handle_data(self, data):
        if self._tag is not None:
            tag, text = self.cells[-1]
            self.cells[-1] = (tag, text + data)

    def rows(self) -> dict[str, str]:
        out, key = {}, None
        for tag, text in self.cells:
            if tag == "th":
                key = text
            elif key is not None:
                out[key] = text
                key = None
        return out


def _html_rows(obj) -> dict[str, str]:
    p = _Rows()
    p.feed(obj._repr_html_())
    return p.rows()


# --- plotting ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("make", [
    lambda y: lp.TimeSeries(y, fs=1.0, units="V", name="c"),
    lambda y: lp.XYData([1.0, 2.0, 3.0], y, xunits="m", units="V", name="c"),
])
def test_complex_series_drawn_as_real_and_imaginary_parts(make) -> None:
    obj = make(np.array([1 + 2j, 3 - 1j, 5j]))
    fig = plot(obj)
    re_ax, im_ax = fig.axes
    np.testing.assert_array_equal(re_ax.get_lines()[0].get_ydata(), obj.y.real)
    np.testing.assert_array_equal(im_ax.get_lines()[0].get_ydata(), obj.y.imag)
    assert re_ax.get_ylabel().startswith("Real part") and im_ax.get_ylabel().startswith("Imaginary part")
    assert "V" in im_ax.get_ylabel()


def test_time_axis_names_the_epoch() -> None:
    ts = lp.TimeSeries(np.zeros(4), fs=1.0, t0=10.0, units="K", name="a", epoch="2016-03-01T12:00:00Z")
    ax = plot(ts).axes[0]
    assert ax.get_xlabel() == f"Time [s] since {ts.epoch}"
    np.testing.assert_array_equal(ax.get_lines()[0].get_xdata(), ts.t)


def test_overlay_of_different_epochs_is_refused() -> None:
    a = lp.TimeSeries(np.zeros(4), fs=1.0, units="K", name="a", epoch="2016-03-01T12:00:00Z")
    b = lp.TimeSeries(np.ones(4), fs=1.0, units="K", name="b", epoch="2016-03-02T12:00:00Z")
    with pytest.raises(ShapeError, match="epochs differ"):
        plot(a, b)


def test_convertible_units_converted_to_first_and_incompatible_split() -> None:
    a = lp.TimeSeries(np.ones(4), fs=1.0, units="K", name="a")
    b = lp.TimeSeries(np.ones(4) * 1000, fs=1.0, units="mK", name="b")
    (ax,) = plot(a, b).axes
    np.testing.assert_allclose(ax.get_lines()[1].get_ydata(), b.to("K").y)
    assert "K" in ax.get_ylabel() and "mixed" not in ax.get_ylabel()
    assert _legend(ax) == ["a", "b (from mK)"]
    w = lp.TimeSeries(np.ones(4) * 7, fs=1.0, units="W", name="w")
    axes = plot(a, w).axes
    assert len(axes) == 2 and "W" in axes[1].get_ylabel()
    np.testing.assert_array_equal(axes[1].get_lines()[0].get_ydata(), w.y)


def test_legend_labels_qualified_by_collection_path() -> None:
    x1 = lp.TimeSeries(np.ones(3), fs=1, units="K", name="T1")
    x2 = lp.TimeSeries(2 * np.ones(3), fs=1, units="K", name="T1")
    run1, run2 = lp.Collection([x1], name="run1"), lp.Collection([x2], name="run2")
    assert _legend(plot(run1, run2).axes[0]) == ["run1/T1", "run2/T1"]
    assert _legend(plot(lp.Collection([run1, run2], name="all")).axes[0]) == ["run1/T1", "run2/T1"]


def test_underscore_name_is_in_the_legend() -> None:
    a = lp.TimeSeries(np.ones(3), fs=1, units="K", name="_raw")
    b = lp.TimeSeries(np.zeros(3), fs=1, units="K", name="cal")
    assert _legend(plot(lp.Collection([a, b], name="c")).axes[0]) == ["_raw", "cal"]


def test_dollar_in_name_and_title_drawn_literally(tmp_path) -> None:
    ts = lp.TimeSeries(np.ones(3), fs=1, units="K", name=r"T$\heater$1")
    fig = plot(ts, title="run $x$", save=tmp_path / "p.png")
    ax = fig.axes[0]
    text = ax.get_legend().get_texts()[0]
    assert text._preprocess_math(text.get_text()) == (ts.name, False)  # literal, no mathtext
    assert ax.title._preprocess_math(ax.title.get_text()) == ("run $x$", False)


def test_linear_x_auto_log_y_considers_dc_sample() -> None:
    fs = lp.FrequencySeries([0.0, 1.0, 2.0, 3.0], [-5.0, 1.0, 3.0, 2.0], units="K")
    ax = plot(fs, logx=False).axes[0]
    assert ax.get_yscale() == "linear"
    np.testing.assert_array_equal(ax.get_lines()[0].get_xydata(), np.c_[fs.f, fs.y])


def test_forced_log_y_notes_hidden_non_positive_values() -> None:
    ts = lp.TimeSeries(np.array([1.0, -2.0, 0.0, 3.0]), fs=1.0, units="K", name="t")
    ax = plot(ts, logy=True).axes[0]
    assert "2 ≤ 0" in _legend(ax)[0]


def test_log_error_band_clipped_not_dropped() -> None:
    fs = lp.FrequencySeries([1.0, 2.0, 3.0], [1.0, 1.0, 1.0], dy=[0.5, 2.0, 0.5], units="K")
    ax = plot(fs).axes[0]
    assert ax.get_yscale() == "log"
    v = ax.collections[0].get_paths()[0].vertices
    assert np.all(np.isfinite(v)) and np.all(v[:, 1] > 0)
    at2 = v[v[:, 0] == 2.0, 1]
    assert at2.max() == pytest.approx(3.0) and at2.min() < 1.0  # band drawn at 2 Hz, lower edge clipped


def test_complex_frequency_series_uncertainty_shaded_on_magnitude() -> None:
    fs = lp.FrequencySeries([1.0, 2.0, 3.0], np.array([1 + 1j, 2j, 3.0]), dy=[0.1, 0.1, 0.1], units="K")
    mag, _ = plot(fs).axes
    v = mag.collections[0].get_paths()[0].vertices
    assert v[:, 1].max() == pytest.approx(3.1)


def test_infinite_samples_are_noted_in_the_legend() -> None:
    ts = lp.TimeSeries(np.array([1.0, 2.0, np.inf, 2.0]), fs=1, units="K", name="t")
    assert _legend(plot(ts).axes[0]) == ["t (1 inf not drawn)"]


# --- reprs and HTML ------------------------------------------------------------------------------------

def test_parameter_estimate_shows_parameter_units() -> None:
    pe = make_estimate([1.0, 2e-3], np.diag([0.01, 1e-8]), names=["A", "tau"], units=["m", "s"], chi2=3.0, dof=2)
    rows = _html_rows(pe)
    assert rows["A"] == "1 ± 0.1 m" and rows["tau"] == "0.002 ± 0.0001 s"
    assert "A=1±0.1 m" in repr(pe) and "tau=0.002±0.0001 s" in repr(pe)


def test_state_space_model_shows_port_units() -> None:
    m = lp.StateSpaceModel(np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[0.0]]), dt=None,
                           inputs=["H1"], outputs=["T1"], states=["s"], input_units=["W"], output_units=["K"],
                           state_units=["K"], name="m")
    rows = _html_rows(m)
    assert rows["inputs"] == "H1 [W]" and rows["outputs"] == "T1 [K]"
    assert "H1 [W]" in repr(m) and "T1 [K]" in repr(m)


def test_time_series_t0_shown_with_round_trip_digits() -> None:
    a = lp.TimeSeries(np.zeros(10), fs=10.0, t0=1234567.4, units="K", name="a")
    rows = _html_rows(a)
    assert float(rows["t0"].split()[0]) == a.t0 and float(rows["fs"].split()[0]) == a.fs
    assert float(rows["duration"].split()[0]) == a.nsecs
    assert f"t0={a.t0!r} s" in repr(a)


def test_xydata_range_is_min_to_max() -> None:
    xy = lp.XYData([5.0, 1.0, 9.0], [1.0, 2.0, 3.0], xunits="m", units="N", name="xy")
    assert _html_rows(xy)["range"] == f"{xy.x.min():g} … {xy.x.max():g} m"
