r"""MCMC likelihoods of the EH1-loop estimates: :func:`~ltpda_py.analysis.tdfit` and
:func:`~ltpda_py.analysis.force_coefficients` (registered in
:data:`ltpda_py.analysis._estimate.LIKELIHOODS`, used by :func:`~ltpda_py.analysis.mcmc.mcmc`).

* **tdfit** (``mcmc(est, [data, inputs])``): :math:`\ln L(\theta) = -\chi^2(\theta)/2` with
  :math:`\chi^2` the whitened residual objective that tdfit minimised, the model *rebuilt from its
  family* at every :math:`\theta` (configuration, fixed parameters, noise model, taper and offsets
  all read from the estimate's ``model``). A scaled covariance (unit weights, or
  ``scale_covariance=True`` with a noise model or ``dy``) scales the likelihood alike, by
  :math:`\hat\sigma^2 = \chi^2_{min}/\nu`, so the posterior's width is the quoted one (a
  version-1 estimate: for unit weights only, as it was recorded). Parameter
  vectors outside the family's declared bounds have :math:`\ln L = -\infty`. What is computed
  once: the inputs and data matrices, the whitening factors (window, weights; one real FFT per
  channel per call) and the whitened data; per call: the family build, its eigendecomposition and
  the exact ZOH response of the real modes by one compiled recursion (:func:`modal_response`)
  that fuses the modal drive, the first-order recursions and the output sum (no intermediate
  ``modes × samples`` arrays). Measured for the EH1 thermal fit (24 modes, 4 sensors, 20000
  samples): see ``docs/analysis.md``. The builder checks that the likelihood at the estimate
  reproduces its χ² (1e-8 relative): data that do not match the fit are refused.
* **force_coefficients** (``mcmc(effects, [acceleration, heaters, thermal, forces])``): the
  problem is linear and Gaussian, so the log-likelihood is exactly a quadratic form,
  :math:`-\tfrac12[\chi^2_{min} + (p-\hat p)^T C^{-1} (p-\hat p)]`. :math:`\hat p` and
  :math:`\chi^2_{min}` are recomputed from the data (whitened regressors re-simulated at the
  thermal estimate; they must reproduce the estimate's values), and :math:`C` is the estimate's
  covariance: :math:`(X_w^T X_w)^{-1}` from the data, plus the propagated thermal covariance when
  the estimate includes it (the linearised marginalisation of the thermal parameters). No
  simulation per sample. The posterior is then exactly :math:`N(\hat p, C)`, the oracle of the
  tests.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..core.errors import ShapeError
from ..core.estimate import ParameterEstimate
from . import _estimate
from .tdfit import Simulator, _Problem, _series_map, fitted_family

try:  # numba is a core dependency; the numpy/scipy path below is kept for robustness
    import numba
except ImportError:  # pragma: no cover
    numba = None

__all__ = ["modal_response", "tdfit_likelihood", "force_likelihood"]


def _modal_kernel(pole: np.ndarray, bm: np.ndarray, cv: np.ndarray, ut: np.ndarray, out: np.ndarray) -> None:
    """``out[k, r] = Σ_i cv[r, i] z_i[k]`` with ``z_i[k+1] = pole_i z_i[k] + Σ_j bm[i, j] ut[k, j]``, z = 0 at k = 0."""
    m, nu = bm.shape
    nr = cv.shape[0]
    n = ut.shape[0]
    z = np.zeros(m)
    for k in range(n):
        for r in range(nr):
            acc = 0.0
            for i in range(m):
                acc += cv[r, i] * z[i]
            out[k, r] = acc
        uk = ut[k]
        for i in range(m):
            d = 0.0
            for j in range(nu):
                d += bm[i, j] * uk[j]
            z[i] = pole[i] * z[i] + d


if numba is not None:  # fastmath: the sums over modes may be reassociated (rounding-level differences)
    _modal_kernel = numba.njit(cache=True, nogil=True, fastmath=True)(_modal_kernel)


def modal_response(sim: Simulator, U: np.ndarray, rows: list[int], ut: np.ndarray | None = None) -> np.ndarray:
    """Outputs ``rows`` (array ``(len(rows), n)``) of ``sim``'s model for inputs ``U``: the same
    exact ZOH response as ``sim(U, rows)`` to rounding, by the compiled fused recursion when the
    model has real modes, otherwise by ``sim`` itself. ``ut``: ``U.T`` as a C-contiguous array,
    if the caller keeps one."""
    if numba is None or not sim.modal or np.iscomplexobj(sim.pole) or sim.C.shape[1] == 0:
        return sim(U, rows)
    ut = np.ascontiguousarray(U.T, dtype=float) if ut is None else ut
    out = np.empty((U.shape[1], len(rows)))
    _modal_kernel(np.ascontiguousarray(sim.pole, dtype=float), np.ascontiguousarray(sim.bm, dtype=float),
                  np.ascontiguousarray(sim.cv[rows], dtype=float), ut, out)
    out = out.T
    d = sim.D[rows]
    if np.any(d):
        out = out + d @ U
    return out


# ------------------------------------------------------------------------------ tdfit
def _tdfit_problem(estimate: ParameterEstimate, data: list[Any]) -> _Problem:
    info = estimate.model
    if len(data) != 2:
        raise ShapeError(f"data: a tdfit likelihood needs [data, inputs] (the outputs and inputs it was fitted to), "
                         f"got {len(data)} objects")
    fam, config, values = fitted_family(estimate)
    model = fam.build(values, **config)
    data_map = _series_map(data[0], "data[0]")
    if sorted(data_map) != sorted(info["outputs"]):
        raise ShapeError(f"data[0]: the fit was made to outputs {info['outputs']}, got {sorted(data_map)}")
    data_map = {o: data_map[o] for o in info["outputs"]}
    noise = info["noise"] if info.get("whitened") else None
    return _Problem(model, data_map, data[1], list(estimate.names), noise, info.get("taper", 0.1),
                    bool(info.get("offsets_marginalised", True)) if noise is not None else True,
                    source=(fam, config, values))


def tdfit_likelihood(estimate: ParameterEstimate, data: list[Any]) -> Any:
    """Vectorised ``ln L(P)`` (parameter rows ``P``) of a :func:`tdfit` estimate (module notes)."""
    prob = _tdfit_problem(estimate, data)
    info = estimate.model
    # the likelihood's scale is the quoted covariance's: a scaled covariance (χ²/ν) widens the
    # likelihood alike. A version-1 estimate (no "weights" entry) scaled it only for unit
    # weights, so a noise-model fit with scale_covariance=True had a posterior narrower than its
    # covariance; kept for those, so that their stored mcmc runs replay
    scaled = info.get("covariance_scaled") and ("weights" in info or not info.get("whitened"))
    scale = estimate.chi2 / estimate.dof if scaled else 1.0
    white_data = prob.batch(prob.D).ravel() if prob.batch is not None else np.concatenate(
        [w(d) for w, d in zip(prob.whiteners, prob.D)])
    fam = prob.family
    ut = np.ascontiguousarray(prob.U.T, dtype=float)

    def chi2(theta: np.ndarray) -> float:
        try:
            model = fam.build(fam.values(prob.values(theta)), **prob.config)
        except ShapeError:  # outside the family's declared bounds
            return math.inf
        y = modal_response(Simulator(model, prob.dt), prob.U, prob.rows, ut)
        wy = prob.batch(y).ravel() if prob.batch is not None else np.concatenate(
            [w(yi) for w, yi in zip(prob.whiteners, y)])
        r = wy - white_data
        return float(np.einsum("i,i->", r, r))  # not BLAS: a threaded ddot is slow on a loaded machine

    def loglike(P: np.ndarray) -> np.ndarray:
        P = np.atleast_2d(np.asarray(P, dtype=float))
        return np.array([-0.5 * chi2(p) / scale for p in P])

    at_fit = chi2(np.asarray(estimate.values, dtype=float))
    if not abs(at_fit - estimate.chi2) <= 1e-8 * max(estimate.chi2, 1.0):
        raise ShapeError(f"data: the likelihood at the fit's values gives chi2 = {at_fit:.10g}, the fit had "
                         f"{estimate.chi2:.10g}; these are not the data (or inputs) the fit was made from")
    loglike.chi2 = chi2  # type: ignore[attr-defined]
    return loglike


# ------------------------------------------------------------------------------ force coefficients
def force_likelihood(estimate: ParameterEstimate, data: list[Any]) -> Any:
    """Vectorised ``ln L(P)`` of a :func:`force_coefficients` ``effects`` estimate: a quadratic form."""
    from .forces import _Design

    info = estimate.model
    if len(data) != 4:
        raise ShapeError("data: a force-coefficient likelihood needs [acceleration, heaters, thermal, forces] "
                         f"(the arguments of force_coefficients), got {len(data)} objects")
    acceleration, heaters, thermal, forces = data
    des = _Design(acceleration, heaters, thermal, forces, info["axis"], info["tm_mass"], info["noise"],
                  info.get("taper", 0.1), bool(info.get("static_force_marginalised", False)))
    p, _, chi2, *_ = des.solve(des.theta)
    best = np.asarray(estimate.values, dtype=float)
    sig = np.sqrt(np.diag(np.asarray(estimate.cov, dtype=float)))
    if list(des.pnames) != list(estimate.names) or not np.all(np.abs(p - best) <= 1e-8 * sig):
        raise ShapeError("data: the force fit recomputed from these data does not reproduce the estimate; "
                         "pass the acceleration, heaters, thermal model and force family it was made from")
    scale = chi2 / estimate.dof if info.get("covariance_scaled") else 1.0
    cov = np.asarray(estimate.cov, dtype=float) / scale  # curvature of chi2 in the data's own weights
    try:
        chol = np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        raise ShapeError("fit: the estimate's covariance is not positive definite; no Gaussian likelihood") from None

    def loglike(P: np.ndarray) -> np.ndarray:
        P = np.atleast_2d(np.asarray(P, dtype=float))
        q = np.linalg.solve(chol, (P - best).T)
        return -0.5 * (chi2 + np.sum(q * q, axis=0)) / scale

    return loglike


_estimate.LIKELIHOODS["tdfit"] = tdfit_likelihood
_estimate.LIKELIHOODS["force_coefficients"] = force_likelihood
