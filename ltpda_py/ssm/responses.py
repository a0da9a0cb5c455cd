"""Frequency, step and impulse responses of a model, as recorded analysis objects.

.. math::

    G(f) = C (\\sigma I - A)^{-1} B + D, \\qquad
    \\sigma = 2\\pi i f \\ \\text{(continuous)}, \\quad
    \\sigma = e^{2\\pi i f\\,dt} \\ \\text{(discrete)}.

The step response is :math:`y(t_k)` for :math:`u(t) = 1` from :math:`t = 0` (exact at the
samples: a step is held constant, so the zero-order-hold discretisation reproduces it); the
impulse response is :math:`h(t_k) = C e^{A t_k} B` (continuous, in
``unit(output) / (unit(input) s)``) or the Markov parameters :math:`h_0 = D,\\ h_k =
C A^{k-1} B` (discrete). Each query returns a :class:`~ltpda_py.Collection` with one member
per (output, input) pair, named ``"<output>/<input>"``, outputs outer, inputs inner.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..core.collection import Collection, make_collection
from ..core.errors import ShapeError
from ..core.normalize import positive_float
from ..core.registry import operation
from ..core.series import FrequencySeries, TimeSeries
from ..core.units import parse_unit, unit_div
from . import _analysis
from ._results import frozen, qualified
from ._validate import (
    as_names,
    check_model,
    float_array,
    kernel_errors,
    label,
    optional_positive,
    pair_keys,
    port_indices,
    port_list,
)
from .model import StateSpaceModel

__all__ = ["frequency_response", "bode", "step", "impulse"]

_SECOND = parse_unit("s")


def _freq_arg(value: Any) -> Any:
    if isinstance(value, FrequencySeries):
        return value
    return float_array("f", unit="Hz")(value)


@operation(
    "ssm.frequency_response",
    1,
    public_path="lp.ssm.frequency_response",
    multi_output=True,
    normalize={"f": _freq_arg, "inputs": as_names, "outputs": as_names},
)
def frequency_response(
    model: StateSpaceModel,
    f: Any,
    inputs: list[str] | None = None,
    outputs: list[str] | None = None,
) -> Collection:
    """Complex frequency response (Bode data) of every (output, input) pair.

    .. math::

        G(f) = C (\\sigma I - A)^{-1} B + D,\\qquad \\sigma = 2\\pi i f \\;(\\text{continuous}),
        \\quad \\sigma = e^{2\\pi i f\\,dt} \\;(\\text{discrete}).

    Parameters
    ----------
    model : StateSpaceModel
    f : array_like or FrequencySeries
        Frequencies in Hz: finite, >= 0, strictly increasing (a FrequencySeries gives its
        ``f``; an astropy Quantity is converted to Hz, a UnitError if it is not a
        frequency). For a discrete model the response is periodic in ``1/dt``.
    inputs, outputs : list of str, optional
        Ports to include (default all); unknown names are a KeyError listing the ports.

    Returns
    -------
    Collection
        One complex :class:`~ltpda_py.FrequencySeries` per pair, named ``"<output>/<input>"``,
        in ``unit(output) / unit(input)``, with ``fs = 1/dt`` for a discrete model. Magnitude
        ``abs(fr[k].y)``, phase ``np.angle(fr[k].y)``.

    Raises
    ------
    ShapeError
        Bad frequencies, a frequency on a pole (infinite response), or two (output, input)
        pairs whose member names coincide (port names containing ``'/'``).
    UnitError
        ``f`` is a Quantity that does not convert to Hz.
    """
    check_model(model)
    freq = f.f if isinstance(f, FrequencySeries) else f
    if not isinstance(freq, np.ndarray):
        raise TypeError(f"f: expected an array of frequencies in Hz or a FrequencySeries, got {type(f).__name__}")
    if freq.size and (freq[0] < 0 or (freq.size > 1 and not np.all(np.diff(freq) > 0))):
        raise ShapeError("f: frequencies must be >= 0 Hz and strictly increasing")
    ii, oi, abcd = _sub_model(model, inputs, outputs)
    keys = iter(pair_keys(model, oi, ii))
    with kernel_errors(f"frequency_response({label(model)})"):
        H = _analysis.frequency_response(*abcd, freq, model.dt)
    fr = frozen(np.array(freq, dtype=np.float64))
    fs = None if model.dt is None else 1.0 / model.dt
    members = {}
    for a, i in enumerate(oi):
        for b, j in enumerate(ii):
            key = next(keys)
            members[key] = FrequencySeries._make(
                f=fr,
                y=frozen(H[a, b].copy()),
                dy=None,
                units=unit_div(model.output_units[i], model.input_units[j]),
                enbw=None,
                navs=None,
                fs=fs,
                name=key,
                description=f"frequency response of {label(model)} from {model.inputs[j]} to {model.outputs[i]}",
            )
    return make_collection(members, name=qualified("frequency_response", model))


#: ``bode`` is :func:`frequency_response` (same operation, same recorded name).
bode = frequency_response


def _time_axis(model: StateSpaceModel, nsecs: float | None, fs: float | None, t: Any) -> tuple[np.ndarray, float]:
    if (nsecs is None) == (t is None):
        raise ShapeError("nsecs, t: give exactly one of nsecs (with fs for a continuous model) and t")
    if fs is not None:
        fs = positive_float("fs")(fs)
    if model.dt is not None:
        if fs is not None and not np.isclose(fs * model.dt, 1.0, rtol=1e-9, atol=0):
            raise ShapeError(f"fs: {fs!r} Hz does not match the sample time dt = {model.dt!r} s of {label(model)}")
        fs = 1.0 / model.dt
    if t is not None:
        tt = np.asarray(t, dtype=np.float64)
        if tt.ndim != 1 or tt.size < 1:
            raise ShapeError(f"t: expected a 1-D array of times, got shape {tt.shape}")
        if fs is None:
            if tt.size < 2:
                raise ShapeError("t: need at least two times (or fs) to know the sampling of a continuous model")
            fs = 1.0 / float(tt[1] - tt[0])
        elif tt.size > 1 and not np.isclose((tt[1] - tt[0]) * fs, 1.0, rtol=1e-9, atol=0):
            raise ShapeError(f"t: spacing {tt[1] - tt[0]!r} s does not match fs = {fs!r} Hz")
        grid = tt
    else:
        if fs is None:
            raise ShapeError(f"fs: a continuous model ({label(model)}) needs the sampling frequency fs of the response")
        nsecs = positive_float("nsecs")(nsecs)
        n = round(nsecs * fs)
        if n < 1 or not np.isclose(n, nsecs * fs, rtol=1e-9, atol=1e-9):
            raise ShapeError(f"nsecs: {nsecs!r} s is not a whole number of samples at fs = {fs!r} Hz")
        grid = np.arange(n) / fs
    return grid, fs


def _response_collection(
    model: StateSpaceModel,
    Y: np.ndarray,
    ii: list[int],
    oi: list[int],
    fs: float,
    kind: str,
    unit_extra: Any,
) -> Collection:
    members = {}
    keys = iter(pair_keys(model, oi, ii))
    for a, i in enumerate(oi):
        for b, j in enumerate(ii):
            key = next(keys)
            units = unit_div(model.output_units[i], model.input_units[j])
            if unit_extra is not None:
                units = unit_div(units, unit_extra)
            members[key] = TimeSeries._make(
                y=frozen(Y[a, b].copy()),
                dy=None,
                fs=fs,
                t0=0.0,
                units=units,
                epoch=None,
                name=key,
                description=f"{kind} response of {label(model)} from {model.inputs[j]} to {model.outputs[i]}",
            )
    return make_collection(members, name=qualified(kind, model))


_TIME_RESPONSE_ARGS = {
    "nsecs": optional_positive("nsecs"),
    "fs": optional_positive("fs"),
    "t": float_array("t", unit="s"),
    "inputs": as_names,
    "outputs": as_names,
}


def _sub_model(model: StateSpaceModel, inputs: Any, outputs: Any) -> tuple[list[int], list[int], tuple]:
    """Indices of the chosen ports and the matrices ``(A, B, C, D)`` between them."""
    ii = port_indices(model, port_list(inputs, "inputs"), "input")
    oi = port_indices(model, port_list(outputs, "outputs"), "output")
    return ii, oi, (model.A, model.B[:, ii], model.C[oi, :], model.D[np.ix_(oi, ii)])


def _time_response(
    model: StateSpaceModel,
    kernel: Callable[..., np.ndarray],
    kind: str,
    unit_extra: Any,
    nsecs: float | None,
    fs: float | None,
    t: Any,
    inputs: Any,
    outputs: Any,
) -> Collection:
    """``kernel(A, B, C, D, grid, dt)`` (step or impulse) between the chosen ports, as a
    Collection of TimeSeries (:func:`_response_collection`)."""
    grid, rate = _time_axis(model, nsecs, fs, t)
    ii, oi, abcd = _sub_model(model, inputs, outputs)
    pair_keys(model, oi, ii)  # refuse colliding member names before computing
    with kernel_errors(f"{kind}({label(model)})"):
        Y = kernel(*abcd, grid, model.dt)
    return _response_collection(model, Y, ii, oi, rate, kind, unit_extra)


@operation(
    "ssm.step",
    1,
    public_path="lp.ssm.step",
    multi_output=True,
    normalize=_TIME_RESPONSE_ARGS,
)
def step(
    model: StateSpaceModel,
    nsecs: float | None = None,
    fs: float | None = None,
    t: Any = None,
    inputs: list[str] | None = None,
    outputs: list[str] | None = None,
) -> Collection:
    """Unit-step responses: one TimeSeries per (output, input) pair, ``"<output>/<input>"``.

    Parameters
    ----------
    model : StateSpaceModel
    nsecs : float, optional
        Length in s; the samples are at ``k / fs``, ``k = 0 .. nsecs*fs - 1``.
    fs : float, optional
        Sampling frequency in Hz; required for a continuous model with ``nsecs``; for a
        discrete model it is ``1/dt`` (if given it must agree).
    t : array_like, optional
        Instead of ``nsecs``: a uniform time grid starting at 0 s (an astropy Quantity is
        converted to s, a UnitError if it is not a time).
    inputs, outputs : list of str, optional
        Ports to include (default all).

    Returns
    -------
    Collection
        TimeSeries in ``unit(output) / unit(input)`` (the response to a step of one unit of
        the input), ``t0 = 0``. A continuous model is sampled exactly (zero-order hold of a
        step is exact).
    """
    check_model(model)
    return _time_response(model, _analysis.step_response, "step", None, nsecs, fs, t, inputs, outputs)


@operation(
    "ssm.impulse",
    1,
    public_path="lp.ssm.impulse",
    multi_output=True,
    normalize=_TIME_RESPONSE_ARGS,
)
def impulse(
    model: StateSpaceModel,
    nsecs: float | None = None,
    fs: float | None = None,
    t: Any = None,
    inputs: list[str] | None = None,
    outputs: list[str] | None = None,
) -> Collection:
    """Impulse responses: one TimeSeries per (output, input) pair, ``"<output>/<input>"``.

    Arguments as :func:`step`. Continuous: :math:`h(t_k) = C e^{A t_k} B` in
    ``unit(output) / (unit(input) s)`` (the :math:`D\\,\\delta(t)` part has no sampled value
    and is omitted); discrete: the response to a unit pulse at ``k = 0`` (:math:`h_0 = D`,
    :math:`h_k = C A^{k-1} B`) in ``unit(output) / unit(input)``.
    """
    check_model(model)
    extra = _SECOND if model.dt is None else None
    return _time_response(model, _analysis.impulse_response, "impulse", extra, nsecs, fs, t, inputs, outputs)
