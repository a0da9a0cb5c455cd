"""Nonlinear least-squares fit of a model expression to series data (LTPDA ``ao/xfit``).

The model is a text in the restricted expression language of
:mod:`ltpda_py.analysis._expression` (``"A*exp(-t/tau) + c"``): the text, the start values
and the units are the recorded parameters, so the fit replays bit-exactly and a saved file
needs no code to be re-run. (LTPDA's ``xfit`` takes a MATLAB function string and
``eval``\\ s it; here the text is parsed and interpreted, never executed.)

1. The residuals :math:`r_i = (y_i - m(x_i; p)) / \\sigma_i` are minimised by
   :func:`scipy.optimize.least_squares` (trust-region reflective, or Levenberg-Marquardt),
   with the model's exact Jacobian from forward-mode differentiation of the expression.
2. :math:`\\sigma_i` is the data's ``dy`` (taken as absolute), or 1 when the data have none;
   then the covariance is scaled by :math:`\\chi^2/\\nu`, the convention of
   :func:`ltpda_py.dsp.fit.lscov` and of MATLAB's ``lscov``/``nlinfit`` used by LTPDA.
3. The covariance is :math:`(J_w^T J_w)^{-1}` at the optimum (:func:`_estimate.covariance`),
   i.e. the Cramér-Rao bound of the linearised model: exact for linear models and Gaussian
   noise, asymptotically right otherwise (``tests/analysis/test_xfit.py`` checks the pulls).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..core.errors import ShapeError, UnitError
from ..core.estimate import ParameterEstimate
from ..core.normalize import name_arg
from ..core.registry import operation
from ..core.series import Series
from ..core.units import conversion_factor, parse_unit, unit_str
from . import _estimate, _expression

__all__ = ["xfit", "p0_arg", "fixed_arg", "units_map_arg", "bounds_arg", "check_p0", "solve", "data_arrays"]

_METHODS = ("trf", "lm")


def _values_arg(argument: str, allow_empty: bool = False):
    def check(value: Any) -> dict[str, float] | None:
        if allow_empty and (value is None or value == {}):
            return None
        if not isinstance(value, dict) or not value:
            raise ShapeError(f"{argument}: expected a dict {{name: number}}, got {value!r}")
        out = {}
        for key, v in value.items():
            if not isinstance(key, str):
                raise ShapeError(f"{argument}: parameter names must be strings, got {key!r}")
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(v):
                raise ShapeError(f"{argument}[{key!r}]: expected a finite number, got {v!r}")
            out[key] = float(v)
        return out

    return check


#: Start values: a mapping of parameter name to a finite number.
p0_arg = _values_arg("p0")
#: Fixed parameters: None or a mapping of parameter name to a finite number.
fixed_arg = _values_arg("fixed", allow_empty=True)


def units_map_arg(value: Any) -> dict[str, str] | None:
    """Parameter units: None or a mapping of name to unit string (canonicalised)."""
    if value is None:
        return None
    if not isinstance(value, dict):
        raise ShapeError(f"units: expected a dict {{parameter: unit}}, got {value!r}")
    return {str(k): unit_str(parse_unit(v, f"units[{k!r}]")) for k, v in value.items()}


def bounds_arg(value: Any) -> dict[str, list[float | None]] | None:
    """Bounds: None or a mapping of name to ``[lower, upper]`` (None for unbounded)."""
    if value is None:
        return None
    if not isinstance(value, dict):
        raise ShapeError(f"bounds: expected a dict {{parameter: [lower, upper]}}, got {value!r}")
    out = {}
    for key, pair in value.items():
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise ShapeError(f"bounds[{key!r}]: expected [lower, upper], got {pair!r}")
        for b in pair:
            if b is not None and (isinstance(b, bool) or not isinstance(b, (int, float, np.integer, np.floating))):
                raise ShapeError(f"bounds[{key!r}]: expected numbers or None, got {pair!r}")
        lo, hi = (None if b is None else float(b) for b in pair)
        if (lo is not None and math.isnan(lo)) or (hi is not None and math.isnan(hi)):
            raise ShapeError(f"bounds[{key!r}]: NaN bound")
        if lo is not None and hi is not None and not lo < hi:
            raise ShapeError(f"bounds[{key!r}]: lower {lo} must be below upper {hi}")
        out[str(key)] = [lo, hi]
    return out


def _method_arg(value: Any) -> str:
    if value not in _METHODS:
        raise ShapeError(f"method: expected one of {_METHODS}, got {value!r}")
    return value


def _tol_arg(argument: str):
    def check(value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < 1:
            raise ShapeError(f"{argument}: expected a tolerance in (0, 1), got {value!r}")
        return float(value)

    return check


def check_p0(expr: _expression.Expression, p0: dict[str, float], bounds: dict | None,
             fixed: dict[str, float] | None = None) -> tuple[Any, ...]:
    """Free names, start vector and bound vectors (order of ``expr.params`` without ``fixed``)."""
    fixed = fixed or {}
    both = sorted(set(p0) & set(fixed))
    if both:
        raise ShapeError(f"p0, fixed: parameter(s) {both} are given as both free and fixed")
    missing = [p for p in expr.params if p not in p0 and p not in fixed]
    extra = sorted((set(p0) | set(fixed)) - set(expr.params))
    if missing or extra:
        raise ShapeError(f"p0: the model {expr.text!r} has parameters {list(expr.params)}; "
                         f"missing {missing}, unknown {extra} (give each in p0 or in fixed)")
    free = tuple(p for p in expr.params if p not in fixed)
    if not free:
        raise ShapeError("p0: no free parameter to fit")
    bounds = bounds or {}
    unknown = sorted(set(bounds) - set(free))
    if unknown:
        raise ShapeError(f"bounds: no free parameter {unknown} in the model; free parameters: {list(free)}")
    lo = np.array([-np.inf if bounds.get(p, [None])[0] is None else bounds[p][0] for p in free])
    hi = np.array([np.inf if bounds.get(p, [None, None])[1] is None else bounds[p][1] for p in free])
    x0 = np.array([p0[p] for p in free])
    outside = [p for p, v, a, b in zip(free, x0, lo, hi) if not a < v < b]
    if outside:
        raise ShapeError(f"p0: start values of {outside} lie outside (or on) their bounds")
    return free, x0, lo, hi


def data_arrays(data: Any, argument: str = "data", *, allow_complex: bool = False) -> tuple[np.ndarray, ...]:
    """``(x, y, dy or None, x unit, variable)`` of a series, validated."""
    if not isinstance(data, Series):
        raise TypeError(f"{argument}: expected a TimeSeries, FrequencySeries or XYData, got {type(data).__name__}")
    x, xu, var = _estimate.axis_of(data, argument)
    if data.y.dtype.kind == "c" and not allow_complex:
        raise ShapeError(f"{argument}: series {data.name!r} is complex; fit a transfer function with fdfit")
    if not np.all(np.isfinite(data.y)):
        raise ShapeError(f"{argument}: series {data.name!r} contains NaN or inf")
    if data.dy is not None and np.any(data.dy <= 0):
        raise ShapeError(f"{argument}: series {data.name!r} has uncertainties dy <= 0; weights 1/dy² need dy > 0")
    return x, data.y, data.dy, xu, var


def fit_unit_factor(data: Any, unit: str, argument: str, what: str = "values") -> float:
    """Factor converting the ``what`` of series ``data`` (in ``data.units``, or its x units for
    ``what="x"``) to the unit ``unit`` a fit was made in; a unit that does not convert is refused."""
    have = data.xunits if what == "x" else data.units
    want = parse_unit(unit)
    if have == want:
        return 1.0
    try:
        return conversion_factor(have, want)
    except UnitError:
        raise UnitError(f"{argument}: the {what} of {data.name!r} are in [{unit_str(have) or '1'}], the fit was made "
                        f"in [{unit_str(want) or '1'}]") from None


def check_fit_chi2(chi2: Any, estimate: ParameterEstimate, size: float, argument: str, loglike: Any,
                   rtol: float = 1e-8) -> None:
    """Refuse data that are not the ones the fit was made from: their χ² at the estimate's
    values (``chi2()``, in the fit's weights) must be the fit's. For an :func:`mcmc` posterior
    (whose ``chi2`` is ``-2 ln L`` at its best sample) ``-2 loglike`` at that sample is checked
    instead (nothing, when the posterior has no ``chi2``). ``size``: the squared norm of the
    weighted data, the scale of the rounding error of a recomputed χ²."""
    if estimate.chi2 is None:
        if "sampler" in estimate.model:
            return
        raise ShapeError(f"{argument}: the estimate {estimate.name!r} has no chi2 to check the data against")
    posterior = "sampler" in estimate.model
    if posterior:
        got = -2.0 * float(np.asarray(loglike(np.asarray([estimate.model["best_sample"]], dtype=float)))[0])
    else:
        got = float(chi2())
    if not abs(got - estimate.chi2) <= rtol * estimate.chi2 + 1e-12 * size:
        where = "the posterior's best sample" if posterior else "the fit's values"
        raise ShapeError(f"{argument}: chi2 at {where} is {got:.10g} with these data, the estimate has "
                         f"{estimate.chi2:.10g}; these are not the data the fit was made from")


def _nfev_arg(value: Any) -> int | None:
    """Normaliser of ``max_nfev``: None or an int >= 1 (not a bool)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ShapeError(f"max_nfev: expected an int >= 1 (number of model evaluations) or None, got {value!r}")
    return int(value)


def solve(resid: Any, jac: Any, x0: np.ndarray, lo: np.ndarray, hi: np.ndarray, method: str, ftol: float,
          xtol: float, max_nfev: int | None) -> Any:
    """Run :func:`scipy.optimize.least_squares` and refuse a failed run with its message."""
    from scipy.optimize import least_squares

    if method == "lm" and (np.any(np.isfinite(lo)) or np.any(np.isfinite(hi))):
        raise ShapeError("method: 'lm' cannot take bounds; use method='trf'")
    r0 = resid(x0)
    if not np.all(np.isfinite(r0)):
        raise ShapeError("p0: the model is not finite at the start values (NaN or inf residuals)")
    res = least_squares(resid, x0, jac=jac, bounds=(lo, hi), method=method, ftol=ftol, xtol=xtol, gtol=ftol,
                        x_scale="jac", max_nfev=max_nfev)
    if res.status <= 0:
        raise ShapeError(f"the fit did not converge: {res.message} (after {res.nfev} evaluations)")
    return res


@operation("analysis.xfit", 1, public_path="lp.analysis.estimators.xfit",
           normalize={"p0": p0_arg, "units": units_map_arg, "bounds": bounds_arg, "method": _method_arg,
                      "fixed": fixed_arg, "ftol": _tol_arg("ftol"), "xtol": _tol_arg("xtol"), "max_nfev": _nfev_arg,
                      "name": name_arg})
def xfit(data: Series, model: str, p0: dict[str, float], units: dict[str, str] | None = None,
         bounds: dict[str, list[float | None]] | None = None, fixed: dict[str, float] | None = None,
         method: str = "trf", ftol: float = 1e-10,
         xtol: float = 1e-10, max_nfev: int | None = None, name: str = "") -> ParameterEstimate:
    """Nonlinear least-squares fit of ``model`` to ``data`` (LTPDA ``ao/xfit``).

    Parameters
    ----------
    data : TimeSeries, FrequencySeries or XYData
        Real, finite data in [y]; weighted by ``1/dy²`` if it has ``dy``.
    model : str
        Expression over parameters and the axis variable (``t`` [s], ``f`` [Hz] or ``x``
        [xunits]; ``x`` is always accepted), e.g. ``"A*exp(-t/tau) + c"``. See
        :mod:`ltpda_py.analysis._expression` for the language.
    p0 : dict
        Start value of every parameter.
    units : dict, optional
        Unit of each parameter (default dimensionless); the model must come out in [y].
    bounds : dict, optional
        ``{name: [lower, upper]}`` (None for no bound); needs ``method="trf"``.
    fixed : dict, optional
        Parameters held at given values (in their ``units``), not fitted.
    method : {"trf", "lm"}
        Trust-region reflective or Levenberg-Marquardt (:func:`scipy.optimize.least_squares`).
    ftol, xtol : float
        Convergence tolerances.
    max_nfev : int, optional
        Evaluation budget (scipy's default when None).
    name : str
        Result name (default ``xfit(<data name>)``).

    Returns
    -------
    ParameterEstimate
        Best-fit values, covariance (module docstring), χ², dof = n - k; ``model`` holds the
        expression, axis and units (:func:`~ltpda_py.analysis._estimate.evaluate` rebuilds the
        curve), the correlation matrix, ``nfev``, the condition number and the names of
        parameters that ended on a bound (``at_bound``: their uncertainty is not meaningful).

    Raises
    ------
    ShapeError
        Bad expression or start values, non-finite data, ``dy <= 0``, fewer data than
        parameters, a fit that does not converge, or a degenerate one.
    UnitError
        A model whose unit is not the data's.
    """
    x, y, dy, xu, var = data_arrays(data)
    expr = _expression.parse(model, var)
    pu = _expression.check_units(expr, units or {}, xu, data.units)
    free, x0, lo, hi = check_p0(expr, p0, bounds, fixed)
    n, k = y.size, len(free)
    if n < k or (dy is None and n == k):
        noise = "" if dy is not None else " and a noise level"
        raise ShapeError(f"data: {n} points cannot determine {k} parameters{noise}")
    w = np.ones(n) if dy is None else 1.0 / dy
    f = expr.bind(free, fixed or {})

    def resid(p: np.ndarray) -> np.ndarray:
        return (y - f(p, x)) * w

    def jac(p: np.ndarray) -> np.ndarray:
        return -(f(p, x, True)[1] * w).T

    res = solve(resid, jac, x0, lo, hi, method, ftol, xtol, max_nfev)
    r = resid(res.x)
    chi2 = float(r @ r)
    dof = n - k
    scale = 1.0 if dy is not None else chi2 / dof
    cov, diag = _estimate.covariance(jac(res.x), free, scale=scale)
    at_bound = [p for p, active in zip(free, res.active_mask) if active != 0]
    extra = {"weighted": dy is not None, "nfev": int(res.nfev), "condition": diag["condition"],
             "at_bound": at_bound, "noise_scale": math.sqrt(scale), "fixed": dict(fixed or {})}
    meta = _estimate.expr_model(expr, var, xu, data.units, "xfit", **extra)
    return _estimate.finish(res.x, cov, free, [pu[p] for p in free], chi2=chi2, dof=dof, model=meta,
                            name=name or f"xfit({data.name})")


def _likelihood(estimate: ParameterEstimate, data: list[Any]) -> Any:
    """Vectorised log L(P) = -χ²/2 of an xfit for parameter rows P (unweighted data: σ = the
    fit's noise scale). The data are converted to the fit's units (axis and values) and must
    reproduce the fit's χ² at its values."""
    model = estimate.model
    if len(data) != 1:
        raise ShapeError(f"data: an xfit likelihood needs the one fitted series, got {len(data)} objects")
    series = data[0]
    x, y, dy, _, _ = data_arrays(series)
    n = estimate.dof + len(estimate.names) if estimate.dof is not None else y.size
    if y.size != n:
        raise ShapeError(f"data: {series.name!r} has {y.size} points, the fit was made to {n}")
    if dy is None and model.get("weighted"):
        raise ShapeError("data: the fit was weighted by dy, but this series has no dy")
    if dy is not None and not model.get("weighted"):
        raise ShapeError("data: the fit was unweighted (its data had no dy), but this series has dy")
    factor = fit_unit_factor(series, model["yunits"], "data")
    y = y * factor
    if hasattr(series, "xunits"):
        x = x * fit_unit_factor(series, model["xunits"], "data", "x")
    f = _estimate.bound_model(estimate)
    w = 1.0 / (dy * factor if dy is not None else np.full(y.size, model["noise_scale"]))
    w_fit = w if dy is not None else np.ones(y.size)  # the fit's own weights (its χ²)

    def loglike(p: np.ndarray) -> np.ndarray:
        r = (y - f(p, x)) * w
        return -0.5 * np.sum(r * r, axis=-1)

    def chi2() -> float:
        r = (y - f(np.asarray(estimate.values, dtype=float), x)) * w_fit
        return float(r @ r)

    check_fit_chi2(chi2, estimate, float(np.sum((y * w_fit) ** 2)), "data", loglike)
    return loglike


_estimate.LIKELIHOODS["xfit"] = _likelihood
