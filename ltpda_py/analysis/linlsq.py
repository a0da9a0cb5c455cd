"""Linear least squares by singular value decomposition (LTPDA ``ao/linlsqsvd``).

For data :math:`y` with standard uncertainties :math:`\\sigma_i` and regressors
:math:`A` (:math:`n \\times k`), the whitened, column-equilibrated design matrix
:math:`B = W^{1/2} A D^{-1}` (:math:`D = \\mathrm{diag}\\,\\|W^{1/2}A_j\\|`) is decomposed as
:math:`B = U \\Sigma V^T`. Singular values below ``rcond`` times the largest are dropped
(rank :math:`r`), and

.. math::

    \\hat p = D^{-1} V_r \\Sigma_r^{-1} U_r^T W^{1/2} y, \\qquad
    C = D^{-1} V_r \\Sigma_r^{-2} V_r^T D^{-1}, \\qquad \\nu = n - r.

With full rank this is the same estimate as :func:`ltpda_py.dsp.fit.lscov` (QR; the tests
compare the two) and the covariance is exact for Gaussian noise. Where :func:`lscov` refuses
a rank-deficient design, :func:`linlsqsvd` returns the minimum-norm solution (in the
equilibrated parameters) and reports, instead of hiding, the directions the data cannot
determine: ``model["null_space"]`` lists the degenerate directions :math:`n = D^{-1} v`
(:math:`A n = 0`: any multiple of :math:`n` can be added to :math:`\\hat p` without changing the
fit). The covariance is then singular and *conditional* on the minimum-norm convention, which
fixes the combination :math:`(D^2 n)^T p = 0` (zero variance, not measured). The rank, the
singular values and the condition number are kept in ``model``. Truncating a small but
non-zero singular value (a larger ``rcond``) trades variance for a bias along the dropped
direction, as in any truncated SVD.

The estimate's ``model`` has ``kind == "lscov"``, so :meth:`ParameterEstimate.eval` with the
regressors rebuilds the fitted curve (:func:`ltpda_py.dsp.fit.evaluate`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..core.errors import ShapeError
from ..core.estimate import ParameterEstimate
from ..core.normalize import name_arg
from ..core.registry import operation
from ..core.series import Series
from ..core.units import unit_div, unit_str
from ..dsp.fit import _names_arg, _same_axis
from . import _estimate
from .xfit import check_fit_chi2, data_arrays, fit_unit_factor

__all__ = ["linlsqsvd", "svd_solve"]


def _rcond_arg(value: Any) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < 1:
        raise ShapeError(f"rcond: expected a relative singular-value threshold in (0, 1) or None, got {value!r}")
    return float(value)


def svd_solve(a: np.ndarray, y: np.ndarray, dy: np.ndarray | None, rcond: float | None) -> dict[str, Any]:
    """Weighted least squares by a truncated SVD on plain arrays (see the module docstring).

    Returns
    -------
    dict
        ``values, cov, chi2, dof, rank, singular_values, condition, null_space`` (null vectors
        as columns, in the original parameter scaling, each scaled to a largest absolute entry of 1).
    """
    n, k = a.shape
    w = np.ones(n) if dy is None else 1.0 / dy
    aw = a * w[:, None]
    yw = y * w
    scale = np.linalg.norm(aw, axis=0)
    if np.any(scale == 0):
        raise ShapeError(f"regressors: column(s) {list(np.flatnonzero(scale == 0))} are all zeros")
    u, s, vt = np.linalg.svd(aw / scale, full_matrices=False)
    tol = (max(n, k) * np.finfo(float).eps if rcond is None else rcond) * s[0]
    r = int(np.count_nonzero(s > tol))
    if dy is None and n <= r:
        raise ShapeError(f"y: {n} points cannot determine {r} parameters and a noise level")
    ur, sr, vr = u[:, :r], s[:r], vt[:r].T
    q = vr @ ((ur.T @ yw) / sr)
    values = q / scale
    resid = yw - aw @ values
    chi2 = float(resid @ resid)
    dof = n - r
    cov = (vr / sr**2) @ vr.T / np.outer(scale, scale)
    if dy is None:
        cov = cov * (chi2 / dof)
    null = vt[r:].T / scale[:, None]
    if null.size:
        null = null / np.max(np.abs(null), axis=0)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else math.inf
    return {"values": values, "cov": cov, "chi2": chi2, "dof": dof, "rank": r, "singular_values": s,
            "condition": cond, "null_space": null}


@operation("analysis.linlsqsvd", 1, public_path="lp.analysis.estimators.linlsqsvd",
           normalize={"names": _names_arg, "rcond": _rcond_arg, "name": name_arg})
def linlsqsvd(y: Series, regressors: list[Series], constant: bool = False, names: list[str] | None = None,
              rcond: float | None = None, name: str = "") -> ParameterEstimate:
    """Linear least squares ``y ≈ Σ_i p_i r_i (+ const)`` by SVD, for ill-conditioned or
    rank-deficient designs (LTPDA ``ao/linlsqsvd``).

    Parameters
    ----------
    y : TimeSeries, FrequencySeries or XYData
        Real, finite data; weighted by ``1/dy²`` if it has ``dy`` (else the covariance is
        scaled by χ²/ν).
    regressors : list of series
        Same kind and axis as ``y``; real and finite.
    constant : bool
        Add a constant term ``const`` in [y].
    names : list of str, optional
        Parameter names (default the regressors' names, then ``const``).
    rcond : float, optional
        Singular values below ``rcond * s_max`` are dropped (default ``max(n, k) ε``).
    name : str
        Result name (default ``linlsqsvd(<y name>)``).

    Returns
    -------
    ParameterEstimate
        ``p_i`` in [y]/[r_i], covariance, χ², dof = n - rank; ``model`` (kind ``"lscov"``)
        adds ``rank``, ``singular_values``, ``condition``, ``null_space`` and a readable
        ``degenerate`` list of the combinations the data cannot determine.
    """
    _, yv, dy, _, _ = data_arrays(y, "y")
    if not isinstance(regressors, (list, tuple)) or not regressors:
        raise ShapeError("regressors: expected a non-empty list of series")
    cols = []
    for i, r in enumerate(regressors):
        _same_axis(y, r, f"regressors[{i}]")
        if r.y.dtype.kind == "c" or not np.all(np.isfinite(r.y)):
            raise ShapeError(f"regressors[{i}]: {r.name!r} must be real and finite")
        cols.append(r.y)
    if constant:
        cols.append(np.ones(len(y)))
    a = np.column_stack(cols)
    k = a.shape[1]
    if names is None:
        raw = [r.name for r in regressors] + (["const"] if constant else [])
        names = [nm if nm and raw.count(nm) == 1 else f"p{i}" for i, nm in enumerate(raw)]
    if len(names) != k or len(set(names)) != k:
        raise ShapeError(f"names: expected {k} unique names (one per regressor{' and const' if constant else ''}), "
                         f"got {names}")
    sol = svd_solve(a, yv, dy, rcond)
    units = [unit_div(y.units, r.units) for r in regressors] + ([y.units] if constant else [])
    null = sol["null_space"]
    degenerate = [" + ".join(f"{c:.3g}*{nm}" for c, nm in zip(col, names) if abs(c) > 1e-3) for col in null.T]
    model = {"kind": "lscov", "method": "svd", "n_regressors": len(regressors), "constant": bool(constant),
             "regressor_units": [unit_str(r.units) for r in regressors], "yunits": unit_str(y.units),
             "weighted": dy is not None, "rank": sol["rank"], "rcond": rcond,
             "singular_values": [float(v) for v in sol["singular_values"]],
             "condition": sol["condition"] if math.isfinite(sol["condition"]) else None,
             "null_space": [[float(v) for v in col] for col in null.T], "degenerate": degenerate,
             "noise_scale": math.sqrt(sol["chi2"] / sol["dof"]) if dy is None else 1.0}
    return _estimate.finish(sol["values"], sol["cov"], names, units, chi2=sol["chi2"], dof=sol["dof"], model=model,
                            name=name or f"linlsqsvd({y.name})")


def _likelihood(estimate: ParameterEstimate, data: list[Any]) -> Any:
    """Vectorised log L(P) = -χ²/2 (parameter rows P) of a linear fit (also of
    :func:`ltpda_py.dsp.fit.lscov`); ``data`` is ``[y, *regressors]``; unweighted fits use
    σ² = χ²/ν of the fit. ``y`` and the regressors are converted to the fit's units, must be
    on one axis and must reproduce the fit's χ² at its values."""
    model = estimate.model
    n_reg = int(model["n_regressors"])
    if len(data) != n_reg + 1:
        raise ShapeError(f"data: a linear-fit likelihood needs [y, {n_reg} regressors], got {len(data)} objects")
    y = data[0]
    _, yv, dy, _, _ = data_arrays(y, "data[0]")
    k = len(estimate.names)
    n = estimate.dof + int(model.get("rank", k)) if estimate.dof is not None else yv.size
    if yv.size != n:
        raise ShapeError(f"data[0]: {y.name!r} has {yv.size} points, the fit was made to {n}")
    if dy is None and model.get("weighted"):
        raise ShapeError("data[0]: the fit was weighted by dy, but this series has no dy")
    if dy is not None and not model.get("weighted"):
        raise ShapeError("data[0]: the fit was unweighted (its y had no dy), but this series has dy")
    factor = fit_unit_factor(y, model["yunits"], "data[0]")
    yv = yv * factor
    dy = None if dy is None else dy * factor
    cols = []
    for i, (r, ru) in enumerate(zip(data[1:], model["regressor_units"]), start=1):
        if not isinstance(r, Series):
            raise TypeError(f"data[{i}]: expected a series (a regressor of the fit), got {type(r).__name__}")
        _same_axis(y, r, f"data[{i}]")
        if r.y.dtype.kind == "c" or not np.all(np.isfinite(r.y)):
            raise ShapeError(f"data[{i}]: {r.name!r} must be real and finite")
        cols.append(np.asarray(r.y, dtype=float) * fit_unit_factor(r, ru, f"data[{i}]"))
    if model.get("constant"):
        cols.append(np.ones(yv.size))
    a = np.column_stack(cols)
    w_fit = np.ones(yv.size) if dy is None else 1.0 / dy
    if dy is None:  # the fit's noise level (a posterior keeps the fit's in noise_scale)
        sigma = float(model["noise_scale"]) if "noise_scale" in model else math.sqrt(estimate.chi2 / estimate.dof)
    else:
        sigma = 1.0
    w = w_fit / sigma

    def loglike(p: np.ndarray) -> np.ndarray:
        r = (yv - p @ a.T) * w
        return -0.5 * np.sum(r * r, axis=-1)

    def chi2() -> float:
        r = (yv - a @ np.asarray(estimate.values, dtype=float)) * w_fit
        return float(r @ r)

    check_fit_chi2(chi2, estimate, float(np.sum((yv * w_fit) ** 2)), "data", loglike)
    return loglike


_estimate.LIKELIHOODS["lscov"] = _likelihood
