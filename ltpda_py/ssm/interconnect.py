"""Interconnection of models by port name: sub-models, unions, cascades, sums and loops.

With :math:`G_i(s) = C_i (sI - A_i)^{-1} B_i + D_i` the transfer matrix of block *i*:

* :func:`select` keeps chosen rows and columns of :math:`G` (the states are kept);
* :func:`append` is the block-diagonal union :math:`\\operatorname{diag}(G_1, G_2, \\dots)`;
* :func:`series` is the cascade :math:`G = G_2 G_1` (outputs of the first feed the inputs
  of the second with the same names);
* :func:`parallel` is the sum :math:`G = G_1 + \\mathrm{sign}\\,G_2` over matching ports;
* :func:`feedback` closes :math:`u = v + \\mathrm{sign}\\,H y`, giving
  :math:`G (I - \\mathrm{sign}\\,H G)^{-1}`, e.g. :math:`G/(1 + GH)` for negative feedback.

All are special cases of the sparse interconnection of :func:`ltpda_py.ssm.assemble.combine`
(an algebraic loop through the feed-throughs is solved once, and refused when singular). A
connection between ports with convertible units carries the conversion factor; with
non-convertible units it is refused. The states of the result are the states of the blocks,
stacked in block order; names shared by several blocks are made unique with the block
prefix (:func:`ltpda_py.ssm._validate.unique_state_names`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..core.errors import ShapeError, UnitError
from ..core.normalize import finite_float, name_arg
from ..core.registry import operation
from ..core.units import conversion_factor
from ._results import port_fields, rebuild
from ._validate import (
    as_names,
    check_model,
    check_models,
    common_dt,
    label,
    link_gain,
    merged_params,
    port_indices,
    port_list,
    unique_state_names,
    ustr,
)
from .assemble import combine
from .model import StateSpaceModel, make_ssm

__all__ = ["select", "append", "series", "parallel", "feedback"]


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
    return rebuild(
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


def _composed(
    matrices: tuple[Any, Any, Any, Any],
    dt: float | None,
    blocks: list[StateSpaceModel],
    in_models: list[StateSpaceModel],
    out_models: list[StateSpaceModel],
    name: str,
    description: str,
) -> StateSpaceModel:
    """The interconnection of ``blocks``: the inputs of ``in_models``, the outputs of
    ``out_models``, all states stacked (:func:`unique_state_names`), params merged."""
    return make_ssm(
        *matrices,
        dt,
        **port_fields(in_models, out_models),
        states=unique_state_names(blocks),
        state_units=[s for m in blocks for s in m.state_units],
        state_descriptions=[s for m in blocks for s in m.state_descriptions],
        params=merged_params(blocks),
        name=name,
        description=description,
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
    return _composed(
        (A, B, C, D),
        dt,
        blocks,
        blocks,
        blocks,
        name or "|".join(names),
        description or f"append of {', '.join(names)}",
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
        raise TypeError(f"connections: expected a dict {{second_input: first_output}}, got {connections!r}")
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
    return _composed(
        (A, B, C, D),
        dt,
        blocks,
        [first],
        [second],
        name or f"{first.name or 'first'}*{second.name or 'second'}",
        description or "series connection",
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
    return _composed(
        (A, B, C, D),
        dt,
        blocks,
        [first],
        [first],
        name or f"{first.name or 'first'}+{second.name or 'second'}",
        description or "parallel connection",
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
            conns.append(((0, k), (0, k), sign * link_gain(plant, k, plant, k, "feedback", "plant", "plant")))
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
    A, B, C, D = combine(blocks, conns, [[((0, j), 1.0)] for j in range(m)], [[((0, j), 1.0)] for j in range(p)])
    return _composed(
        (A, B, C, D),
        dt,
        blocks,
        [plant],
        [plant],
        name or f"feedback({plant.name})",
        description or "closed loop",
    )
