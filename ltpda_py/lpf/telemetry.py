"""Simulated LPF telemetry of a heater experiment: sensor readouts and TM acceleration, seeded.

What is observed in a heater run, simulated from injected "true" parameters:

1. the commanded heater powers (given: :func:`~ltpda_py.lpf.thermal_model.heater_inputs`),
   deposited with an optional heater-efficiency error (``truth["heater_efficiency"]``);
2. the EH thermal network at the true parameters (:func:`~ltpda_py.lpf.families.eh_thermal`),
   discretised by zero-order hold at the heaters' sampling time and simulated;
3. the temperature-sensor readouts ``TS_<wall>_<k>`` = true sensor temperature + sensor
   noise of one-sided PSD

   .. math:: S_T(f) = L_T^2 \\,[1 + f_c / f] \\quad \\mathrm{K^2/Hz},

   flat at ``level`` :math:`L_T` (K/√Hz) above the corner :math:`f_c` and 1/f below it
   (:func:`sensor_noise_psd`; default 1e-5 K/√Hz, corner 1 mHz, a modelling choice near
   the LPF temperature-diagnostics noise);
4. the TM acceleration along the interferometer axis, ``a_x`` = F_x / m from the per-effect
   force block at the true scale factors (:func:`~ltpda_py.lpf.families.force_effects`) +
   acceleration noise at the LPF requirement level, one-sided PSD

   .. math:: S_a(f) = L_a^2 \\,[1 + (f / f_k)^2]^2 \\quad \\mathrm{m^2\\,s^{-4}/Hz}

   with :math:`L_a` = 3e-14 m s⁻² Hz^-1/2 and :math:`f_k` = 3 mHz (PHYSICS.md), applied at
   every frequency of the record (:func:`acceleration_noise_psd`).

The noise is Gaussian, synthesised in the frequency domain (:mod:`ltpda_py.dsp._noise`,
``pad``-times longer record, first part kept, zero mean). Each channel has its own stream:
``numpy.random.SeedSequence(seed).spawn(n_sensors + 1)``, sensors in output order, the
acceleration last; the seed is recorded, so the telemetry replays bit for bit.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..core.collection import Collection, make_collection
from ..core.errors import ShapeError
from ..core.normalize import seed_arg
from ..core.registry import operation
from ..core.series import TimeSeries
from ..core.units import parse_unit
from ..dsp import _noise
from ..dsp.noise import psd_model
from ..ssm.ops import discretize, simulate
from .exchange import DEFAULT_H
from .families import (
    FORCE_PARAMETERS,
    THERMAL_PARAMETERS,
    eh_thermal,
    force_effects,
    force_effects_v1,
    force_effects_v2,
)

__all__ = ["telemetry", "telemetry_v1", "telemetry_v2", "sensor_noise_psd", "acceleration_noise_psd", "TRUTH_NAMES",
           "DEFAULT_SENSOR_NOISE", "DEFAULT_ACCELERATION_NOISE"]

#: Every parameter a study may inject: the thermal family's and the force family's.
TRUTH_NAMES = tuple(p.name for p in THERMAL_PARAMETERS + FORCE_PARAMETERS)
#: Sensor noise: flat ``level`` (K/√Hz), 1/f in the PSD below ``corner`` (Hz).
DEFAULT_SENSOR_NOISE: dict[str, float] = {"level": 1e-5, "corner": 1e-3}
#: Acceleration noise at the LPF requirement: ``level`` (m s⁻² Hz^-1/2), ``f_knee`` (Hz), ``scale``.
DEFAULT_ACCELERATION_NOISE: dict[str, float] = {"level": 3e-14, "f_knee": 3e-3, "scale": 1.0}


def _spec(value: Mapping[str, Any] | None, default: Mapping[str, float], argument: str) -> dict[str, float]:
    out = dict(default)
    if value is None:
        return out
    if not isinstance(value, Mapping):
        raise ShapeError(f"{argument}: expected a dict with keys {sorted(default)}, got {type(value).__name__}")
    unknown = sorted(set(value) - set(default))
    if unknown:
        raise ShapeError(f"{argument}: unknown keys {unknown}; expected {sorted(default)}")
    for key, v in value.items():
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not np.isfinite(v) \
                or v < 0:
            raise ShapeError(f"{argument}[{key!r}]: expected a finite number >= 0, got {v!r}")
        if key == "f_knee" and v == 0:
            raise ShapeError(f"{argument}[{key!r}]: expected a frequency > 0 Hz, got {v!r}")
        out[key] = float(v)
    return out


def sensor_noise_psd(level: float = 1e-5, corner: float = 1e-3) -> dict[str, Any]:
    """The temperature-sensor noise PSD ``level² (1 + corner / f)`` (K²/Hz) as a PSD model dict
    (:func:`ltpda_py.dsp.noise.psd_model`); ``level`` in K/√Hz, ``corner`` in Hz."""
    s0 = float(level) ** 2
    return {"kind": "sum", "terms": [{"kind": "powerlaw", "level": s0, "exponent": 0.0, "f0": 1.0},
                                     {"kind": "powerlaw", "level": s0 * float(corner), "exponent": -1.0, "f0": 1.0}]}


def acceleration_noise_psd(level: float = 3e-14, f_knee: float = 3e-3, scale: float = 1.0) -> dict[str, Any]:
    """The LPF requirement PSD ``(scale · level)² (1 + (f/f_knee)²)²`` (m² s⁻⁴/Hz) as a PSD model dict;
    ``level`` in m s⁻² Hz^-1/2, ``f_knee`` in Hz."""
    s0 = (float(scale) * float(level)) ** 2
    fk = float(f_knee)
    return {"kind": "sum", "terms": [{"kind": "powerlaw", "level": s0, "exponent": 0.0, "f0": 1.0},
                                     {"kind": "powerlaw", "level": 2.0 * s0 / fk**2, "exponent": 2.0, "f0": 1.0},
                                     {"kind": "powerlaw", "level": s0 / fk**4, "exponent": 4.0, "f0": 1.0}]}


def _truth(truth: Mapping[str, Any] | None) -> tuple[dict[str, float], dict[str, float]]:
    truth = dict(truth or {})
    unknown = sorted(set(truth) - set(TRUTH_NAMES))
    if unknown:
        raise ShapeError(f"truth: unknown parameter(s) {unknown}; injectable: {list(TRUTH_NAMES)}")
    thermal = {p.name: truth[p.name] for p in THERMAL_PARAMETERS if p.name in truth}
    force = {p.name: truth[p.name] for p in FORCE_PARAMETERS if p.name in truth}
    return eh_thermal.family.values(thermal, argument="truth"), force_effects.family.values(force, argument="truth")


def _heater_series(heaters: Any) -> dict[str, TimeSeries]:
    if isinstance(heaters, Collection) or isinstance(heaters, Mapping):
        pairs = dict(heaters.items())
    else:
        raise ShapeError(f"heaters: expected a Collection or dict of heater TimeSeries, got {type(heaters).__name__}")
    for key, ts in pairs.items():
        if not isinstance(ts, TimeSeries):
            raise ShapeError(f"heaters[{key!r}]: expected a TimeSeries, got {type(ts).__name__}")
    if not pairs:
        raise ShapeError("heaters: no heater series given")
    return pairs


@operation("lpf.telemetry", 3, public_path="lp.lpf.telemetry", multi_output=True, normalize={"seed": seed_arg})
def telemetry(
    heaters: Any,
    truth: dict[str, float] | None = None,
    seed: int | None = None,
    sensor_noise: dict[str, float] | None = None,
    acceleration_noise: dict[str, float] | None = None,
    geometry: dict[str, Any] | None = None,
    thermal: dict[str, Any] | None = None,
    optics: dict[str, Any] | None = None,
    mesh: float = DEFAULT_H,
    variant: str = "accommodation",
    tm_mass: float = 1.96,
    axis: str = "x",
    pad: int = 2,
) -> Collection:
    """Simulated telemetry of a heater run: noisy sensor readouts and TM acceleration.

    Parameters
    ----------
    heaters : Collection or dict of TimeSeries
        Commanded heater powers by heater-group input name (``H1``, ``H2``; W), e.g. from
        :func:`~ltpda_py.lpf.thermal_model.heater_inputs`; they set the time axis.
    truth : dict, optional
        Injected parameters (any of :data:`TRUTH_NAMES`): the thermal family's
        ``heat_capacity_scale``, ``joint_conductance_scale``, ``mount_conductance_scale``,
        ``heater_efficiency`` and the force family's ``rp_scale``, ``rm_scale``; the rest nominal (1).
    seed : int, optional
        Seed of the noise (drawn and recorded if None).
    sensor_noise : dict, optional
        ``{"level": K/√Hz, "corner": Hz}`` (default :data:`DEFAULT_SENSOR_NOISE`); level 0 for none.
    acceleration_noise : dict, optional
        ``{"level": m s⁻² Hz^-1/2, "f_knee": Hz, "scale": factor}``
        (default :data:`DEFAULT_ACCELERATION_NOISE`, the LPF requirement).
    geometry, thermal : dict, optional
        Configuration of the thermal family (:func:`~ltpda_py.lpf.families.eh_thermal`).
    optics, mesh, variant
        Configuration of the force family (:func:`~ltpda_py.lpf.families.force_effects`).
    tm_mass : float
        TM mass, kg.
    axis : {"x", "y", "z"}
        Force axis of the acceleration channel.
    pad : int
        Noise-synthesis length factor (see :func:`ltpda_py.noise.colored`).

    Returns
    -------
    Collection
        The sensor readouts ``TS_...`` (K, relative to T0) and ``a_<axis>`` (m s⁻²).

    Notes
    -----
    Version 3 builds the force family's version 3 (the gains of ``lpf.force_block`` version 4);
    version 2 (:func:`telemetry_v2`) its version 2 and version 1 (:func:`telemetry_v1`) its
    version 1, both kept for replay.
    """
    return _telemetry(heaters, truth, seed, sensor_noise, acceleration_noise, geometry, thermal, optics, mesh,
                      variant, tm_mass, axis, pad, force_effects)


@operation("lpf.telemetry", 2, public_path="lp.lpf.telemetry_v2", multi_output=True, normalize={"seed": seed_arg})
def telemetry_v2(
    heaters: Any,
    truth: dict[str, float] | None = None,
    seed: int | None = None,
    sensor_noise: dict[str, float] | None = None,
    acceleration_noise: dict[str, float] | None = None,
    geometry: dict[str, Any] | None = None,
    thermal: dict[str, Any] | None = None,
    optics: dict[str, Any] | None = None,
    mesh: float = DEFAULT_H,
    variant: str = "accommodation",
    tm_mass: float = 1.96,
    axis: str = "x",
    pad: int = 2,
) -> Collection:
    """Version 2 of :func:`telemetry`: the acceleration from the force family's version 2 (the
    gains of ``lpf.force_block`` version 3). Kept so that files holding version 2 replay
    bit-exactly; use :func:`telemetry`."""
    return _telemetry(heaters, truth, seed, sensor_noise, acceleration_noise, geometry, thermal, optics, mesh,
                      variant, tm_mass, axis, pad, force_effects_v2)


@operation("lpf.telemetry", 1, public_path="lp.lpf.telemetry_v1", multi_output=True, normalize={"seed": seed_arg})
def telemetry_v1(
    heaters: Any,
    truth: dict[str, float] | None = None,
    seed: int | None = None,
    sensor_noise: dict[str, float] | None = None,
    acceleration_noise: dict[str, float] | None = None,
    geometry: dict[str, Any] | None = None,
    thermal: dict[str, Any] | None = None,
    optics: dict[str, Any] | None = None,
    mesh: float = DEFAULT_H,
    variant: str = "accommodation",
    tm_mass: float = 1.96,
    axis: str = "x",
    pad: int = 2,
) -> Collection:
    """Version 1 of :func:`telemetry`: the acceleration from the force family's version 1 (the
    gains of ``lpf.force_block`` version 2). Kept so that files holding version 1 replay
    bit-exactly; use :func:`telemetry`."""
    return _telemetry(heaters, truth, seed, sensor_noise, acceleration_noise, geometry, thermal, optics, mesh,
                      variant, tm_mass, axis, pad, force_effects_v1)


def _telemetry(heaters: Any, truth: dict[str, float] | None, seed: int | None, sensor_noise: dict[str, float] | None,
               acceleration_noise: dict[str, float] | None, geometry: dict[str, Any] | None,
               thermal: dict[str, Any] | None, optics: dict[str, Any] | None, mesh: float, variant: str,
               tm_mass: float, axis: str, pad: int, force_family: Any) -> Collection:
    if axis not in ("x", "y", "z"):
        raise ShapeError(f"axis: expected 'x', 'y' or 'z', got {axis!r}")
    if isinstance(tm_mass, bool) or not isinstance(tm_mass, (int, float)) or not np.isfinite(tm_mass) or tm_mass <= 0:
        raise ShapeError(f"tm_mass: expected a mass > 0 kg, got {tm_mass!r}")
    if isinstance(pad, bool) or not isinstance(pad, int) or pad < 1:
        raise ShapeError(f"pad: expected an int >= 1, got {pad!r}")
    s_noise = _spec(sensor_noise, DEFAULT_SENSOR_NOISE, "sensor_noise")
    a_noise = _spec(acceleration_noise, DEFAULT_ACCELERATION_NOISE, "acceleration_noise")
    thermal_truth, force_truth = _truth(truth)
    series = _heater_series(heaters)
    ref = next(iter(series.values()))
    fs, n = ref.fs, len(ref)
    model = eh_thermal(thermal_truth, geometry=geometry, thermal=thermal, include_tm_outputs=True)
    temps = simulate(discretize(model, 1.0 / fs), series)
    block = force_family(force_truth, geometry=geometry, optics=optics, mesh=mesh, variant=variant)
    row = block.output_index(f"F_{axis}")
    force = np.zeros(n)
    for j, port in enumerate(block.inputs):
        if block.D[row, j] != 0.0:
            force += block.D[row, j] * temps[port].y
    sensors = [o for o in model.outputs if o.startswith("TS_")]
    streams = np.random.SeedSequence(seed).spawn(len(sensors) + 1)
    s_psd = sensor_noise_psd(s_noise["level"], s_noise["corner"])
    members: list[TimeSeries] = []
    kelvin = parse_unit("K")
    for name, ss in zip(sensors, streams[:-1]):
        y = np.array(temps[name].y, dtype=np.float64)
        if s_noise["level"] > 0:
            y = y + _colored(n, fs, s_psd, ss, pad)
        members.append(_ts(y, ref, kelvin, name, f"sensor readout {name} (true + noise), K relative to T0"))
    a = force / float(tm_mass)
    if a_noise["level"] > 0 and a_noise["scale"] > 0:
        a = a + _colored(n, fs, acceleration_noise_psd(a_noise["level"], a_noise["f_knee"], a_noise["scale"]),
                         streams[-1], pad)
    members.append(_ts(a, ref, parse_unit("m s-2"), f"a_{axis}", f"TM acceleration along {axis} (F/m + noise)"))
    return make_collection(members, name="telemetry")


def _colored(n: int, fs: float, psd: dict[str, Any], seq: np.random.SeedSequence, pad: int) -> np.ndarray:
    rng = np.random.Generator(np.random.PCG64(seq))
    return _noise.coloured_noise(n, fs, lambda f: psd_model(psd, f), rng=rng, pad=pad)


def _ts(y: np.ndarray, ref: TimeSeries, units: Any, name: str, description: str) -> TimeSeries:
    y = np.ascontiguousarray(y, dtype=np.float64)
    y.setflags(write=False)
    return TimeSeries._make(y=y, dy=None, fs=ref.fs, t0=ref.t0, units=units, epoch=ref.epoch, name=name,
                            description=description)
