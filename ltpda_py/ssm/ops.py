"""Registered operations on :class:`~ltpda_py.StateSpaceModel` analysis objects.

Each operation validates its arguments (errors name the model, the port and what was
expected), calls a numerical kernel of ``ltpda_py.ssm._*`` and returns a new analysis object
whose history is one node. Scripts call them as ``lp.ssm.<name>``; the models also have thin
methods (``m.discretize(dt)``, ``m.simulate({...})``, ``m.bode(f)``...).

Units
-----
* Frequencies are in Hz everywhere (``f`` of :func:`frequency_response`).
* :func:`poles` and :func:`zeros` of a continuous model are values of the Laplace variable
  :math:`s` in ``rad / s`` (the imaginary part is an angular frequency: divide by
  :math:`2\\pi` for Hz; ``rad / s`` does not silently convert to ``Hz``); of a discrete model,
  dimensionless values of :math:`z`.
* A response of output *o* to input *i* (frequency response, DC gain, step response) is in
  ``unit(o) / unit(i)``; a continuous impulse response in ``unit(o) / (unit(i) s)``.

Naming
------
Multi-output queries return a :class:`~ltpda_py.Collection` with one member per
(output, input) pair named ``"<output>/<input>"``, outputs outer, inputs inner, in port
order (``fr["T_EH+X_00/H1"]``). :func:`simulate` names its outputs by output port and its
states ``"x:<state>"``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..core.collection import Collection, make_collection
from ..core.constant import Constant
from ..core.errors import ShapeError, UnitError
from ..core.normalize import finite_float, name_arg, positive_float
from ..core.registry import operation
from ..core.series import FrequencySeries, TimeSeries
from ..core.units import DIMENSIONLESS, conversion_factor, parse_unit, unit_div
from . import _analysis, _discretize, _simulate
from ._validate import (
    as_names,
    check_model,
    check_models,
    common_dt,
    float_array,
    kernel_errors,
    label,
    link_gain,
    merged_params,
    method_arg,
    optional_positive,
    port_indices,
    port_list,
    unique_state_names,
    ustr,
)
from .assemble import combine
from .model import StateSpaceModel, make_ssm

__all__ = [
    "append",
    "balred",
    "bode",
    "dcgain",
    "discretize",
    "feedback",
    "frequency_response",
    "impulse",
    "is_stable",
    "minreal",
    "parallel",
    "poles",
    "select",
    "series",
    "simulate",
    "step",
    "to_continuous",
    "zeros",
]

_SECOND = parse_unit("s")
_RAD_PER_S = parse_unit("rad / s")


def _rebuild(
    model: StateSpaceModel, A: Any, B: Any, C: Any, D: Any, dt: float | None, **changes: Any
) -> StateSpaceModel:
    """A model with new matrices and the ports, descriptions and params of ``model``."""
    fields = dict(
        inputs=model.inputs,
        outputs=model.outputs,
        states=model.states,
        input_units=model.input_units,
        output_units=model.output_units,
        state_units=model.state_units,
        input_descriptions=model.input_descriptions,
        output_descriptions=model.output_descriptions,
        state_descriptions=model.state_descriptions,
        params=model.params,
        name=model.name,
        description=model.description,
    )
    fields.update(changes)
    return make_ssm(A, B, C, D, dt, **fields)


# --------------------------------------------------------------------------- time base
@operation(
    "ssm.discretize",
    1,
    public_path="lp.ssm.discretize",
    normalize={"dt": positive_float("dt"), "method": method_arg(_discretize.DISCRETIZE_METHODS)},
)
def discretize(model: StateSpaceModel, dt: float, method: str = "zoh") -> StateSpaceModel:
    """Discretise a continuous model with sample time ``dt`` (LTPDA ``modifyTimeStep``).

    Parameters
    ----------
    model : StateSpaceModel
        A continuous model (``dt=None``). A discrete model is accepted only when its ``dt``
        equals the requested one (the result is then an equal model).
    dt : float
        Sample time in s (> 0).
    method : {"zoh", "foh", "tustin", "impulse"}
        Zero-order hold (default: exact for inputs held constant over each sample, as
        sampled heater commands are), first-order hold, bilinear (Tustin) transform, or
        impulse invariance (strictly proper models only). See
        :func:`ltpda_py.ssm._discretize.discretize` for the formulas.

    Returns
    -------
    StateSpaceModel
        Same ports, states, units, descriptions, params and name; ``dt`` set.

    Raises
    ------
    ShapeError
        ``model`` is already discrete with another ``dt`` (convert it with
        :func:`to_continuous` first), or the method is not applicable.
    """
    check_model(model)
    if model.dt is not None:
        if np.isclose(model.dt, dt, rtol=1e-12, atol=0):
            return model._replace()
        raise ShapeError(
            f"dt: {label(model)} is already discrete with dt = {model.dt!r} s; it cannot be "
            f"discretised "
            f"again with dt = {dt!r} s. Convert it back with to_continuous(model) first, or "
            f"discretise "
            "the continuous model it came from"
        )
    with kernel_errors(f"discretize({label(model)})"):
        Ad, Bd, Cd, Dd = _discretize.discretize(model.A, model.B, model.C, model.D, dt, method)
    return _rebuild(model, Ad, Bd, Cd, Dd, dt)


@operation(
    "ssm.to_continuous",
    1,
    public_path="lp.ssm.to_continuous",
    normalize={"method": method_arg(_discretize.TO_CONTINUOUS_METHODS)},
)
def to_continuous(model: StateSpaceModel, method: str = "zoh") -> StateSpaceModel:
    """The continuous model whose discretisation (``method``) is the discrete ``model``.

    Parameters
    ----------
    model : StateSpaceModel
        A discrete model.
    method : {"zoh", "tustin"}
        Inverse zero-order hold (matrix logarithm; needs no eigenvalue of ``A`` on the closed
        negative real axis) or inverse bilinear transform (needs no eigenvalue at -1).

    Raises
    ------
    ShapeError
        ``model`` is continuous, or the inverse does not exist.
    """
    check_model(model)
    if model.dt is None:
        raise ShapeError(f"model: {label(model)} is already continuous (dt=None)")
    with kernel_errors(f"to_continuous({label(model)})"):
        A, B, C, D = _discretize.to_continuous(model.A, model.B, model.C, model.D, model.dt, method)
    return _rebuild(model, A, B, C, D, None)


# --------------------------------------------------------------------------- ports and structure
@operation(
    "ssm.select",
    1,
    public_path="lp.ssm.select",
    normalize={"inputs": as_names, "outputs": as_names},
)
def select(
    model: StateSpaceModel, inputs: list[str] | None = None, outputs: list[str] | None = None
) -> StateSpaceModel:
    """The sub-model from the chosen inputs to the chosen outputs (states are kept).

    Parameters
    ----------
    model : StateSpaceModel
    inputs, outputs : list of str, optional
        Port names in the order wanted (None keeps all; ``[]`` keeps none).

    Raises
    ------
    KeyError
        An unknown port name; the message lists the model's ports.
    """
    check_model(model)
    ii = port_indices(model, port_list(inputs, "inputs"), "input")
    oi = port_indices(model, port_list(outputs, "outputs"), "output")

    def pick(seq: tuple, idx: list[int]) -> list:
        return [seq[k] for k in idx]

    B = model.B[:, ii]
    C = model.C[oi, :]
    D = model.D[np.ix_(oi, ii)]
    return _rebuild(
        model,
        model.A,
        B,
        C,
        D,
        model.dt,
        inputs=pick(model.inputs, ii),
        outputs=pick(model.outputs, oi),
        input_units=pick(model.input_units, ii),
        output_units=pick(model.output_units, oi),
        input_descriptions=pick(model.input_descriptions, ii),
        output_descriptions=pick(model.output_descriptions, oi),
    )


def _stacked_fields(blocks: list[StateSpaceModel]) -> dict[str, Any]:
    return dict(
        states=unique_state_names(blocks),
        state_units=[s for m in blocks for s in m.state_units],
        state_descriptions=[s for m in blocks for s in m.state_descriptions],
        params=merged_params(blocks),
    )


@operation("ssm.append", 1, public_path="lp.ssm.append", normalize={"name": name_arg})
def append(models: list[StateSpaceModel], name: str = "", description: str = "") -> StateSpaceModel:
    """Block-diagonal union of independent models (inputs, outputs and states stacked).

    Parameters
    ----------
    models : list of StateSpaceModel
        Port names must be unique across the models (use :func:`assemble` to connect ports
        by name); the time-base rule of :func:`assemble` applies.

    Raises
    ------
    ShapeError
        A port name used by two models, or different time bases.
    """
    blocks = check_models(models)
    dt = common_dt(blocks)
    for kind in ("inputs", "outputs"):
        seen: dict[str, int] = {}
        for b, m in enumerate(blocks):
            for nm in getattr(m, kind):
                if nm in seen:
                    raise ShapeError(
                        f"models: {kind[:-1]} {nm!r} exists in both "
                        f"{label(blocks[seen[nm]], seen[nm])} and "
                        f"{label(m, b)}; append() needs distinct port names (assemble() "
                        f"connects ports by name)"
                    )
                seen[nm] = b
    ext_in = [[((b, j), 1.0)] for b, m in enumerate(blocks) for j in range(len(m.inputs))]
    ext_out = [[((b, j), 1.0)] for b, m in enumerate(blocks) for j in range(len(m.outputs))]
    A, B, C, D = combine(blocks, [], ext_in, ext_out)
    names = [m.name or f"block{i}" for i, m in enumerate(blocks)]
    return make_ssm(
        A,
        B,
        C,
        D,
        dt,
        inputs=[p for m in blocks for p in m.inputs],
        outputs=[p for m in blocks for p in m.outputs],
        input_units=[p for m in blocks for p in m.input_units],
        output_units=[p for m in blocks for p in m.output_units],
        input_descriptions=[p for m in blocks for p in m.input_descriptions],
        output_descriptions=[p for m in blocks for p in m.output_descriptions],
        name=name or "|".join(names),
        description=description or f"append of {', '.join(names)}",
        **_stacked_fields(blocks),
    )


@operation("ssm.series", 1, public_path="lp.ssm.series", normalize={"name": name_arg})
def series(
    first: StateSpaceModel,
    second: StateSpaceModel,
    connections: dict[str, str] | None = None,
    name: str = "",
    description: str = "",
) -> StateSpaceModel:
    """Cascade ``u -> first -> second -> y`` (:math:`G = G_2 G_1`), connected by port name.

    Parameters
    ----------
    first, second : StateSpaceModel
    connections : dict, optional
        ``{second_input: first_output}`` where the names differ. By default every input of
        ``second`` is fed by the output of ``first`` with the same name. Every input of
        ``second`` must be fed (use :func:`assemble` to keep some external).
    name, description : str
        Of the result (default name ``"<first>*<second>"``).

    Returns
    -------
    StateSpaceModel
        Inputs of ``first``, outputs of ``second``, states of both.

    Raises
    ------
    KeyError
        A name in ``connections`` that is not a port, or an input of ``second`` with no
        output of ``first`` of that name (the message lists ``first``'s outputs).
    UnitError
        Connected ports with non-convertible units (convertible ones are scaled).
    """
    check_model(first, "first")
    check_model(second, "second")
    if connections is not None and not isinstance(connections, Mapping):
        raise TypeError(
            f"connections: expected a dict {{second_input: first_output}}, got {connections!r}"
        )
    blocks = [first, second]
    dt = common_dt(blocks, "second", ("first", "second"))
    conns = []
    mapping = dict(connections or {})
    for k in mapping:
        second.input_index(k)
    for j, nm in enumerate(second.inputs):
        src = mapping.get(nm, nm)
        if src not in first.outputs:
            raise KeyError(
                f"second: input {nm!r} of {label(second)} has no source: {label(first)} has no "
                f"output "
                f"{src!r}; its outputs are: {', '.join(first.outputs)} (map it with "
                f"connections=...)"
            )
        i = first.output_index(src)
        conns.append(((0, i), (1, j), link_gain(first, i, second, j, "series", "first", "second")))
    A, B, C, D = combine(
        blocks,
        conns,
        [[((0, j), 1.0)] for j in range(len(first.inputs))],
        [[((1, j), 1.0)] for j in range(len(second.outputs))],
    )
    return make_ssm(
        A,
        B,
        C,
        D,
        dt,
        inputs=first.inputs,
        outputs=second.outputs,
        input_units=first.input_units,
        output_units=second.output_units,
        input_descriptions=first.input_descriptions,
        output_descriptions=second.output_descriptions,
        name=name or f"{first.name or 'first'}*{second.name or 'second'}",
        description=description or "series connection",
        **_stacked_fields(blocks),
    )


@operation(
    "ssm.parallel",
    1,
    public_path="lp.ssm.parallel",
    normalize={"sign": finite_float("sign"), "name": name_arg},
)
def parallel(
    first: StateSpaceModel,
    second: StateSpaceModel,
    sign: float = 1.0,
    name: str = "",
    description: str = "",
) -> StateSpaceModel:
    """Same inputs, outputs summed: :math:`G = G_1 + \\mathrm{sign}\\; G_2`, matched by name.

    ``second`` must have the same input names and output names as ``first`` (in any order);
    the result has ``first``'s port order and units: ``second``'s inputs and outputs are
    scaled where their units differ but convert.

    Raises
    ------
    ShapeError
        Different port-name sets (the message lists the differences).
    UnitError
        Ports of the same name with non-convertible units.
    """
    check_model(first, "first")
    check_model(second, "second")
    blocks = [first, second]
    dt = common_dt(blocks, "second", ("first", "second"))
    for kind in ("inputs", "outputs"):
        a, b = set(getattr(first, kind)), set(getattr(second, kind))
        if a != b:
            raise ShapeError(
                f"second: parallel() needs the same {kind} in both models; only in first: "
                f"{sorted(a - b)}, only in second: {sorted(b - a)}"
            )
    ext_in = []
    for j, nm in enumerate(first.inputs):
        k = second.input_index(nm)
        fu, su = first.input_units[j], second.input_units[k]
        try:
            g = 1.0 if fu == su else conversion_factor(fu, su)
        except UnitError:
            raise UnitError(
                f"second: input {nm!r} is in [{ustr(fu)}] in {label(first)} but in [{ustr(su)}] in "
                f"{label(second)}; not convertible"
            ) from None
        ext_in.append([((0, j), 1.0), ((1, k), g)])
    ext_out = []
    for j, nm in enumerate(first.outputs):
        k = second.output_index(nm)
        fu, su = first.output_units[j], second.output_units[k]
        try:
            g = 1.0 if fu == su else conversion_factor(su, fu)
        except UnitError:
            raise UnitError(
                f"second: output {nm!r} is in [{ustr(fu)}] in {label(first)} but in "
                f"[{ustr(su)}] in "
                f"{label(second)}; not convertible, so they cannot be summed"
            ) from None
        ext_out.append([((0, j), 1.0), ((1, k), sign * g)])
    A, B, C, D = combine(blocks, [], ext_in, ext_out)
    return make_ssm(
        A,
        B,
        C,
        D,
        dt,
        inputs=first.inputs,
        outputs=first.outputs,
        input_units=first.input_units,
        output_units=first.output_units,
        input_descriptions=first.input_descriptions,
        output_descriptions=first.output_descriptions,
        name=name or f"{first.name or 'first'}+{second.name or 'second'}",
        description=description or "parallel connection",
        **_stacked_fields(blocks),
    )


@operation(
    "ssm.feedback",
    1,
    public_path="lp.ssm.feedback",
    normalize={"sign": finite_float("sign"), "name": name_arg},
)
def feedback(
    plant: StateSpaceModel,
    controller: StateSpaceModel | None = None,
    sign: float = -1.0,
    name: str = "",
    description: str = "",
) -> StateSpaceModel:
    """Close a loop around ``plant``: :math:`u_{plant} = v + \\mathrm{sign}\\; y_{controller}`.

    Parameters
    ----------
    plant : StateSpaceModel
    controller : StateSpaceModel, optional
        Fed by the plant outputs of the same names as its inputs; its outputs are added
        (times ``sign``) to the plant inputs of the same names. Every controller input must
        be a plant output and every controller output a plant input. ``None``: unity
        feedback, output ``k`` to input ``k`` (needs as many outputs as inputs).
    sign : float
        ``-1`` (default) for negative feedback, ``+1`` for positive.

    Returns
    -------
    StateSpaceModel
        External inputs ``v`` and outputs of the plant (the closed loop, e.g.
        :math:`G/(1 + GH)` for a single loop); states of plant then controller.

    Raises
    ------
    KeyError, UnitError, ShapeError
        Unmatched names, non-convertible units, a singular algebraic loop.
    """
    check_model(plant, "plant")
    m, p = len(plant.inputs), len(plant.outputs)
    conns = []
    if controller is None:
        if m != p:
            raise ShapeError(
                f"controller: unity feedback needs as many outputs as inputs; {label(plant)} has "
                f"{p} outputs and {m} inputs (give a controller model)"
            )
        blocks = [plant]
        dt = common_dt(blocks, "plant", ("plant",))
        for k in range(m):
            conns.append(
                ((0, k), (0, k), sign * link_gain(plant, k, plant, k, "feedback", "plant", "plant"))
            )
    else:
        check_model(controller, "controller")
        blocks = [plant, controller]
        dt = common_dt(blocks, "controller", ("plant", "controller"))
        for j, nm in enumerate(controller.inputs):
            if nm not in plant.outputs:
                raise KeyError(
                    f"controller: input {nm!r} of {label(controller)} is not an output of "
                    f"{label(plant)}; "
                    f"its outputs are: {', '.join(plant.outputs)}"
                )
            i = plant.output_index(nm)
            conns.append(
                (
                    (0, i),
                    (1, j),
                    link_gain(plant, i, controller, j, "feedback", "plant", "controller"),
                )
            )
        for j, nm in enumerate(controller.outputs):
            if nm not in plant.inputs:
                raise KeyError(
                    f"controller: output {nm!r} of {label(controller)} is not an input of "
                    f"{label(plant)}; "
                    f"its inputs are: {', '.join(plant.inputs)}"
                )
            i = plant.input_index(nm)
            conns.append(
                (
                    (1, j),
                    (0, i),
                    sign * link_gain(controller, j, plant, i, "feedback", "controller", "plant"),
                )
            )
    A, B, C, D = combine(
        blocks, conns, [[((0, j), 1.0)] for j in range(m)], [[((0, j), 1.0)] for j in range(p)]
    )
    return make_ssm(
        A,
        B,
        C,
        D,
        dt,
        inputs=plant.inputs,
        outputs=plant.outputs,
        input_units=plant.input_units,
        output_units=plant.output_units,
        input_descriptions=plant.input_descriptions,
        output_descriptions=plant.output_descriptions,
        name=name or f"feedback({plant.name})",
        description=description or "closed loop",
        **_stacked_fields(blocks),
    )


def _reduced_states(model: StateSpaceModel, r: int, prefix: str) -> dict[str, Any]:
    units = set(model.state_units)
    unit = units.pop() if len(units) == 1 else DIMENSIONLESS
    return dict(
        states=[f"{prefix}{k + 1}" for k in range(r)], state_units=unit, state_descriptions=None
    )


@operation("ssm.minreal", 1, public_path="lp.ssm.minreal", normalize={"tol": positive_float("tol")})
def minreal(model: StateSpaceModel, tol: float = 1e-9) -> StateSpaceModel:
    """Minimal realisation: remove uncontrollable, then unobservable states.

    Orthogonal projections on the controllable and observable subspaces (rank threshold
    ``tol`` relative to the matrix norms); works for unstable models too.

    Returns
    -------
    StateSpaceModel
        The model itself (same states) when it is already minimal; otherwise a model with
        fewer states named ``xm1, xm2...`` (combinations of the original states, in their
        common unit if they share one, else dimensionless). Ports, units and params kept.
    """
    check_model(model)
    with kernel_errors(f"minreal({label(model)})"):
        A, B, C, D = _analysis.minreal(model.A, model.B, model.C, model.D, tol)
    if A.shape[0] == model.n_states:
        return model._replace()
    return _rebuild(model, A, B, C, D, model.dt, **_reduced_states(model, A.shape[0], "xm"))


@operation(
    "ssm.balred", 1, public_path="lp.ssm.balred", normalize={"tol": optional_positive("tol")}
)
def balred(
    model: StateSpaceModel, order: int | None = None, tol: float | None = None
) -> StateSpaceModel:
    """Balanced truncation of a stable model (square-root method).

    Parameters
    ----------
    order : int, optional
        Number of states to keep.
    tol : float, optional
        Without ``order``: keep the states whose Hankel singular value exceeds
        ``tol × sigma_1`` (default 1e-10).

    Returns
    -------
    StateSpaceModel
        States ``xb1..xbr`` (balanced coordinates); ``params`` gains ``balred_hsv_next``
        (:math:`\\sigma_{r+1}`, a lower bound of :math:`\\|G - G_r\\|_\\infty`) and
        ``balred_error_bound`` (:math:`2\\sum_{i>r}\\sigma_i`, an upper bound), in the units
        of the response.
    """
    check_model(model)
    if order is not None and (isinstance(order, bool) or not isinstance(order, (int, np.integer))):
        raise ShapeError(f"order: expected an integer or None, got {order!r}")
    with kernel_errors(f"balred({label(model)})"):
        A, B, C, D, hsv = _analysis.balanced_truncation(
            model.A, model.B, model.C, model.D, order, tol, model.dt
        )
    r = A.shape[0]
    params = model.params
    params["balred_hsv_next"] = float(hsv[r]) if r < hsv.size else 0.0
    params["balred_error_bound"] = float(2.0 * np.sum(hsv[r:]))
    return _rebuild(model, A, B, C, D, model.dt, params=params, **_reduced_states(model, r, "xb"))


# --------------------------------------------------------------------------- queries
def is_stable(model: StateSpaceModel) -> bool:
    """Asymptotic stability: all poles with Re < 0 (continuous) or inside the unit circle
    (discrete). A plain bool (not recorded)."""
    check_model(model)
    return _analysis.is_stable(model.A, model.dt)


def _qualified(what: str, model: StateSpaceModel) -> str:
    """``what(model name)``, or ``what`` for an unnamed model."""
    return f"{what}({model.name})" if model.name else what


def _root_units(model: StateSpaceModel) -> Any:
    return DIMENSIONLESS if model.dt is not None else _RAD_PER_S


@operation("ssm.poles", 1, public_path="lp.ssm.poles")
def poles(model: StateSpaceModel) -> Constant:
    """Poles (eigenvalues of ``A``) as a complex :class:`~ltpda_py.Constant`.

    Sorted by real, then imaginary part. Continuous: values of :math:`s` in ``rad / s``
    (a pole :math:`-\\sigma \\pm i\\omega` decays at rate σ and oscillates at ω/2π Hz);
    discrete: dimensionless values of :math:`z`.
    """
    check_model(model)
    lam = _analysis.poles(model.A)
    return Constant._make(
        value=_frozen(lam),
        dy=None,
        units=_root_units(model),
        name=_qualified("poles", model),
        description=f"poles of {label(model)}",
    )


@operation("ssm.zeros", 1, public_path="lp.ssm.zeros")
def zeros(model: StateSpaceModel) -> Constant:
    """Transmission zeros as a complex :class:`~ltpda_py.Constant` (units as :func:`poles`).

    The finite generalised eigenvalues of the Rosenbrock pencil (exact for square models;
    non-square ones are compressed, see :func:`ltpda_py.ssm._analysis.transmission_zeros`).
    """
    check_model(model)
    with kernel_errors(f"zeros({label(model)})"):
        z = _analysis.transmission_zeros(model.A, model.B, model.C, model.D)
    return Constant._make(
        value=_frozen(z),
        dy=None,
        units=_root_units(model),
        name=_qualified("zeros", model),
        description=f"transmission zeros of {label(model)}",
    )


@operation("ssm.dcgain", 1, public_path="lp.ssm.dcgain", multi_output=True)
def dcgain(model: StateSpaceModel) -> Collection:
    """Zero-frequency gains: a Collection of Constants ``"<output>/<input>"`` in output/input units.

    Continuous: :math:`G(0) = D - C A^{-1} B`; discrete: :math:`G(z=1)`.

    Raises
    ------
    ShapeError
        The model has a pole at :math:`s = 0` (:math:`z = 1`): the gain is infinite.
    """
    check_model(model)
    with kernel_errors(f"dcgain({label(model)})"):
        G = _analysis.dc_gain(model.A, model.B, model.C, model.D, model.dt)
    members = {}
    for i, o in enumerate(model.outputs):
        for j, nm in enumerate(model.inputs):
            members[f"{o}/{nm}"] = Constant._make(
                value=_frozen(np.array(G[i, j])),
                dy=None,
                units=unit_div(model.output_units[i], model.input_units[j]),
                name=f"{o}/{nm}",
                description=f"DC gain from {nm} to {o}",
            )
    return make_collection(members, name=_qualified("dcgain", model))


def _frozen(arr: np.ndarray) -> np.ndarray:
    """``arr`` (fresh, made here) as a C-contiguous read-only array."""
    if not arr.flags.c_contiguous:
        arr = np.ascontiguousarray(arr)
    arr.setflags(write=False)
    return arr


def _freq_arg(value: Any) -> Any:
    if isinstance(value, FrequencySeries):
        return value
    return float_array("f")(value)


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
        ``f``). For a discrete model the response is periodic in ``1/dt``.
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
        Bad frequencies, or a frequency on a pole (infinite response).
    """
    check_model(model)
    freq = f.f if isinstance(f, FrequencySeries) else f
    if not isinstance(freq, np.ndarray):
        raise TypeError(
            f"f: expected an array of frequencies in Hz or a FrequencySeries, got "
            f"{type(f).__name__}"
        )
    if freq.size and (freq[0] < 0 or (freq.size > 1 and not np.all(np.diff(freq) > 0))):
        raise ShapeError("f: frequencies must be >= 0 Hz and strictly increasing")
    ii = port_indices(model, port_list(inputs, "inputs"), "input")
    oi = port_indices(model, port_list(outputs, "outputs"), "output")
    with kernel_errors(f"frequency_response({label(model)})"):
        H = _analysis.frequency_response(
            model.A, model.B[:, ii], model.C[oi, :], model.D[np.ix_(oi, ii)], freq, model.dt
        )
    fr = _frozen(np.array(freq, dtype=np.float64))
    fs = None if model.dt is None else 1.0 / model.dt
    members = {}
    for a, i in enumerate(oi):
        for b, j in enumerate(ii):
            key = f"{model.outputs[i]}/{model.inputs[j]}"
            members[key] = FrequencySeries._make(
                f=fr,
                y=_frozen(H[a, b].copy()),
                dy=None,
                units=unit_div(model.output_units[i], model.input_units[j]),
                enbw=None,
                navs=None,
                fs=fs,
                name=key,
                description=f"frequency response of {label(model)} from {model.inputs[j]} to "
                f"{model.outputs[i]}",
            )
    return make_collection(members, name=_qualified("frequency_response", model))


#: ``bode`` is :func:`frequency_response` (same operation, same recorded name).
bode = frequency_response


def _time_axis(
    model: StateSpaceModel, nsecs: float | None, fs: float | None, t: Any
) -> tuple[np.ndarray, float]:
    if (nsecs is None) == (t is None):
        raise ShapeError(
            "nsecs, t: give exactly one of nsecs (with fs for a continuous model) and t"
        )
    if fs is not None:
        fs = positive_float("fs")(fs)
    if model.dt is not None:
        if fs is not None and not np.isclose(fs * model.dt, 1.0, rtol=1e-9, atol=0):
            raise ShapeError(
                f"fs: {fs!r} Hz does not match the sample time dt = {model.dt!r} s of "
                f"{label(model)}"
            )
        fs = 1.0 / model.dt
    if t is not None:
        tt = np.asarray(t, dtype=np.float64)
        if tt.ndim != 1 or tt.size < 1:
            raise ShapeError(f"t: expected a 1-D array of times, got shape {tt.shape}")
        if fs is None:
            if tt.size < 2:
                raise ShapeError(
                    "t: need at least two times (or fs) to know the sampling of a continuous model"
                )
            fs = 1.0 / float(tt[1] - tt[0])
        elif tt.size > 1 and not np.isclose((tt[1] - tt[0]) * fs, 1.0, rtol=1e-9, atol=0):
            raise ShapeError(f"t: spacing {tt[1] - tt[0]!r} s does not match fs = {fs!r} Hz")
        grid = tt
    else:
        if fs is None:
            raise ShapeError(
                f"fs: a continuous model ({label(model)}) needs the sampling frequency fs of "
                f"the response"
            )
        nsecs = positive_float("nsecs")(nsecs)
        n = round(nsecs * fs)
        if n < 1 or not np.isclose(n, nsecs * fs, rtol=1e-9, atol=1e-9):
            raise ShapeError(
                f"nsecs: {nsecs!r} s is not a whole number of samples at fs = {fs!r} Hz"
            )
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
    for a, i in enumerate(oi):
        for b, j in enumerate(ii):
            key = f"{model.outputs[i]}/{model.inputs[j]}"
            units = unit_div(model.output_units[i], model.input_units[j])
            if unit_extra is not None:
                units = unit_div(units, unit_extra)
            members[key] = TimeSeries._make(
                y=_frozen(Y[a, b].copy()),
                dy=None,
                fs=fs,
                t0=0.0,
                units=units,
                epoch=None,
                name=key,
                description=f"{kind} response of {label(model)} from {model.inputs[j]} to "
                f"{model.outputs[i]}",
            )
    return make_collection(members, name=_qualified(kind, model))


@operation(
    "ssm.step",
    1,
    public_path="lp.ssm.step",
    multi_output=True,
    normalize={
        "nsecs": optional_positive("nsecs"),
        "fs": optional_positive("fs"),
        "t": float_array("t"),
        "inputs": as_names,
        "outputs": as_names,
    },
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
        Instead of ``nsecs``: a uniform time grid starting at 0 s.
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
    grid, rate = _time_axis(model, nsecs, fs, t)
    ii = port_indices(model, port_list(inputs, "inputs"), "input")
    oi = port_indices(model, port_list(outputs, "outputs"), "output")
    with kernel_errors(f"step({label(model)})"):
        Y = _analysis.step_response(
            model.A, model.B[:, ii], model.C[oi, :], model.D[np.ix_(oi, ii)], grid, model.dt
        )
    return _response_collection(model, Y, ii, oi, rate, "step", None)


@operation(
    "ssm.impulse",
    1,
    public_path="lp.ssm.impulse",
    multi_output=True,
    normalize={
        "nsecs": optional_positive("nsecs"),
        "fs": optional_positive("fs"),
        "t": float_array("t"),
        "inputs": as_names,
        "outputs": as_names,
    },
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
    grid, rate = _time_axis(model, nsecs, fs, t)
    ii = port_indices(model, port_list(inputs, "inputs"), "input")
    oi = port_indices(model, port_list(outputs, "outputs"), "output")
    with kernel_errors(f"impulse({label(model)})"):
        Y = _analysis.impulse_response(
            model.A, model.B[:, ii], model.C[oi, :], model.D[np.ix_(oi, ii)], grid, model.dt
        )
    return _response_collection(
        model, Y, ii, oi, rate, "impulse", _SECOND if model.dt is None else None
    )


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
        f"inputs: expected a mapping input name -> TimeSeries (or a Collection), "
        f"got {type(inputs).__name__}"
    )


def _initial_state(model: StateSpaceModel, x0: Any) -> np.ndarray | None:
    if x0 is None:
        return None
    if isinstance(x0, Mapping):
        out = np.zeros(model.n_states)
        for key, value in x0.items():
            if key not in model.states:
                raise KeyError(
                    f"x0: {label(model)} has no state {key!r}; its states are: "
                    f"{', '.join(model.states)}"
                )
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


def _x0_arg(value: Any) -> Any:
    if value is None or isinstance(value, Mapping):
        return value
    return float_array("x0")(value)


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
        (other states zero). Default zero.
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
        complex data; fs that does not match ``1/dt`` (the message gives both).
    KeyError
        An input name the model does not have (the message lists its inputs).
    UnitError
        An input series whose unit does not convert to its port's unit.

    Notes
    -----
    Uses the block-lifted kernel :func:`ltpda_py.ssm._simulate.simulate` (BLAS-3, exact
    recursion, self-checked with a sequential fallback): tens of times faster than
    :func:`scipy.signal.dlsim` on the LPF-sized models (``benchmarks/bench_ssm_simulate.py``).
    """
    check_model(model)
    if not isinstance(zero_missing, (bool, np.bool_)) or not isinstance(states, (bool, np.bool_)):
        raise TypeError("zero_missing, states: expected True or False")
    if model.dt is None:
        hint = ""
        pairs0 = [p for p in _input_pairs(inputs) if isinstance(p[1], TimeSeries)]
        if pairs0:
            rate = pairs0[0][1].fs
            hint = f" (e.g. model.discretize(dt={1.0 / rate!r}) for inputs at {rate!r} Hz)"
        raise ShapeError(
            f"model: {label(model)} is continuous; simulate() needs a discrete model: "
            f"discretize it first{hint}"
        )
    pairs = _input_pairs(inputs)
    given: dict[str, TimeSeries] = {}
    for key, ts in pairs:
        if not isinstance(ts, TimeSeries):
            raise TypeError(f"inputs[{key!r}]: expected a TimeSeries, got {type(ts).__name__}")
        if key not in model.inputs:
            raise KeyError(
                f"inputs: {label(model)} has no input {key!r}; its inputs are: "
                f"{', '.join(model.inputs) or '(none)'}"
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
        raise ShapeError(
            f"inputs: give at least one input series (it defines the time axis) for {label(model)}"
        )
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
            raise ShapeError(
                f"inputs[{key!r}]: fs = {ts.fs!r} Hz differs from fs = {fs!r} Hz of "
                f"inputs[{ref_key!r}]"
            )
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
            raise ShapeError(
                f"inputs[{key!r}]: epoch {ts.epoch!r} differs from {epoch!r} of inputs[{ref_key!r}]"
            )
        if ts.y.dtype.kind == "c":
            raise ShapeError(
                f"inputs[{key!r}]: complex data; a real state-space model needs real inputs"
            )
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
    members: dict[str, TimeSeries] = {}
    Yc = _rows(Y)
    for i, o in enumerate(model.outputs):
        members[o] = TimeSeries._make(
            y=Yc[i],
            dy=None,
            fs=fs,
            t0=t0,
            units=model.output_units[i],
            epoch=epoch,
            name=o,
            description=model.output_descriptions[i] or f"output {o} of {label(model)}",
        )
    if X is not None:
        Xc = _rows(X)
        for k, s in enumerate(model.states):
            key = f"x:{s}"
            members[key] = TimeSeries._make(
                y=Xc[k],
                dy=None,
                fs=fs,
                t0=t0,
                units=model.state_units[k],
                epoch=epoch,
                name=key,
                description=model.state_descriptions[k] or f"state {s}",
            )
    return make_collection(members, name=name or model.name or "simulation")
