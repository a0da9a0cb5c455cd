"""History diff (issue 13): causes found from the histories alone, first divergence first."""

from __future__ import annotations

import json

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.cli import main
from ltpda_py.core.histdiff import diff
from ltpda_py.core.history import History, Node


def _chain(seed=1, sigma=1.0, factor=2.0, nfft=None, y=None):
    base = lp.noise.white(fs=1.0, nsecs=64, sigma=sigma, seed=seed, name="n")
    if y is not None:
        base = lp.TimeSeries(y, fs=1.0, units="m", name="n")
    return (base * factor).psd(nfft=nfft)


def test_identical_histories():
    d = diff(_chain(), _chain())
    assert d.identical and not d and d.changes == ()
    assert "identical" in str(d)


def test_single_parameter_cause_with_path():
    d = diff(_chain(seed=1), _chain(seed=5))
    assert not d.identical and bool(d)
    assert len(d.changes) == 1
    c = d.changes[0]
    assert (c.kind, c.op_a, c.key, c.old, c.new) == ("parameter", "noise.white", "seed", 1, 5)
    assert c.path[0].startswith("dsp.psd") and c.path[-1].startswith("noise.white")
    assert c.depth == 2


def test_causes_ordered_from_first_divergence_down():
    d = diff(_chain(sigma=1.0, factor=2.0, nfft=None), _chain(sigma=3.0, factor=2.0, nfft=32))
    kinds = [(c.op_a, c.key) for c in d.changes]
    assert kinds == [("noise.white", "sigma"), ("dsp.psd", "nfft")]
    assert d.changes[0].depth > d.changes[1].depth


def test_consequences_are_not_reported_as_causes():
    # only the leaf differs; the multiply and psd nodes differ in id but not in their own fields
    d = diff(_chain(seed=1), _chain(seed=2))
    assert [c.op_a for c in d.changes] == ["noise.white"]


def test_leaf_data_summary_names_the_changed_elements():
    y = np.arange(50.0)
    y2 = y.copy()
    y2[7] += 0.5
    y2[9] -= 2.0
    d = diff(_chain(y=y), _chain(y=y2))
    (c,) = d.changes
    assert c.kind == "leaf data" and c.key == "y" and c.op_a == "TimeSeries"
    assert c.detail == {"n_differ": 2, "max_abs_diff": 2.0}
    assert c.old["mean"] == pytest.approx(y.mean()) and c.new["mean"] == pytest.approx(y2.mean())


def test_operation_and_version_changes():
    leaf = lp.noise.white(fs=1.0, nsecs=16, sigma=1.0, seed=1)
    d = diff(leaf.psd(), leaf.asd())
    assert [c.kind for c in d.changes] == ["operation"]
    assert (d.changes[0].op_a, d.changes[0].op_b) == ("dsp.psd", "dsp.asd")
    n = leaf.history.node
    other = Node(n.op, n.version + 1, n.params_json, n.inputs, n.blobs)
    d = diff(History(n), History(other))
    assert [(c.kind, c.old, c.new) for c in d.changes] == [("version", n.version, n.version + 1)]


def test_selector_of_multi_output_node():
    sim = lp.Collection([lp.noise.white(fs=1.0, nsecs=8, sigma=1.0, seed=1, name="a"),
                         lp.noise.white(fs=1.0, nsecs=8, sigma=1.0, seed=2, name="b")])
    model = lp.StateSpaceModel(np.array([[0.5]]), np.array([[1.0, 1.0]]), np.array([[1.0], [2.0]]),
                               np.zeros((2, 2)), dt=1.0, inputs=["a", "b"], outputs=["y1", "y2"], states=["x"])
    out = model.simulate({"a": sim["a"], "b": sim["b"]})
    d = diff(out["y1"], out["y2"])
    assert [(c.kind, c.old, c.new) for c in d.changes] == [("selector", "y1", "y2")]


def test_diff_refuses_non_objects():
    with pytest.raises(lp.LtpdaError, match="a: expected an analysis object"):
        diff(np.ones(3), _chain())


def test_cli_diff_exit_codes_and_json(tmp_path, capsys):
    lp.save(_chain(seed=1), tmp_path / "a.nc")
    lp.save(_chain(seed=3), tmp_path / "b.nc")
    assert main(["diff", str(tmp_path / "a.nc"), str(tmp_path / "a.nc")]) == 0
    capsys.readouterr()
    assert main(["diff", str(tmp_path / "a.nc"), str(tmp_path / "b.nc"), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["identical"] is False
    assert [(c["key"], c["old"], c["new"]) for c in doc["changes"]] == [("seed", 1, 3)]
    assert main(["diff", str(tmp_path / "a.nc"), str(tmp_path / "b.nc")]) == 1
    assert "seed: 1 → 3" in capsys.readouterr().out


@pytest.mark.parametrize(("x", "y"), [(0.0, -0.0), (1, 1.0), ("true", "1"), ('{"k":0.0}', '{"k":-0.0}')])
def test_parameters_equal_in_python_but_recorded_differently_are_a_change(x, y):
    """``lp.diff`` compared parameters with ``==``, so ``ts * 0.0`` against ``ts * -0.0`` (or
    ``1`` against ``1.0``, ``true`` against ``1``) was "identical" although the node ids differ
    (and the products' sign bits do). Oracle: the node ids, and the canonical JSON texts."""
    ts = lp.TimeSeries(np.arange(4.0), fs=2.0, units="K", name="T")
    if isinstance(x, str):  # the same node with the parameter b recorded as the JSON text x / y
        n = (ts * 2.0).history.node
        a, b = (History(Node(n.op, n.version, n.params_json.replace('"b":2.0', f'"b":{v}'), n.inputs, n.blobs))
                for v in (x, y))
    else:
        a, b = ts * x, ts * y
    ida, idb = (h.node.id if isinstance(h, History) else h.history.node.id for h in (a, b))
    assert ida != idb
    d = diff(a, b)
    assert not d.identical and bool(d)
    assert [c.kind for c in d.changes] == ["parameter"]
    assert json.dumps(d.changes[0].old) != json.dumps(d.changes[0].new)
