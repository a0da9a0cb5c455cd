"""Model-order reduction: minimal realisation and balanced truncation.

:func:`minreal` removes the uncontrollable, then the unobservable part of a realisation
(orthogonal projections, so it works for unstable models); the transfer matrix is unchanged.
:func:`balred` keeps the :math:`r` dominant states of a stable model in balanced coordinates,
where both Gramians equal :math:`\\Sigma = \\operatorname{diag}(\\sigma_1 \\ge \\sigma_2 \\ge
\\dots)`, the Hankel singular values; the error obeys

.. math::

    \\sigma_{r+1} \\le \\|G - G_r\\|_\\infty \\le 2 \\sum_{i > r} \\sigma_i .

The reduced states are combinations of the original ones and get new names (``xm<k>``,
``xb<k>``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.errors import ShapeError
from ..core.normalize import positive_float
from ..core.registry import operation
from ..core.units import DIMENSIONLESS
from . import _analysis
from ._results import rebuild
from ._validate import check_model, kernel_errors, label, optional_positive
from .model import StateSpaceModel

__all__ = ["minreal", "balred"]


def _reduced_states(model: StateSpaceModel, r: int, prefix: str) -> dict[str, Any]:
    units = set(model.state_units)
    unit = units.pop() if len(units) == 1 else DIMENSIONLESS
    return dict(states=[f"{prefix}{k + 1}" for k in range(r)], state_units=unit, state_descriptions=None)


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
    return rebuild(model, A, B, C, D, model.dt, **_reduced_states(model, A.shape[0], "xm"))


@operation("ssm.balred", 1, public_path="lp.ssm.balred", normalize={"tol": optional_positive("tol")})
def balred(model: StateSpaceModel, order: int | None = None, tol: float | None = None) -> StateSpaceModel:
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
        A, B, C, D, hsv = _analysis.balanced_truncation(model.A, model.B, model.C, model.D, order, tol, model.dt)
    r = A.shape[0]
    params = model.params
    params["balred_hsv_next"] = float(hsv[r]) if r < hsv.size else 0.0
    params["balred_error_bound"] = float(2.0 * np.sum(hsv[r:]))
    return rebuild(model, A, B, C, D, model.dt, params=params, **_reduced_states(model, r, "xb"))
