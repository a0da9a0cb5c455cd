"""Boundaries of the LPF thermal-model and model-family configuration (probe of session 5).

Each test pins one defect of the probe: bad input is refused with the library's error,
naming the argument, instead of silently giving another model.
"""

from __future__ import annotations

import astropy.units as u
import numpy as np
import pytest

import ltpda_py as lp
from ltpda_py.core.errors import ShapeError, UnitError
from ltpda_py.lpf.exchange.mesh import build_mesh
from ltpda_py.lpf.experiment import HeaterExperiment
from ltpda_py.lpf.geometry import Geometry
from ltpda_py.lpf.thermal_network import (
    HeaterSpec,
    SensorSpec,
    ThermalParameters,
    build_network,
    sample_transfer_functions,
)

COARSE = 0.046  # coarse radiosity mesh: the refusals come before any gain is computed


# --------------------------------------------------------------------------- 01 packaged placements
@pytest.mark.parametrize("n", [3, 4])
def test_packaged_heaters_refused_on_a_geometry_they_were_not_placed_for(n):
    with pytest.raises(ValueError, match=r"packaged heater 'H1_1'.*n=2.*pass heaters and sensors"):
        build_network(Geometry(n=n))
    with pytest.raises(ShapeError, match=r"eh_thermal: geometry n=3: the packaged heater"):
        lp.lpf.families.eh_thermal(geometry={"n": 3})
    with pytest.raises(ShapeError, match=r"thermal_model: geometry n=4: the packaged heater"):
        lp.lpf.thermal_model(geometry={"n": 4})


def test_packaged_sensors_refused_and_own_placements_accepted_on_other_n():
    p = ThermalParameters.default()
    own_heaters = [HeaterSpec("H1_1", "H1", "EH+X_11")]
    with pytest.raises(ValueError, match=r"packaged sensor 'TS_\+X_1'"):
        build_network(Geometry(n=3), p.replace(heaters=own_heaters))
    net = build_network(Geometry(n=3), p.replace(heaters=own_heaters, sensors=[SensorSpec("S", "EH-X_12")]))
    assert net.input_names == ("H1",) and net.sensor_names == ("S",)


# --------------------------------------------------------------------------- 02 Quantity frequencies
def test_quantity_frequency_converted_to_hz():
    net = build_network(Geometry())
    hq = sample_transfer_functions(net, u.Quantity([1.0, 2.0], u.mHz))
    hp = sample_transfer_functions(net, [1e-3, 2e-3])
    assert hq.f.tolist() == [1e-3, 2e-3]
    assert hq.response.tobytes() == hp.response.tobytes()
    with pytest.raises(UnitError, match="f: expected frequencies in Hz"):
        sample_transfer_functions(net, u.Quantity([1.0], u.s))


# --------------------------------------------------------------------------- 03 gaps
@pytest.mark.parametrize("gaps", [(True, 2.9e-3, 3.5e-3), ("4e-3", "2.9e-3", "3.5e-3")])
def test_gaps_refuse_bools_and_strings(gaps):
    with pytest.raises(TypeError, match="gaps"):
        Geometry(gaps=gaps)
    with pytest.raises(ShapeError, match=r"geometry\['gaps'\]"):
        lp.lpf.thermal_model(geometry={"gaps": list(gaps)})


# --------------------------------------------------------------------------- 04 mesh=True
def test_mesh_true_refused():
    with pytest.raises(ShapeError, match="mesh: expected a radiosity-mesh size > 0 m, got True"):
        lp.lpf.force_block("radiation_pressure", mesh=True)
    with pytest.raises(ValueError, match="h "):
        build_mesh(Geometry(), h=True)


# --------------------------------------------------------------------------- 05 complex scalars
def test_numpy_complex_scalars_refused():
    with pytest.raises(ValueError, match="mount_conductance must be a real number"):
        ThermalParameters.default(mount_conductance=np.complex128(0.02 + 5j))
    with pytest.raises(ValueError, match="amplitude must be a real number"):
        HeaterExperiment(amplitude=np.complex128(0.01 + 1j))


# --------------------------------------------------------------------------- 06 sensor positions
@pytest.mark.parametrize("position", [(True, False), "01", ("0.5", "0.5")])
def test_sensor_position_must_be_two_real_numbers(position):
    with pytest.raises(ValueError, match="position must be two real numbers"):
        SensorSpec("S", "EH+X_00", position)


def test_sensor_position_string_refused_through_thermal_model():
    with pytest.raises(ShapeError, match="position must be two real numbers"):
        lp.lpf.thermal_model(parameters={"sensors": [{"name": "TS_a", "facet": "EH+X_01", "position": "11"}]})
    ok = SensorSpec("S", "EH+X_00", [0.25, np.float64(0.75)])
    assert ok.position == (0.25, 0.75)


# --------------------------------------------------------------------------- 07 f_knee = 0
def test_acceleration_noise_f_knee_zero_refused():
    h = lp.lpf.heater_inputs(total=400.0, duration=400.0, period=200.0)
    with pytest.raises(ShapeError, match=r"acceleration_noise\['f_knee'\]: expected a frequency > 0 Hz"):
        lp.lpf.telemetry(h, seed=1, mesh=COARSE, acceleration_noise={"f_knee": 0.0})


# --------------------------------------------------------------------------- 08 geometry errors
@pytest.mark.parametrize(("call", "key"), [
    (lambda: lp.lpf.force_block(geometry={"side": -1}), "side"),
    (lambda: lp.lpf.force_block(geometry={"gaps": 0.004}), "gaps"),
    (lambda: lp.lpf.forces.gain_matrix(geometry={"n": 2.0}), "n"),
    (lambda: lp.lpf.families.force_effects(geometry={"side": 0}), "side"),
    (lambda: lp.lpf.thermal_model(geometry={"gaps": 0.004}), "gaps"),
])
def test_geometry_errors_are_shape_errors_naming_the_key(call, key):
    with pytest.raises(ShapeError, match=rf"geometry\['{key}'\]"):
        call()


def test_scalar_gaps_message():
    with pytest.raises(ShapeError, match=r"expected 3 gaps in m \(x, y, z\), got 0.004"):
        lp.lpf.force_block(geometry={"gaps": 0.004})


# --------------------------------------------------------------------------- 09 optics messages
@pytest.mark.parametrize(("effect", "optics", "variant", "message"), [
    ("radiometer", {"rm_rho_tm": 1.5}, "accommodation", r"optics\['rm_rho_tm'\]: expected a value in \[0, 1\]"),
    ("radiometer", {"rm_eps_eh": 2.0}, "paper_equivalent_emissivity", r"optics\['rm_eps_eh'\]"),
    ("radiation_pressure", {"eps_eh": 1.2}, "accommodation", r"optics\['eps_eh'\]: expected a value in \[0, 1\]"),
    ("radiation_pressure", {"rho_tm": 0.99}, "accommodation", r"optics\['eps_tm'\] \+ optics\['rho_tm'\] \(TM"),
    ("total", {"p": -1.0}, "accommodation", r"optics\['p'\]"),
])
def test_optics_errors_name_the_optics_key(effect, optics, variant, message):
    with pytest.raises(ShapeError, match=message):
        lp.lpf.force_block(effect, optics=optics, variant=variant, mesh=COARSE)


# --------------------------------------------------------------------------- 10 name lists
@pytest.mark.parametrize(("kw", "message"), [
    ({"outputs": "TS_+X_1"}, "outputs: expected a list of names"),
    ({"inputs": "H1"}, "inputs: expected a list of names"),
    ({"inputs": ["H1", "H1"]}, r"inputs: names given more than once: \['H1'\]"),
    ({"outputs": ["TS_+X_1", "TS_+X_1"]}, "outputs: names given more than once"),
])
def test_transfer_function_names_not_split_or_repeated(kw, message):
    with pytest.raises(ShapeError, match=message):
        lp.lpf.thermal_transfer_functions([1e-3], subdivisions=1, **kw)
    net = build_network(Geometry())
    with pytest.raises(ShapeError, match=message):
        sample_transfer_functions(net, [1e-3], **kw)


# --------------------------------------------------------------------------- 11 variant typo
@pytest.mark.parametrize("effect", ["radiation_pressure", "radiometer", "total"])
def test_variant_validated_for_every_effect(effect):
    with pytest.raises(ShapeError, match="variant: expected one of"):
        lp.lpf.force_block(effect, variant="acommodation", mesh=COARSE)


# --------------------------------------------------------------------------- 12 include_tm_outputs
@pytest.mark.parametrize("value", ["False", "no", 0.0, 1])
def test_include_tm_outputs_must_be_bool(value):
    with pytest.raises(ShapeError, match="include_tm_outputs: expected True or False"):
        lp.lpf.thermal_model(include_tm_outputs=value)
    with pytest.raises(ShapeError, match="include_tm_outputs: expected True or False"):
        lp.lpf.families.eh_thermal(include_tm_outputs=value)
    assert len(build_network(Geometry(), include_tm_outputs=np.False_).output_names) == 28


# --------------------------------------------------------------------------- 13 tiny mesh
def _must_not_compute(*args, **kwargs):
    raise AssertionError("the gains of a too-fine mesh were computed instead of refused")


@pytest.mark.parametrize(("h", "message"), [
    (1e-3, r"mesh: 0.001 m gives at least 472083 radiosity cells .* and this machine has 16 GiB"),
    (3e-3, r"mesh: 0.003 m gives 267520 radiosity cells on the finest Richardson level"),
    (1e-6, r"mesh: 1e-06 m gives at least"),
])
def test_tiny_mesh_refused_before_allocating(monkeypatch, h, message):
    # the gain computation is replaced by a sentinel, so a regression fails without allocating;
    # a machine of 16 GiB (the limit: operators of 72 (cells / 8)^2 bytes at most that much)
    monkeypatch.setattr(lp.lpf.forces, "_physical_memory", lambda: 16.0 * 2**30)
    monkeypatch.setattr(lp.lpf.forces, "radiation_pressure_gains", _must_not_compute)
    monkeypatch.setattr(lp.lpf.forces, "radiometer_gains", _must_not_compute)
    with pytest.raises(ShapeError, match=message):
        lp.lpf.forces.gain_matrix("radiation_pressure", mesh=h)
    with pytest.raises(ShapeError, match="mesh: "):
        lp.lpf.force_block("total", mesh=h)


def test_the_mesh_limit_follows_the_machines_memory(monkeypatch):
    """The 6 mm mesh (68 224 cells, ~4.9 GiB of operators) passes on a 16 GiB machine and is
    refused on a 2 GiB one; the default passes on both."""
    from ltpda_py.lpf.geometry import Geometry

    check = lp.lpf.forces._check_mesh_size
    for gib, ok in ((16.0, True), (2.0, False)):
        monkeypatch.setattr(lp.lpf.forces, "_physical_memory", lambda g=gib: g * 2**30)
        check(Geometry(), 0.012, "blended")
        if ok:
            check(Geometry(), 0.006, "blended")
        else:
            with pytest.raises(ShapeError, match="68224 radiosity cells"):
                check(Geometry(), 0.006, "blended")
