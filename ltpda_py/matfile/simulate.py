"""Simulation with LTPDA's input conventions (``ssm/simulate`` of LTPDA 2.x), as an operation.

Our :func:`ltpda_py.ssm.simulate` refuses inputs that start at different times or carry units
that do not convert to the port's. LTPDA's ``simulate`` checked neither: it used the samples in
order, on the time axis of the first input, and LTPDA saved many series without units. To
reproduce an LTPDA simulation from its own objects, :func:`ltpda_simulate`

1. takes the time axis (``t0``, epoch) of the first input for all inputs (their ``fs`` and
   lengths must still agree);
2. reads a dimensionless input as being in its port's unit (a series *with* units must still
   convert to the port's unit: forces stay forces);
3. then simulates with :func:`ltpda_py.ssm.simulate`.

Both relaxations are explicit in the operation's name and recorded like any other call.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..core.collection import Collection
from ..core.errors import ShapeError
from ..core.normalize import name_arg
from ..core.registry import operation
from ..core.series import TimeSeries
from ..core.units import DIMENSIONLESS
from ..ssm.model import StateSpaceModel
from ..ssm.ops import simulate

__all__ = ["ltpda_simulate"]


@operation("ltpda.simulate", 1, public_path="lp.matfile.ltpda_simulate", multi_output=True,
           normalize={"name": name_arg})
def ltpda_simulate(model: StateSpaceModel, inputs: Any, name: str = "") -> Collection:
    """Simulate ``model`` with LTPDA's input conventions (see the module docstring).

    Parameters
    ----------
    model : StateSpaceModel
        A discrete model (e.g. from :func:`ltpda_py.matfile.ltpda_discretize`).
    inputs : mapping of port name -> TimeSeries, or Collection
        The input series; the first one gives the time axis.
    name : str
        Name of the returned collection.

    Returns
    -------
    Collection
        One TimeSeries per output port, as :func:`ltpda_py.ssm.simulate`.
    """
    if not isinstance(model, StateSpaceModel):
        raise TypeError(f"model: expected a StateSpaceModel, got {type(model).__name__}")
    pairs = list(inputs.items()) if isinstance(inputs, (Mapping, Collection)) else None
    if not pairs:
        raise ShapeError("inputs: expected a non-empty mapping of input port name -> TimeSeries")
    ref = pairs[0][1]
    if not isinstance(ref, TimeSeries):
        raise TypeError(f"inputs[{pairs[0][0]!r}]: expected a TimeSeries, got {type(ref).__name__}")
    aligned = {}
    for key, ts in pairs:
        if not isinstance(ts, TimeSeries):
            raise TypeError(f"inputs[{key!r}]: expected a TimeSeries, got {type(ts).__name__}")
        units = ts.units
        if units == DIMENSIONLESS and key in model.inputs:
            units = model.input_units[model.input_index(key)]
        aligned[key] = ts._replace(t0=ref.t0, epoch=ref.epoch, units=units)
    return simulate(model, aligned, name=name)
