"""The EH1 heater experiment pipeline end to end, through the `ltpda` command.

Asserts the paper's qualitative temperature observations and conclusions on the pipeline's
own outputs, that every output replays bit-exactly from the file, and that --set works.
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
