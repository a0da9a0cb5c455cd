r"""Force coefficients from the TM acceleration: per-effect scale factors and the total ΔT → F gain.

The TM acceleration along an axis is modelled as

.. math:: a(t) = \frac{1}{m}\,D_{\mathrm{row}}(s)\,T(t) + n(t), \qquad
          D(s) = s_{RP}\,G_{RP} + s_{RM}\,G_{RM},

with :math:`T(t)` the facet temperatures *re-simulated* from the heater inputs with the
identified thermal model (they are not observed), :math:`D(s)` a linear force family
(:func:`ltpda_py.lpf.families.force_effects`) and :math:`n` the acceleration noise. The steps:

1. **Regressors.** The force family is rebuilt at its base point and at the base point plus
   one in each parameter; the differences are its gradients. Linearity is checked (a second
   step of two must give twice the change), so the fit is an exact linear least-squares
   problem :math:`a - c = \sum_i s_i g_i(t)`.
2. **Whitening** by the acceleration-noise PSD (:class:`~ltpda_py.analysis.whiten.Whitener`,
   DC dropped = an unknown static force), then **linear least squares by SVD** of the
   column-equilibrated regressors (:func:`lsq_svd`, which is
   ``linlsqsvd``'s :func:`~ltpda_py.analysis.linlsq.svd_solve`): estimates, covariance
   :math:`V \Sigma^{-2} V^T` (absolute with a noise model), χ².
3. **The total coefficient** :math:`k` of :math:`F = k\,\Delta T` (N/K), with
   :math:`\Delta T` the difference of the face-mean temperatures of the +axis and −axis EH
   walls, is fitted the same way with the single regressor :math:`\Delta T(t)/m`. Its
   estimand is the projection of the true force on the true ΔT with the same weights.
4. **Thermal uncertainty.** With a :func:`~ltpda_py.analysis.tdfit` estimate as thermal
   model, the regressors depend on its parameters; their covariance is propagated
   (central differences, step 0.1 σ) and added: :math:`C = C_{noise} + G C_\theta G^T`.
5. **Degeneracy.** If two effects have (nearly) the same signature, the data determine only a
   combination. The covariance's principal axes are reported: the *degenerate direction*
   (largest variance, unit vector in parameter space) and the best-determined combination
   (weights normalised to sum 1, with its value and σ), and ``degenerate`` is set when any
   correlation exceeds 0.99 in magnitude. Nothing is truncated: the full covariance is kept.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..core.collection import Collection, make_collection
from ..core.errors import ShapeError, UnitError
from ..core.estimate import ParameterEstimate, make_estimate
from ..core.normalize import name_arg
from ..core.registry import operation
from ..core.series import TimeSeries
from ..core.units import conversion_factor, parse_unit
from ..dsp.fit import start_gap, start_text
from ..dsp.noise import _model_arg
from ..ssm.family import family_of
from ..ssm.model import StateSpaceModel
from .linlsq import svd_solve
from .tdfit import Simulator, _inputs_matrix, _jsonable, _product, _ts, correlation, fitted_family
from .whiten import Whitener

__all__ = ["force_coefficients", "lsq_svd"]


def lsq_svd(X: np.ndarray, y: np.ndarray, rcond: float = 1e-13) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Linear least squares ``y ≈ X p`` (unit weights) by SVD of the column-equilibrated ``X``:
    :func:`ltpda_py.analysis.linlsq.svd_solve` (the implementation of ``linlsqsvd``), refusing a
    rank-deficient design.

    Returns ``(p, C, s, chi2)``: the solution, ``(XᵀX)⁻¹`` (unscaled), the singular values of
    the equilibrated matrix (their ratio measures how well the data separate the
    coefficients) and the residual sum of squares.

    Raises
    ------
    ShapeError
        If a regressor is zero or the regressors are dependent to ``rcond`` (then no
        covariance exists: the coefficients are not separable at all).
    """
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float)
    if X.ndim != 2 or y.shape != (X.shape[0],):
        raise ShapeError(f"lsq_svd: X must be (n, k) and y (n,), got {X.shape} and {y.shape}")
    if np.any(np.linalg.norm(X, axis=0) == 0):
        raise ShapeError("lsq_svd: a regressor is identically zero (the data cannot determine its coefficient)")
    sol = svd_solve(X, y, np.ones(y.size), rcond)
    if sol["rank"] < X.shape[1]:
        raise ShapeError(f"lsq_svd: the regressors are linearly dependent (singular values "
                         f"{sol['singular_values'].tolist()}); the coefficients cannot be separated: fix all but one "
                         "of them")
    cov = sol["cov"]
    return sol["values"], 0.5 * (cov + cov.T), sol["singular_values"], sol["chi2"]


def _thermal(thermal: Any) -> tuple[Any, dict[str, Any], dict[str, float], list[str], np.ndarray, np.ndarray]:
    """Family, config, values; fitted names, values and covariance (empty for a plain model)."""
    if isinstance(thermal, ParameterEstimate):
        fam, config, values = fitted_family(thermal)
        return fam, config, values, list(thermal.names), np.asarray(thermal.values, float), np.asarray(thermal.cov)
    if isinstance(thermal, StateSpaceModel):
        fam, config, values = family_of(thermal, "thermal")
        return fam, config, values, [], np.zeros(0), np.zeros((0, 0))
    raise ShapeError(f"thermal: expected a tdfit ParameterEstimate or a family StateSpaceModel, "
                     f"got {type(thermal).__name__}")


def _gradients(forces: StateSpaceModel, row: int) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
    """Parameter names, base values, base row of D and the per-parameter gradient rows."""
    fam, config, base = family_of(forces, "forces")
    if forces.n_states:
        raise ShapeError(f"forces: expected a static (D-only) force family, {forces.name!r} has states")
    names = list(fam.names)
    d0 = np.asarray(fam.build(base, **config).D)[row]
    grads = []
    for k in names:
        one = fam.build(fam.values({k: base[k] + 1.0}, base=base), **config).D[row] - d0
        two = fam.build(fam.values({k: base[k] + 2.0}, base=base), **config).D[row] - d0
        scale = max(np.abs(two).max(), 1e-300)
        if np.abs(two - 2.0 * one).max() > 1e-9 * scale:
            raise ShapeError(f"forces: family {fam.name!r} is not linear in {k!r}; force_coefficients needs a "
                             "linear force family")
        grads.append(one)
    return names, np.array([base[k] for k in names]), d0, np.array(grads)


def _wall_rows(outputs: tuple[str, ...], axis: str) -> tuple[list[int], list[int]]:
    up = [i for i, o in enumerate(outputs) if o.startswith(f"T_EH+{axis.upper()}_")]
    down = [i for i, o in enumerate(outputs) if o.startswith(f"T_EH-{axis.upper()}_")]
    if not up or not down:
        raise ShapeError(f"thermal: the model has no T_EH+{axis.upper()}_* / T_EH-{axis.upper()}_* facet outputs")
    return up, down


class _Demean:
    """Removal of the mean: the exact least-squares marginalisation of an unknown constant
    (an intercept column) for unit weights; ``size`` is the number of independent residuals."""

    def __init__(self, n: int) -> None:
        self.size = n - 1

    def __call__(self, r: np.ndarray) -> np.ndarray:
        r = np.asarray(r, dtype=float)
        return r - np.mean(r, axis=-1, keepdims=True)


def _check_acceleration(acceleration: Any, ref: TimeSeries) -> None:
    """The acceleration: a real, finite TimeSeries on the heaters' time grid (same absolute start)."""
    if not isinstance(acceleration, TimeSeries):
        raise ShapeError(f"acceleration: expected a TimeSeries, got {type(acceleration).__name__}")
    if acceleration.y.dtype.kind == "c" or not np.all(np.isfinite(acceleration.y)):
        raise ShapeError(f"acceleration: series {acceleration.name!r} must be real and finite (it contains NaN, inf "
                         "or complex values)")
    gap = start_gap(acceleration, ref)
    if (len(acceleration) != len(ref) or not math.isclose(acceleration.fs, ref.fs, rel_tol=1e-12)
            or abs(gap) > 1e-9 / ref.fs):
        raise ShapeError(f"acceleration: {len(acceleration)} samples at {acceleration.fs!r} Hz from "
                         f"{start_text(acceleration)}; the heaters have {len(ref)} at {ref.fs!r} Hz from "
                         f"{start_text(ref)}"
                         + (f" ({gap:g} s apart: not simultaneous)" if gap else ""))


class _Design:
    """Everything a force fit needs that does not depend on the thermal parameters.

    ``static``: marginalise the static force also without a noise model (version 2 of
    :func:`force_coefficients`; with a noise model the whitening always does).
    """

    def __init__(self, acceleration: TimeSeries, heaters: Any, thermal: Any, forces: StateSpaceModel, axis: str,
                 tm_mass: float, noise: Any, taper: float, static: bool = True) -> None:
        self.fam, self.config, self.values, self.tnames, self.theta, self.tcov = _thermal(thermal)
        model = self.fam.build(self.values, **self.config)
        self.U, ref = _inputs_matrix(model, heaters)
        _check_acceleration(acceleration, ref)
        try:
            factor = conversion_factor(acceleration.units, parse_unit("m s-2"))
        except UnitError:
            raise UnitError(f"acceleration: expected units of m s-2, got [{acceleration.units}]") from None
        self.a = np.asarray(acceleration.y, float) * factor
        self.ref, self.dt, self.mass = ref, 1.0 / ref.fs, float(tm_mass)
        row = forces.output_index(f"F_{axis}")
        self.pnames, self.pbase, d0, grads = _gradients(forces, row)
        used = np.flatnonzero((np.abs(grads).sum(axis=0) + np.abs(d0)) > 0)
        missing = [forces.inputs[j] for j in used if forces.inputs[j] not in model.outputs]
        if missing:
            raise ShapeError(f"thermal: the model has no outputs {missing[:4]}... that the force block needs")
        self.rows = [model.output_index(forces.inputs[j]) for j in used]
        self.d0, self.grads = d0[used], grads[:, used]
        up, down = _wall_rows(model.outputs, axis)
        self.wall = np.zeros(len(model.outputs))
        self.wall[up] = 1.0 / len(up)
        self.wall[down] = -1.0 / len(down)
        self.wall_rows = [i for i in range(len(model.outputs)) if self.wall[i] != 0]
        self.noise = None if noise is None else _model_arg(dict(noise))
        if self.noise is None and static:
            self.whiten: Any = _Demean(len(ref))
        else:
            self.whiten = Whitener(len(ref), ref.fs, self.noise, taper, True)
        self.aw = self.whiten(self.a)

    def solve(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, np.ndarray, np.ndarray,
                                                float, np.ndarray]:
        """Both fits at thermal parameters ``theta`` (the fitted names; others as given)."""
        vals = dict(self.values)
        vals.update(zip(self.tnames, theta.tolist()))
        model = self.fam.build(self.fam.values(vals, argument="thermal"), **self.config)
        sim = Simulator(model, self.dt)
        temps = sim(self.U, self.rows)
        regs = _product(self.grads, temps) / self.mass
        offset = _product(self.d0[None, :], temps)[0] / self.mass - _product(self.pbase[None, :], regs)[0]
        yw = self.aw - self.whiten(offset)
        p, cov, s, chi2 = lsq_svd(self.whiten(regs).T, yw)
        dT = _product(self.wall[self.wall_rows][None, :], sim(self.U, self.wall_rows))[0]
        xk = self.whiten(dT / self.mass)
        k, ck, _, chi2k = lsq_svd(xk[:, None], self.aw)
        fitted = offset + _product(p[None, :], regs)[0]
        return p, cov, chi2, s, k, ck, chi2k, fitted


def _principal(cov: np.ndarray, names: list[str], values: np.ndarray) -> dict[str, Any]:
    """Degeneracy report: principal axes of the covariance (see the module notes)."""
    if len(names) < 2 or not np.all(np.isfinite(cov)):
        return {"degenerate": bool(not np.all(np.isfinite(cov)))}
    w, v = np.linalg.eigh(cov)
    worst, best = v[:, -1], v[:, 0]
    worst = worst * np.sign(worst[np.argmax(np.abs(worst))])
    comb = best / best.sum() if abs(best.sum()) > 1e-12 else best
    s = np.sqrt(np.diag(cov))
    corr = cov / np.outer(s, s)
    off = np.abs(corr[~np.eye(len(names), dtype=bool)])
    return {
        "degenerate": bool(off.max() > 0.99),
        "max_abs_correlation": float(off.max()),
        "degenerate_direction": dict(zip(names, worst.tolist())),
        "sigma_along_degenerate_direction": float(np.sqrt(w[-1])),
        "best_combination_weights": dict(zip(names, comb.tolist())),
        "best_combination_value": float(comb @ values),
        "best_combination_sigma": float(np.sqrt(comb @ cov @ comb)),
    }


@operation("analysis.force_coefficients", 2, public_path="lp.analysis.force_coefficients", multi_output=True,
           normalize={"name": name_arg})
def force_coefficients(
    acceleration: TimeSeries,
    heaters: Any,
    thermal: Any,
    forces: StateSpaceModel,
    axis: str = "x",
    tm_mass: float = 1.96,
    noise: Any = None,
    propagate: bool = True,
    taper: float = 0.1,
    name: str = "",
) -> Collection:
    """Per-effect force scale factors and the total ΔT → F coefficient from the TM acceleration.

    Parameters
    ----------
    acceleration : TimeSeries
        Measured TM acceleration along ``axis`` (m s⁻²), real and finite, on the time grid of
        the heaters (same length, ``fs`` and absolute start ``epoch + t0``).
    heaters : Collection or dict of TimeSeries
        Heater inputs of the thermal model (W).
    thermal : ParameterEstimate or StateSpaceModel
        The identified thermal model (a :func:`~ltpda_py.analysis.tdfit` estimate, whose
        covariance is propagated), or a family model taken as exact.
    forces : StateSpaceModel
        A linear force family model (:func:`ltpda_py.lpf.families.force_effects`); its
        parameters are the coefficients estimated.
    axis : {"x", "y", "z"}
        Force axis.
    tm_mass : float
        TM mass, kg.
    noise : dict, optional
        One-sided acceleration-noise PSD model (m² s⁻⁴/Hz) for whitening; without it, unit
        weights and covariances scaled by χ²/ν.
    propagate : bool
        Add the thermal-parameter covariance (when ``thermal`` is an estimate).
    taper : float
        Tukey fraction of the whitening (see :func:`~ltpda_py.analysis.tdfit`).

    The static force (DC) is always marginalised: with ``noise`` by dropping the DC bin of the
    whitened residuals, without it by an unknown constant fitted with the coefficients (the
    ordinary least-squares fit with an intercept column; ν = n − 1 − k). Version 1 (kept for
    replay, :func:`force_coefficients_v1`) did not remove it without ``noise``.

    Returns
    -------
    Collection
        ``effects`` (ParameterEstimate of the force family's parameters, with the degeneracy
        report in its ``model``), ``k_<axis>`` (ParameterEstimate of the total coefficient,
        N/K) and ``fit:a_<axis>`` (the fitted acceleration without the static force, m s⁻²).
    """
    return _force_coefficients(acceleration, heaters, thermal, forces, axis, tm_mass, noise, propagate, taper, name,
                               static=True)


@operation("analysis.force_coefficients", 1, public_path="lp.analysis.forces.force_coefficients_v1",
           multi_output=True, normalize={"name": name_arg})
def force_coefficients_v1(
    acceleration: TimeSeries,
    heaters: Any,
    thermal: Any,
    forces: StateSpaceModel,
    axis: str = "x",
    tm_mass: float = 1.96,
    noise: Any = None,
    propagate: bool = True,
    taper: float = 0.1,
    name: str = "",
) -> Collection:
    """Version 1 of :func:`force_coefficients`: without ``noise`` it did not marginalise the
    static force (a constant acceleration offset biased the coefficients and inflated their
    σ). Kept so that files holding version 1 replay; use :func:`force_coefficients`."""
    return _force_coefficients(acceleration, heaters, thermal, forces, axis, tm_mass, noise, propagate, taper, name,
                               static=False)


def _force_coefficients(acceleration: Any, heaters: Any, thermal: Any, forces: StateSpaceModel, axis: str,
                        tm_mass: float, noise: Any, propagate: bool, taper: float, name: str, *,
                        static: bool) -> Collection:
    """Both versions (``static``: version 2, the static force marginalised without ``noise`` too)."""
    if axis not in ("x", "y", "z"):
        raise ShapeError(f"axis: expected 'x', 'y' or 'z', got {axis!r}")
    if not isinstance(acceleration, TimeSeries):
        raise ShapeError(f"acceleration: expected a TimeSeries, got {type(acceleration).__name__}")
    if isinstance(tm_mass, bool) or not isinstance(tm_mass, (int, float)) or not tm_mass > 0:
        raise ShapeError(f"tm_mass: expected a mass > 0 kg, got {tm_mass!r}")
    if not (isinstance(propagate, (bool, np.bool_)) or (type(propagate) is int and propagate in (0, 1))):
        raise ShapeError(f"propagate: expected True or False, got {propagate!r}")
    des = _Design(acceleration, heaters, thermal, forces, axis, tm_mass, noise, taper, static)
    p, cov, chi2, sing, k, ck, chi2k, fitted = des.solve(des.theta)
    n_res = des.whiten.size
    dof, dofk = n_res - p.size, n_res - 1
    if dofk < 1 or dof < 1:
        raise ShapeError(f"acceleration: {len(acceleration)} samples cannot determine {p.size} coefficients, the "
                         "static force and a noise level")
    scaled = noise is None
    if scaled:
        cov, ck = cov * chi2 / dof, ck * chi2k / dofk
    cov_noise, ck_noise = cov.copy(), ck.copy()
    if propagate and des.tnames:
        sig = np.sqrt(np.diag(des.tcov))
        gp, gk = [], []
        for j, s in enumerate(sig):
            h = 0.1 * s if s > 0 else 1e-6 * max(abs(des.theta[j]), 1.0)
            e = np.zeros_like(des.theta)
            e[j] = h
            hi, lo = des.solve(des.theta + e), des.solve(des.theta - e)
            gp.append((hi[0] - lo[0]) / (2 * h))
            gk.append((hi[4] - lo[4]) / (2 * h))
        G, Gk = np.array(gp).T, np.array(gk).T
        cov = cov + G @ des.tcov @ G.T
        ck = ck + Gk @ des.tcov @ Gk.T
    info = {"kind": "force_coefficients", "axis": axis, "tm_mass": des.mass, "noise": _jsonable(des.noise),
            "covariance_scaled": scaled, "thermal_propagated": bool(propagate and des.tnames), "taper": taper,
            "singular_values": sing.tolist(),
            "sigma_noise_only": np.sqrt(np.diag(cov_noise)).tolist()}
    if static:
        info["static_force_marginalised"] = True
    est = make_estimate(p, cov, des.pnames, [""] * p.size, chi2=chi2, dof=dof, model={})
    info["correlation"] = _jsonable(correlation(est))
    info.update(_principal(cov, des.pnames, p))
    effects = make_estimate(p, cov, des.pnames, [""] * p.size, chi2=chi2, dof=dof, model=info, name="effects",
                            description=f"force-family coefficients from a_{axis}")
    ax = axis.upper()
    kinfo = {"kind": "force_coefficient_total", "axis": axis,
             "regressor": f"dT_{axis} = mean(T_EH+{ax}) - mean(T_EH-{ax})", "covariance_scaled": scaled,
             "sigma_noise_only": float(np.sqrt(ck_noise[0, 0]))}
    if static:
        kinfo["static_force_marginalised"] = True
    total = make_estimate(k, ck, [f"k_{axis}"], ["N / K"], chi2=chi2k, dof=dofk, model=kinfo, name=f"k_{axis}",
                          description=f"total dT_{axis} -> F_{axis} coefficient")
    fit_ts = _ts(fitted, None, des.ref, "m s-2", f"fit:a_{axis}", f"fitted TM acceleration along {axis}")
    return make_collection([effects, total, fit_ts], name=name or f"force_coefficients(a_{axis})")
