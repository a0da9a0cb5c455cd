"""LPF thermal diagnostics: EH geometry, exchange factors, force gains, thermal network, experiments.

Registered operations (replayable): :func:`heater_inputs`, :func:`thermal_model`,
:func:`thermal_transfer_functions`, :func:`force_block`, :func:`requirement_asd`, :func:`snr`,
:func:`telemetry` and the model families of :mod:`.families`.
The numerical modules work on plain arrays, one concept per file (table: ``docs/lpf.md``):

* :mod:`.geometry` — TM/EH geometry, facet table, surface optics;
* :mod:`.viewfactors` (package) — closed-form, obstructed, vector/moment view factors;
* :mod:`.exchange` (package) — radiosity mesh, operators, solve, Richardson extrapolation,
  the gain matrices of both effects;
* :mod:`.montecarlo` — the independent Monte-Carlo check of the gains;
* :mod:`.thermal_network` (package) — thermal parameters, network, frequency responses;
* :mod:`.experiment` — heater schedules (Table 4);
* :mod:`.forces`, :mod:`.thermal_model`, :mod:`.requirement`, :mod:`.telemetry`,
  :mod:`.families` — the registered operations and model families.
"""

from . import families, forces, requirement
from . import thermal_model as thermal
from .forces import force_block, gain_matrix
from .geometry import Geometry, SurfaceOptics
from .requirement import requirement_asd, snr
from .telemetry import acceleration_noise_psd, sensor_noise_psd, telemetry, telemetry_v1, telemetry_v2
from .thermal_model import heater_inputs, thermal_model, thermal_transfer_functions

__all__ = [
    "Geometry", "SurfaceOptics", "families", "telemetry", "telemetry_v1", "telemetry_v2", "sensor_noise_psd",
    "acceleration_noise_psd",
    "force_block", "forces", "gain_matrix", "heater_inputs", "requirement",
    "requirement_asd", "snr", "thermal", "thermal_model", "thermal_transfer_functions",
]
