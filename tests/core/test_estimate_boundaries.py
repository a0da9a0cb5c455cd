"""ParameterEstimate at the boundary: what it holds can be saved, exported and submitted, and
cannot be changed after construction (probe of session 12: a NaN, array, complex or Fraction in
``model`` and a NaN ``chi2`` were accepted and then crashed ``lp.save``, ``to_prov`` and
``Repository.submit`` inside ``json``; nested model values could be mutated through
``est.model``; a fractional ``dof`` was truncated; complex values lost their imaginary part).
Oracles: the values put in, and the file read back."""

from __future__ import annotations

import warnings
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ltpda_py as lp
from ltpda_py.core.errors import ShapeError
from ltpda_py.io.graph import to_prov


def _est(**kw):
    return lp.ParameterEstimate([1.0], [[1.0]], ["a"], name="e", **kw)


@pytest.mark.parametrize("model, where", [({"x": float("nan")}, r"model\['x'\]"),
                                          ({"x": [1.0, float("inf")]}, r"model\['x'\]\[1\]"),
                                          ({"x": np.arange(3.0)}, r"model\['x'\]: a ndarray"),
                                          ({"x": 1 + 2j}, r"model\['x'\]: a complex"),
                                          ({"x": Fraction(1, 3)}, r"model\['x'\]: a Fraction"),
                                          ([1, 2], "model: expected a dict")])
def test_models_a_file_cannot_hold_are_refused_by_path(model, where):
    with pytest.raises(ShapeError, match=where):
        _est(model=model)
    with pytest.raises(lp.LtpdaError, match="keys must be strings"):  # the history's own rule, first
        _est(model={3: "a"})


@pytest.mark.parametrize("chi2", [float("nan"), float("inf"), -1.0, True, "1"])
def test_chi2_must_be_finite_and_non_negative(chi2):
    with pytest.raises(ShapeError, match="chi2: expected a finite number >= 0"):
        _est(chi2=chi2)


@pytest.mark.parametrize("dof", [3.7, -1, float("nan"), True])
def test_dof_must_be_a_whole_number(dof):
    """3.7 used to become 3 (and chi2/dof changed with it)."""
    with pytest.raises(ShapeError, match="dof: expected a whole number"):
        _est(dof=dof)


def test_whole_float_dof_and_numpy_scalars_are_exact():
    est = _est(chi2=np.float64(6.0), dof=4.0, model={"n": np.int64(2**62), "f": np.float32(0.5), "ok": np.bool_(True)})
    assert est.dof == 4 and type(est.dof) is int and est.chi2 == 6.0
    assert est.model == {"n": 2**62, "f": 0.5, "ok": True}
    assert type(est.model["n"]) is int and type(est.model["ok"]) is bool


def test_complex_values_or_covariance_are_refused():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # it used to be numpy's ComplexWarning and a dropped imaginary part
        with pytest.raises(ShapeError, match="values: complex values"):
            lp.ParameterEstimate(np.array([1 + 2j]), [[1.0]], ["a"])
        with pytest.raises(ShapeError, match="cov: complex values"):
            lp.ParameterEstimate([1.0], np.array([[1 + 1j]]), ["a"])


def test_the_model_cannot_be_changed_after_construction(tmp_path):
    model = {"kind": "poly", "cfg": {"order": 2}, "grid": [1.0, 2.0], "pair": (1, 2)}
    est = _est(model=model)
    model["cfg"]["order"] = 99  # the caller's dict
    est.model["grid"].append(3.0)  # through the accessor
    expected = {"kind": "poly", "cfg": {"order": 2}, "grid": [1.0, 2.0], "pair": [1, 2]}
    assert est.model == expected
    lp.save(est, tmp_path / "e.nc")
    back = lp.load(tmp_path / "e.nc")
    assert back.model == expected == lp.replay(back).model  # tuples are lists in the file and in memory


_key = st.text(max_size=4).filter(lambda k: not k.startswith("$"))  # '$' keys: the history's own tags
_json = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False, allow_infinity=False)
                     | st.text(max_size=5),
                     lambda inner: st.lists(inner, max_size=3) | st.dictionaries(_key, inner, max_size=3),
                     max_leaves=8)


@settings(max_examples=40, deadline=None)
@given(model=st.dictionaries(_key, _json, max_size=4))
def test_every_accepted_model_saves_exports_and_loads_equal(tmp_path_factory, model):
    est = _est(model=model)
    to_prov(est)  # used to raise inside json for NaN, arrays, complex
    path = tmp_path_factory.mktemp("m") / "e.nc"
    lp.save(est, path)
    assert lp.load(path).model == est.model
