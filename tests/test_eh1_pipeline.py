"""The EH1 heater experiment pipeline end to end, through the `ltpda` command.

Asserts the paper's qualitative temperature observations and conclusions on the pipeline's
own outputs, that every output replays bit-exactly from the file, and that --set works; and
each headline number (peak F_x, a_x, the SNR in 1-30 mHz, the heater power for SNR 50)
against an independent derivation whose source is stated in its test.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.cli import main

PIPELINE = str(Path(__file__).resolve().parents[1] / "pipelines" / "eh1_heater_experiment.py")
FAST = ["--set", "mesh=0.024"]  # coarse base radiosity mesh: same physics, faster gains


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("eh1")
    assert main(["run", PIPELINE, *FAST, "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def results(run_dir):
    return lp.load(run_dir / "results.nc")


def _at(ts, t):
    return float(ts.y[int(round((t - ts.t0) * ts.fs))])


def test_outputs_files_and_figures(run_dir, results):
    for name in ("heater_inputs.png", "temperatures.png", "forces_torques.png", "acceleration_asd.png",
                 "summary.json", "results.nc"):
        path = run_dir / name
        assert path.exists() and path.stat().st_size > 0, name
        if name.endswith(".png"):
            assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for key in ("H1", "H2", "T_EH+X_00", "TS_+X_1", "dT_x", "dT_y", "dT_z", "F_x_RP", "F_x_RM", "F_x",
                "tau_z", "a_x", "asd_a_x", "requirement", "snr_a_x", "P_for_snr", "model"):
        assert key in results, key
    assert results["F_x"].units.is_equivalent("N")
    assert results["a_x"].units.is_equivalent("m s-2")


def test_heater_inputs_are_table_4(results):
    h1, h2 = results["H1"], results["H2"]
    assert len(h1) == 20000 and h1.fs == 1.0
    assert _at(h1, 500) == 0.010 and _at(h2, 500) == 0.0
    assert _at(h1, 1500) == 0.0 and _at(h2, 1500) == 0.010
    assert np.all(h1.y[4000:] == 0) and np.all(h2.y[4000:] == 0)


def test_paper_temperature_observations(results):
    px, mx = results["T_+X_mean"], results["T_-X_mean"]
    # +X heats most while H1 is on, -X rises less
    assert _at(px, 999) > 2 * _at(mx, 999) > 0
    # +X does not cool back to its start while H2 heats
    assert min(px.y[1000:2000]) > 0.3 * _at(px, 999)
    # both drift upwards over the heating run
    assert _at(px, 2999) > _at(px, 999) and _at(mx, 3999) > _at(mx, 1999)
    # after the heaters stop the faces converge within about 1000 s ...
    d_stop = abs(_at(px, 4000) - _at(mx, 4000))
    d_later = abs(_at(px, 5000) - _at(mx, 5000))
    assert d_later < 0.1 * d_stop
    # ... and then decay together, slowly, towards T0
    assert 0 < _at(px, 19999) < _at(px, 6000)
    assert _at(px, 19999) > 0.3 * _at(px, 6000)


def test_paper_conclusions(results, run_dir):
    peak = {k: float(np.max(np.abs(results[k].y))) for k in
            ("F_x", "F_y", "F_z", "tau_x", "tau_y", "tau_z")}
    # the force along x dominates; y, z forces are much smaller
    assert peak["F_x"] > 10 * peak["F_y"] and peak["F_x"] > 10 * peak["F_z"]
    # every torque stays far below the DC 1.1e-11 N m specification
    for k in ("tau_x", "tau_y", "tau_z"):
        assert peak[k] < 0.01 * 1.1e-11
    # each effect separately, and the total is their sum
    np.testing.assert_allclose(results["F_x"].y, results["F_x_RP"].y + results["F_x_RM"].y,
                               rtol=0, atol=1e-12 * peak["F_x"])
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["max peak |tau| / spec"] < 0.01
    assert summary["SNR a_x (1-30 mHz)"] == pytest.approx(float(results["snr_a_x"].value))


def test_snr_and_power_for_target(results):
    snr = float(results["snr_a_x"].value)
    assert snr > 0
    # SNR is linear in heater power: P(SNR=50) = P * 50 / SNR
    assert float(results["P_for_snr"].value) == pytest.approx(0.010 * 50 / snr, rel=1e-12)


def test_replay_command_reproduces_every_output(run_dir, capsys):
    assert main(["replay", str(run_dir / "results.nc")]) == 0
    out = capsys.readouterr().out
    assert "DIFFERS" not in out


def test_set_changes_the_result(tmp_path, results):
    assert main(["run", PIPELINE, *FAST, "--set", "amplitude=0.02", "--out", str(tmp_path)]) == 0
    doubled = lp.load(tmp_path / "results.nc")
    # the model is linear: twice the power, twice the force
    np.testing.assert_allclose(doubled["F_x"].y, 2 * results["F_x"].y, rtol=1e-9, atol=1e-30)
    assert doubled["F_x"].history.id != results["F_x"].history.id


# ------------------------------------------------------------------ headline numbers
# Each of the pipeline's headline numbers (peak F_x, a_x, the SNR in 1-30 mHz, the heater power
# for SNR 50) against an independent derivation; the source of each is stated in the test.
TM_MASS = 1.96  # kg, PHYSICS.md ("TM: gold-platinum cube, side 46 mm, mass 1.96 kg")
FMIN, FMAX = 1e-3, 3e-2  # Hz, PHYSICS.md: requirement band 1-30 mHz
P0, SNR_TARGET = 0.010, 50.0  # W per active group (Table 4), design SNR (PHYSICS.md)


def _table4_heaters() -> tuple[np.ndarray, np.ndarray]:
    """PHYSICS.md Table 4, written with numpy: 10 mW, H1 and H2 alternately, period 2000 s,
    duty 50 % (H1 first), 4000 s of heating in a 20000 s signal at 1 Hz."""
    t = np.arange(20000.0)
    on = t < 4000.0
    first_half = (t % 2000.0) < 1000.0
    return np.where(on & first_half, P0, 0.0), np.where(on & ~first_half, P0, 0.0)


@pytest.fixture(scope="module")
def independent_temperatures():
    """Facet temperatures (K above T0, one column per facet in geometry order) simulated by
    scipy (``cont2discrete`` zero-order hold + ``dlsim``: exact for inputs constant over each
    1 s sample) from the plain thermal-network matrices and the numpy Table-4 heaters.
    Independent of the pipeline's heater operation, port-name assembly, discretisation and
    simulation."""
    from scipy import signal

    from ltpda_py.lpf.geometry import Geometry
    from ltpda_py.lpf.thermal_network import ThermalParameters, build_network

    names = Geometry().facets().names
    net = build_network(Geometry(), ThermalParameters.default(wall_thickness=0.015), include_tm_outputs=True)
    assert net.input_names == ("H1", "H2")
    ad, bd, cd, dd, _ = signal.cont2discrete((net.A, net.B, net.C, net.D), 1.0, method="zoh")
    _, y, _ = signal.dlsim((ad, bd, cd, dd, 1.0), np.column_stack(_table4_heaters()))
    return names, y[:, [net.output_names.index(f"T_{n}") for n in names]]


@pytest.fixture(scope="module")
def independent_fx(independent_temperatures):
    """F_x(t) = G_total[F_x, :] · T_facets(t): the independently simulated temperatures times
    the library's gain matrix on the same 24 mm base mesh (whose six rows are checked against
    the Monte-Carlo tracer in tests/lpf/test_montecarlo_six_rows.py)."""
    from ltpda_py.lpf.forces import gain_matrix

    return independent_temperatures[1] @ gain_matrix("total", mesh=0.024)[0]


def _hand_snr(a: np.ndarray, dt: float = 1.0) -> float:
    """Matched-filter SNR written out from PHYSICS.md/docs: SNR² = 4 Σ_k |X_k|² / S(f_k) Δf over
    the DFT bins with 1 mHz <= f_k <= 30 mHz, X_k = dt · Σ_n a_n e^{-2πi kn/N}, Δf = 1/(N dt),
    S(f) = (3e-14 [1 + (f / 3 mHz)²])² (m s⁻²)² / Hz. The DFT is evaluated as an explicit
    sum (no FFT, no library code) on the bins of the band only, 50 bins at a time."""
    n = a.size
    k = np.arange(int(np.ceil(FMIN * n * dt)), int(np.floor(FMAX * n * dt)) + 1)
    f = k / (n * dt)
    assert f[0] == pytest.approx(FMIN) and f[-1] == pytest.approx(FMAX)
    X = np.concatenate([dt * (np.exp(-2j * np.pi * np.outer(kk, np.arange(n)) / n) @ a)
                        for kk in np.array_split(k, max(1, k.size // 50))])
    S = (3e-14 * (1.0 + (f / 3e-3) ** 2)) ** 2
    return float(np.sqrt(4.0 * np.sum(np.abs(X) ** 2 / S) / (n * dt)))


def test_headline_peak_force_x(results, independent_fx):
    """Peak |F_x| equals the gain matrix times independently simulated facet temperatures
    (rounding only: different summation orders), over the whole series."""
    fx = results["F_x"].y
    peak = float(np.max(np.abs(fx)))
    assert peak == pytest.approx(float(np.max(np.abs(independent_fx))), rel=1e-9)
    np.testing.assert_allclose(fx, independent_fx, rtol=0, atol=1e-9 * peak)


def test_headline_peak_force_x_lumped_estimate(independent_temperatures, independent_fx):
    """Lumped order-of-magnitude check of F_x without any view factor: infinite parallel grey
    plates (PHYSICS.md Eq. 2 with the multi-reflection factor ε_w (1 + ρ_TM) / (1 − ρ_w ρ_TM)
    = 1.4348, plus Eq. 3 for the radiometer, A = the 46 mm TM face) times the face-mean
    ΔT_x of the independently simulated temperatures. In the real cavity part of the flux
    leaves sideways through the 4 mm gaps and reaches the TM obliquely, so the force is
    expected below the infinite-plate value (measured 0.63 of it); the stated tolerance is a
    factor [0.4, 1.0] (a wrong mass, unit or sign of the gains lies far outside)."""
    from scipy.constants import c, sigma

    names, temps = independent_temperatures
    mean = {w: temps[:, [i for i, n in enumerate(names) if n.startswith(f"EH{w}_")]].mean(axis=1)
            for w in ("+X", "-X")}
    dtx = mean["+X"] - mean["-X"]
    area, t0 = 0.046**2, 293.0
    k_rp = (8.0 / 3.0) * sigma * t0**3 * area / c * 0.05 * (1 + 0.98) / (1 - 0.95 * 0.98)
    k_rm = 1e-5 * area / (4.0 * t0)
    assert k_rp == pytest.approx(1.4348 * 2.6846e-11, rel=1e-4)  # PHYSICS.md's numbers
    assert k_rm == pytest.approx(1.8055e-11, rel=1e-4)
    lumped = (k_rp + k_rm) * np.max(np.abs(dtx))
    ratio = float(np.max(np.abs(independent_fx))) / lumped
    assert 0.4 < ratio < 1.0, ratio
    # heating +X pushes the TM towards -X: F_x and ΔT_x have opposite signs at the peak
    i = int(np.argmax(np.abs(dtx)))
    assert independent_fx[i] * dtx[i] < 0


def test_headline_acceleration_is_force_over_mass(results):
    """a_x = F_x / m exactly (Newton), with m = 1.96 kg from PHYSICS.md."""
    np.testing.assert_allclose(results["a_x"].y, results["F_x"].y / TM_MASS, rtol=1e-15, atol=0)


def test_headline_snr_hand_computed_matched_filter(results, independent_fx):
    """The SNR against a matched filter written out with numpy (see :func:`_hand_snr`) on
    a_x = F_x / 1.96 kg; agrees to rounding (FFT vs explicit DFT)."""
    want = _hand_snr(independent_fx / TM_MASS)
    assert float(results["snr_a_x"].value) == pytest.approx(want, rel=1e-9)
    assert 10 < want < 1000  # PHYSICS.md: the design target is SNR ≈ 50, so the same order


def test_headline_power_for_target_snr(results, independent_fx):
    """The chain is linear in the heater power (heat → temperature → force → acceleration), so
    SNR ∝ P and P(SNR = 50) = P0 · 50 / SNR(P0), with SNR(P0) the hand-computed value."""
    want = P0 * SNR_TARGET / _hand_snr(independent_fx / TM_MASS)
    assert float(results["P_for_snr"].value) == pytest.approx(want, rel=1e-9)
    assert results["P_for_snr"].units.is_equivalent("W")
