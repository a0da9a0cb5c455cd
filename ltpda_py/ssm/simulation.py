"""Time-domain simulation of a discrete model driven by input series (LTPDA ``ssm/simulate``).

.. math::

    x_{k+1} = A x_k + B u_k, \\qquad y_k = C x_k + D u_k, \\qquad k = 0 \\dots N-1,

with :math:`x_0` given (zero by default). Inputs are matched to the ports by name, their
units converted to the port units, and their sampling checked against ``dt``. The recursion
is evaluated by the block-lifted BLAS-3 kernel :func:`ltpda_py.ssm._simulate.simulate`,
which is exact up to rounding and checks itself against the plain recursion.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import astropy.units as u
import numpy as np

from ..core.collection import Collection, make_collection
from ..core.errors import ShapeError, UnitError
from ..core.normalize import finite_float, name_arg
from ..core.registry import operation
from ..core.series import TimeSeries
from ..core.units import conversion_factor
from . import _simulate
from ._validate import check_model, float_array, kernel_errors, label, ustr
from .model import StateSpaceModel

__all__ = ["simulate"]


# --------------------------------------------------------------------------- simulation
def _input_pairs(inputs: Any) -> list[tuple[str, Any]]:
    if isinstance(inputs, Collection):
        return list(inputs.items())
    if isinstance(inputs, Mapping):
        for key in inputs:
            if not isinstance(key, str):
                raise TypeError(f"inputs: keys must be input port names (str), got {key!r}")
        return list(inputs.items())
    if isinstance(inputs, (list, tuple)):
        for k, ts in enumerate(inputs):
            if not isinstance(ts, TimeSeries):
                raise TypeError(f"inputs[{k}]: expected a TimeSeries, got {type(ts).__name__}")
        return [(ts.name, ts) for ts in inputs]
    raise TypeError(
        f"inputs: expected a mapping input name -> TimeSeries (or a Collection), got {type(inputs).__name__}"
    )


def _initial_state(model: StateSpaceModel, x0: Any) -> np.ndarray | None:
    if x0 is None:
        return None
    if isinstance(x0, Mapping):
        out = np.zeros(model.n_states)
        for key, value in x0.items():
            if key not in model.states:
                raise KeyError(f"x0: {label(model)} has no state {key!r}; its states are: {', '.join(model.states)}")
            out[model.states.index(key)] = finite_float(f"x0[{key!r}]")(value)
        return out
    arr = np.asarray(x0, dtype=np.float64).reshape(-1) if np.ndim(x0) <= 1 else None
    if arr is None or arr.size != model.n_states:
        raise ShapeError(
            f"x0: expected {model.n_states} initial state values (one per state of "
            f"{label(model)}), "
            f"got shape {np.shape(x0)}"
        )
    if not np.all(np.isfinite(arr)):
        raise ShapeError("x0: initial state values must be finite")
    return arr


def _rows(M: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """Read-only array with contiguous rows holding ``M`` (a fresh kernel result).

    The simulation kernel already lays its outputs out channel by channel, so usually
    this only flags the array read-only (no copy). Other layouts (a transposed
    time-major array) are copied in column chunks so each transposed piece stays in cache.
    """
    if M.ndim == 2 and M.strides[1] == M.itemsize:
        out = M  # rows already contiguous; the kernel result is ours
    else:
        out = np.empty(M.shape)
        for k in range(0, M.shape[1], chunk):
            out[:, k : k + chunk] = M[:, k : k + chunk]
    out.setflags(write=False)
    return out


def _series(
    rows: np.ndarray,
    names: Sequence[str],
    units: Sequence[Any],
    descriptions: Sequence[str],
    axis: dict[str, Any],
    default_description: Callable[[str], str],
) -> dict[str, TimeSeries]:
    """One TimeSeries per row of ``rows`` (read-only), named ``names[k]``, on the time ``axis``
    (``fs``, ``t0``, ``epoch``) of the inputs."""
    return {
        nm: TimeSeries._make(
            y=rows[k],
            dy=None,
            units=units[k],
            name=nm,
            description=descriptions[k] or default_description(nm),
            **axis,
        )
        for k, nm in enumerate(names)
    }


def _x0_arg(value: Any) -> Any:
    if value is None or isinstance(value, Mapping):
        return value
    if isinstance(value, u.Quantity):
        raise UnitError(
            f"x0: got an astropy Quantity in [{ustr(value.unit)}]; give plain values in the units of the "
            "model's states (model.state_units), e.g. x0=[q.to_value(unit) for q, unit in "
            "zip(x0, model.state_units)]: the initial state is not converted from a Quantity"
        )
    return float_array("x0")(value)


def _check_member_names(model: StateSpaceModel) -> None:
    """ShapeError when a state series ``"x:<state>"`` would have an output port's name."""
    for s in model.states:
        if f"x:{s}" in model.outputs:
            raise ShapeError(
                f"states: {label(model)} has an output port named {'x:' + s!r} and a state {s!r}, whose "
                f"series would also be named {'x:' + s!r}; rename the output or the state, or simulate "
                "with states=False"
            )


@operation(
    "ssm.simulate",
    1,
    public_path="lp.ssm.simulate",
    multi_output=True,
    normalize={"x0": _x0_arg, "name": name_arg},
)
def simulate(
    model: StateSpaceModel,
    inputs: Any,
    x0: Any = None,
    zero_missing: bool = False,
    states: bool = False,
    name: str = "",
) -> Collection:
    """Simulate a discrete model driven by input time series (LTPDA ``ssm/simulate``).

    Parameters
    ----------
    model : StateSpaceModel
        A discrete model (discretise a continuous one first: ``model.discretize(dt=1/fs)``).
    inputs : mapping of str to TimeSeries, or Collection, or list of TimeSeries
        Series for the input ports, keyed by port name (a list is keyed by series names).
        All must be real and finite, sampled at ``fs = 1/dt``, and have the same length,
        ``t0`` and epoch. A series' unit must be convertible to its port's unit; the values
        are converted (e.g. mW into a W port).
    x0 : array_like or dict, optional
        Initial state (one value per state, in state units), or ``{state name: value}``
        (other states zero). Default zero. An astropy Quantity is refused (UnitError): the
        values must be given in the states' own units (``model.state_units``), which may
        differ from state to state.
    zero_missing : bool
        Hold the input ports without a series at zero. Without it, a missing input is an
        error (a forgotten heater must not pass silently).
    states : bool
        Also return the state trajectories.
    name : str
        Name of the returned collection (default: the model's name).

    Returns
    -------
    Collection
        One TimeSeries per output port, named by the port, in the output's unit, with the
        inputs' ``fs``, ``t0`` and epoch; with ``states=True`` also ``"x:<state>"`` series
        (the state before each step, as :func:`scipy.signal.dlsim`). Input uncertainties
        (``dy``) are not propagated: the outputs have none.

    Raises
    ------
    ShapeError
        Continuous model; missing inputs; different lengths, ``t0`` or epochs; NaN/inf or
        complex data; fs that does not match ``1/dt`` (the message gives both); with
        ``states=True``, a state series name ``"x:<state>"`` equal to an output port name.
    KeyError
        An input name the model does not have (the message lists its inputs).
    UnitError
        An input series whose unit does not convert to its port's unit; ``x0`` given as a
        Quantity.

    Notes
    -----
    Uses the block-lifted kernel :func:`ltpda_py.ssm._simulate.simulate` (BLAS-3, exact
    recursion, self-checked with a sequential fallback): tens of times faster than
    :func:`scipy.signal.dlsim` on the LPF-sized models (``benchmarks/bench_ssm_simulate.py``).
    """
    check_model(model)
    if not isinstance(zero_missing, (bool, np.bool_)) or not isinstance(states, (bool, np.bool_)):
        raise TypeError("zero_missing, states: expected True or False")
    if states:
        _check_member_names(model)
    if model.dt is None:
        hint = ""
        pairs0 = [p for p in _input_pairs(inputs) if isinstance(p[1], TimeSeries)]
        if pairs0:
            rate = pairs0[0][1].fs
            hint = f" (e.g. model.discretize(dt={1.0 / rate!r}) for inputs at {rate!r} Hz)"
        raise ShapeError(
            f"model: {label(model)} is continuous; simulate() needs a discrete model: discretize it first{hint}"
        )
    pairs = _input_pairs(inputs)
    given: dict[str, TimeSeries] = {}
    for key, ts in pairs:
        if not isinstance(ts, TimeSeries):
            raise TypeError(f"inputs[{key!r}]: expected a TimeSeries, got {type(ts).__name__}")
        if key not in model.inputs:
            raise KeyError(
                f"inputs: {label(model)} has no input {key!r}; its inputs are: {', '.join(model.inputs) or '(none)'}"
            )
        if key in given:
            raise ShapeError(f"inputs: input {key!r} is given twice")
        given[key] = ts
    missing = [nm for nm in model.inputs if nm not in given]
    if missing and not zero_missing:
        raise ShapeError(
            f"inputs: no series for input(s) {missing} of {label(model)}; give them, or pass "
            "zero_missing=True to hold them at zero"
        )
    if not given:
        raise ShapeError(f"inputs: give at least one input series (it defines the time axis) for {label(model)}")
    order = [nm for nm in model.inputs if nm in given]
    ref_key = order[0]
    ref = given[ref_key]
    fs, t0, n, epoch = ref.fs, ref.t0, len(ref), ref.epoch
    for key in order:
        ts = given[key]
        if not np.isclose(ts.fs * model.dt, 1.0, rtol=1e-9, atol=0):
            raise ShapeError(
                f"inputs[{key!r}]: series {ts.name!r} is sampled at fs = {ts.fs!r} Hz but "
                f"{label(model)} "
                f"has dt = {model.dt!r} s (fs = {1.0 / model.dt!r} Hz); resample the input or "
                f"discretize the model with dt = {1.0 / ts.fs!r}"
            )
        if ts.fs != fs and not np.isclose(ts.fs, fs, rtol=1e-12, atol=0):
            raise ShapeError(f"inputs[{key!r}]: fs = {ts.fs!r} Hz differs from fs = {fs!r} Hz of inputs[{ref_key!r}]")
        if len(ts) != n:
            raise ShapeError(
                f"inputs[{key!r}]: {len(ts)} samples, but inputs[{ref_key!r}] has {n}; "
                "all inputs must have the same length"
            )
        if abs(ts.t0 - t0) > 1e-9 / fs:
            raise ShapeError(
                f"inputs[{key!r}]: t0 = {ts.t0!r} s, but inputs[{ref_key!r}] starts at t0 = "
                f"{t0!r} s; "
                "all inputs must start together"
            )
        if ts.epoch != epoch:
            raise ShapeError(f"inputs[{key!r}]: epoch {ts.epoch!r} differs from {epoch!r} of inputs[{ref_key!r}]")
        if ts.y.dtype.kind == "c":
            raise ShapeError(f"inputs[{key!r}]: complex data; a real state-space model needs real inputs")
        if not np.all(np.isfinite(ts.y)):
            raise ShapeError(f"inputs[{key!r}]: series {ts.name!r} contains NaN or inf")
    U = np.zeros((len(model.inputs), n))
    for key in order:
        j = model.input_index(key)
        ts = given[key]
        pu = model.input_units[j]
        try:
            factor = 1.0 if ts.units == pu else conversion_factor(ts.units, pu)
        except UnitError:
            raise UnitError(
                f"inputs[{key!r}]: series {ts.name!r} is in [{ustr(ts.units)}] but input "
                f"{key!r} of "
                f"{label(model)} expects [{ustr(pu)}]; the units are not convertible"
            ) from None
        U[j] = ts.y if factor == 1.0 else ts.y * factor
    s0 = _initial_state(model, x0)
    with kernel_errors(f"simulate({label(model)})"):
        result = _simulate.simulate(model.A, model.B, model.C, model.D, U, s0, bool(states))
    Y, X = result if states else (result, None)
    ref_axis = {"fs": fs, "t0": t0, "epoch": epoch}
    members = _series(
        _rows(Y),
        model.outputs,
        model.output_units,
        model.output_descriptions,
        ref_axis,
        lambda o: f"output {o} of {label(model)}",
    )
    if X is not None:
        names = [f"x:{s}" for s in model.states]
        members.update(
            _series(
                _rows(X), names, model.state_units, model.state_descriptions, ref_axis, lambda key: f"state {key[2:]}"
            )
        )
    return make_collection(members, name=name or model.name or "simulation")
