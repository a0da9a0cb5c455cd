"""Pipelines, sweeps and the run cache at the boundary (probe of session 12). Each test failed
on the previous code: a cached run reused for another input (a dict's order, an edited helper
module, a replaced data file), sweep members that shared or lost settings, a table that
rounded integer settings, or raw numpy errors for bad Monte-Carlo arguments. Oracles: the
pipelines' arithmetic by hand, and the same pipeline run without a cache."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.cli import main
from ltpda_py.exec import ResultCache
from ltpda_py.exec.sweep import Distribution, member_settings, sweep
from ltpda_py.pipeline import parse_settings, run_pipeline


def _pipeline(folder, body, name="pipe.py"):
    path = folder / name
    path.write_text(textwrap.dedent(body))
    return path


def _value(out, key="r"):
    return float(out["results"][key].value)


def test_two_orders_of_a_dict_setting_are_two_runs(tmp_path):
    pipe = _pipeline(tmp_path, """
        import ltpda_py as lp
        def run(terms=None):
            total = 0.0
            for v in terms.values():
                total += v
            return {"r": lp.Constant(total)}
    """)
    cache = ResultCache(tmp_path / "c")
    first = run_pipeline(pipe, {"terms": {"a": 0.1, "b": 0.2, "c": 0.3}}, tmp_path / "o1", store=cache)
    second = run_pipeline(pipe, {"terms": {"c": 0.3, "b": 0.2, "a": 0.1}}, tmp_path / "o2", store=cache)
    assert _value(first) == (0.1 + 0.2) + 0.3 and _value(second) == (0.3 + 0.2) + 0.1  # 0.6000000000000001, 0.6
    assert cache.run_hits == 0


def test_an_edited_helper_module_is_run_as_edited(tmp_path):
    helper = tmp_path / "helper_mod_s12.py"
    helper.write_text("SCALE = 1.0\n")
    pipe = _pipeline(tmp_path, """
        import ltpda_py as lp
        import helper_mod_s12
        def run():
            return {"r": lp.Constant(helper_mod_s12.SCALE)}
    """)
    import sys

    sys.path.insert(0, str(tmp_path))
    try:
        cache = ResultCache(tmp_path / "c")
        assert _value(run_pipeline(pipe, {}, tmp_path / "o1", store=cache)) == 1.0
        helper.write_text("SCALE = 2.0\n")
        assert _value(run_pipeline(pipe, {}, tmp_path / "o2", store=cache)) == 2.0  # not the module kept in memory
        assert _value(run_pipeline(pipe, {}, tmp_path / "o3", store=cache)) == 2.0 and cache.run_hits == 1
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("helper_mod_s12", None)


def test_a_replaced_input_file_is_another_run(tmp_path):
    data = tmp_path / "in.nc"
    lp.save(lp.Constant(1.0, name="x"), data)
    pipe = _pipeline(tmp_path, """
        import ltpda_py as lp
        def run(data=""):
            return {"r": lp.load(data) * 3.0}
    """)
    cache = ResultCache(tmp_path / "c")
    assert _value(run_pipeline(pipe, {"data": str(data)}, tmp_path / "o1", store=cache)) == 3.0
    assert _value(run_pipeline(pipe, {"data": str(data)}, tmp_path / "o2", store=cache)) == 3.0
    assert cache.run_hits == 1
    lp.save(lp.Constant(5.0, name="x"), data)
    assert _value(run_pipeline(pipe, {"data": str(data)}, tmp_path / "o3", store=cache)) == 15.0
    assert cache.run_hits == 1


_MEMBER = """
    import ltpda_py as lp
    def run(opts=None, seed=0):
        opts.setdefault("calls", 0)
        opts["calls"] += 1  # a pipeline that changes its argument in place
        return {"off": lp.Constant(100.0 * opts.get("gain", 1.0) + opts.get("offset", 0.0)),
                "calls": lp.Constant(float(opts["calls"])), "s": lp.Constant(float(seed % 1000))}
"""


def test_members_never_share_a_setting_dict(tmp_path):
    """A dict grid value and base= were shared by every member (serial), so members saw the last
    member's dotted setting and the calls of earlier ones."""
    pipe = _pipeline(tmp_path, _MEMBER)
    opts = {"gain": 2.0}
    table = sweep(pipe, grid={"opts": [opts], "opts.offset": [1.0, 5.0]}, out=tmp_path / "s", plot=False,
                  member_figures=False, keys=["off", "calls"])
    np.testing.assert_array_equal(table["off"].value, [201.0, 205.0])
    np.testing.assert_array_equal(table["calls"].value, [1.0, 1.0])
    assert opts == {"gain": 2.0}
    base = {"opts": {"gain": 1.0}}
    table = sweep(pipe, grid={"seed": [1, 2, 3]}, base=base, out=tmp_path / "b", plot=False, member_figures=False,
                  keys=["calls"])
    np.testing.assert_array_equal(table["calls"].value, [1.0, 1.0, 1.0])
    assert base == {"opts": {"gain": 1.0}}


def test_a_dotted_key_before_its_parent_is_refused(tmp_path):
    pipe = _pipeline(tmp_path, _MEMBER)
    with pytest.raises(ValueError, match="comes after settings of its entries"):
        sweep(pipe, grid={"opts.gain": [2.0], "opts": [{"offset": 3.0}]}, out=tmp_path / "s", plot=False)


def test_integer_settings_beyond_2_53_are_exact_in_the_table(tmp_path):
    pipe = _pipeline(tmp_path, _MEMBER)
    table = sweep(pipe, grid={"seed": [2**53, 2**53 + 1]}, base={"opts": {}}, out=tmp_path / "s", plot=False,
                  member_figures=False, keys=["s"])
    assert table["seed"].value.tolist() == [2**53, 2**53 + 1]
    np.testing.assert_array_equal(table["s"].value, [2**53 % 1000, (2**53 + 1) % 1000])
    with pytest.raises(lp.ShapeError, match="beyond int64"):
        sweep(pipe, grid={"seed": [2**70]}, base={"opts": {}}, out=tmp_path / "t", plot=False)


@pytest.mark.parametrize("kw, match", [
    (dict(samples=True, seed=1, vary={"x": "uniform:0:1"}), "samples: expected a positive integer"),
    (dict(samples=3, seed=-1, vary={"x": "uniform:0:1"}), "seed: expected a non-negative integer"),
    (dict(samples=3, seed=1.5, vary={"x": "uniform:0:1"}), "seed: expected a non-negative integer"),
    (dict(samples=3, seed=True, vary={"x": "uniform:0:1"}), "seed: expected a non-negative integer"),
    (dict(samples=3, seed=1, vary={"x": "uniform:-1e308:1e308"}), "wider than a float holds"),
    (dict(grid={"x": [1, 2]}, seed=5, vary={"x": "uniform:0:1"}), "belong to a Monte-Carlo sweep"),
])
def test_bad_monte_carlo_arguments_are_refused_by_name(kw, match):
    with pytest.raises(ValueError, match=match):
        member_settings(**kw)


def test_distribution_parameters_must_be_numbers():
    with pytest.raises(ValueError, match="parameter a must be a number"):
        Distribution("normal", "1", 2.0)


def test_keys_must_be_a_list_and_must_not_name_settings(tmp_path):
    pipe = _pipeline(tmp_path, _MEMBER)
    with pytest.raises(ValueError, match="keys: expected a list"):
        sweep(pipe, grid={"seed": [1]}, keys="off", out=tmp_path / "s")
    with pytest.raises(ValueError, match=r"\['seed'\] name both a setting"):
        sweep(pipe, grid={"seed": [1]}, keys=["seed"], out=tmp_path / "s")


def test_repeated_command_line_keys_are_refused(tmp_path, capsys):
    with pytest.raises(ValueError, match="'x' is given twice"):
        parse_settings(["x=1", "x=2"])
    assert parse_settings(["a=nan", "b=-inf", "c=inf"])["b"] == -np.inf and np.isnan(parse_settings(["a=nan"])["a"])
    pipe = _pipeline(tmp_path, _MEMBER)
    assert main(["sweep", str(pipe), "--grid", "seed=1,2", "--grid", "seed=3", "--out", str(tmp_path / "s")]) == 2
    assert "given twice" in capsys.readouterr().err
