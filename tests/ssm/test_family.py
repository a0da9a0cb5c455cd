"""Model families: registered operations with named numeric parameters, rebuilt at any vector."""

from __future__ import annotations

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.core.errors import ShapeError
from ltpda_py.ssm.family import FamilyParameter, family, family_of, model_family, rebuild
from ltpda_py.ssm.model import make_ssm

RC_PARAMETERS = (
    FamilyParameter("tau", 100.0, "s", 1e-3, 1e6, "time constant"),
    FamilyParameter("gain", 2.0, "K / W", 0.0, 1e3, "DC gain"),
)


@model_family("tests.family_rc", 1, RC_PARAMETERS)
def rc(parameters=None, offset_output: bool = False, name: str = "rc"):
    """First-order RC: dT/dt = (gain P - T) / tau."""
    p = parameters
    c = [[1.0], [1.0]] if offset_output else [[1.0]]
    return make_ssm([[-1.0 / p["tau"]]], [[p["gain"] / p["tau"]]], c, np.zeros((len(c), 1)), None,
                    inputs=["P"], outputs=["T", "T2"][: len(c)], states=["T"], input_units="W",
                    output_units="K", state_units="K", params=p, name=name)


def test_family_records_the_full_parameter_vector_and_builds_the_analytic_matrices():
    m = rc({"tau": 50.0})
    assert m.history.node.op == "tests.family_rc"
    assert m.params == {"tau": 50.0, "gain": 2.0}  # default of gain filled in
    assert m.A[0, 0] == -1.0 / 50.0 and m.B[0, 0] == 2.0 / 50.0
    assert m.history.node.params["parameters"] == {"tau": 50.0, "gain": 2.0}


def test_family_of_recovers_family_config_and_values():
    m = rc({"gain": 3.0}, offset_output=True)
    fam, config, values = family_of(m)
    assert fam is family("tests.family_rc")
    assert config == {"offset_output": True, "name": "rc"}
    assert values == {"tau": 100.0, "gain": 3.0}
    again = rebuild(m, {"tau": 10.0})
    assert again.A[0, 0] == -0.1 and again.B[0, 0] == pytest.approx(0.3, rel=1e-15)
    assert again.outputs == ("T", "T2") and again.history is None  # rebuild is not recorded


def test_set_parameters_is_recorded_and_replays(tmp_path):
    m = rc()
    m2 = lp.ssm.set_parameters(m, {"tau": 7.0}, name="rc7")
    assert m2.params["tau"] == 7.0 and m2.name == "rc7"
    assert m2.history.node.op == "ssm.set_parameters"
    assert m2.history.node.inputs[0][0].id == m.history.node.id
    back = lp.replay(m2)
    assert np.array_equal(back.A, m2.A)
    lp.save(m2, tmp_path / "m.nc")
    loaded = lp.load(tmp_path / "m.nc")
    assert np.array_equal(lp.replay(loaded).A, m2.A)


def test_family_of_a_loaded_model(tmp_path):
    lp.save(rc({"tau": 3.0}), tmp_path / "rc.nc")
    loaded = lp.load(tmp_path / "rc.nc")
    fam, _, values = family_of(loaded)
    assert fam.name == "tests.family_rc" and values["tau"] == 3.0


@pytest.mark.parametrize("bad, match", [
    ({"tau": -1.0}, "tau"), ({"tau": float("nan")}, "tau"), ({"nope": 1.0}, "nope"), ({"gain": "x"}, "gain"),
    ({"gain": True}, "gain"),
])
def test_bad_parameter_values_are_refused(bad, match):
    with pytest.raises(ShapeError, match=match):
        rc(bad)


def test_a_model_not_made_by_a_family_is_refused():
    m = lp.StateSpaceModel([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    with pytest.raises(ShapeError, match="not a model family"):
        family_of(m)
    with pytest.raises(ShapeError, match="not a model family"):
        family_of(rc().discretize(1.0))
    with pytest.raises(ShapeError, match="StateSpaceModel"):
        family_of(lp.Constant(1.0))


def test_builder_must_take_parameters_first():
    with pytest.raises(TypeError, match="parameters"):
        @model_family("tests.family_bad", 1, RC_PARAMETERS)
        def bad(values=None):  # pragma: no cover - never called
            return None


def test_parameter_declaration_is_checked():
    with pytest.raises(ValueError, match="outside"):
        FamilyParameter("x", 5.0, "", 0.0, 1.0)
    with pytest.raises(ValueError, match="identifier"):
        FamilyParameter("not valid", 0.0)
