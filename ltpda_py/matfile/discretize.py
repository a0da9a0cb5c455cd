"""LTPDA's own discretisation (``ssm/modifyTimeStep``, method ``internal``), as an operation.

LTPDA 2.x discretised a continuous ``ssm`` before ``simulate`` with its internal algorithm
(``timeStepConvert``, defaults ``outputAntiAlias = true``, ``timeStepDivider = false``):

.. math::

    A_d = e^{A\\,\\Delta t}, \\qquad
    B_d = \\Big(\\sum_{i=1}^{35} \\frac{A^{i-1} \\Delta t^{i}}{i!}\\Big) B
    \\quad\\text{(zero-order hold, LTPDA's 35-term series)}

    C_d = C\\,\\tfrac12 (I + A_d), \\qquad D_d = D + C\\,\\tfrac12 B_d
    \\quad\\text{(output "anti-alias": the mean of the ZOH output at both ends of the step)}

so LTPDA's simulated output is :math:`y_k = \\tfrac12 C (x_k + x_{k+1}) + D u_k`, not the
plain ZOH output :math:`C x_k + D u_k`. With ``output_anti_alias=False`` only A and B change
(then it is the zero-order hold of :func:`ltpda_py.ssm.discretize`, up to the truncation of
the series). Reproducing an LTPDA simulation needs this, not ZOH: on the harmonic oscillator
of the MCMC test data the two differ by 2 % of the output, while this one matches LTPDA's
stored output to 3e-15 (docs/ltpda-import.md).

The 35-term series is LTPDA's; it is accurate while ``||A dt||`` is of order one or less
(LTPDA's ``timeStepDivider`` option, for stiffer models, is not reproduced).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from ..core.errors import ShapeError
from ..core.normalize import positive_float
from ..core.registry import operation
from ..ssm.model import StateSpaceModel, make_ssm

__all__ = ["ltpda_discretize", "expint_series"]


def expint_series(A: np.ndarray, t: float, terms: int = 35) -> np.ndarray:
    """LTPDA's ``ExpInt``: the truncated series of :math:`\\int_0^t e^{A s} ds`."""
    n = A.shape[0]
    a1 = A * t
    a2 = np.eye(n) * t
    out = np.zeros_like(A, dtype=np.float64)
    for i in range(1, terms + 1):
        out = out + a2
        a2 = a1 @ a2 / (i + 1)
    return out


def _bool(name: str):
    def check(value: object) -> bool:
        if not isinstance(value, (bool, np.bool_)):
            raise ShapeError(f"{name}: expected True or False, got {value!r}")
        return bool(value)

    return check


@operation("ltpda.discretize", 1, public_path="lp.matfile.ltpda_discretize",
           normalize={"dt": positive_float("dt"), "output_anti_alias": _bool("output_anti_alias")})
def ltpda_discretize(model: StateSpaceModel, dt: float, output_anti_alias: bool = True) -> StateSpaceModel:
    """Discretise a continuous model as LTPDA's ``modifyTimeStep`` (method ``internal``) did.

    Parameters
    ----------
    model : StateSpaceModel
        A continuous model.
    dt : float
        Sample time in s.
    output_anti_alias : bool
        LTPDA's ``outputAntiAlias`` (default true, as in LTPDA): average the output over the step.

    Returns
    -------
    StateSpaceModel
        Discrete model with the same ports, units, descriptions, params and name.

    Raises
    ------
    ShapeError
        The model is already discrete.
    """
    if not isinstance(model, StateSpaceModel):
        raise TypeError(f"model: expected a StateSpaceModel, got {type(model).__name__}")
    if model.dt is not None:
        raise ShapeError(f"model: {model.name!r} is already discrete (dt = {model.dt} s)")
    A, B, C, D = (np.asarray(m, dtype=np.float64) for m in (model.A, model.B, model.C, model.D))
    n = A.shape[0]
    Ad = sla.expm(A * dt)
    Bd = expint_series(A, dt) @ B
    if output_anti_alias:
        Cd = C @ (0.5 * (np.eye(n) + Ad))
        Dd = D + C @ (0.5 * Bd)
    else:
        Cd, Dd = C.copy(), D.copy()
    return make_ssm(Ad, Bd, Cd, Dd, dt, inputs=model.inputs, outputs=model.outputs, states=model.states,
                    input_units=model.input_units, output_units=model.output_units, state_units=model.state_units,
                    input_descriptions=model.input_descriptions, output_descriptions=model.output_descriptions,
                    state_descriptions=model.state_descriptions, params=model.params, name=model.name,
                    description=model.description)
