"""Force coefficients from the TM acceleration: exact recovery, the RP/RM degeneracy, pulls."""

from __future__ import annotations

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.analysis.forces import lsq_svd
from ltpda_py.core.errors import ShapeError, UnitError
from ltpda_py.lpf.forces import gain_matrix
from ltpda_py.lpf.telemetry import acceleration_noise_psd
from ltpda_py.ssm.family import FamilyParameter, model_family
from ltpda_py.ssm.model import make_ssm

MESH = 0.046
THERMAL = {"heat_capacity_scale": 0.9, "joint_conductance_scale": 1.2, "mount_conductance_scale": 0.8,
           "heater_efficiency": 1.05}
FORCES = {"rp_scale": 1.25, "rm_scale": 0.7}
NOISE = acceleration_noise_psd()


@pytest.fixture(scope="module")
def setup():
    h = lp.lpf.heater_inputs(total=12000.0)
    heaters = {"H1": h["H1"], "H2": h["H2"]}
    clean = lp.lpf.telemetry(heaters, truth={**THERMAL, **FORCES}, seed=0, mesh=MESH,
                             sensor_noise={"level": 0.0}, acceleration_noise={"level": 0.0})
    return heaters, clean["a_x"], lp.lpf.families.eh_thermal(THERMAL), lp.lpf.families.force_effects(mesh=MESH)


def _pm_x_gains(effect):
    g = gain_matrix(effect, mesh=MESH)[0]
    names = lp.lpf.thermal.geometry_from(None).facets().names
    return sum(g[j] for j, n in enumerate(names) if str(n).startswith("EH+X"))


def test_noiseless_acceleration_gives_the_injected_scales(setup):
    heaters, a, thermal, forces = setup
    fc = lp.analysis.force_coefficients(a, heaters, thermal, forces, noise=NOISE)
    np.testing.assert_allclose(fc["effects"].values, [1.25, 0.7], rtol=1e-7)
    np.testing.assert_allclose(fc["fit:a_x"].y, a.y, rtol=1e-9, atol=1e-22)
    # total coefficient: close to the static value of the ±X walls (side walls add < 1 %)
    static = 1.25 * _pm_x_gains("radiation_pressure") + 0.7 * _pm_x_gains("radiometer")
    k, _ = fc["k_x"]["k_x"]
    assert abs(k / static - 1) < 0.01 and str(fc["k_x"].units[0]) == "N / K"


def test_the_degeneracy_is_reported_with_its_direction(setup):
    heaters, a, thermal, forces = setup
    noisy = a + lp.noise.colored(fs=1.0, nsecs=len(a), psd=NOISE, units="m s-2", seed=5)
    e = lp.analysis.force_coefficients(noisy, heaters, thermal, forces, noise=NOISE)["effects"]
    info = e.model
    assert info["degenerate"] and info["max_abs_correlation"] > 0.99
    assert abs(lp.analysis.correlation(e)[0, 1]) > 0.99
    # oracle: F_x sees s_RP c_RP + s_RM c_RM (c = ±X wall gains), so the invisible direction is
    # (c_RM, -c_RP) and the determined combination has weights (c_RP, c_RM) / (c_RP + c_RM)
    c_rp, c_rm = abs(_pm_x_gains("radiation_pressure")), abs(_pm_x_gains("radiometer"))
    d = np.array([info["degenerate_direction"]["rp_scale"], info["degenerate_direction"]["rm_scale"]])
    expect = np.array([c_rm, -c_rp]) / np.hypot(c_rm, c_rp)
    assert min(np.abs(d - expect).max(), np.abs(d + expect).max()) < 5e-3
    w = info["best_combination_weights"]
    assert abs(w["rp_scale"] - c_rp / (c_rp + c_rm)) < 2e-3
    truth_comb = w["rp_scale"] * 1.25 + w["rm_scale"] * 0.7
    assert abs(info["best_combination_value"] - truth_comb) < 4 * info["best_combination_sigma"]
    assert info["best_combination_sigma"] < 1e-2 * info["sigma_along_degenerate_direction"]


def test_pulls_of_the_force_coefficients(setup):
    """25 noise realisations: pulls of the determined combination, k_x and rp_scale ~ N(0, 1)."""
    heaters, a, thermal, forces = setup
    k_true = lp.analysis.force_coefficients(a, heaters, thermal, forces, noise=NOISE)["k_x"].values[0]
    pulls = []
    for seed in range(25):
        noisy = a + lp.noise.colored(fs=1.0, nsecs=len(a), psd=NOISE, units="m s-2", seed=100 + seed)
        fc = lp.analysis.force_coefficients(noisy, heaters, thermal, forces, noise=NOISE)
        info = fc["effects"].model
        w = info["best_combination_weights"]
        comb = (info["best_combination_value"] - (w["rp_scale"] * 1.25 + w["rm_scale"] * 0.7)) / \
            info["best_combination_sigma"]
        kx, sk = fc["k_x"]["k_x"]
        rp, srp = fc["effects"]["rp_scale"]
        pulls.append([comb, (kx - k_true) / sk, (rp - 1.25) / srp])
    p = np.array(pulls)
    # a sigma wrong by a factor 2 gives a pull width of 0.5 or 2: both fail
    assert np.all(np.abs(p.mean(axis=0)) < 0.7), p.mean(axis=0)
    assert np.all((p.std(axis=0) > 0.65) & (p.std(axis=0) < 1.45)), p.std(axis=0)


def test_thermal_uncertainty_is_propagated(setup):
    heaters, a, _, forces = setup
    est = lp.ParameterEstimate([0.9, 1.2, 0.8, 1.05], np.diag([1e-3, 1e-3, 1e-3, 1e-3]) ** 2 + 0.0,
                               list(THERMAL), model={"kind": "tdfit", "family": "lpf.families.eh_thermal",
                                                     "family_version": 1, "config": {"include_tm_outputs": True},
                                                     "fixed": {}})
    fc = lp.analysis.force_coefficients(a, heaters, est, forces, noise=NOISE)
    k = fc["k_x"]
    assert k.errors[0] > k.model["sigma_noise_only"]
    without = lp.analysis.force_coefficients(a, heaters, est, forces, noise=NOISE, propagate=False)["k_x"]
    np.testing.assert_allclose(without.errors[0], k.model["sigma_noise_only"], rtol=1e-12)


def test_lsq_svd_against_the_normal_equations():
    rng = np.random.default_rng(1)
    X = rng.standard_normal((200, 3)) * [1e-12, 1.0, 1e6]
    y = X @ [2.0, -1.0, 0.5] + rng.standard_normal(200)
    p, cov, sv, chi2 = lsq_svd(X, y)
    assert sv.shape == (3,) and np.all(sv > 0)
    # oracle: the normal equations of the column-scaled problem (well conditioned after scaling)
    norm = np.linalg.norm(X, axis=0)
    Xs = X / norm
    ref = np.linalg.solve(Xs.T @ Xs, Xs.T @ y) / norm
    np.testing.assert_allclose(p, ref, rtol=1e-7)
    np.testing.assert_allclose(cov, np.linalg.inv(Xs.T @ Xs) / np.outer(norm, norm), rtol=1e-8)
    np.testing.assert_allclose(chi2, np.sum((y - X @ ref) ** 2), rtol=1e-10)
    with pytest.raises(ShapeError, match="dependent"):
        lsq_svd(np.column_stack([X[:, 0], 2 * X[:, 0]]), y)
    with pytest.raises(ShapeError, match="zero"):
        lsq_svd(np.column_stack([X[:, 0], 0 * X[:, 0]]), y)


@model_family("tests.force_quadratic", 1, (FamilyParameter("s", 1.0, "", -10.0, 10.0),))
def quadratic(parameters=None, name: str = "q"):
    names = [f"T_{n}" for n in lp.lpf.thermal.geometry_from(None).facets().names]
    d = np.zeros((6, len(names)))
    d[0, 0] = parameters["s"] ** 2 * 1e-12
    return make_ssm(np.zeros((0, 0)), np.zeros((0, len(names))), np.zeros((6, 0)), d, None, inputs=names,
                    outputs=["F_x", "F_y", "F_z", "tau_x", "tau_y", "tau_z"], input_units="K",
                    output_units=["N"] * 3 + ["N m"] * 3, name=name)


def test_bad_inputs(setup):
    heaters, a, thermal, forces = setup
    with pytest.raises(ShapeError, match="not linear"):
        lp.analysis.force_coefficients(a, heaters, thermal, quadratic(), noise=NOISE)
    with pytest.raises(UnitError, match="m s-2"):
        lp.analysis.force_coefficients(a * lp.Constant(1.0, units="s"), heaters, thermal, forces)
    with pytest.raises(ShapeError, match="axis"):
        lp.analysis.force_coefficients(a, heaters, thermal, forces, axis="q")
    with pytest.raises(ShapeError, match="thermal"):
        lp.analysis.force_coefficients(a, heaters, lp.Constant(1.0), forces)


def test_force_coefficients_replay(setup, tmp_path):
    heaters, a, thermal, forces = setup
    noisy = a + lp.noise.colored(fs=1.0, nsecs=len(a), psd=NOISE, units="m s-2", seed=9)
    fc = lp.analysis.force_coefficients(noisy, heaters, thermal, forces, noise=NOISE)
    lp.save(fc, tmp_path / "fc.nc")
    back = lp.load(tmp_path / "fc.nc")
    assert np.array_equal(lp.replay(back["effects"]).cov, fc["effects"].cov)
    assert back["effects"].model["degenerate_direction"] == fc["effects"].model["degenerate_direction"]
