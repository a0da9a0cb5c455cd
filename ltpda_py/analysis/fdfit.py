"""Frequency-domain fit of a model PSD or transfer function, weighted by the estimator's
standard error (LTPDA: ``ao/xfit`` on a spectrum with its ``dy``, the frequency-domain fits of
``ssm``/``mcmc``).

**Spectra (real data).** A Welch or LPSD estimate :math:`\\hat S_i` of a Gaussian process
with PSD :math:`S_i` is distributed as :math:`S_i\\,\\chi^2_{2K_i}/(2K_i)`: its standard error
is proportional to the *true* PSD, :math:`\\sigma_i = r_i S_i` with relative error
:math:`r_i = 1/\\sqrt{K_i}`. The relative error is taken from the spectrum's ``dy``
(:math:`r_i = dy_i/\\hat S_i`) or, when it has none, from its ``navs`` metadata
(:math:`r_i = 1/\\sqrt{navs_i}`; exact for non-overlapping segments; overlapping Welch
segments and windowed neighbouring bins are correlated, which ``variance_factor`` accounts
for, see :func:`window_variance_factor`). Bins at 0 Hz and at the Nyquist frequency (one real
DFT coefficient: :math:`\\chi^2_{K}`, not :math:`\\chi^2_{2K}`) are not used.

``weights="model"`` (default) uses :math:`\\sigma_i = r_i S(f_i;\\hat p)` and iterates the
weighted least squares to a fixed point; its stationarity condition
:math:`\\sum_i K_i\\,\\partial_a S_i (S_i - \\hat S_i)/S_i^2 = 0` is that of the Whittle (Gamma)
likelihood, so the estimate is its maximum and is unbiased for large :math:`K`.
``weights="data"`` uses :math:`\\sigma_i = r_i \\hat S_i` (the plain weighted fit of a spectrum
with its ``dy``, as in LTPDA); it is biased low by about :math:`2/K` relative (a level fitted
to Gamma-distributed bins with weights :math:`1/\\hat S^2` is :math:`S(K-2)/K`), because the
weights are correlated with the data. The covariance is
:math:`(J_w^T J_w)^{-1}\\times` ``variance_factor`` — the Fisher information of the Whittle
likelihood at the estimate; it is not rescaled by :math:`\\chi^2/\\nu`.

The model must be the *expected estimate*, i.e. the PSD seen through the estimator's window:
the expected Welch estimate weights the lag-k autocovariance by the window's correlation
:math:`\\rho_k = \\sum_n w_n w_{n+k}/\\sum_n w_n^2` (for a rectangular window
:math:`1 - |k|/N`). The difference from the PSD is of relative order :math:`1/N` for smooth
spectra; it does not average away with more segments, so in long records it shows up in the
pulls (``tests/analysis/test_fdfit.py`` puts it into the model).

**Transfer functions (complex data).** The residuals :math:`(\\hat H_i - H(f_i;p))` are split
into real and imaginary parts, each with standard uncertainty :math:`dy_i/\\sqrt 2` (``dy``
is the standard uncertainty of the complex estimate, required).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..core.errors import ShapeError
from ..core.estimate import ParameterEstimate
from ..core.normalize import name_arg, positive_float
from ..core.registry import operation
from ..core.series import FrequencySeries
from . import _estimate, _expression
from .xfit import (
    _method_arg,
    _nfev_arg,
    _tol_arg,
    bounds_arg,
    check_fit_chi2,
    check_p0,
    data_arrays,
    fit_unit_factor,
    fixed_arg,
    p0_arg,
    solve,
    units_map_arg,
)

__all__ = ["fdfit", "relative_errors", "window_variance_factor"]

_MAX_ITER = 50


def _weights_arg(value: Any) -> str | None:
    if value not in (None, "model", "data"):
        raise ShapeError(f"weights: expected 'model', 'data' or None, got {value!r}")
    return value


def _fopt(argument: str):
    def check(value: Any) -> float | None:
        if value is None:
            return None
        return positive_float(argument)(value)

    return check


def window_variance_factor(window: np.ndarray, overlap: float = 0.0, navs: int | None = None) -> float:
    """Variance inflation of a smooth fit to a Welch spectrum over independent bins and segments.

    The relative error ``1/sqrt(navs)`` of each bin assumes independent bins and segments. For
    a window :math:`w` of length :math:`N`, segments shifted by :math:`D = N - \\mathrm{round}(
    \\text{overlap}\\,N)` samples and :math:`K` = ``navs`` segments, the variance of a
    parameter fitted with a model smooth over a few bins is that of independent bins times

    .. math::

        \\frac{N}{(\\sum_n w_n^2)^2}\\Big[\\sum_n w_n^4 + 2\\sum_{j=1}^{K-1}\\big(1 - \\tfrac{j}{K}\\big)
        \\sum_n w_n^2 w_{n+jD}^2\\Big]

    (the sum over bin offsets of the squared correlation of periodogram bins within and
    across segments). Without overlap it is :math:`N\\sum w^4/(\\sum w^2)^2`: 1 for the
    rectangular window, 35/18 for Hann.

    Parameters
    ----------
    window : ndarray
        The window samples (e.g. :func:`ltpda_py.dsp.windows.get_window`).
    overlap : float
        Segment overlap fraction in [0, 1) (as given to ``psd``).
    navs : int, optional
        Number of averaged segments (needed when ``overlap > 0``; the spectrum's ``navs``).
    """
    w = np.asarray(window, dtype=np.float64)
    if w.ndim != 1 or w.size < 2 or not np.all(np.isfinite(w)) or not np.any(w):
        raise ShapeError("window: expected a 1-D array of finite window samples")
    if isinstance(overlap, bool) or not isinstance(overlap, (int, float)) or not 0.0 <= overlap < 1.0:
        raise ShapeError(f"overlap: expected a fraction in [0, 1), got {overlap!r}")
    n = w.size
    w2 = w**2
    total = float(np.sum(w2**2))
    noverlap = min(int(np.floor(overlap * n + 0.5)), n - 1)
    if noverlap:
        if isinstance(navs, bool) or not isinstance(navs, (int, np.integer)) or navs < 1:
            raise ShapeError(f"navs: overlapping segments need the number of averages, got {navs!r}")
        step = n - noverlap
        for j in range(1, int(navs)):
            if j * step >= n:
                break
            total += 2.0 * (1.0 - j / navs) * float(np.sum(w2[j * step :] * w2[: n - j * step]))
    return float(n * total / np.sum(w2) ** 2)


def relative_errors(spec: FrequencySeries) -> np.ndarray:
    """Relative standard error ``r_i`` of a spectrum estimate: ``dy/y``, else ``1/sqrt(navs)``.

    Raises
    ------
    ShapeError
        A spectrum with neither ``dy`` nor ``navs``, or with a non-positive value where the
        relative error is needed.
    """
    y = np.asarray(spec.y)
    if spec.dy is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.asarray(spec.dy) / y
        return r
    if spec.navs is None:
        raise ShapeError(f"data: spectrum {spec.name!r} has neither dy nor navs; the fit needs the estimator's "
                         "standard error (make it with psd/lpsd, or give dy)")
    navs = np.broadcast_to(np.asarray(spec.navs, dtype=np.float64), y.shape)
    if np.any(navs < 1):
        raise ShapeError(f"data: spectrum {spec.name!r} has navs < 1")
    return 1.0 / np.sqrt(navs)


def _selection(spec: FrequencySeries, fmin: float | None, fmax: float | None, complex_data: bool) -> np.ndarray:
    f = np.asarray(spec.f)
    keep = np.ones(f.size, dtype=bool)
    if not complex_data:
        keep &= f > 0
        if spec.fs is not None:
            keep &= ~np.isclose(f, spec.fs / 2.0, rtol=1e-12, atol=0)
    if fmin is not None:
        keep &= f >= fmin
    if fmax is not None:
        keep &= f <= fmax
    return keep


@operation("analysis.fdfit", 1, public_path="lp.analysis.estimators.fdfit",
           normalize={"p0": p0_arg, "units": units_map_arg, "bounds": bounds_arg, "fixed": fixed_arg,
                      "weights": _weights_arg, "fmin": _fopt("fmin"), "fmax": _fopt("fmax"),
                      "variance_factor": positive_float("variance_factor"), "method": _method_arg,
                      "ftol": _tol_arg("ftol"), "xtol": _tol_arg("xtol"), "max_nfev": _nfev_arg, "name": name_arg})
def fdfit(data: FrequencySeries, model: str, p0: dict[str, float], units: dict[str, str] | None = None,
          bounds: dict[str, list[float | None]] | None = None, fixed: dict[str, float] | None = None,
          weights: str | None = None, fmin: float | None = None, fmax: float | None = None,
          variance_factor: float = 1.0, method: str = "trf", ftol: float = 1e-10, xtol: float = 1e-10,
          max_nfev: int | None = None, name: str = "") -> ParameterEstimate:
    """Fit a model PSD (real data) or transfer function (complex data) in the frequency domain
    (LTPDA: ``ao/xfit`` of a spectrum weighted by its ``dy``; ``ssm`` frequency-domain fits).

    Parameters
    ----------
    data : FrequencySeries
        A PSD estimate (real, > 0; with ``dy`` or ``navs``) or a complex transfer-function
        estimate with ``dy``.
    model : str
        Expression in ``f`` [Hz] and the parameters (see :func:`~ltpda_py.analysis.xfit.xfit`),
        in the data's units, e.g. ``"S0*(1 + (fc/f)**2)"`` or ``"g/(1 + 1j*f/fc)"``.
    p0, units, bounds, fixed
        As :func:`~ltpda_py.analysis.xfit.xfit`.
    weights : {"model", "data"}, optional
        For spectra: standard error from the model (default; Whittle maximum likelihood) or
        from the data (LTPDA-style, biased); see the module docstring. Transfer functions
        always use ``dy`` ("data").
    fmin, fmax : float, optional
        Frequency band in Hz.
    variance_factor : float
        Multiplies the covariance (correlated bins, e.g. :func:`window_variance_factor`).
    method, ftol, xtol, max_nfev
        As :func:`~ltpda_py.analysis.xfit.xfit`.
    name : str
        Result name (default ``fdfit(<data name>)``).

    Returns
    -------
    ParameterEstimate
        Values, covariance, χ² (with the final weights), dof = n - k; ``model`` holds the
        expression, the band, the weighting, the number of iterations and the correlation.
    """
    if not isinstance(data, FrequencySeries):
        raise TypeError(f"data: expected a FrequencySeries (PSD or transfer function), got {type(data).__name__}")
    is_complex = data.y.dtype.kind == "c"
    f_all, y_all, _, xu, var = data_arrays(data, allow_complex=True)
    if is_complex:
        if weights == "model":
            raise ShapeError("weights: a transfer-function fit is weighted by the data's dy; give weights='data'")
        if data.dy is None:
            raise ShapeError(f"data: transfer function {data.name!r} has no dy; give the standard uncertainty "
                             "of the estimate (e.g. from its coherence)")
    mode = "data" if is_complex else (weights or "model")
    keep = _selection(data, fmin, fmax, is_complex)
    f, yv = f_all[keep], y_all[keep]
    if is_complex:
        sig = np.asarray(data.dy)[keep] / math.sqrt(2.0)
        rel = None
    else:
        if np.any(yv <= 0):
            raise ShapeError(f"data: spectrum {data.name!r} has values <= 0 in the band; a PSD fit needs S > 0")
        rel = relative_errors(data)[keep]
        if not np.all(np.isfinite(rel)) or np.any(rel <= 0):
            raise ShapeError(f"data: spectrum {data.name!r} has non-positive or non-finite relative errors dy/y")
        sig = rel * yv
    expr = _expression.parse(model, var)
    pu = _expression.check_units(expr, units or {}, xu, data.units)
    free, x0, lo, hi = check_p0(expr, p0, bounds, fixed)
    n, k = f.size * (2 if is_complex else 1), len(free)
    if n <= k:
        raise ShapeError(f"data: {n} values in the band cannot determine {k} parameters")
    g = expr.bind(free, fixed or {})

    def split(z: np.ndarray) -> np.ndarray:
        return np.concatenate([z.real, z.imag], axis=-1) if is_complex else np.real(z)

    def run(sigma: np.ndarray, start: np.ndarray) -> Any:
        s2 = np.concatenate([sigma, sigma]) if is_complex else sigma

        def resid(p: np.ndarray) -> np.ndarray:
            return split(yv - g(p, f)) / s2

        def jac(p: np.ndarray) -> np.ndarray:
            return -(split(g(p, f, True)[1]) / s2).T

        return solve(resid, jac, start, lo, hi, method, ftol, xtol, max_nfev), resid, jac

    res, resid, jac = run(sig, x0)
    iterations = 1
    if mode == "model":
        for iterations in range(2, _MAX_ITER + 1):  # noqa: B007 - the count is reported
            s_model = np.real(g(res.x, f))
            if np.any(s_model <= 0) or not np.all(np.isfinite(s_model)):
                raise ShapeError("model: the fitted PSD is not positive and finite in the band")
            new, resid, jac = run(rel * s_model, res.x)
            step = np.max(np.abs(new.x - res.x) / np.maximum(np.abs(new.x), 1e-300))
            res = new
            if step < 1e-9:
                break
        else:
            raise ShapeError(f"the model-weighted fit did not settle in {_MAX_ITER} iterations")
    r = resid(res.x)
    chi2 = float(r @ r)
    cov, diag = _estimate.covariance(jac(res.x), free, scale=variance_factor)
    at_bound = [p for p, active in zip(free, res.active_mask) if active != 0]
    extra = {"weights": mode, "fmin": fmin, "fmax": fmax, "variance_factor": variance_factor,
             "iterations": iterations, "nfev": int(res.nfev), "condition": diag["condition"], "at_bound": at_bound,
             "fixed": dict(fixed or {}), "n_used": int(f.size)}
    meta = _estimate.expr_model(expr, var, xu, data.units, "fdfit", **extra)
    return _estimate.finish(res.x, cov, free, [pu[p] for p in free], chi2=chi2, dof=n - k, model=meta,
                            name=name or f"fdfit({data.name})")


def _likelihood(estimate: ParameterEstimate, data: list[Any]) -> Any:
    """Vectorised log-likelihood (parameter rows P) of a frequency-domain fit: Whittle (Gamma)
    for a model-weighted PSD fit, Gaussian with the data's errors otherwise; divided by
    ``variance_factor``. The spectrum is converted to the fit's unit and must reproduce the
    fit's χ² at its values (the data it was made from)."""
    model = estimate.model
    if len(data) != 1 or not isinstance(data[0], FrequencySeries):
        raise ShapeError("data: an fdfit likelihood needs the one fitted FrequencySeries")
    spec = data[0]
    is_complex = spec.y.dtype.kind == "c"
    data_arrays(spec, allow_complex=True)
    keep = _selection(spec, model["fmin"], model["fmax"], is_complex)
    if "n_used" in model and int(keep.sum()) != int(model["n_used"]):
        raise ShapeError(f"data: {spec.name!r} has {int(keep.sum())} frequencies in the fit's band, the fit used "
                         f"{model['n_used']}")
    factor = fit_unit_factor(spec, model["yunits"], "data")
    f, y = np.asarray(spec.f)[keep], np.asarray(spec.y)[keep] * factor
    g = _estimate.bound_model(estimate)
    vf = float(model["variance_factor"])
    best = np.asarray(estimate.values, dtype=float)
    if is_complex:
        if spec.dy is None:
            raise ShapeError(f"data: transfer function {spec.name!r} has no dy; the fit was weighted by it")
        sig = np.asarray(spec.dy)[keep] * factor / math.sqrt(2.0)

        def loglike(p: np.ndarray) -> np.ndarray:
            d = (y - g(p, f)) / sig
            return -0.5 * np.sum(d.real**2 + d.imag**2, axis=-1) / vf

        def chi2() -> float:
            d = (y - g(best, f)) / sig
            return float(np.sum(d.real**2 + d.imag**2))

        check_fit_chi2(chi2, estimate, float(np.sum(np.abs(y / sig) ** 2)), "data", loglike)
        return loglike
    rel = relative_errors(spec)[keep]
    if model["weights"] == "data":
        sig = rel * y

        def loglike(p: np.ndarray) -> np.ndarray:
            d = (y - g(p, f)) / sig
            return -0.5 * np.sum(d * d, axis=-1) / vf

        def chi2() -> float:
            d = (y - np.real(g(best, f))) / sig
            return float(d @ d)

        check_fit_chi2(chi2, estimate, float(np.sum((y / sig) ** 2)), "data", loglike)
        return loglike
    # model weights: the fit's χ² used the weights of the previous iteration (converged to 1e-9)
    s0 = np.real(g(best, f))

    def chi2_model() -> float:
        d = (y - s0) / (rel * s0)
        return float(d @ d)

    check_fit_chi2(chi2_model, estimate, float(np.sum((y / (rel * s0)) ** 2)), "data", None, rtol=1e-6)
    kk = 1.0 / rel**2

    def loglike(p: np.ndarray) -> np.ndarray:
        s = np.real(g(p, f))
        with np.errstate(all="ignore"):
            out = -np.sum(kk * (np.log(s) + y / s), axis=-1) / vf
        bad = np.any(~(s > 0), axis=-1) | ~np.all(np.isfinite(s), axis=-1)
        return np.where(bad, -np.inf, out)

    return loglike


_estimate.LIKELIHOODS["fdfit"] = _likelihood
