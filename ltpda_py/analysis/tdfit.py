r"""Time-domain fit of a state-space model family to measured outputs (LTPDA ``ssm/tdfit``).

Given measured inputs :math:`u(t)` (e.g. heater powers) and measured outputs :math:`d_o(t)`
(e.g. temperature-sensor readouts), :func:`tdfit` finds the parameters :math:`\theta` of a
model family (:mod:`ltpda_py.ssm.family`) that minimise

.. math:: \chi^2(\theta) = \sum_o \lVert W_o\,[y_o(\theta) - d_o] \rVert^2 ,

with :math:`y_o(\theta)` the family's model at :math:`\theta`, discretised by zero-order hold
at the data's sampling time and simulated from rest.

1. **Simulation.** The model is rebuilt at every trial :math:`\theta` (unrecorded) and
   simulated exactly: when :math:`A` is diagonalisable with well-conditioned eigenvectors
   (``cond(V) < 1e8``, true for thermal networks), in modal form — each mode a first-order
   recursion :math:`z_{k+1} = e^{\lambda\Delta t} z_k + \frac{e^{\lambda \Delta t} - 1}{\lambda}
   (V^{-1}B)\,u_k` run by :func:`scipy.signal.lfilter` — otherwise by the ZOH discretisation
   and the lifted kernel of :mod:`ltpda_py.ssm._simulate`. Both are the exact ZOH response.
2. **Whitening** (optional, ``noise=``). With a one-sided noise PSD :math:`S_o(f)` per output
   (a PSD model dict, :func:`ltpda_py.dsp.noise.psd_model`, in the port unit²/Hz or in the
   unit its ``"units"`` entry names, converted), :math:`W_o` maps a residual to its
   real DFT coefficients divided by their standard deviation under that noise:
   :math:`\mathrm{Re}\,X_k, \mathrm{Im}\,X_k` by :math:`\sqrt{n f_s S(f_k)/4}` for
   :math:`0 < k < n/2`, the Nyquist bin by :math:`\sqrt{n f_s S/2}` — ``n − 1`` unit-variance
   numbers. The DC bin is dropped, which is exactly the same as fitting an unknown constant
   offset per channel (a constant has only a DC coefficient). The DFT treats the record as
   periodic; for noise whose PSD varies slowly over a bin this is the usual, slightly
   approximate, frequency-domain likelihood (the pull study measures how good it is).
   Without ``noise``, data that carry ``dy`` are weighted by :math:`1/dy` (absolute standard
   uncertainties, no offsets fitted); otherwise the residuals are used as they are (unit
   weights). (Version 1 of the operation ignored ``dy``.)
3. **Minimisation**: :func:`scipy.optimize.least_squares` (trust-region reflective, bounds
   from the family), forward-difference Jacobian during the iterations. A run that stops at
   ``max_nfev`` is refused (it has not converged).
4. **Covariance**: at the solution the Jacobian :math:`J` of the whitened residuals is
   recomputed by central differences (one-sided, into the interior, for a parameter on a
   family bound; such parameters are listed in ``at_bound``), and :math:`C = (J^T J)^{-1}`
   (by SVD). A Jacobian that cannot determine every parameter (the check of every fit here,
   :func:`ltpda_py.analysis._estimate.covariance`) is refused, naming the combination. With a
   noise model or ``dy`` the weights are absolute and :math:`C` is not scaled
   (``scale_covariance=False``, the default then); with unit weights :math:`C` is scaled by
   :math:`\chi^2/\nu` (MATLAB ``lscov`` convention, :mod:`ltpda_py.dsp._lsq`). :math:`\nu` =
   number of residuals − number of fitted parameters. Correlation, condition number, the
   optimiser's status and the family, configuration and fixed parameters are kept in the
   estimate's ``model`` dict, so :func:`predict` can rebuild the fitted model from the
   estimate alone.

:func:`predict` evaluates the fitted model (any outputs, also non-observed ones, and linear
combinations of outputs) with its uncertainty propagated from the covariance, linearised
(central-difference sensitivities × covariance) and optionally checked by sampling.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import lfilter

from ..core.collection import Collection, make_collection
from ..core.errors import ShapeError
from ..core.estimate import ParameterEstimate, make_estimate
from ..core.normalize import name_arg, seed_arg
from ..core.registry import operation
from ..core.series import TimeSeries
from ..core.units import parse_unit, unit_str
from ..ssm import _discretize, _simulate
from ..ssm.family import ModelFamily, family, family_of
from ..ssm.model import StateSpaceModel
from . import _estimate
from . import _tdfit_checks as _checks
from ._tdfit_checks import fit_names as _fit_names
from ._tdfit_checks import inputs_matrix as _inputs_matrix
from ._tdfit_checks import series_map as _series_map
from ._tdfit_checks import stack as _stack
from .whiten import DiagonalWeights, Whitener
from .xfit import _tol_arg

__all__ = ["tdfit", "tdfit_v1", "predict", "correlation", "Simulator", "Whitener"]


# ------------------------------------------------------------------------------ numerics
def _product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for a small ``a`` and a long ``b``, single-threaded (``einsum``, no BLAS): on a
    loaded machine a multi-threaded BLAS call of this shape can be ten times slower."""
    return np.einsum("ij,jk->ik", a, b)


class Simulator:
    """Exact zero-order-hold simulation of one (continuous or discrete) model from rest.

    ``Simulator(model, dt)(U, rows)`` returns the outputs ``rows`` (indices) for inputs ``U``
    of shape ``(n_inputs, n_steps)`` (see the module notes for the two methods).
    """

    def __init__(self, model: StateSpaceModel, dt: float) -> None:
        self.D = np.asarray(model.D)
        self.C = np.asarray(model.C)
        a, b = np.asarray(model.A), np.asarray(model.B)
        self.modal = False
        if a.shape[0] == 0:
            return
        lam, v = np.linalg.eig(a)
        if np.isfinite(lam).all() and np.linalg.cond(v) < 1e8:
            if np.all(lam.imag == 0) and np.all(v.imag == 0):  # real modes (thermal networks): real arithmetic
                lam, v = lam.real, v.real
            vi = np.linalg.inv(v)
            if model.dt is None:
                z = lam * dt
                gain = np.where(z == 0, dt, np.expm1(z) / np.where(lam == 0, 1.0, lam))
                self.pole = np.exp(z)
            else:
                gain = np.ones_like(lam)
                self.pole = lam
            self.bm = (vi @ b) * gain[:, None]
            self.cv = self.C @ v
            self.modal = True
        elif model.dt is None:
            self.mats = tuple(_discretize.discretize(a, b, self.C, self.D, dt, "zoh"))[:4]
        else:
            self.mats = (a, b, self.C, self.D)

    def __call__(self, U: np.ndarray, rows: Sequence[int]) -> np.ndarray:
        rows = list(rows)
        direct = _product(self.D[rows], U)
        if self.C.shape[1] == 0:
            return direct
        if self.modal:
            drive = _product(self.bm, U)
            z = np.empty(drive.shape, dtype=drive.dtype)
            for i in range(drive.shape[0]):
                z[i] = lfilter([0.0, 1.0], [1.0, -self.pole[i]], drive[i])
            return _product(self.cv[rows], z).real + direct
        a, b, c, d = self.mats
        return np.asarray(_simulate.simulate(a, b, c[rows], d[rows], U))


def correlation(estimate: ParameterEstimate) -> np.ndarray:
    """Correlation matrix of an estimate, 0 (not NaN) where a variance is 0 (JSON-safe metadata)."""
    from ._estimate import correlation as _corr

    return np.nan_to_num(_corr(estimate), nan=0.0)


#: Largest column-scaled condition number of the covariance Jacobian that tdfit accepts. The
#: Jacobian is a central difference (step 1e-5 relative), accurate to ~1e-11 relative (rounding
#: ε/h), so a singular value below 1e-9 of the largest cannot be told from 0: an exactly
#: degenerate pair of parameters shows as ~1e-12, and would get a finite (too small) sigma.
FD_CONDITION_LIMIT = 1e9


def covariance_from_jacobian(jac: np.ndarray, rcond: float = 1e-12, names: Sequence[str] | None = None,
                             hint: str = "") -> tuple[np.ndarray, float, int]:
    """``(JᵀJ)⁻¹`` by SVD; returns the covariance, the condition number of J and its rank.

    With ``names``, a Jacobian that does not determine every parameter is refused first: by the
    check of every fit of this package (:func:`ltpda_py.analysis._estimate.covariance`: a zero
    column, or a column-scaled condition number of ``1/(n ε)`` or more), and by
    :data:`FD_CONDITION_LIMIT` for a finite-difference Jacobian; the message names the parameter
    or the combination the data cannot separate (``hint`` appended). A Jacobian that passes but
    whose unscaled singular values span more than ``1/rcond`` (parameters of very different
    scales) gets the column-scaled covariance of that check, never a truncated pseudo-inverse
    (which would give a direction zero variance).
    """
    scaled = None
    if names is not None:
        try:
            scaled, diag = _estimate.covariance(jac, list(names))
        except ShapeError as exc:
            raise ShapeError(f"fit: {exc}{hint}") from None
        if not diag["condition"] < FD_CONDITION_LIMIT:
            colscale = np.linalg.norm(jac, axis=0)
            v = np.linalg.svd(jac / colscale, full_matrices=False)[2][-1] / colscale
            v = v / np.max(np.abs(v))
            combo = " + ".join(f"{c:.3g}*{nm}" for c, nm in zip(v, names) if abs(c) > 1e-3)
            raise ShapeError(f"fit: degenerate fit: the data cannot separate the parameter combination {combo} "
                             f"(condition number {diag['condition']:.3g} of the finite-difference Jacobian, "
                             f"limit {FD_CONDITION_LIMIT:.0e}); fix a parameter{hint}")
    _, s, vt = np.linalg.svd(jac, full_matrices=False)
    keep = s > rcond * s[0] if s.size and s[0] > 0 else np.zeros(s.shape, bool)
    cond = float(s[0] / s[-1]) if s.size and s[-1] > 0 else math.inf
    if scaled is not None and not keep.all():
        return scaled, cond, int(s.size)
    inv = np.where(keep, 1.0 / np.where(keep, s, 1.0) ** 2, 0.0)
    cov = (vt.T * inv) @ vt
    return 0.5 * (cov + cov.T), cond, int(keep.sum())


def jacobian_at(residual: Any, theta: np.ndarray, r0: np.ndarray, lower: np.ndarray,
                upper: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """Jacobian of ``residual`` at ``theta`` for the covariance, inside the bounds.

    Central differences with step ``1e-5 max(|θ|, 1e-3)``, shrunk to half the distance to a
    near bound; where such a step would still leave the bounds (θ within 1e-12 of a bound, or
    on it), the second-order one-sided difference :math:`(-3 r_0 + 4 r(θ+h) - r(θ+2h))/(2h)`
    into the interior. Returns the Jacobian and the indices of the one-sided columns.
    """
    steps = 1e-5 * np.maximum(np.abs(theta), 1e-3)
    steps = np.minimum(steps, 0.5 * np.minimum(theta - lower, upper - theta).clip(min=1e-12))
    cols, one_sided = [], []
    for i, h in enumerate(steps):
        e = np.zeros_like(theta)
        if lower[i] <= theta[i] - h and theta[i] + h <= upper[i]:
            e[i] = h
            cols.append((residual(theta + e) - residual(theta - e)) / (2.0 * h))
            continue
        up, down = upper[i] - theta[i], theta[i] - lower[i]
        side = 1.0 if up >= down else -1.0
        h = min(1e-5 * max(abs(theta[i]), 1e-3), 0.5 * max(up, down))
        if not h > 0:
            raise ShapeError(f"fit: parameter {i} has no room between its bounds [{lower[i]}, {upper[i]}]")
        e[i] = side * h
        cols.append(side * (-3.0 * r0 + 4.0 * residual(theta + e) - residual(theta + 2.0 * e)) / (2.0 * h))
        one_sided.append(i)
    return np.column_stack(cols), one_sided


# ------------------------------------------------------------------------------ the fit
class _Problem:
    """Residual function of a tdfit: rebuild, simulate, subtract, whiten.

    ``noise``: None (unit weights), ``"dy"`` (weights ``1/dy`` of the data) or PSD model(s)
    (frequency-domain whitening). ``strict``: version-2 unit rules of the PSD models
    (:func:`~ltpda_py.analysis._tdfit_checks.noise_per_output`).
    """

    def __init__(self, model: StateSpaceModel, data: Mapping[str, TimeSeries], inputs: Any, fit: Sequence[str],
                 noise: Any, taper: float = 0.1, offsets: bool = True,
                 source: tuple[ModelFamily, dict[str, Any], dict[str, float]] | None = None,
                 strict: bool = False) -> None:
        self.family, self.config, self.base = family_of(model) if source is None else source
        self.fit = list(fit)
        self.U, ref = _inputs_matrix(model, inputs)
        self.dt = 1.0 / ref.fs
        self.outputs = list(data)
        self.rows = [model.output_index(o) for o in self.outputs]
        units = [model.output_units[r] for r in self.rows]
        self.D = _stack(data, self.outputs, units, "data", ref)
        self.units = units
        dy = isinstance(noise, str) and noise == "dy"
        lost = not dy and noise is not None and offsets
        n = self.U.shape[1]
        if len(self.outputs) * (n - lost) <= len(self.fit):
            raise ShapeError(f"data: {len(self.outputs) * (n - lost)} residuals ({n} samples per output"
                             f"{', less the DC bin of each for the offsets' if lost else ''}) cannot determine "
                             f"{len(self.fit)} parameters")
        if dy:
            inv = _checks.dy_weights(data, self.outputs, units)
            self.noise: Any = "dy"
            self.whiteners: list[Any] = [DiagonalWeights(row) for row in inv]
            self.batch: Any = DiagonalWeights(inv)
            return
        per = _checks.noise_per_output(noise, data, self.outputs, units, strict)
        self.noise = per
        self.whiteners = [Whitener(n, ref.fs, per[o], taper, offsets) for o in self.outputs]
        same = all(per[o] == per[self.outputs[0]] for o in self.outputs)
        self.batch = self.whiteners[0] if same else None

    def values(self, theta: np.ndarray) -> dict[str, float]:
        vals = dict(self.base)
        vals.update({k: float(v) for k, v in zip(self.fit, theta)})
        return vals

    def simulate(self, theta: np.ndarray, rows: Sequence[int] | None = None) -> np.ndarray:
        model = self.family.build(self.family.values(self.values(theta)), **self.config)
        return Simulator(model, self.dt)(self.U, self.rows if rows is None else rows)

    def residual(self, theta: np.ndarray) -> np.ndarray:
        r = self.simulate(theta) - self.D
        if self.batch is not None:
            return self.batch(r).ravel()
        return np.concatenate([w(ri) for w, ri in zip(self.whiteners, r)])


def _jsonable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


_TDFIT_NORMALIZE = {"name": name_arg, "xtol": _tol_arg("xtol"), "ftol": _tol_arg("ftol"),
                    "scale_covariance": _checks.bool_or_none_arg("scale_covariance")}


@operation("analysis.tdfit", 2, public_path="lp.analysis.tdfit", normalize=_TDFIT_NORMALIZE)
def tdfit(
    model: StateSpaceModel,
    data: Any,
    inputs: Any,
    fit: list[str] | None = None,
    start: dict[str, float] | None = None,
    noise: Any = None,
    scale_covariance: bool | None = None,
    taper: float = 0.1,
    offsets: bool = True,
    xtol: float = 1e-10,
    ftol: float = 1e-10,
    max_nfev: int = 200,
    name: str = "",
) -> ParameterEstimate:
    """Fit parameters of a model family to measured outputs given measured inputs.

    Parameters
    ----------
    model : StateSpaceModel
        A model made by a family operation (e.g. :func:`ltpda_py.lpf.families.eh_thermal`);
        it fixes the family, its configuration and the values of the parameters not fitted.
    data : Collection or dict of TimeSeries
        Measured outputs by output port name (units convertible to the port units). Without
        ``noise``, data that carry ``dy`` (all of them, or none) are weighted by ``1/dy``, taken
        as absolute standard uncertainties (as ``curve_fit(sigma=dy, absolute_sigma=True)``).
    inputs : Collection or dict of TimeSeries
        Measured inputs, one per model input, same time axis as ``data``.
    fit : list of str, optional
        Parameters to fit (default: all of the family's).
    start : dict, optional
        Start values of fitted parameters (default: the values of ``model``).
    noise : dict, optional
        One-sided noise PSD model (:func:`ltpda_py.dsp.noise.psd_model` dict) for all outputs,
        or a dict output -> PSD model: residuals are whitened (module notes); the data's ``dy``
        is then not used. A model may carry its unit, ``"units": "mK2 / Hz"``, converted to the
        port unit²/Hz; without one it is taken in the port unit²/Hz, which is refused for data
        in another unit (ambiguous). ``"dy"``: weight by the data's ``dy`` (the default when
        the data carry it).
    scale_covariance : bool, optional
        Scale the covariance by χ²/ν; default: only with unit weights (no ``noise``, no ``dy``).
    taper : float
        Tukey-window fraction applied before the DFT of the whitening (0.1: 5 % cosine
        tapers at each end; against spectral leakage of strongly coloured noise).
    offsets : bool
        With a noise PSD: marginalise an unknown constant offset per output (weighted mean
        removed, DC bin dropped). ``False`` keeps the DC bin (needs a PSD finite at 0 Hz).
    xtol, ftol : float
        Tolerances of :func:`scipy.optimize.least_squares`, in (0, 1).
    max_nfev : int
        Evaluation budget; a fit that exhausts it is refused (not converged).
    name : str
        Name of the estimate (default ``tdfit(<model name>)``).

    Returns
    -------
    ParameterEstimate
        Fitted values, covariance, χ², ν; ``model`` holds ``kind="tdfit"``, the family and its
        configuration, the fixed parameters, the correlation matrix, the condition number of
        the Jacobian, the optimiser's report, ``weights`` (``"unit"``, ``"dy"`` or
        ``"noise PSD"``; ``whitened`` is True for the last two; ``noise`` holds the PSD models
        converted to the port unit²/Hz, named in ``noise_units``) and ``at_bound``: parameters
        that ended on a family bound (their uncertainty is not meaningful there; the
        covariance uses one-sided differences into the interior for them).

    Raises
    ------
    ShapeError
        A model not made by a family, unknown parameter names, mismatched series, bad noise
        model, bad options, too few residuals, a fit that did not converge within
        ``max_nfev``, or a degenerate one (the parameter combination the data cannot separate
        is named).
    UnitError
        Series whose units do not convert to the model's ports, or a noise PSD whose unit does
        not (or is ambiguous, see ``noise``).
    """
    return _tdfit(model, data, inputs, fit, start, noise, scale_covariance, taper, offsets, xtol, ftol, max_nfev,
                  name, 2)


@operation("analysis.tdfit", 1, public_path="lp.analysis.tdfit.v1", normalize=_TDFIT_NORMALIZE)
def tdfit_v1(
    model: StateSpaceModel,
    data: Any,
    inputs: Any,
    fit: list[str] | None = None,
    start: dict[str, float] | None = None,
    noise: Any = None,
    scale_covariance: bool | None = None,
    taper: float = 0.1,
    offsets: bool = True,
    xtol: float = 1e-10,
    ftol: float = 1e-10,
    max_nfev: int = 200,
    name: str = "",
) -> ParameterEstimate:
    """Version 1 of :func:`tdfit` (``lp.analysis.tdfit.v1``): the data's ``dy`` is not used (unit
    weights without ``noise``), and a noise PSD model without ``units`` is taken in the port
    unit²/Hz whatever the data's unit. Kept so that files holding version 1 replay bit-exactly;
    use :func:`tdfit`. The refusals of version 2 (no convergence, degenerate fit, bad options)
    apply."""
    return _tdfit(model, data, inputs, fit, start, noise, scale_covariance, taper, offsets, xtol, ftol, max_nfev,
                  name, 1)


tdfit.v1 = tdfit_v1  # type: ignore[attr-defined]  # the public path of version 1


def _weights_of(noise: Any, data: Mapping[str, TimeSeries], version: int) -> tuple[Any, str, list[str]]:
    """(noise argument of _Problem, weighting, outputs whose dy is not used)."""
    carry = [o for o, ts in data.items() if ts.dy is not None]
    if isinstance(noise, str):
        if noise != "dy" or version < 2:
            raise ShapeError(f"noise: expected a PSD model dict, a dict output -> PSD model, 'dy' or None, "
                             f"got {noise!r}")
        return "dy", "dy", []
    if noise is not None:
        return noise, "noise PSD", carry
    if version < 2 or not carry:
        return None, "unit", carry
    bare = [o for o in data if o not in carry]
    if bare:
        raise ShapeError(f"data: {carry} carry dy but {bare} do not; give dy for every fitted output (weights "
                         "1/dy) or for none (unit weights), or give noise=")
    return "dy", "dy", []


def _tdfit(model: StateSpaceModel, data: Any, inputs: Any, fit: Any, start: Any, noise: Any, scale_covariance: Any,
           taper: Any, offsets: Any, xtol: float, ftol: float, max_nfev: Any, name: str,
           version: int) -> ParameterEstimate:
    fam, _, base = family_of(model)
    names = _fit_names(fam, fit)
    data_map = _series_map(data, "data")
    for key in data_map:
        if key not in model.outputs:
            raise ShapeError(f"data: model {model.name!r} has no output {key!r}; its outputs: {list(model.outputs)}")
    if start is not None:
        unknown = sorted(set(start) - set(names))
        if unknown:
            raise ShapeError(f"start: {unknown} are not fitted parameters ({names})")
    x0 = np.array([fam.values(start or {}, base=base, argument="start")[k] for k in names])
    if isinstance(max_nfev, bool) or not isinstance(max_nfev, int) or max_nfev < 1:
        raise ShapeError(f"max_nfev: expected an int >= 1, got {max_nfev!r}")
    if not isinstance(offsets, (bool, np.bool_)):
        raise ShapeError(f"offsets: expected True or False, got {offsets!r}")
    how, weights, unused = _weights_of(noise, data_map, version)
    prob = _Problem(model, data_map, inputs, names, how, taper, bool(offsets), strict=version >= 2)
    lower = np.array([fam.parameter(k).lower for k in names])
    upper = np.array([fam.parameter(k).upper for k in names])
    sol = least_squares(prob.residual, x0, bounds=(lower, upper), method="trf", jac="2-point", x_scale="jac",
                        xtol=xtol, ftol=ftol, gtol=1e-12, max_nfev=max_nfev)
    if sol.status <= 0:
        raise ShapeError(f"max_nfev: the fit did not converge: {sol.message} (after {sol.nfev} evaluations, "
                         f"max_nfev={max_nfev}); raise max_nfev or start nearer the optimum")
    theta = sol.x
    r = prob.residual(theta)
    chi2 = float(r @ r)
    dof = r.size - theta.size
    jac, one_sided = jacobian_at(prob.residual, theta, r, lower, upper)
    at_bound = [k for i, k in enumerate(names) if sol.active_mask[i] != 0 or i in one_sided]
    hint = f" (the fit ended on the bound of {', '.join(at_bound)})" if at_bound else ""
    cov, cond, rank = covariance_from_jacobian(jac, names=names, hint=hint)
    whitened = weights != "unit"
    scaled = (not whitened) if scale_covariance is None else bool(scale_covariance)
    if scaled:
        cov = cov * (chi2 / dof)
    units = [fam.parameter(k).unit for k in names]
    fixed = {k: v for k, v in base.items() if k not in names}
    est = make_estimate(theta, cov, names, units, chi2=chi2, dof=dof, model={}, name="", description="")
    info = {
        "kind": "tdfit", "family": fam.name, "family_version": fam.version, "config": _jsonable(prob.config),
        "fixed": fixed, "start": dict(zip(names, x0.tolist())), "outputs": prob.outputs, "inputs": list(model.inputs),
        "output_units": [unit_str(x) for x in prob.units], "noise": _jsonable(prob.noise), "whitened": whitened,
        "covariance_scaled": scaled, "residuals_per_output": prob.whiteners[0].size, "taper": taper,
        "offsets_marginalised": bool(offsets and weights == "noise PSD"),
        "correlation": _jsonable(correlation(est)), "condition_number": cond if math.isfinite(cond) else None,
        "rank": rank, "nfev": int(sol.nfev), "status": int(sol.status), "message": str(sol.message),
        "optimality": float(sol.optimality),
    }
    if version >= 2:
        info.update({"weights": weights, "dy_unused": unused, "at_bound": at_bound})
        if weights == "noise PSD":
            info["noise_units"] = {o: _checks.psd_unit(u) for o, u in zip(prob.outputs, prob.units)}
    return make_estimate(theta, cov, names, units, chi2=chi2, dof=dof, model=info,
                         name=name or f"tdfit({model.name})", description=f"time-domain fit of {fam.name}")


# ------------------------------------------------------------------------------ the fitted model
def fitted_family(estimate: ParameterEstimate) -> tuple[ModelFamily, dict[str, Any], dict[str, float]]:
    """Family, configuration and full parameter vector of a :func:`tdfit` estimate."""
    if not isinstance(estimate, ParameterEstimate):
        raise ShapeError(f"estimate: expected a ParameterEstimate, got {type(estimate).__name__}")
    info = estimate.model
    if info.get("kind") != "tdfit":
        raise ShapeError(f"estimate: {estimate.name!r} was not made by tdfit (model kind {info.get('kind')!r})")
    try:
        fam = family(info["family"], int(info["family_version"]))
    except KeyError as exc:
        raise ShapeError(f"estimate: {exc.args[0]}") from None
    values = dict(info["fixed"])
    values.update(zip(estimate.names, (float(v) for v in estimate.values)))
    return fam, dict(info["config"]), fam.values(values, argument="estimate")


@operation("analysis.predict", 1, public_path="lp.analysis.predict", multi_output=True,
           normalize={"seed": seed_arg, "name": name_arg})
def predict(
    estimate: ParameterEstimate,
    inputs: Any,
    outputs: list[str] | None = None,
    combinations: dict[str, dict[str, float]] | None = None,
    uncertainty: bool = True,
    n_samples: int = 0,
    seed: int | None = 0,
    name: str = "",
) -> Collection:
    """The fitted model's outputs, with their uncertainty propagated from the estimate.

    Parameters
    ----------
    estimate : ParameterEstimate
        From :func:`tdfit`; the model is rebuilt from its family at the fitted values.
    inputs : Collection or dict of TimeSeries
        Model inputs (e.g. the heater powers).
    outputs : list of str, optional
        Outputs to predict (default all), observed or not (e.g. the EH facet temperatures).
    combinations : dict, optional
        Named linear combinations of the predicted outputs, ``{name: {output: weight}}``
        (e.g. face-mean differences; weights are finite real numbers), predicted with their
        own propagated uncertainty.
    uncertainty : bool
        Give each series ``dy`` = linearised standard uncertainty
        :math:`\\sqrt{\\mathrm{diag}(S\\,C\\,S^T)}`, with :math:`S` the central-difference
        sensitivity (step 0.1 σ) of the output to the fitted parameters.
    n_samples : int
        If > 0, also draw that many parameter vectors from :math:`N(\\hat\\theta, C)`,
        simulate each, and return the sample standard deviation as ``sigma_mc:<name>``: the
        check of the linearisation.
    seed : int
        Seed of the sampling.

    Returns
    -------
    Collection
        One TimeSeries per output and combination (output units, ``dy`` if ``uncertainty``),
        and the ``sigma_mc:`` series if ``n_samples > 0``.
    """
    fam, config, values = fitted_family(estimate)
    model = fam.build(values, **config)
    outs = list(model.outputs) if outputs is None else list(outputs)
    for o in outs:
        model.output_index(o)
    if isinstance(n_samples, bool) or not isinstance(n_samples, int) or n_samples < 0:
        raise ShapeError(f"n_samples: expected an int >= 0, got {n_samples!r}")
    cnames, cmat = _checks.combination_matrix(combinations, outs, model)
    U, ref = _inputs_matrix(model, inputs)
    dt = 1.0 / ref.fs
    rows = [model.output_index(o) for o in outs]
    names = list(estimate.names)
    theta = np.asarray(estimate.values, dtype=float)

    def run(th: np.ndarray) -> np.ndarray:
        vals = dict(values)
        vals.update(zip(names, th.tolist()))
        y = Simulator(fam.build(fam.values(vals, argument="estimate"), **config), dt)(U, rows)
        return np.vstack([y, _product(cmat, y)]) if cnames else y

    y0 = run(theta)
    cov = np.asarray(estimate.cov, dtype=float)
    sigma = np.sqrt(np.diag(cov))
    dy = None
    if uncertainty and theta.size:
        sens = []
        for i, s in enumerate(sigma):
            h = 0.1 * s if s > 0 else 1e-6 * max(abs(theta[i]), 1.0)
            e = np.zeros_like(theta)
            e[i] = h
            sens.append((run(theta + e) - run(theta - e)) / (2.0 * h))
        S = np.stack(sens, axis=-1)  # (channels, n, k)
        dy = np.sqrt(np.maximum(np.einsum("cnk,kl,cnl->cn", S, cov, S), 0.0))
    all_names = outs + cnames
    all_units = [model.output_units[r] for r in rows]
    if cnames:
        cunit = model.output_units[model.output_index(next(iter(next(iter(combinations.values())))))]
        all_units += [cunit] * len(cnames)
    members = [_ts(y0[i], None if dy is None else dy[i], ref, all_units[i], nm,
                   f"{nm} of the fitted {fam.name} model") for i, nm in enumerate(all_names)]
    if n_samples:
        rng = np.random.Generator(np.random.PCG64(seed))
        draws = rng.multivariate_normal(theta, cov, size=n_samples, method="eigh")
        acc = np.zeros_like(y0)
        acc2 = np.zeros_like(y0)
        for th in draws:
            dev = run(th) - y0
            acc += dev
            acc2 += dev * dev
        mean = acc / n_samples
        sd = np.sqrt(np.maximum(acc2 / n_samples - mean**2, 0.0) * n_samples / max(n_samples - 1, 1))
        members += [_ts(sd[i], None, ref, all_units[i], f"sigma_mc:{nm}",
                        f"sample standard deviation of {nm} over {n_samples} draws") for i, nm in enumerate(all_names)]
    return make_collection(members, name=name or f"predict({estimate.name})")


def _ts(y: np.ndarray, dy: np.ndarray | None, ref: TimeSeries, units: Any, name: str, description: str) -> TimeSeries:
    y = np.ascontiguousarray(y, dtype=np.float64)
    y.setflags(write=False)
    if dy is not None:
        dy = np.ascontiguousarray(dy, dtype=np.float64)
        dy.setflags(write=False)
    return TimeSeries._make(y=y, dy=dy, fs=ref.fs, t0=ref.t0, units=parse_unit(units) if isinstance(units, str)
                            else units, epoch=ref.epoch, name=name, description=description)
