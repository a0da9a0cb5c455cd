"""Registered operations of the LPF thermal chain: heater inputs and the EH thermal model.

These wrap the plain-numpy builders (:mod:`.thermal_network`, :mod:`.experiment`) as
history-recording operations whose parameters are plain data, so the thermal model and the
heater signals of a pipeline replay from their files.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.collection import make_collection
from ..core.errors import ShapeError
from ..core.registry import operation
from ..core.series import TimeSeries
from ..core.units import parse_unit
from ..ssm.model import StateSpaceModel, make_ssm
from .experiment import HeaterExperiment
from .geometry import Geometry
from .thermal_network import ThermalParameters, build_network

__all__ = ["heater_inputs", "thermal_model", "geometry_from", "DEFAULT_GEOMETRY"]

DEFAULT_GEOMETRY: dict[str, Any] = {"side": 0.046, "gaps": [4.0e-3, 2.9e-3, 3.5e-3], "n": 2}


def geometry_from(geometry: dict[str, Any] | None) -> Geometry:
    """A :class:`Geometry` from a plain dict ``{"side", "gaps", "n"}`` (defaults: PHYSICS.md)."""
    spec = dict(DEFAULT_GEOMETRY)
    if geometry:
        unknown = sorted(set(geometry) - set(spec))
        if unknown:
            raise ShapeError(f"geometry: unknown keys {unknown}; expected side, gaps, n")
        spec.update(geometry)
    gaps = spec["gaps"]
    if isinstance(gaps, (str, bytes, dict)) or not isinstance(gaps, (list, tuple, np.ndarray)) or len(gaps) != 3:
        raise ShapeError(f"geometry['gaps']: expected 3 gaps in m (x, y, z), got {gaps!r}")
    try:
        return Geometry(side=spec["side"], gaps=tuple(gaps), n=spec["n"])
    except (TypeError, ValueError) as exc:
        msg = str(exc)
        key = next((k for k in ("side", "gaps", "n") if msg.startswith(k)), None)
        raise ShapeError(f"geometry[{key!r}]: {msg}" if key else f"geometry: {msg}") from None


def _ops_value_error(exc: ValueError) -> ShapeError:
    return ShapeError(str(exc))


@operation("lpf.heater_inputs", 1, public_path="lp.lpf.heater_inputs", multi_output=True)
def heater_inputs(
    housing: str = "EH1",
    heaters: list[str] | None = None,
    amplitude: float = 0.010,
    heaters_per_group: int = 2,
    period: float = 2000.0,
    duty: float = 0.5,
    start: float = 0.0,
    duration: float = 4000.0,
    total: float = 20000.0,
    fs: float = 1.0,
    per: str = "group",
) -> Any:
    """Heater power time series of an alternating heater run (default: the paper's Table 4).

    Group k of ``heaters`` is on during slot k of each period (H1 in the first half-period,
    H2 in the second, for two groups), for ``duty * period`` s, from ``start`` for
    ``duration`` s, in a signal of ``total`` s at ``fs`` Hz. ``amplitude`` (W) is the power
    of the active group, shared equally by its ``heaters_per_group`` physical heaters.

    Returns
    -------
    Collection
        One TimeSeries in W per heater group (``per="group"``) or per physical heater
        (``per="heater"``: ``H1_1, H1_2, ...``).
    """
    if heaters is None:
        heaters = ["H1", "H2"]
    elif isinstance(heaters, str) or not isinstance(heaters, (list, tuple)):
        raise ShapeError(f"heaters: expected a list of heater-group names such as ['H1', 'H2'] (or None), "
                         f"got {heaters!r}")
    try:
        exp = HeaterExperiment(housing=housing, heaters=tuple(heaters), amplitude=amplitude,
                               heaters_per_group=heaters_per_group, period=period, duty=duty, start=start,
                               duration=duration, total=total, fs=fs)
        powers = exp.heater_powers(per=per)
    except ValueError as exc:
        raise _ops_value_error(exc) from None
    watt = parse_unit("W")
    series = []
    for key, p in powers.items():
        y = np.array(p, dtype=np.float64)
        y.setflags(write=False)
        series.append(TimeSeries._make(y=y, dy=None, fs=float(fs), t0=0.0, units=watt, epoch=None, name=key,
                                       description=f"{housing} heater {key} power"))
    return make_collection(series, name="heaters")


@operation("lpf.thermal_model", 1, public_path="lp.lpf.thermal_model")
def thermal_model(
    geometry: dict[str, Any] | None = None,
    parameters: dict[str, Any] | None = None,
    subdivisions: int = 1,
    inputs: str = "groups",
    include_tm_outputs: bool = True,
    name: str = "EH1_thermal",
) -> StateSpaceModel:
    """Continuous thermal state-space model of the EH (W in, K out) from the lumped network.

    Parameters
    ----------
    geometry : dict, optional
        ``{"side": m, "gaps": [m, m, m], "n": facets per edge}``; defaults as PHYSICS.md.
    parameters : dict, optional
        Overrides of :class:`~ltpda_py.lpf.thermal_network.ThermalParameters` fields (SI
        units, e.g. ``{"wall_thickness": 0.02}``); defaults from ``data/eh1_thermal.json``.
    subdivisions : int
        Split each facet into ``M × M`` thermal nodes (1 = the paper's resolution).
    inputs : {"groups", "heaters"}
        Heater groups (H1, H2) or physical heaters (H1_1, ...) as inputs.
    include_tm_outputs : bool
        Also output the (zero) TM facet temperatures, so force blocks assemble completely.

    Returns
    -------
    StateSpaceModel
        States = node temperature deviations from T0 (K); outputs ``T_<facet>`` and sensor
        readings ``TS_<wall>_<k>`` (K); the physical parameters are kept in ``params``.
    """
    try:
        params = ThermalParameters.default(**(parameters or {}))
        net = build_network(geometry_from(geometry), params, subdivisions=subdivisions, inputs=inputs,
                            include_tm_outputs=include_tm_outputs)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"thermal_model: {exc}") from None
    numeric = {k: float(v) for k, v in vars(params).items()
               if isinstance(v, (int, float)) and not isinstance(v, bool)}
    return make_ssm(net.A, net.B, net.C, net.D, None, inputs=list(net.input_names),
                    outputs=list(net.output_names), states=list(net.state_names),
                    input_units=list(net.input_units), output_units=list(net.output_units),
                    state_units=list(net.state_units), params=numeric, name=name,
                    description="LPF EH lumped thermal network (ESATAN stand-in), T relative to T0")


@operation("lpf.thermal_transfer_functions", 1, public_path="lp.lpf.thermal_transfer_functions", multi_output=True)
def thermal_transfer_functions(
    f: Any,
    geometry: dict[str, Any] | None = None,
    parameters: dict[str, Any] | None = None,
    subdivisions: int = 3,
    outputs: list[str] | None = None,
    inputs: list[str] | None = None,
) -> Any:
    """Sampled heater → facet/sensor transfer functions of a (finer) thermal network, in K/W.

    The stand-in for ESATAN's node-to-node transfer-function samples: each facet of the
    network is split into ``subdivisions × subdivisions`` nodes and the responses
    ``H(f) = C (2πif − A)⁻¹ B`` are evaluated exactly at ``f`` (Hz). Fit them into a
    state-space model with :func:`ltpda_py.ssm.fit.fit`.

    Returns
    -------
    Collection
        One complex FrequencySeries per (output, input) pair, named ``"<output>/<input>"``.
    """
    from .thermal_network import sample_transfer_functions

    try:
        params = ThermalParameters.default(**(parameters or {}))
        net = build_network(geometry_from(geometry), params, subdivisions=subdivisions)
        samples = sample_transfer_functions(net, f, outputs=outputs, inputs=inputs)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"thermal_transfer_functions: {exc}") from None
    unit = parse_unit("K / W")
    freq = np.array(samples.f, dtype=np.float64)
    freq.setflags(write=False)
    from ..core.series import FrequencySeries

    series = []
    for i, out in enumerate(samples.output_names):
        for j, inp in enumerate(samples.input_names):
            y = np.array(samples.response[i, j], dtype=np.complex128)
            y.setflags(write=False)
            series.append(FrequencySeries._make(f=freq, y=y, dy=None, units=unit, enbw=None, navs=None, fs=None,
                                                name=f"{out}/{inp}",
                                                description=f"thermal response {inp} -> {out} "
                                                            f"({subdivisions}x{subdivisions} sub-nodes per facet)"))
    return make_collection(series, name="thermal_transfer_functions")
