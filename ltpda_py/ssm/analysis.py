"""Structural queries of a model: stability, poles, transmission zeros and DC gain.

* Poles: the eigenvalues :math:`\\lambda_i` of :math:`A`. Continuous: values of the Laplace
  variable :math:`s` in ``rad / s``; discrete: dimensionless values of :math:`z`.
* Invariant (transmission) zeros: the values :math:`s_0` at which the Rosenbrock system
  matrix

  .. math::

      P(s) = \\begin{bmatrix} A - sI & B \\\\ C & D \\end{bmatrix}

  loses rank below its normal rank (see :func:`ltpda_py.ssm._zeros.invariant_zeros`).
* DC gain: :math:`G(0) = D - C A^{-1} B` (continuous) or :math:`G(1) = C (I-A)^{-1} B + D`
  (discrete), in ``unit(output) / unit(input)``.
"""

from __future__ import annotations

import numpy as np

from ..core.collection import Collection, make_collection
from ..core.constant import Constant
from ..core.registry import operation
from ..core.units import DIMENSIONLESS, parse_unit, unit_div
from . import _analysis, _zeros
from ._results import frozen, qualified
from ._validate import check_model, kernel_errors, label, pair_keys
from .model import StateSpaceModel

__all__ = ["is_stable", "poles", "zeros", "dcgain"]


_RAD_PER_S = parse_unit("rad / s")


# --------------------------------------------------------------------------- queries
def is_stable(model: StateSpaceModel) -> bool:
    """Asymptotic stability: all poles with Re < 0 (continuous) or inside the unit circle
    (discrete). A plain bool (not recorded)."""
    check_model(model)
    return _analysis.is_stable(model.A, model.dt)


def _roots(model: StateSpaceModel, values: np.ndarray, what: str, description: str) -> Constant:
    """Poles or zeros as a complex Constant: ``rad / s`` (continuous, values of :math:`s`)
    or dimensionless (discrete, values of :math:`z`)."""
    return Constant._make(
        value=frozen(values),
        dy=None,
        units=DIMENSIONLESS if model.dt is not None else _RAD_PER_S,
        name=qualified(what, model),
        description=description,
    )


@operation("ssm.poles", 1, public_path="lp.ssm.poles")
def poles(model: StateSpaceModel) -> Constant:
    """Poles (eigenvalues of ``A``) as a complex :class:`~ltpda_py.Constant`.

    Sorted by real, then imaginary part. Continuous: values of :math:`s` in ``rad / s``
    (a pole :math:`-\\sigma \\pm i\\omega` decays at rate σ and oscillates at ω/2π Hz);
    discrete: dimensionless values of :math:`z`.
    """
    check_model(model)
    lam = _analysis.poles(model.A)
    return _roots(model, lam, "poles", f"poles of {label(model)}")


@operation("ssm.zeros", 2, public_path="lp.ssm.zeros")
def zeros(model: StateSpaceModel) -> Constant:
    """Invariant (transmission) zeros as a complex :class:`~ltpda_py.Constant`.

    The values :math:`s_0` (continuous, in ``rad / s``) or :math:`z_0` (discrete,
    dimensionless) at which the system matrix

    .. math::

        P(s) = \\begin{bmatrix} A - sI & B \\\\ C & D \\end{bmatrix}

    has a rank below its normal rank, for square and non-square models alike
    (Emami-Naeini/Van Dooren deflation, :func:`ltpda_py.ssm._zeros.invariant_zeros`). For a
    minimal model these are the zeros of the transfer matrix; a mode that is uncontrollable
    (unobservable) is a zero only where it makes :math:`P` lose rank, e.g. in a square
    model, but not when it stays observable (controllable) in a tall (wide) one.

    Returns
    -------
    Constant
        Sorted by real, then imaginary part; empty when there are none.

    Notes
    -----
    Version 2. Version 1 compressed a non-square model to square ones and reported a
    spurious zero at a mode that is uncontrollable but observable (issue 12); it stays
    registered (:func:`zeros_v1`) so that files written with it replay.
    """
    check_model(model)
    with kernel_errors(f"zeros({label(model)})"):
        z = _zeros.invariant_zeros(model.A, model.B, model.C, model.D)
    return _roots(model, z, "zeros", f"transmission zeros of {label(model)}")


@operation("ssm.zeros", 1, public_path="lp.ssm.analysis.zeros_v1")
def zeros_v1(model: StateSpaceModel) -> Constant:
    """Version 1 of :func:`zeros`, kept only to replay files that recorded it (do not use:
    wrong for non-square models with uncontrollable or unobservable modes)."""
    check_model(model)
    with kernel_errors(f"zeros({label(model)})"):
        z = _zeros.transmission_zeros_v1(model.A, model.B, model.C, model.D)
    return _roots(model, z, "zeros", f"transmission zeros of {label(model)}")


@operation("ssm.dcgain", 1, public_path="lp.ssm.dcgain", multi_output=True)
def dcgain(model: StateSpaceModel) -> Collection:
    """Zero-frequency gains: a Collection of Constants ``"<output>/<input>"`` in output/input units.

    Continuous: :math:`G(0) = D - C A^{-1} B`; discrete: :math:`G(z=1)`.

    Raises
    ------
    ShapeError
        The model has a pole at :math:`s = 0` (:math:`z = 1`): the gain is infinite; or two
        (output, input) pairs have the same member name (port names containing ``'/'``).
    """
    check_model(model)
    with kernel_errors(f"dcgain({label(model)})"):
        G = _analysis.dc_gain(model.A, model.B, model.C, model.D, model.dt)
    keys = iter(pair_keys(model, range(len(model.outputs)), range(len(model.inputs))))
    members = {}
    for i, o in enumerate(model.outputs):
        for j, nm in enumerate(model.inputs):
            key = next(keys)
            members[key] = Constant._make(
                value=frozen(np.array(G[i, j])),
                dy=None,
                units=unit_div(model.output_units[i], model.input_units[j]),
                name=key,
                description=f"DC gain from {nm} to {o}",
            )
    return make_collection(members, name=qualified("dcgain", model))
