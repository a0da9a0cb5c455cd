"""Argument checks of :func:`~ltpda_py.analysis.tdfit.tdfit` and
:func:`~ltpda_py.analysis.tdfit.predict`: series maps and their time axes, unit conversion of
data, inputs and the noise PSD, the data's ``dy`` weights, fitted-parameter names, combination
weights and the normalisers of the scalar options.

Every check refuses with a library error (:class:`ShapeError`, :class:`UnitError`) that names the
argument at fault; nothing here computes a fit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..core.collection import Collection
from ..core.errors import ShapeError, UnitError
from ..core.series import TimeSeries
from ..core.units import conversion_factor, parse_unit, unit_div, unit_pow, unit_str
from ..dsp.fit import start_gap, start_text
from ..dsp.noise import _model_arg
from ..ssm.family import ModelFamily
from ..ssm.model import StateSpaceModel

__all__ = ["bool_or_none_arg", "combination_matrix", "dy_weights", "fit_names", "inputs_matrix", "noise_per_output",
           "psd_unit", "series_map", "stack"]

_HZ = parse_unit("Hz")


def bool_or_none_arg(argument: str):
    """Normaliser: ``None``, ``True`` or ``False`` (a numpy bool too), kept as given; anything else
    (a string such as ``"False"``, which is truthy, or a number) is refused naming ``argument``."""

    def check(value: Any) -> Any:
        if value is not None and not isinstance(value, (bool, np.bool_)):
            raise ShapeError(f"{argument}: expected True, False or None, got {value!r}")
        return value

    return check


def series_map(value: Any, argument: str) -> dict[str, TimeSeries]:
    """A Collection, dict or list of real, finite TimeSeries as a dict by port name."""
    if isinstance(value, (Collection, Mapping)):
        pairs = dict(value.items())
    elif isinstance(value, (list, tuple)):
        pairs = {getattr(ts, "name", ""): ts for ts in value}
    else:
        raise ShapeError(f"{argument}: expected a Collection or dict of TimeSeries by port name, "
                         f"got {type(value).__name__}")
    if not pairs:
        raise ShapeError(f"{argument}: no series given")
    for key, ts in pairs.items():
        if not isinstance(ts, TimeSeries):
            raise ShapeError(f"{argument}[{key!r}]: expected a TimeSeries, got {type(ts).__name__}")
        if ts.y.dtype.kind == "c" or not np.all(np.isfinite(ts.y)):
            raise ShapeError(f"{argument}[{key!r}]: series {ts.name!r} must be real and finite")
    return pairs


def _factor(ts: TimeSeries, unit: Any, argument: str, port: str) -> float:
    try:
        return 1.0 if ts.units == unit else conversion_factor(ts.units, unit)
    except UnitError:
        raise UnitError(f"{argument}[{port!r}]: series {ts.name!r} is in [{unit_str(ts.units) or '1'}], the "
                        f"model port expects [{unit_str(unit) or '1'}]") from None


def stack(series: Mapping[str, TimeSeries], ports: Sequence[str], units: Sequence[Any], argument: str,
          ref: TimeSeries) -> np.ndarray:
    """Rows of ``series`` in port order, converted to the port units, on ``ref``'s time axis."""
    out = np.empty((len(ports), len(ref)))
    for i, (port, unit) in enumerate(zip(ports, units)):
        ts = series[port]
        if (len(ts) != len(ref) or not math.isclose(ts.fs, ref.fs, rel_tol=1e-12)
                or abs(start_gap(ts, ref)) > 1e-9 / ref.fs):  # absolute starts: epoch + t0
            raise ShapeError(f"{argument}[{port!r}]: {len(ts)} samples at {ts.fs!r} Hz from {start_text(ts)}; "
                             f"expected {len(ref)} samples at {ref.fs!r} Hz from {start_text(ref)} like the others")
        out[i] = ts.y * _factor(ts, unit, argument, port)
    return out


def inputs_matrix(model: StateSpaceModel, inputs: Any) -> tuple[np.ndarray, TimeSeries]:
    """The inputs as a ``(n_inputs, n)`` array in the model's input units, and the reference series."""
    series = series_map(inputs, "inputs")
    unknown = sorted(set(series) - set(model.inputs))
    missing = [p for p in model.inputs if p not in series]
    if unknown or missing:
        raise ShapeError(f"inputs: the model's inputs are {list(model.inputs)}; missing {missing}, unknown {unknown}")
    ref = series[model.inputs[0]]
    return stack(series, model.inputs, model.input_units, "inputs", ref), ref


def dy_weights(data: Mapping[str, TimeSeries], ports: Sequence[str], units: Sequence[Any]) -> np.ndarray:
    """``1/dy`` of every data series, converted to the port units: an array ``(len(ports), n)``.

    Raises
    ------
    ShapeError
        A series without ``dy``, or with a ``dy`` that is 0 somewhere (weights ``1/dy`` need dy > 0).
    """
    rows = []
    for port, unit in zip(ports, units):
        ts = data[port]
        if ts.dy is None:
            raise ShapeError(f"data[{port!r}]: series {ts.name!r} has no dy; weights by the data's dy need it "
                             "on every fitted output")
        dy = np.asarray(ts.dy, dtype=float) * _factor(ts, unit, "data", port)
        if not np.all(np.isfinite(dy)) or np.any(dy <= 0):
            raise ShapeError(f"data[{port!r}]: series {ts.name!r} has uncertainties dy <= 0; weights 1/dy need "
                             "dy > 0 at every sample (or give a noise PSD model, noise=)")
        rows.append(1.0 / dy)
    return np.array(rows)


def psd_unit(port_unit: Any) -> str:
    """The unit of a PSD of a signal in ``port_unit``: ``port_unit²/Hz``, as a string."""
    return unit_str(unit_div(unit_pow(port_unit, 2), _HZ))


def _scaled(model: dict[str, Any], factor: float) -> dict[str, Any]:
    """A PSD model dict whose values are ``factor`` times those of ``model`` (a unit conversion)."""
    if factor == 1.0:
        return model
    if model["kind"] == "powerlaw":
        return {**model, "level": float(model["level"]) * factor}
    if model["kind"] == "table":
        return {**model, "psd": [float(p) * factor for p in model["psd"]]}
    return {**model, "terms": [_scaled(t, factor) for t in model["terms"]]}


def _port_model(model: Mapping[str, Any], port: str, port_unit: Any, ts: TimeSeries, where: str,
                strict: bool) -> dict[str, Any]:
    """One output's PSD model in the port unit²/Hz (its ``units`` entry converted and removed)."""
    target = unit_div(unit_pow(port_unit, 2), _HZ)
    canon = _model_arg({k: v for k, v in model.items() if k != "units"})
    if "units" in model:
        given = model["units"]
        if not isinstance(given, str):
            raise UnitError(f"{where}['units']: expected a unit string such as {unit_str(target)!r}, got {given!r}")
        unit = parse_unit(given, f"{where}['units']")
        try:
            factor = conversion_factor(unit, target)
        except UnitError:
            raise UnitError(f"{where}['units']: the PSD of output {port!r} is in [{unit_str(unit) or '1'}], "
                            f"which does not convert to the port's [{unit_str(target) or '1'}]") from None
        return _scaled(canon, factor)
    if strict and not (ts.units == port_unit or conversion_factor(ts.units, port_unit) == 1.0):
        raise UnitError(f"{where}: the PSD model of output {port!r} has no 'units', and data[{port!r}] is in "
                        f"[{unit_str(ts.units) or '1'}] while the port is in [{unit_str(port_unit) or '1'}]; "
                        f"say which: add 'units': {unit_str(target)!r} (the port's) or "
                        f"{unit_str(unit_div(unit_pow(ts.units, 2), _HZ))!r} (the data's) to the model")
    return canon


def noise_per_output(noise: Any, data: Mapping[str, TimeSeries], outputs: Sequence[str], units: Sequence[Any],
                     strict: bool) -> dict[str, Any]:
    """The noise PSD model of every output (None for none), in the port unit²/Hz.

    A model may carry ``"units"`` (the unit of its values, e.g. ``"mK2 / Hz"``): its values are
    converted to the port unit²/Hz and the entry removed, so the returned dicts are what
    :func:`~ltpda_py.dsp.noise.psd_model` evaluates and what the estimate records. A model
    without ``units`` is in the port unit²/Hz; ``strict`` (tdfit version 2) refuses it for data
    in another unit (which unit was meant is ambiguous), version 1 takes it as it is.
    """
    if noise is None:
        return dict.fromkeys(outputs)
    if isinstance(noise, Mapping) and "kind" in noise:
        given = {o: ("noise", noise) for o in outputs}
    elif isinstance(noise, Mapping):
        missing = [o for o in outputs if o not in noise]
        unknown = sorted(set(noise) - set(outputs))
        if missing or unknown:
            raise ShapeError(f"noise: give a PSD model for every fitted output; missing {missing}, unknown {unknown}")
        given = {o: (f"noise[{o!r}]", noise[o]) for o in outputs}
    else:
        raise ShapeError(f"noise: expected a PSD model dict, a dict output -> PSD model or None, "
                         f"got {type(noise).__name__}")
    models = {}
    for o, unit in zip(outputs, units):
        where, model = given[o]
        if not isinstance(model, Mapping):
            raise ShapeError(f"{where}: expected a PSD model dict, got {type(model).__name__}")
        models[o] = _port_model(model, o, unit, data[o], where, strict)
    return models


def fit_names(fam: ModelFamily, fit: Any) -> list[str]:
    """The fitted parameter names in the family's order (all of them for ``None``)."""
    if fit is None:
        return list(fam.names)
    if isinstance(fit, str) or not isinstance(fit, Sequence) or not fit:
        raise ShapeError(f"fit: expected a non-empty list of parameter names of {fam.name!r}, got {fit!r}")
    unknown = [n for n in fit if n not in fam.names]
    if unknown:
        raise ShapeError(f"fit: family {fam.name!r} has no parameter(s) {unknown}; its parameters: {list(fam.names)}")
    if len(set(fit)) != len(fit):
        raise ShapeError(f"fit: duplicate parameter names in {list(fit)}")
    return [n for n in fam.names if n in fit]


def _weight(value: Any, where: str) -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ShapeError(f"{where}: expected a finite real number (weight), got {value!r}")
    w = float(value)
    if not math.isfinite(w):
        raise ShapeError(f"{where}: expected a finite real number (weight), got {value!r}")
    return w


def combination_matrix(combinations: Any, outputs: Sequence[str], model: StateSpaceModel) -> tuple[list[str], Any]:
    """Names and weight matrix ``(n_combinations, len(outputs))`` of :func:`predict`'s combinations."""
    if combinations is None:
        return [], np.zeros((0, len(outputs)))
    if not isinstance(combinations, Mapping):
        raise ShapeError("combinations: expected a dict name -> {output: weight}")
    rows = []
    for cname, weights in combinations.items():
        if not isinstance(weights, Mapping) or not weights:
            raise ShapeError(f"combinations[{cname!r}]: expected a non-empty dict output -> weight")
        row = np.zeros(len(outputs))
        for o, w in weights.items():
            if o not in outputs:
                raise ShapeError(f"combinations[{cname!r}]: {o!r} is not among the predicted outputs")
            row[outputs.index(o)] = _weight(w, f"combinations[{cname!r}][{o!r}]")
        rows.append(row)
    units = {model.output_units[model.output_index(o)] for c in combinations.values() for o in c}
    if len(units) > 1:
        raise ShapeError(f"combinations: outputs of one combination must share a unit, got {sorted(map(str, units))}")
    return list(combinations), np.array(rows)
