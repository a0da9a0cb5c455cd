"""Registered LPF operations: heater inputs, thermal model, force blocks, requirement, SNR."""

from __future__ import annotations

import astropy.units as u
import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.lpf.experiment import HeaterExperiment
from ltpda_py.lpf.forces import AXES, force_block, gain_matrix
from ltpda_py.lpf.geometry import Geometry
from ltpda_py.lpf.requirement import requirement_asd, snr
from ltpda_py.lpf.thermal_model import heater_inputs, thermal_model
from ltpda_py.lpf.thermal_network import ThermalParameters, build_network

COARSE = 0.024  # base radiosity mesh (m) coarse enough for fast tests


def test_heater_inputs_match_experiment_and_replay(tmp_path):
    h = heater_inputs()
    ref = HeaterExperiment().heater_powers()
    assert h.names == ("H1", "H2")
    for key in ("H1", "H2"):
        np.testing.assert_array_equal(h[key].y, ref[key])
        assert str(h[key].units) == "W" and h[key].fs == 1.0
    # Table 4: 10 mW alternately, 4000 s of heating -> 20 J per group
    assert h["H1"].y.sum() == pytest.approx(0.010 * 2000)
    lp.save(h, tmp_path / "h.nc")
    back = lp.load(tmp_path / "h.nc")
    lp.replay(back["H2"])
    assert back["H2"].history.selector == "H2"


def test_heater_inputs_bad_timing_names_parameter():
    with pytest.raises(lp.ShapeError, match="duration|total"):
        heater_inputs(duration=30000.0, total=20000.0)


def test_thermal_model_equals_network_matrices():
    m = thermal_model(parameters={"wall_thickness": 0.02})
    net = build_network(Geometry(), ThermalParameters.default(wall_thickness=0.02), include_tm_outputs=True)
    np.testing.assert_array_equal(m.A, net.A)
    np.testing.assert_array_equal(m.B, net.B)
    assert m.inputs == ("H1", "H2")
    assert all(str(x) == "W" for x in m.input_units)
    assert all(str(x) == "K" for x in m.output_units)
    assert "T_EH+X_00" in m.outputs and "T_TM-Z_11" in m.outputs
    assert m.params["wall_thickness"] == 0.02


def test_thermal_model_bad_parameter():
    with pytest.raises(lp.ShapeError, match="wall_thickness"):
        thermal_model(parameters={"wall_thickness": -1.0})
    with pytest.raises(lp.ShapeError, match="unknown keys"):
        thermal_model(geometry={"sides": 0.04})


def test_force_blocks_names_units_and_sum():
    rp = force_block("radiation_pressure", mesh=COARSE)
    rm = force_block("radiometer", mesh=COARSE)
    tot = force_block("total", mesh=COARSE)
    names = tuple(f"T_{n}" for n in Geometry().facets().names)
    for blk, sfx in ((rp, "_RP"), (rm, "_RM"), (tot, "")):
        assert blk.inputs == names
        assert blk.outputs == tuple(a + sfx for a in AXES)
        assert blk.n_states == 0
        assert blk.output_units == (u.N,) * 3 + (u.N * u.m,) * 3
    np.testing.assert_allclose(tot.D, rp.D + rm.D, rtol=0, atol=0)
    np.testing.assert_array_equal(rp.D, gain_matrix("radiation_pressure", mesh=COARSE))
    # thermal outputs and force inputs share names: they assemble by name
    assert set(tot.inputs) <= set(thermal_model().outputs)


def test_force_block_physics_sign_and_symmetry():
    """Heating +X pushes the TM towards -X; heating -X the mirror; y/z heating gives no F_x."""
    g = gain_matrix("total", mesh=COARSE)
    facets = Geometry().facets()
    plus = [i for i, n in enumerate(facets.names) if n.startswith("EH+X")]
    minus = [i for i, n in enumerate(facets.names) if n.startswith("EH-X")]
    fx_plus, fx_minus = g[0, plus].sum(), g[0, minus].sum()
    assert fx_plus < 0 < fx_minus
    assert fx_plus == pytest.approx(-fx_minus, rel=1e-9)


def test_force_block_bad_inputs():
    with pytest.raises(lp.ShapeError, match="effect"):
        force_block("outgassing")
    with pytest.raises(lp.ShapeError, match="mesh"):
        force_block("radiometer", mesh=-1.0)
    with pytest.raises(lp.ShapeError, match="optics"):
        force_block("radiometer", optics={"emissivity": 0.1}, mesh=COARSE)
    with pytest.raises(lp.ShapeError):
        force_block("radiation_pressure", optics={"eps_tm": 0.5, "rho_tm": 0.9}, mesh=COARSE)


def test_gain_scheme_bad_inputs():
    """A gain scheme that does not exist is refused by name (``version``, ``edge_crossings``)."""
    from ltpda_py.lpf import exchange
    from ltpda_py.lpf.forces import gain_matrix

    for bad in (0, 5, "3", None, True):
        with pytest.raises(lp.ShapeError, match="version: expected one of"):
            gain_matrix("radiometer", mesh=COARSE, version=bad)
    mesh = exchange.build_mesh(lp.lpf.Geometry(), 0.046)
    for bad in ("yes", 1, None):
        with pytest.raises(ValueError, match="edge_crossings must be True or False"):
            exchange.exchange_operators(mesh, edge_crossings=bad)


def test_requirement_closed_form():
    req = requirement_asd(f=[1e-3, 3e-3, 3e-2])
    np.testing.assert_allclose(req.y, [3e-14 * (1 + 1 / 9), 6e-14, 3e-14 * 101], rtol=1e-15)
    assert req.units.is_equivalent(lp.core.units.parse_unit("m s-2 Hz(-1/2)"))


def test_snr_of_a_sine_matches_closed_form():
    """SNR² = 4 ∫|X|²/S df; for a sine of amplitude A over T s: SNR = A sqrt(T / S(f0))."""
    fs, T = 1.0, 20000.0
    f0 = 100 / T  # on the DFT grid, inside 1-30 mHz
    A = 1e-14
    sig = lp.waveform.sine(fs=fs, nsecs=T, f=f0, amplitude=A, units="m s-2", name="a")
    value = float(snr(sig).value)
    S = (3e-14 * (1 + (f0 / 3e-3) ** 2)) ** 2
    assert value == pytest.approx(A * np.sqrt(T / S), rel=1e-9)
    # linear in amplitude
    assert float(snr(sig * 3.0).value) == pytest.approx(3 * value, rel=1e-12)


def test_snr_bad_inputs():
    sig = lp.waveform.sine(fs=1.0, nsecs=100.0, f=0.01, units="m")
    with pytest.raises(lp.UnitError, match="acceleration"):
        snr(sig)
    acc = lp.waveform.sine(fs=1.0, nsecs=100.0, f=0.01, units="m s-2")
    with pytest.raises(lp.ShapeError, match="fmin"):
        snr(acc, fmin=0.02, fmax=0.01)
