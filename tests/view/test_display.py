"""Rich display (issue 13): HTML tables, escaped, and history drawings."""

from __future__ import annotations

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.cli import main
from ltpda_py.view.draw import node_label


def test_timeseries_html_has_the_facts():
    ts = lp.TimeSeries(np.zeros(100), fs=10.0, t0=5.0, units="mK", name="T1")
    html = ts._repr_html_()
    for text in ("TimeSeries", "T1", "mK", "100 samples", "10 Hz", "5 s", ts.history.id[:12]):
        assert text in html


def test_constant_html_shows_value_uncertainty_units():
    html = lp.Constant(123.19538263, units="K", dy=0.25)._repr_html_()
    assert "123.195 ± 0.25 K" in html


def test_html_escapes_names():
    ts = lp.TimeSeries([1.0, 2.0], fs=1.0, name="<script>alert(1)</script>")
    html = ts._repr_html_()
    assert "<script>" not in html and "&lt;script&gt;" in html


def test_collection_and_estimate_and_ssm_html():
    a = lp.TimeSeries([1.0, 2.0, 3.0], fs=1.0, units="m", name="a")
    coll = lp.Collection([a, lp.Constant(2.0, units="s", name="c")])
    html = coll._repr_html_()
    assert "members" in html and "a, c" in html
    fit = lp.TimeSeries(np.arange(10.0) * 2.0 + 1.0 + 0.01 * np.sin(np.arange(10)), fs=1.0, units="m").linfit()
    assert "±" in fit._repr_html_()
    m = lp.StateSpaceModel(np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]]), np.zeros((1, 1)),
                           inputs=["u"], outputs=["y"], states=["x"])
    assert "continuous" in m._repr_html_()
    assert "operation" in a.history._repr_html_()


def test_node_label_shows_operation_name_and_scalar_params():
    ts = lp.noise.white(fs=2.0, nsecs=4, sigma=1.0, seed=3, name="n")
    label = node_label(ts.history.node, max_params=10)
    assert label.splitlines()[0] == "noise.white"
    assert "“n”" in label and "fs=2.0" in label and "seed=3" in label


@pytest.mark.parametrize("fmt", ["svg", "png"])
def test_show_and_cli_draw(tmp_path, fmt):
    ts = (lp.noise.white(fs=1.0, nsecs=32, sigma=1.0, seed=1, name="n") * 2.0).psd()
    drawing = lp.show(ts)
    assert drawing._repr_svg_().lstrip().startswith("<?xml")
    path = drawing.save(tmp_path / f"h.{fmt}")
    head = path.read_bytes()[:8]
    assert head.startswith(b"\x89PNG") if fmt == "png" else b"<?xml" in head
    lp.save(ts, tmp_path / "r.nc")
    assert main(["history", str(tmp_path / "r.nc"), "--format", fmt, "-o", str(tmp_path / f"cli.{fmt}")]) == 0
    assert (tmp_path / f"cli.{fmt}").stat().st_size > 1000
    with pytest.raises(ValueError, match="svg or .png"):
        drawing.save(tmp_path / "h.pdf")
