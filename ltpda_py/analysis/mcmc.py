"""MCMC posterior sampling of any fit of this package, with emcee (LTPDA ``ao/mcmc``,
``ssm/mcmc``).

1. The likelihood is rebuilt from the fit's ``model`` dict and the data it was fitted to, by
   the builder its estimator registered in :data:`ltpda_py.analysis._estimate.LIKELIHOODS`:
   Gaussian :math:`-\\chi^2/2` for xfit, linlsqsvd/lscov and transfer-function fdfit; the
   Whittle (Gamma) likelihood for a model-weighted PSD fdfit. The data are converted to the
   units the fit was made in (a unit that does not convert is refused), must be on one axis,
   and must reproduce the fit's χ² at its values: other data are refused, never sampled as if
   they were the fit's. The prior is flat, restricted to the box ``bounds`` when given
   (:math:`-\\infty` outside).
2. The walkers start around the best fit, drawn from ``N(best, spread² C)`` with the fit's
   covariance ``C`` (so the ensemble starts at the posterior's scale and shape), and
   are advanced by :class:`emcee.EnsembleSampler` (affine-invariant stretch move; the
   likelihood is evaluated for all walkers of a step at once, ``vectorize=True``). All random
   numbers come from ``seed`` (recorded; drawn from OS entropy and recorded when None): a
   PCG64 stream for the start, an MT19937 ``RandomState`` for emcee's own draws. The sampler
   runs serially, so a replay is bit-exact.
3. After discarding ``burn`` steps and thinning by ``thin``, the posterior mean and sample
   covariance form a :class:`~ltpda_py.ParameterEstimate`; its ``model`` keeps the fit's model
   (so :func:`~ltpda_py.analysis._estimate.evaluate` works on it) plus the diagnostics: the
   seed, walkers, steps, burn-in, thinning, mean and per-walker acceptance fractions, the
   integrated autocorrelation time of each parameter (emcee's estimator) with the number of
   effective samples, whether the chain is longer than 50 autocorrelation times (emcee's
   reliability rule), and the 16/50/84 % quantiles.
4. The full chains (steps × walkers, one :class:`~ltpda_py.Constant` per parameter, in the
   parameter's unit) and the log-posterior are returned beside the estimate;
   :func:`corner_plot` draws them.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.ao import frozen
from ..core.collection import Collection, make_collection
from ..core.constant import Constant
from ..core.errors import ShapeError
from ..core.estimate import ParameterEstimate
from ..core.normalize import name_arg, positive_float, seed_arg
from ..core.registry import operation
from ..core.units import DIMENSIONLESS
from . import _estimate
from .xfit import bounds_arg

__all__ = ["mcmc", "corner_plot"]


def _int_arg(argument: str, lo: int, hi: int):
    def check(value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
            raise ShapeError(f"{argument}: expected an int in {lo}..{hi}, got {value!r}")
        return int(value)

    return check


def _opt_int(argument: str, lo: int, hi: int):
    inner = _int_arg(argument, lo, hi)
    return lambda v: None if v is None else inner(v)


def _data_list(value: Any) -> list[Any]:
    if isinstance(value, (list, tuple)):
        return list(value)
    return [value]


@operation("analysis.mcmc", 1, public_path="lp.analysis.estimators.mcmc", multi_output=True,
           normalize={"nwalkers": _int_arg("nwalkers", 2, 4096), "nsteps": _int_arg("nsteps", 10, 10**7),
                      "burn": _opt_int("burn", 0, 10**7), "thin": _int_arg("thin", 1, 10**6), "seed": seed_arg,
                      "bounds": bounds_arg, "spread": positive_float("spread"), "name": name_arg})
def mcmc(fit: ParameterEstimate, data: Any, nwalkers: int = 32, nsteps: int = 2000, burn: int | None = None,
         thin: int = 1, seed: int | None = None, bounds: dict[str, list[float | None]] | None = None,
         spread: float = 1.0, name: str = "") -> Collection:
    """Sample the posterior of a fit with emcee (LTPDA ``ao/mcmc``).

    Parameters
    ----------
    fit : ParameterEstimate
        A fit made by :func:`~ltpda_py.analysis.xfit.xfit`, :func:`~ltpda_py.analysis.fdfit.fdfit`,
        :func:`~ltpda_py.analysis.linlsq.linlsqsvd` or :func:`ltpda_py.dsp.fit.lscov` (its
        values and errors place the walkers).
    data : series or list of series
        What the fit was made from: the data series (xfit, fdfit), or ``[y, *regressors]``
        (linear fits); in any units convertible to the fit's.
    nwalkers : int
        Number of walkers (at least twice the number of parameters).
    nsteps : int
        Steps per walker.
    burn : int, optional
        Steps discarded at the start (default ``nsteps // 4``).
    thin : int
        Keep every ``thin``-th step after the burn-in.
    seed : int, optional
        Seed of every random number (None: drawn and recorded).
    bounds : dict, optional
        ``{name: [lower, upper]}``: uniform prior box (default flat, unbounded).
    spread : float
        Scale of the walkers' start distribution ``N(best, spread² C)``.
    name : str
        Collection name (default ``mcmc(<fit name>)``).

    Returns
    -------
    Collection
        ``posterior`` (ParameterEstimate: posterior mean and covariance; ``chi2`` is
        :math:`-2 \\ln L` at the best sample for Gaussian likelihoods, None for the Whittle
        likelihood; diagnostics in ``model``), ``chain:<parameter>`` (Constant, steps × walkers,
        in the parameter's unit) and ``log_prob`` (Constant, steps × walkers).

    Raises
    ------
    ShapeError
        A fit kind without a likelihood (e.g. a Fisher bound), data that do not match it, too
        few walkers, a burn-in longer than the chain, start values outside the bounds.
    """
    import emcee

    if not isinstance(fit, ParameterEstimate):
        raise TypeError(f"fit: expected a ParameterEstimate, got {type(fit).__name__}")
    kind = fit.model.get("kind")
    builder = _estimate.LIKELIHOODS.get(kind)
    if builder is None:
        raise ShapeError(f"fit: no likelihood is known for a fit of kind {kind!r} (known: "
                         f"{sorted(_estimate.LIKELIHOODS)})")
    loglike = builder(fit, _data_list(data))
    names, k = list(fit.names), len(fit.names)
    if nwalkers < 2 * k:
        raise ShapeError(f"nwalkers: emcee needs at least 2 x {k} = {2 * k} walkers for {k} parameters")
    burn = nsteps // 4 if burn is None else burn
    if burn >= nsteps:
        raise ShapeError(f"burn: {burn} steps leave nothing of a {nsteps}-step chain")
    bounds = bounds or {}
    unknown = sorted(set(bounds) - set(names))
    if unknown:
        raise ShapeError(f"bounds: no parameter {unknown}; parameters: {names}")
    lo = np.array([-np.inf if bounds.get(p, [None])[0] is None else bounds[p][0] for p in names])
    hi = np.array([np.inf if bounds.get(p, [None, None])[1] is None else bounds[p][1] for p in names])
    best = np.asarray(fit.values, dtype=np.float64)
    if not np.all((best > lo) & (best < hi)):
        raise ShapeError("bounds: the fit's values lie outside the prior box")

    def log_prob(p: np.ndarray) -> np.ndarray:
        p = np.atleast_2d(p)
        inside = np.all((p > lo) & (p < hi), axis=1)
        with np.errstate(all="ignore"):
            v = np.asarray(loglike(p), dtype=np.float64)
        return np.where(inside & np.isfinite(v), v, -np.inf)

    if not np.isfinite(log_prob(best)[0]):
        raise ShapeError("fit: the likelihood is not finite at the fit's values (do the data match the fit?)")
    seeds = np.random.SeedSequence(seed).spawn(2)
    start_rng = np.random.Generator(np.random.PCG64(seeds[0]))
    p0 = best + spread * start_rng.standard_normal((nwalkers, k)) @ _start_factor(fit).T
    p0 = np.clip(p0, np.nextafter(lo, hi), np.nextafter(hi, lo))
    sampler = emcee.EnsembleSampler(nwalkers, k, log_prob, vectorize=True)
    sampler.random_state = np.random.RandomState(np.random.MT19937(seeds[1])).get_state()
    sampler.run_mcmc(p0, nsteps, progress=False)
    chain = sampler.get_chain()  # (nsteps, nwalkers, k)
    lp_all = sampler.get_log_prob()
    flat = chain[burn::thin].reshape(-1, k)
    mean = flat.mean(axis=0)
    cov = np.atleast_2d(np.cov(flat, rowvar=False))
    tau = sampler.get_autocorr_time(discard=burn, quiet=True, tol=0)
    kept = nsteps - burn
    reliable = bool(np.all(np.isfinite(tau)) and kept > 50 * np.max(tau))
    acc = sampler.acceptance_fraction
    ibest = np.unravel_index(np.argmax(lp_all), lp_all.shape)
    q = np.percentile(flat, [16.0, 50.0, 84.0], axis=0)
    model = dict(fit.model)
    model.pop("correlation", None)
    model.update({"sampler": "emcee", "emcee_version": emcee.__version__, "seed": str(seed), "nwalkers": nwalkers,
                  "nsteps": nsteps, "burn": burn, "thin": thin, "spread": spread,
                  "acceptance_fraction": float(np.mean(acc)), "acceptance_per_walker": [float(a) for a in acc],
                  "autocorr_time": [float(t) if np.isfinite(t) else None for t in tau],
                  "n_effective": [float(nwalkers * kept / t) if np.isfinite(t) and t > 0 else None for t in tau],
                  "autocorr_reliable": reliable, "best_sample": [float(v) for v in chain[ibest]],
                  "quantiles_16_50_84": [[float(v) for v in row] for row in q]})
    whittle = kind == "fdfit" and fit.model.get("weights") == "model"
    chi2 = None if whittle else float(-2.0 * lp_all[ibest])
    post = _estimate.finish(mean, cov, names, list(fit.units), chi2=chi2, dof=fit.dof, model=model,
                            name="posterior")
    members: dict[str, Any] = {"posterior": post}
    for j, (pname, unit) in enumerate(zip(names, fit.units)):
        members[f"chain:{pname}"] = Constant._make(value=frozen(np.ascontiguousarray(chain[:, :, j])), dy=None,
                                                   units=unit, name=f"chain:{pname}",
                                                   description=f"emcee chain of {pname} (steps x walkers)")
    members["log_prob"] = Constant._make(value=frozen(np.ascontiguousarray(lp_all)), dy=None, units=DIMENSIONLESS,
                                         name="log_prob", description="log posterior (steps x walkers)")
    return make_collection(members, name=name or f"mcmc({fit.name})")


def _start_factor(fit: ParameterEstimate) -> np.ndarray:
    """``L`` with ``L Lᵀ`` = the fit's covariance (Cholesky; the diagonal where it is singular)."""
    cov = np.asarray(fit.cov, dtype=np.float64)
    try:
        return np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        err = np.sqrt(np.maximum(np.diag(cov), 0.0))
        return np.diag(np.where(err > 0, err, np.maximum(np.abs(fit.values), 1.0) * 1e-6))


def corner_plot(result: Collection, truths: dict[str, float] | None = None, bins: int = 30) -> Any:
    """Corner plot (1-D and 2-D marginal histograms) of an :func:`mcmc` result (matplotlib).

    Parameters
    ----------
    result : Collection
        The output of :func:`mcmc` (burn-in and thinning are those recorded in it).
    truths : dict, optional
        Values to mark (e.g. injected parameters).
    bins : int
        Histogram bins.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    if not isinstance(result, Collection) or "posterior" not in result:
        raise TypeError("result: expected the Collection returned by mcmc()")
    post = result["posterior"]
    names = list(post.names)
    burn, thin = post.model["burn"], post.model["thin"]
    samples = np.column_stack([np.asarray(result[f"chain:{p}"].value)[burn::thin].ravel() for p in names])
    k = len(names)
    fig, axes = plt.subplots(k, k, figsize=(2.2 * k + 1, 2.2 * k + 1), squeeze=False)
    for i in range(k):
        for j in range(k):
            ax = axes[i, j]
            if j > i:
                ax.set_visible(False)
                continue
            if i == j:
                ax.hist(samples[:, i], bins=bins, histtype="step", color="k")
                lo, mid, hi = np.percentile(samples[:, i], [16, 50, 84])
                for v in (lo, mid, hi):
                    ax.axvline(v, color="k", ls="--", lw=0.8)
                ax.set_title(f"{names[i]} = {mid:.4g} (+{hi - mid:.2g}/-{mid - lo:.2g})", fontsize=8)
            else:
                ax.hist2d(samples[:, j], samples[:, i], bins=bins, cmap="Greys")
            if truths and names[j] in truths:
                ax.axvline(truths[names[j]], color="tab:blue")
            if truths and i != j and names[i] in truths:
                ax.axhline(truths[names[i]], color="tab:blue")
            if i == k - 1:
                ax.set_xlabel(f"{names[j]} [{post.units[j]}]")
            if j == 0 and i > 0:
                ax.set_ylabel(f"{names[i]} [{post.units[i]}]")
    fig.tight_layout()
    return fig
