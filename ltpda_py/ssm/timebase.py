"""Time base of a model: discretisation and its inverse (LTPDA ``ssm/modifyTimeStep``).

A continuous model :math:`\\dot x = A x + B u,\\ y = C x + D u` sampled with period
:math:`T` (``dt`` in s) under a zero-order hold (inputs constant over each sample) becomes

.. math::

    x_{k+1} = A_d x_k + B_d u_k, \\qquad y_k = C x_k + D u_k, \\qquad
    A_d = e^{AT}, \\quad B_d = \\int_0^T e^{A\\tau}\\,d\\tau\\; B ,

computed from one matrix exponential of :math:`\\begin{bmatrix} A & B \\\\ 0 & 0
\\end{bmatrix} T`. The other methods (first-order hold, Tustin, impulse invariance) and the
inverse maps are documented with the kernel :func:`ltpda_py.ssm._discretize.discretize`.
Ports, units, state names and params are kept; only ``dt`` and the matrices change.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import ShapeError
from ..core.normalize import positive_float
from ..core.registry import operation
from . import _discretize
from ._results import rebuild
from ._validate import check_model, kernel_errors, label, method_arg
from .model import StateSpaceModel

__all__ = ["discretize", "to_continuous"]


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
    return rebuild(model, Ad, Bd, Cd, Dd, dt)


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
    return rebuild(model, A, B, C, D, None)
