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
   (a PSD model dict, :func:`ltpda_py.dsp.noise.psd_model`), :math:`W_o` maps a residual to its
   real DFT coefficients divided by their standard deviation under that noise:
   :math:`\mathrm{Re}\,X_k, \mathrm{Im}\,X_k` by :math:`\sqrt{n f_s S(f_k)/4}` for
   :math:`0 < k < n/2`, the Nyquist bin by :math:`\sqrt{n f_s S/2}` — ``n − 1`` unit-variance
   numbers. The DC bin is dropped, which is exactly the same as fitting an unknown constant
   offset per channel (a constant has only a DC coefficient). The DFT treats the record as
   periodic; for noise whose PSD varies slowly over a bin this is the usual, slightly
   approximate, frequency-domain likelihood (the pull study measures how good it is).
   Without ``noise`` the residuals are used as they are (unit weights).
3. **Minimisation**: :func:`scipy.optimize.least_squares` (trust-region reflective, bounds
   from the family), forward-difference Jacobian during the iterations.
4. **Covariance**: at the solution the Jacobian :math:`J` of the whitened residuals is
   recomputed by central differences, and :math:`C = (J^T J)^{-1}` (by SVD). With a noise
   model the weights are absolute and :math:`C` is not scaled (``scale_covariance=False``, the
   default then); without one, :math:`C` is scaled by :math:`\chi^2/\nu` (MATLAB ``lscov``
   convention, :mod:`ltpda_py.dsp._lsq`). :math:`\nu` = number of residuals − number of
   fitted parameters. Correlation, condition number, the optimiser's status and the
   family, configuration and fixed parameters are kept in the estimate's ``model`` dict, so
   :func:`predict` can rebuild the fitted model from the estimate alone.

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
from ..core.errors import ShapeError, UnitError
from ..core.estimate import ParameterEstimate, make_estimate
from ..core.normalize import name_arg, seed_arg
from ..core.registry import operation
from ..core.series import TimeSeries
from ..core.units import conversion_factor, parse_unit, unit_str
from ..dsp.noise import _model_arg
from ..ssm import _discretize, _simulate
from ..ssm.family import ModelFamily, family, family_of
from ..ssm.model import StateSpaceModel
from .whiten import Whitener

__all__ = ["tdfit", "predict", "correlation", "Simulator", "Whitener"]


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


def covariance_from_jacobian(jac: np.ndarray, rcond: float = 1e-12) -> tuple[np.ndarray, float, int]:
    """``(JᵀJ)⁻¹`` by SVD; returns the covariance, the condition number of J and its rank."""
    _, s, vt = np.linalg.svd(jac, full_matrices=False)
    keep = s > rcond * s[0] if s.size and s[0] > 0 else np.zeros(s.shape, bool)
    inv = np.where(keep, 1.0 / np.where(keep, s, 1.0) ** 2, 0.0)
    cov = (vt.T * inv) @ vt
    cond = float(s[0] / s[-1]) if s.size and s[-1] > 0 else math.inf
    return 0.5 * (cov + cov.T), cond, int(keep.sum())


# ------------------------------------------------------------------------------ argument checks
def _series_map(value: Any, argument: str) -> dict[str, TimeSeries]:
    if isinstance(value, (Collection, Mapping)):
        pairs = dict(value.items())
    elif isinstance(value, (list, tuple)):
        pairs = {getattr(ts, "name", ""): ts for ts in value}
    else:
        raise ShapeError(f"{argument}: expected a Collection or dict of TimeSeries by port name, "
                         f"got {type(value).__name__}")
    if not pairs:
        raise ShapeError(f"{argument}: no series given")
    for key, ts in pairs.items():
        if not isinstance(ts, TimeSeries):
            raise ShapeError(f"{argument}[{key!r}]: expected a TimeSeries, got {type(ts).__name__}")
        if ts.y.dtype.kind == "c" or not np.all(np.isfinite(ts.y)):
            raise ShapeError(f"{argument}[{key!r}]: series {ts.name!r} must be real and finite")
    return pairs


def _stack(series: Mapping[str, TimeSeries], ports: Sequence[str], units: Sequence[Any], argument: str,
           ref: TimeSeries) -> np.ndarray:
    """Rows of ``series`` in port order, converted to the port units, on ``ref``'s time axis."""
    out = np.empty((len(ports), len(ref)))
    for i, (port, unit) in enumerate(zip(ports, units)):
        ts = series[port]
        if len(ts) != len(ref) or not math.isclose(ts.fs, ref.fs, rel_tol=1e-12) or abs(ts.t0 - ref.t0) > 1e-9 / ref.fs:
            raise ShapeError(f"{argument}[{port!r}]: {len(ts)} samples at {ts.fs!r} Hz from t0 = {ts.t0!r} s; "
                             f"expected {len(ref)} samples at {ref.fs!r} Hz from t0 = {ref.t0!r} s like the others")
        try:
            factor = 1.0 if ts.units == unit else conversion_factor(ts.units, unit)
        except UnitError:
            raise UnitError(f"{argument}[{port!r}]: series {ts.name!r} is in [{unit_str(ts.units) or '1'}], the "
                            f"model port expects [{unit_str(unit) or '1'}]") from None
        out[i] = ts.y * factor
    return out


def _inputs_matrix(model: StateSpaceModel, inputs: Any) -> tuple[np.ndarray, TimeSeries]:
    series = _series_map(inputs, "inputs")
    unknown = sorted(set(series) - set(model.inputs))
    missing = [p for p in model.inputs if p not in series]
    if unknown or missing:
        raise ShapeError(f"inputs: the model's inputs are {list(model.inputs)}; missing {missing}, unknown {unknown}")
    ref = series[model.inputs[0]]
    return _stack(series, model.inputs, model.input_units, "inputs", ref), ref


def _noise_per_output(noise: Any, outputs: Sequence[str]) -> dict[str, Any]:
    if noise is None:
        return dict.fromkeys(outputs)
    if isinstance(noise, Mapping) and "kind" in noise:
        model = _model_arg(dict(noise))
        return dict.fromkeys(outputs, model)
    if not isinstance(noise, Mapping):
        raise ShapeError(f"noise: expected a PSD model dict or a dict output -> PSD model, got {type(noise).__name__}")
    missing = [o for o in outputs if o not in noise]
    unknown = sorted(set(noise) - set(outputs))
    if missing or unknown:
        raise ShapeError(f"noise: give a PSD model for every fitted output; missing {missing}, unknown {unknown}")
    return {o: _model_arg(dict(noise[o])) for o in outputs}


# ------------------------------------------------------------------------------ the fit
class _Problem:
    """Residual function of a tdfit: rebuild, simulate, subtract, whiten."""

    def __init__(self, model: StateSpaceModel, data: Mapping[str, TimeSeries], inputs: Any, fit: Sequence[str],
                 noise: Any, taper: float = 0.1, offsets: bool = True,
                 source: tuple[ModelFamily, dict[str, Any], dict[str, float]] | None = None) -> None:
        self.family, self.config, self.base = family_of(model) if source is None else source
        self.fit = list(fit)
        self.U, ref = _inputs_matrix(model, inputs)
        self.dt = 1.0 / ref.fs
        self.outputs = list(data)
        self.rows = [model.output_index(o) for o in self.outputs]
        units = [model.output_units[r] for r in self.rows]
        self.D = _stack(data, self.outputs, units, "data", ref)
        per = _noise_per_output(noise, self.outputs)
        self.noise = per
        self.whiteners = [Whitener(self.U.shape[1], ref.fs, per[o], taper, offsets) for o in self.outputs]
        same = all(per[o] == per[self.outputs[0]] for o in self.outputs)
        self.batch = self.whiteners[0] if same else None
        self.units = units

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

    def jacobian(self, theta: np.ndarray, steps: np.ndarray) -> np.ndarray:
        cols = []
        for i, h in enumerate(steps):
            e = np.zeros_like(theta)
            e[i] = h
            cols.append((self.residual(theta + e) - self.residual(theta - e)) / (2.0 * h))
        return np.column_stack(cols)


def _fit_names(fam: ModelFamily, fit: Any) -> list[str]:
    if fit is None:
        return list(fam.names)
    if isinstance(fit, str) or not isinstance(fit, Sequence) or not fit:
        raise ShapeError(f"fit: expected a non-empty list of parameter names of {fam.name!r}, got {fit!r}")
    unknown = [n for n in fit if n not in fam.names]
    if unknown:
        raise ShapeError(f"fit: family {fam.name!r} has no parameter(s) {unknown}; its parameters: {list(fam.names)}")
    if len(set(fit)) != len(fit):
        raise ShapeError(f"fit: duplicate parameter names in {list(fit)}")
    return [n for n in fam.names if n in fit]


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


@operation("analysis.tdfit", 1, public_path="lp.analysis.tdfit", normalize={"name": name_arg})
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
        Measured outputs by output port name (units convertible to the port units).
    inputs : Collection or dict of TimeSeries
        Measured inputs, one per model input, same time axis as ``data``.
    fit : list of str, optional
        Parameters to fit (default: all of the family's).
    start : dict, optional
        Start values of fitted parameters (default: the values of ``model``).
    noise : dict, optional
        One-sided noise PSD model (:func:`ltpda_py.dsp.noise.psd_model` dict, output units²/Hz)
        for all outputs, or a dict output -> PSD model: residuals are whitened (module notes).
    scale_covariance : bool, optional
        Scale the covariance by χ²/ν; default: only when no ``noise`` is given.
    taper : float
        Tukey-window fraction applied before the DFT of the whitening (0.1: 5 % cosine
        tapers at each end; against spectral leakage of strongly coloured noise).
    offsets : bool
        With ``noise``: marginalise an unknown constant offset per output (weighted mean
        removed, DC bin dropped). ``False`` keeps the DC bin (needs a PSD finite at 0 Hz).
    xtol, ftol, max_nfev
        Tolerances and evaluation budget of :func:`scipy.optimize.least_squares`.
    name : str
        Name of the estimate (default ``tdfit(<model name>)``).

    Returns
    -------
    ParameterEstimate
        Fitted values, covariance, χ², ν; ``model`` holds ``kind="tdfit"``, the family and its
        configuration, the fixed parameters, the correlation matrix, the condition number of
        the Jacobian and the optimiser's report.

    Raises
    ------
    ShapeError
        A model not made by a family, unknown parameter names, mismatched series, bad noise model.
    UnitError
        Series whose units do not convert to the model's ports.
    """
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
    for key, bad in (("xtol", xtol), ("ftol", ftol)):
        if not (isinstance(bad, (int, float)) and bad > 0):
            raise ShapeError(f"{key}: expected a tolerance > 0, got {bad!r}")
    if isinstance(max_nfev, bool) or not isinstance(max_nfev, int) or max_nfev < 1:
        raise ShapeError(f"max_nfev: expected an int >= 1, got {max_nfev!r}")
    if not isinstance(offsets, (bool, np.bool_)):
        raise ShapeError(f"offsets: expected True or False, got {offsets!r}")
    prob = _Problem(model, data_map, inputs, names, noise, taper, bool(offsets))
    lower = np.array([fam.parameter(k).lower for k in names])
    upper = np.array([fam.parameter(k).upper for k in names])
    sol = least_squares(prob.residual, x0, bounds=(lower, upper), method="trf", jac="2-point", x_scale="jac",
                        xtol=xtol, ftol=ftol, gtol=1e-12, max_nfev=max_nfev)
    theta = sol.x
    r = prob.residual(theta)
    chi2 = float(r @ r)
    dof = r.size - theta.size
    if dof <= 0:
        raise ShapeError(f"data: {r.size} residuals cannot determine {theta.size} parameters")
    steps = 1e-5 * np.maximum(np.abs(theta), 1e-3)
    steps = np.minimum(steps, 0.5 * np.minimum(theta - lower, upper - theta).clip(min=1e-12))
    jac = prob.jacobian(theta, steps)
    cov, cond, rank = covariance_from_jacobian(jac)
    whitened = noise is not None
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
        "offsets_marginalised": bool(offsets and whitened),
        "correlation": _jsonable(correlation(est)), "condition_number": cond if math.isfinite(cond) else None,
        "rank": rank, "nfev": int(sol.nfev), "status": int(sol.status), "message": str(sol.message),
        "optimality": float(sol.optimality),
    }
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


def _combination_matrix(combinations: Any, outputs: Sequence[str], model: StateSpaceModel) -> tuple[list[str], Any]:
    if combinations is None:
        return [], np.zeros((0, len(outputs)))
    if not isinstance(combinations, Mapping):
        raise ShapeError("combinations: expected a dict name -> {output: weight}")
    rows = []
    for cname, weights in combinations.items():
        if not isinstance(weights, Mapping) or not weights:
            raise ShapeError(f"combinations[{cname!r}]: expected a non-empty dict output -> weight")
        row = np.zeros(len(outputs))
        for o, w in weights.items():
            if o not in outputs:
                raise ShapeError(f"combinations[{cname!r}]: {o!r} is not among the predicted outputs")
            row[outputs.index(o)] = float(w)
        rows.append(row)
    units = {model.output_units[model.output_index(o)] for c in combinations.values() for o in c}
    if len(units) > 1:
        raise ShapeError(f"combinations: outputs of one combination must share a unit, got {sorted(map(str, units))}")
    return list(combinations), np.array(rows)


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
        (e.g. face-mean differences), predicted with their own propagated uncertainty.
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
    cnames, cmat = _combination_matrix(combinations, outs, model)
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
