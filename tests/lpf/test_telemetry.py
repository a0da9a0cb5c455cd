"""Simulated telemetry: noiseless parts against scipy, noise PSDs against their definitions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import cont2discrete, dlsim, welch

import ltpda_py as lp
from ltpda_py.core.errors import ShapeError
from ltpda_py.lpf.forces import gain_matrix
from ltpda_py.lpf.telemetry import acceleration_noise_psd, sensor_noise_psd
from ltpda_py.lpf.thermal_network import ThermalParameters

MESH = 0.046
TRUTH = {"heat_capacity_scale": 1.2, "joint_conductance_scale": 0.6, "mount_conductance_scale": 1.5,
         "heater_efficiency": 0.9, "rp_scale": 1.3, "rm_scale": 0.4}
QUIET = {"sensor_noise": {"level": 0.0}, "acceleration_noise": {"level": 0.0}}


@pytest.fixture(scope="module")
def heaters():
    return lp.lpf.heater_inputs(total=8000.0)


def _oracle_temperatures(h):
    """scipy: the thermal_model at the physically scaled parameters, ZOH + dlsim."""
    base = ThermalParameters.default()
    m = lp.lpf.thermal_model(parameters={"specific_heat": base.specific_heat * 1.2,
                                         "joint_conductance_per_length": base.joint_conductance_per_length * 0.6,
                                         "mount_conductance": base.mount_conductance * 1.5})
    ad, bd, cd, dd, _ = cont2discrete((m.A, m.B * 0.9, m.C, m.D), 1.0, method="zoh")
    u = np.column_stack([h["H1"].y, h["H2"].y])
    _, y, _ = dlsim((ad, bd, cd, dd, 1.0), u)
    return dict(zip(m.outputs, y.T))


def test_noiseless_telemetry_matches_scipy(heaters):
    tel = lp.lpf.telemetry(heaters, truth=TRUTH, seed=1, mesh=MESH, **QUIET)
    temps = _oracle_temperatures(heaters)
    for k in ("TS_+X_1", "TS_+X_2", "TS_-X_1", "TS_-X_2"):
        np.testing.assert_allclose(tel[k].y, temps[k], rtol=1e-9, atol=1e-12)
    g = 1.3 * gain_matrix("radiation_pressure", mesh=MESH) + 0.4 * gain_matrix("radiometer", mesh=MESH)
    names = [f"T_{n}" for n in lp.lpf.thermal.geometry_from(None).facets().names]
    force = sum(g[0, j] * temps[n] for j, n in enumerate(names) if n in temps)
    np.testing.assert_allclose(tel["a_x"].y, force / 1.96, rtol=1e-8, atol=1e-22)
    assert str(tel["a_x"].units) == "m / s2" and str(tel["TS_+X_1"].units) == "K"


def _band_ratio(x, fs, model, f1, f2, nperseg):
    f, p = welch(x, fs=fs, nperseg=nperseg, window="hann")
    band = (f >= f1) & (f <= f2)
    return np.mean(p[band] / lp.dsp.noise.psd_model(model, f[band]))


def test_sensor_noise_has_the_documented_psd(heaters):
    clean = lp.lpf.telemetry(heaters, seed=2, mesh=MESH, **QUIET)
    ratios_flat, ratios_red = [], []
    for seed in range(4):
        tel = lp.lpf.telemetry(heaters, seed=seed, mesh=MESH, sensor_noise={"level": 2e-5, "corner": 2e-3})
        n = tel["TS_+X_1"].y - clean["TS_+X_1"].y
        model = sensor_noise_psd(2e-5, 2e-3)
        ratios_flat.append(_band_ratio(n, 1.0, model, 0.02, 0.4, 800))
        ratios_red.append(_band_ratio(n, 1.0, model, 5e-4, 2e-3, 4000))
    assert abs(np.mean(ratios_flat) - 1) < 0.05
    assert abs(np.mean(ratios_red) - 1) < 0.25
    # the model itself: level² (1 + fc / f)
    np.testing.assert_allclose(lp.dsp.noise.psd_model(model, np.array([2e-3, 1.0])),
                               [2 * 4e-10, 4e-10 * (1 + 2e-3)], rtol=1e-14)


def test_acceleration_noise_is_at_the_requirement(heaters):
    clean = lp.lpf.telemetry(heaters, seed=3, mesh=MESH, **QUIET)
    tel = lp.lpf.telemetry(heaters, seed=3, mesh=MESH, sensor_noise={"level": 0.0})
    n = tel["a_x"].y - clean["a_x"].y
    model = acceleration_noise_psd()
    assert abs(_band_ratio(n, 1.0, model, 1e-3, 3e-2, 4000) - 1) < 0.15
    f = np.array([1e-3, 3e-3, 3e-2])
    np.testing.assert_allclose(np.sqrt(lp.dsp.noise.psd_model(model, f)),
                               lp.lpf.requirement.requirement_curve(f), rtol=1e-12)


def test_seeded_replayable_and_channels_independent(heaters, tmp_path):
    a = lp.lpf.telemetry(heaters, seed=11, mesh=MESH)
    b = lp.lpf.telemetry(heaters, seed=11, mesh=MESH)
    c = lp.lpf.telemetry(heaters, seed=12, mesh=MESH)
    assert np.array_equal(a["TS_+X_1"].y, b["TS_+X_1"].y)
    assert not np.array_equal(a["TS_+X_1"].y, c["TS_+X_1"].y)
    clean = lp.lpf.telemetry(heaters, seed=0, mesh=MESH, **QUIET)
    n1, n2 = a["TS_+X_1"].y - clean["TS_+X_1"].y, a["TS_-X_1"].y - clean["TS_-X_1"].y
    assert abs(np.corrcoef(n1, n2)[0, 1]) < 0.1
    lp.save(a, tmp_path / "tel.nc")
    back = lp.load(tmp_path / "tel.nc")
    assert np.array_equal(lp.replay(back["a_x"]).y, a["a_x"].y)
    unseeded = lp.lpf.telemetry(heaters, mesh=MESH)
    assert np.array_equal(lp.replay(unseeded["TS_+X_2"]).y, unseeded["TS_+X_2"].y)  # drawn seed recorded


@pytest.mark.parametrize("kwargs, match", [
    ({"truth": {"bogus": 1.0}}, "bogus"), ({"truth": {"heater_efficiency": -1.0}}, "heater_efficiency"),
    ({"sensor_noise": {"level": -1.0}}, "level"), ({"sensor_noise": {"lvl": 1.0}}, "lvl"),
    ({"axis": "w"}, "axis"), ({"tm_mass": 0.0}, "tm_mass"), ({"heaters": 3}, "heaters"),
])
def test_bad_arguments_are_refused(heaters, kwargs, match):
    args = {"heaters": heaters, "mesh": MESH, **kwargs}
    with pytest.raises(ShapeError, match=match):
        lp.lpf.telemetry(**args)


def test_telemetry_versions_use_their_force_family_and_replay(heaters):
    """``lpf.telemetry`` 3 builds the force family 3 (gains of ``lpf.force_block`` 4), version 2
    the family 2 (version 3's gains), version 1 the family 1 (version 2's gains): the
    acceleration follows each version's gains (oracle: the same temperatures times the gains of
    ``gain_matrix(version=...)``), the sensors are the same, and all replay bit for bit with
    their own version."""
    from ltpda_py.lpf.telemetry import telemetry_v1, telemetry_v2

    new = lp.lpf.telemetry(heaters, truth=TRUTH, seed=1, mesh=MESH, **QUIET)
    mid = telemetry_v2(heaters, truth=TRUTH, seed=1, mesh=MESH, **QUIET)
    old = telemetry_v1(heaters, truth=TRUTH, seed=1, mesh=MESH, **QUIET)
    assert (new.history.node.version, mid.history.node.version, old.history.node.version) == (3, 2, 1)
    np.testing.assert_array_equal(new["TS_+X_1"].y, old["TS_+X_1"].y)
    np.testing.assert_array_equal(new["TS_+X_1"].y, mid["TS_+X_1"].y)
    temps = _oracle_temperatures(heaters)
    names = [f"T_{n}" for n in lp.lpf.thermal.geometry_from(None).facets().names]
    for tel, version in ((new, 4), (mid, 3), (old, 2)):
        g = (1.3 * gain_matrix("radiation_pressure", mesh=MESH, version=version)
             + 0.4 * gain_matrix("radiometer", mesh=MESH, version=version))
        force = sum(g[0, j] * temps[n] for j, n in enumerate(names) if n in temps)
        np.testing.assert_allclose(tel["a_x"].y, force / 1.96, rtol=1e-8, atol=1e-22)
    assert not np.array_equal(new["a_x"].y, old["a_x"].y)
    assert not np.array_equal(new["a_x"].y, mid["a_x"].y)
    for tel in (new, mid, old):
        again = lp.replay(tel["a_x"])
        assert again.y.tobytes() == tel["a_x"].y.tobytes()
    for fam, version, gains in ((lp.lpf.families.force_effects_v1, 1, 2), (lp.lpf.families.force_effects_v2, 2, 3),
                                (lp.lpf.families.force_effects, 3, 4)):
        f = fam({"rp_scale": 1.0, "rm_scale": 1.0}, mesh=MESH)
        assert f.history.node.version == version
        assert f.D.tobytes() == gain_matrix("total", mesh=MESH, version=gains).tobytes()
        assert lp.replay(f).D.tobytes() == f.D.tobytes()
