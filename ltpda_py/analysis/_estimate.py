"""Shared construction of the :class:`~ltpda_py.ParameterEstimate` of every estimator, the
covariance of a (non)linear least-squares fit, and the evaluation of a fitted model.

Every estimator in this package ends the same way:

1. the covariance comes from the whitened Jacobian :math:`J_w = W^{1/2} J` by an SVD,
   :math:`C = V \\Sigma^{-2} V^T` (never the normal equations), scaled by
   :math:`\\chi^2/\\nu` when the data had no uncertainties (the ``lscov`` convention of
   :mod:`ltpda_py.dsp.fit`); a Jacobian whose condition number exceeds ``1/(n ε)`` is a
   degenerate fit and is refused with the degenerate parameter combination named;
2. :func:`finish` checks the covariance (finite, symmetric, non-negative diagonal),
   computes the correlation matrix and stores it with the fit diagnostics in the estimate's
   JSON-safe ``model`` dict, so both survive save/load;
3. :func:`evaluate` (``analysis.evaluate``) rebuilds the fitted model curve on the axis of
   any series from the ``model`` dict, with ``dy = sqrt(diag(J C Jᵀ))``.

Step 3 is also what :mod:`ltpda_py.analysis.mcmc` uses to rebuild the likelihood of a fit:
each estimator registers a likelihood builder for its model kind in :data:`LIKELIHOODS`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..core.ao import frozen
from ..core.errors import ShapeError, UnitError
from ..core.estimate import ParameterEstimate, make_estimate
from ..core.registry import operation
from ..core.series import FrequencySeries, Series
from ..core.units import parse_unit, unit_str
from . import _expression

__all__ = ["LIKELIHOODS", "axis_of", "correlation", "covariance", "evaluate", "finish"]

#: model kind -> builder(estimate, data objects) -> vectorised log-likelihood: an (m, k) array of
#: parameter rows to an (m,) array (for MCMC).
LIKELIHOODS: dict[str, Callable[..., Callable[[np.ndarray], float]]] = {}


def axis_of(data: Any, argument: str) -> tuple[np.ndarray, Any, str]:
    """``(x values, x unit, variable name)`` of a series: t [s], f [Hz] or x [xunits]."""
    from ..dsp.fit import _axis

    return _axis(data, argument)


def covariance(jw: np.ndarray, names: Sequence[str], *, scale: float = 1.0) -> tuple[np.ndarray, dict[str, Any]]:
    """Covariance ``scale (J_wᵀ J_w)⁻¹`` by SVD, and a diagnostics dict (condition number).

    Parameters
    ----------
    jw : ndarray
        Whitened Jacobian, n data × k parameters (rows divided by the data's standard uncertainties).
    names : list of str
        Parameter names, for the error message of a degenerate fit.
    scale : float
        Factor applied to the covariance (χ²/ν for unweighted fits).

    Raises
    ------
    ShapeError
        Non-finite Jacobian, or a rank-deficient one (the degenerate direction is named).
    """
    if not np.all(np.isfinite(jw)):
        raise ShapeError("the model's Jacobian is not finite at the best fit (NaN or inf); check the model and data")
    n, k = jw.shape
    colscale = np.linalg.norm(jw, axis=0)
    if np.any(colscale == 0):
        dead = [names[i] for i in np.flatnonzero(colscale == 0)]
        raise ShapeError(f"the data do not constrain parameter(s) {dead}: the model does not depend on them here")
    _, s, vt = np.linalg.svd(jw / colscale, full_matrices=False)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    if not cond < 1.0 / (max(n, k) * np.finfo(float).eps):
        v = vt[-1] / colscale
        v = v / np.max(np.abs(v))
        combo = " + ".join(f"{c:.3g}*{nm}" for c, nm in zip(v, names) if abs(c) > 1e-3)
        raise ShapeError(f"degenerate fit: the data cannot separate the parameter combination {combo} "
                         f"(condition number {cond:.3g}); fix a parameter or use linlsqsvd")
    inv = (vt.T / s**2) @ vt
    cov = inv / np.outer(colscale, colscale) * scale
    return 0.5 * (cov + cov.T), {"condition": cond}


def _finite_or_none(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def correlation(estimate_or_cov: Any) -> np.ndarray:
    """Correlation matrix ``C_ij / sqrt(C_ii C_jj)`` of an estimate (or a covariance matrix).

    Entries of a parameter with zero variance are NaN.
    """
    cov = estimate_or_cov.cov if isinstance(estimate_or_cov, ParameterEstimate) else np.asarray(estimate_or_cov)
    err = np.sqrt(np.diag(cov))
    with np.errstate(divide="ignore", invalid="ignore"):
        corr = cov / np.outer(err, err)
    return corr


def finish(values: Any, cov: Any, names: Sequence[str], units: Sequence[Any], *, chi2: float | None,
           dof: int | None, model: dict[str, Any], name: str) -> ParameterEstimate:
    """Validate and build the estimate; the correlation matrix goes into ``model``.

    Raises
    ------
    ShapeError
        A covariance that is not finite, not symmetric, or has a negative variance.
    """
    c = np.array(cov, dtype=np.float64)
    if not np.all(np.isfinite(c)):
        raise ShapeError(f"{name}: covariance is not finite")
    if c.size and not np.allclose(c, c.T, rtol=1e-10, atol=0):
        raise ShapeError(f"{name}: covariance is not symmetric")
    if np.any(np.diag(c) < 0):
        raise ShapeError(f"{name}: covariance has a negative variance")
    corr = correlation(c)
    full = dict(model)
    full["correlation"] = [[_finite_or_none(v) for v in row] for row in corr]
    return make_estimate(values, 0.5 * (c + c.T), list(names), list(units), chi2=chi2, dof=dof, model=full, name=name)


# ------------------------------------------------------------------------- model evaluation
def expr_model(expr: _expression.Expression, axis: str, xunits: Any, yunits: Any, kind: str,
               **extra: Any) -> dict[str, Any]:
    """The ``model`` dict of an expression fit (how :func:`evaluate` rebuilds the curve)."""
    return {"kind": kind, "expr": expr.text, "variable": expr.variable, "axis": axis,
            "xunits": unit_str(xunits), "yunits": unit_str(yunits), **extra}


def expression_of(estimate: ParameterEstimate, argument: str = "estimate") -> _expression.Expression:
    """The parsed model expression of an expression-model estimate."""
    model = estimate.model
    if "expr" not in model:
        raise ShapeError(f"{argument}: estimate {estimate.name!r} has no model expression (kind "
                         f"{model.get('kind')!r}); expected one made by xfit, fdfit or whiten")
    expr = _expression.parse(model["expr"], model["variable"])
    fixed = model.get("fixed") or {}
    free = tuple(p for p in expr.params if p not in fixed)
    if free != tuple(estimate.names):
        raise ShapeError(f"{argument}: parameters {list(estimate.names)} do not match the model's free "
                         f"parameters {list(free)}")
    return expr


def bound_model(estimate: ParameterEstimate) -> Callable[..., Any]:
    """``f(p, x, jacobian=False)`` of an expression-model estimate (fixed parameters applied)."""
    expr = expression_of(estimate)
    return expr.bind(tuple(estimate.names), dict(estimate.model.get("fixed") or {}))


@operation("analysis.evaluate", 1, public_path="lp.analysis.estimators.evaluate")
def evaluate(estimate: ParameterEstimate, like: Series, name: str | None = None) -> Series:
    """The fitted model of an estimate on the axis of ``like``, with ``dy = sqrt(diag(J C Jᵀ))``.

    LTPDA: evaluating the ``smodel``/``pest`` returned by ``xfit`` (``pest/eval``).

    Parameters
    ----------
    estimate : ParameterEstimate
        From :func:`~ltpda_py.analysis.xfit.xfit`, :func:`~ltpda_py.analysis.fdfit.fdfit` or
        :func:`~ltpda_py.analysis.whiten.whiten1D` (an expression model).
    like : TimeSeries, FrequencySeries or XYData
        Series giving the axis (its axis unit must be the model's).
    name : str, optional
        Result name (default ``eval(<estimate name>)``).

    Returns
    -------
    Series
        Same kind and grid as ``like``, in the model's units. For a complex model ``dy`` is
        the standard uncertainty of the complex value, ``sqrt(var Re + var Im)``.
    """
    if not isinstance(estimate, ParameterEstimate):
        raise TypeError(f"estimate: expected a ParameterEstimate, got {type(estimate).__name__}")
    f = bound_model(estimate)
    x, xu, _ = axis_of(like, "like")
    model = estimate.model
    if xu != parse_unit(model["xunits"]):
        raise UnitError(f"like: its axis is in [{unit_str(xu) or '1'}], the model's in [{model['xunits'] or '1'}]")
    y, jac = f(estimate.values, x, True)
    k = len(estimate.names)
    jr = np.real(jac).reshape(k, -1)
    var = np.einsum("in,ij,jn->n", jr, estimate.cov, jr)
    if np.iscomplexobj(jac):
        ji = np.imag(jac).reshape(k, -1)
        var = var + np.einsum("in,ij,jn->n", ji, estimate.cov, ji)
    dy = frozen(np.sqrt(np.maximum(var, 0.0)).reshape(x.shape))
    yv = frozen(np.ascontiguousarray(y))
    out_name = name if name is not None else f"eval({estimate.name})"
    units = parse_unit(model["yunits"])
    extra = {"enbw": None, "navs": None} if isinstance(like, FrequencySeries) else {}
    return like._replace(y=yv, dy=dy, units=units, name=out_name, **extra)
