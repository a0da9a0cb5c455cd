"""Building the result objects of the state-space operations (private).

The operations in :mod:`~ltpda_py.ssm.timebase`, :mod:`~ltpda_py.ssm.interconnect`,
:mod:`~ltpda_py.ssm.reduction`, :mod:`~ltpda_py.ssm.analysis`,
:mod:`~ltpda_py.ssm.responses` and :mod:`~ltpda_py.ssm.simulation` return new analysis
objects; the helpers here give them the ports, names and read-only arrays of their inputs in
one place.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .model import StateSpaceModel, make_ssm

__all__ = ["frozen", "port_fields", "qualified", "rebuild"]


def rebuild(
    model: StateSpaceModel, A: Any, B: Any, C: Any, D: Any, dt: float | None, **changes: Any
) -> StateSpaceModel:
    """A model with new matrices and the ports, descriptions and params of ``model``.

    ``changes`` override any keyword of :func:`~ltpda_py.ssm.model.make_ssm` (for example
    new state names after a reduction).
    """
    fields = dict(
        port_fields([model], [model]),
        states=model.states,
        state_units=model.state_units,
        state_descriptions=model.state_descriptions,
        params=model.params,
        name=model.name,
        description=model.description,
    )
    fields.update(changes)
    return make_ssm(A, B, C, D, dt, **fields)


def port_fields(
    in_models: Sequence[StateSpaceModel], out_models: Sequence[StateSpaceModel]
) -> dict[str, tuple[Any, ...]]:
    """Input ports (names, units, descriptions) stacked from ``in_models``, outputs from
    ``out_models``: the keywords of :func:`~ltpda_py.ssm.model.make_ssm` for the ports."""
    fields: dict[str, tuple[Any, ...]] = {}
    for kind, models in (("input", in_models), ("output", out_models)):
        for key in (f"{kind}s", f"{kind}_units", f"{kind}_descriptions"):
            fields[key] = tuple(x for m in models for x in getattr(m, key))
    return fields


def frozen(arr: np.ndarray) -> np.ndarray:
    """``arr`` (fresh, made here) as a C-contiguous read-only array."""
    if not arr.flags.c_contiguous:
        arr = np.ascontiguousarray(arr)
    arr.setflags(write=False)
    return arr


def qualified(what: str, model: StateSpaceModel) -> str:
    """``what(model name)``, or ``what`` for an unnamed model."""
    return f"{what}({model.name})" if model.name else what
