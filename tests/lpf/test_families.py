"""The LPF model families against the plain builders they scale (independent construction)."""

from __future__ import annotations

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.core.errors import ShapeError
from ltpda_py.lpf.forces import gain_matrix
from ltpda_py.lpf.thermal_network import ThermalParameters
from ltpda_py.ssm.family import family_of

MESH = 0.046  # coarse radiosity mesh: fast, and the same for every test that uses the gains


def test_eh_thermal_at_nominal_equals_the_thermal_model():
    fam = lp.lpf.families.eh_thermal()
    ref = lp.lpf.thermal_model()
    assert fam.outputs == ref.outputs and fam.inputs == ref.inputs
    np.testing.assert_array_equal(fam.A, ref.A)
    np.testing.assert_array_equal(fam.B, ref.B)
    np.testing.assert_array_equal(fam.C, ref.C)


def test_eh_thermal_scales_map_onto_the_physical_parameters():
    base = ThermalParameters.default()
    p = {"heat_capacity_scale": 1.3, "joint_conductance_scale": 0.7, "mount_conductance_scale": 1.9,
         "heater_efficiency": 0.8}
    fam = lp.lpf.families.eh_thermal(p)
    ref = lp.lpf.thermal_model(parameters={"specific_heat": base.specific_heat * 1.3,
                                           "joint_conductance_per_length": base.joint_conductance_per_length * 0.7,
                                           "mount_conductance": base.mount_conductance * 1.9})
    np.testing.assert_allclose(fam.A, ref.A, rtol=1e-14, atol=0)
    np.testing.assert_allclose(fam.B, 0.8 * ref.B, rtol=1e-14, atol=0)
    assert fam.params == p


def test_heat_capacity_scale_scales_all_rates():
    a1 = lp.lpf.families.eh_thermal().A
    a2 = lp.lpf.families.eh_thermal({"heat_capacity_scale": 2.0}).A
    np.testing.assert_allclose(a2, a1 / 2.0, rtol=1e-14, atol=0)


def _response(m, f):
    """Sensor responses to H1 at frequencies f (Hz), computed directly: C (2πif - A)⁻¹ B."""
    rows = [m.output_index(o) for o in m.outputs if o.startswith("TS_")]
    return np.array([m.C[rows] @ np.linalg.solve(2j * np.pi * fk * np.eye(m.n_states) - m.A, m.B[:, 0]) for fk in f])


def test_common_scale_is_a_near_degeneracy():
    # scaling capacities, joints, mount and heater power by one factor changes the sensor responses
    # only through the couplings that are not scaled (in-wall conduction, radiation): far less
    # than scaling one parameter alone
    f = np.geomspace(1e-5, 1e-2, 12)
    nominal = _response(lp.lpf.families.eh_thermal(), f)
    lam = 1.05
    common = _response(lp.lpf.families.eh_thermal({
        "heat_capacity_scale": lam, "joint_conductance_scale": lam, "mount_conductance_scale": lam,
        "heater_efficiency": lam}), f)
    alone = _response(lp.lpf.families.eh_thermal({"heat_capacity_scale": lam}), f)
    d_common = np.abs(common / nominal - 1).max()
    d_alone = np.abs(alone / nominal - 1).max()
    assert 0 < d_common < 0.3 * d_alone


def test_force_effects_is_the_scaled_sum_of_the_gain_matrices():
    fb = lp.lpf.families.force_effects({"rp_scale": 0.7, "rm_scale": 1.4}, mesh=MESH)
    expect = 0.7 * gain_matrix("radiation_pressure", mesh=MESH) + 1.4 * gain_matrix("radiometer", mesh=MESH)
    np.testing.assert_allclose(fb.D, expect, rtol=1e-15, atol=0)
    total = lp.lpf.force_block("total", mesh=MESH)
    np.testing.assert_allclose(lp.lpf.families.force_effects(mesh=MESH).D, total.D, rtol=1e-14, atol=1e-30)
    assert fb.outputs == ("F_x", "F_y", "F_z", "tau_x", "tau_y", "tau_z") and fb.inputs == total.inputs


def test_families_replay_and_are_recognised_after_loading(tmp_path):
    m = lp.lpf.families.eh_thermal({"mount_conductance_scale": 0.5}, geometry={"gaps": [4e-3, 3e-3, 3.5e-3]})
    lp.save(m, tmp_path / "m.nc")
    back = lp.load(tmp_path / "m.nc")
    np.testing.assert_array_equal(lp.replay(back).A, m.A)
    fam, config, values = family_of(back)
    assert fam.name == "lpf.families.eh_thermal" and values["mount_conductance_scale"] == 0.5
    assert config["geometry"] == {"gaps": [4e-3, 3e-3, 3.5e-3]}


@pytest.mark.parametrize("bad", [{"heater_efficiency": 0.0}, {"heat_capacity_scale": -1.0}, {"bogus": 1.0}])
def test_bad_family_parameters_are_refused(bad):
    with pytest.raises(ShapeError):
        lp.lpf.families.eh_thermal(bad)


def test_bad_thermal_override_is_refused():
    with pytest.raises(ShapeError, match="thermal"):
        lp.lpf.families.eh_thermal(thermal={"not_a_field": 1.0})
