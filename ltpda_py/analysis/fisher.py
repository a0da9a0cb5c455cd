"""Fisher information and Cramér-Rao bounds of an experiment design (LTPDA: the Fisher matrix
of ``ssm``/``mcmc`` experiment design, ``ao/fisher``-style).

For a model :math:`m(t; p)` measured with additive Gaussian noise the Fisher information is

* **white noise** (standard deviation :math:`\\sigma_i` per sample, time domain):
  :math:`F_{ab} = \\sum_i \\partial_a m_i\\, \\partial_b m_i / \\sigma_i^2`;
* **coloured stationary noise** with one-sided PSD :math:`S(f)` (frequency domain): with
  :math:`\\tilde m_a(f_k) = \\Delta t \\sum_n \\partial_a m(t_n) e^{-2\\pi i k n/N}`,
  :math:`T = N \\Delta t`,

  .. math::

      F_{ab} = \\sum_k \\frac{c_k}{T\\,S(f_k)}\\,
      \\mathrm{Re}\\big(\\overline{\\tilde m_a(f_k)}\\, \\tilde m_b(f_k)\\big),
      \\qquad c_k = 4 \\;(0 < f_k < f_s/2),\\; c_k = 2 \\;(f_k = 0, f_s/2),

  over the bins of the band ``[fmin, fmax]``; for white noise, :math:`S = 2\\sigma^2/f_s`, it
  equals the time-domain expression exactly (Parseval; tested). It treats the DFT bins as
  independent, which is exact for circular stationary noise and asymptotically right otherwise.

The Cramér-Rao bound is :math:`C \\succeq F^{-1}`: no unbiased estimator does better, and an
efficient one (least squares for white noise, a whitened fit for coloured noise) attains it.
The tests compare it with analytic cases (straight line; a sinusoid's amplitude,
:math:`\\sigma_A^2 = S(f_0)/T`) and with the scatter of :func:`~ltpda_py.analysis.xfit.xfit`
over many seeded realisations.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.constant import Constant
from ..core.errors import ShapeError, UnitError
from ..core.estimate import ParameterEstimate
from ..core.normalize import name_arg
from ..core.registry import operation
from ..core.series import FrequencySeries, Series, TimeSeries
from ..core.units import conversion_factor, parse_unit, unit_div, unit_mul, unit_str
from . import _estimate, _expression
from .xfit import fixed_arg, p0_arg, units_map_arg

__all__ = ["fisher", "fisher_matrix"]


def _fopt(value: Any) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
        raise ShapeError(f"fmin, fmax: expected a frequency >= 0 Hz or None, got {value!r}")
    return float(value)


def fisher_matrix(jac: np.ndarray, *, sigma: np.ndarray | None = None, psd: np.ndarray | None = None,
                  fs: float | None = None, band: np.ndarray | None = None) -> np.ndarray:
    """Fisher matrix from the model Jacobian ``jac`` (k, n) on plain arrays.

    Give ``sigma`` (n,) for white noise, or ``psd`` (n//2 + 1,) one-sided [y²/Hz] on the rfft
    grid with ``fs`` for coloured noise (``band``: boolean mask of the bins used).
    """
    if sigma is not None:
        jw = jac / sigma
        return jw @ jw.T
    n = jac.shape[1]
    dt = 1.0 / fs
    mt = dt * np.fft.rfft(jac, axis=1)
    c = np.full(mt.shape[1], 4.0)
    c[0] = 2.0
    if n % 2 == 0:
        c[-1] = 2.0
    w = c / (n * dt * psd)
    if band is not None:
        w = np.where(band, w, 0.0)
    return np.real(np.einsum("ak,k,bk->ab", np.conj(mt), w, mt))


def _noise_psd(noise: Any, f: np.ndarray, want: Any, band: np.ndarray) -> np.ndarray:
    if isinstance(noise, ParameterEstimate):
        g = _estimate.bound_model(noise)
        unit = parse_unit(noise.model["yunits"])
        s = np.real(g(noise.values, f))
    elif isinstance(noise, FrequencySeries):
        fn, sn = np.asarray(noise.f), np.asarray(noise.y)
        if sn.dtype.kind == "c" or not np.all(np.isfinite(sn)) or np.any(sn < 0):
            raise ShapeError(f"noise: PSD {noise.name!r} must be real, finite and >= 0")
        unit = noise.units
        pos = fn > 0
        if pos.sum() < 2:
            raise ShapeError("noise: a PSD table needs at least two positive frequencies")
        if not np.all(np.diff(fn) > 0):
            raise ShapeError(f"noise: the frequencies of PSD {noise.name!r} must be strictly increasing")
        lo, hi = float(fn[pos][0]), float(fn[-1])
        slack = 1e-9 * hi  # rounding of frequency grids computed in different ways
        outside = band & (f > 0) & ((f < lo - slack) | (f > hi + slack))
        if outside.any():
            bad = f[outside]
            raise ShapeError(f"noise: PSD {noise.name!r} is tabulated on {lo:g}..{hi:g} Hz, but the band has DFT "
                             f"frequencies from {bad.min():g} to {bad.max():g} Hz outside it; the table is not "
                             "extrapolated (restrict the band with fmin/fmax, or give the PSD there)")
        s = np.full(f.size, np.nan)
        inside = f > 0
        with np.errstate(divide="ignore"):
            s[inside] = np.exp(np.interp(np.log(f[inside]), np.log(fn[pos]), np.log(sn[pos])))
        if fn[0] == 0:
            s[~inside] = sn[0]
    else:
        raise TypeError(f"noise: expected a FrequencySeries PSD or a PSD-model ParameterEstimate, "
                        f"got {type(noise).__name__}")
    try:
        factor = conversion_factor(unit, want)
    except UnitError:
        raise UnitError(f"noise: the PSD is in [{unit_str(unit) or '1'}], the design needs "
                        f"[{unit_str(want) or '1'}]") from None
    s = s * factor
    if not np.all(np.isfinite(s[band])) or np.any(s[band] <= 0):
        raise ShapeError("noise: the PSD must be positive and finite at every frequency of the band "
                         "(exclude 0 Hz with fmin for a 1/f model)")
    return s


@operation("analysis.fisher", 1, public_path="lp.analysis.estimators.fisher",
           normalize={"params": p0_arg, "units": units_map_arg, "fixed": fixed_arg, "fmin": _fopt, "fmax": _fopt,
                      "name": name_arg})
def fisher(design: Series, model: str, params: dict[str, float], units: dict[str, str] | None = None,
           fixed: dict[str, float] | None = None, sigma: Any = None, noise: Any = None, fmin: float | None = None,
           fmax: float | None = None, name: str = "") -> ParameterEstimate:
    """Fisher information and Cramér-Rao bound of measuring ``model`` on ``design`` (LTPDA:
    the Fisher matrix of experiment design, ``ao/fisher`` / ``ssm`` optimal design).

    Parameters
    ----------
    design : TimeSeries or XYData
        The sampling of the experiment and the unit of the measured quantity [y]; its values
        are not used, its ``dy`` (if any) is the white-noise level when neither ``sigma`` nor
        ``noise`` is given.
    model : str
        Expression of the expected signal (see :func:`~ltpda_py.analysis.xfit.xfit`) in [y].
    params : dict
        Parameter values at which the information is computed (the design point).
    units, fixed
        As :func:`~ltpda_py.analysis.xfit.xfit`.
    sigma : float or Constant, optional
        White-noise standard deviation per sample in [y] (a Constant is converted).
    noise : FrequencySeries or ParameterEstimate, optional
        Coloured noise: a one-sided PSD in [y]²/Hz (interpolated log-log onto the DFT grid; the
        band must lie within its frequencies, it is not extrapolated) or a PSD model from
        :func:`~ltpda_py.analysis.fdfit.fdfit`; needs a TimeSeries design.
    fmin, fmax : float, optional
        Band of the coloured-noise information, Hz.
    name : str
        Result name (default ``fisher(<design name>)``).

    Returns
    -------
    ParameterEstimate
        ``values`` = the design point, ``cov`` = the Cramér-Rao bound :math:`F^{-1}`,
        ``chi2`` None, ``dof`` = n - k; ``model["fisher"]`` holds :math:`F`.
    """
    if not isinstance(design, Series):
        raise TypeError(f"design: expected a TimeSeries or XYData, got {type(design).__name__}")
    x, xu, var = _estimate.axis_of(design, "design")
    if isinstance(design, FrequencySeries):
        raise TypeError("design: expected a TimeSeries or XYData (the sampling of a measurement)")
    if sigma is not None and noise is not None:
        raise ShapeError("sigma, noise: give one noise description, not both")
    expr = _expression.parse(model, var)
    pu = _expression.check_units(expr, units or {}, xu, design.units)
    fixed = fixed or {}
    missing = [p for p in expr.params if p not in params and p not in fixed]
    extra = sorted((set(params) | set(fixed)) - set(expr.params))
    if missing or extra:
        raise ShapeError(f"params: the model has parameters {list(expr.params)}; missing {missing}, unknown {extra}")
    free = tuple(p for p in expr.params if p not in fixed)
    p0 = np.array([params[p] for p in free])
    g = expr.bind(free, fixed)
    value, jac = g(p0, x, True)
    if np.iscomplexobj(value) or not np.all(np.isfinite(jac)):
        raise ShapeError("model: the signal model must be real and differentiable at the design point")
    jac = np.real(jac)
    n = x.size
    if noise is None:
        if sigma is None:
            if design.dy is None:
                raise ShapeError("sigma: give the white-noise level (sigma), a coloured noise PSD (noise), or a "
                                 "design with dy")
            sig = np.asarray(design.dy, dtype=np.float64)
        elif isinstance(sigma, Constant):
            sig = np.full(n, float(sigma) * conversion_factor(sigma.units, design.units))
        else:
            if isinstance(sigma, bool) or not isinstance(sigma, (int, float)):
                raise ShapeError(f"sigma: expected a number or a Constant in [{unit_str(design.units)}], "
                                 f"got {sigma!r}")
            sig = np.full(n, float(sigma))
        if not np.all(np.isfinite(sig)) or np.any(sig <= 0):
            raise ShapeError("sigma: the white-noise level must be finite and > 0")
        fm = fisher_matrix(jac, sigma=sig)
        kind = "white"
    else:
        if not isinstance(design, TimeSeries):
            raise TypeError("design: coloured-noise information needs an evenly sampled TimeSeries design")
        f = np.fft.rfftfreq(n, 1.0 / design.fs)
        band = np.ones(f.size, dtype=bool)
        if fmin is not None:
            band &= f >= fmin
        if fmax is not None:
            band &= f <= fmax
        if not band.any():
            raise ShapeError(f"fmin, fmax: no DFT frequency of the design lies in [{fmin}, {fmax}] Hz")
        want = unit_div(unit_mul(design.units, design.units), parse_unit("Hz"))
        s = _noise_psd(noise, f, want, band)
        fm = fisher_matrix(jac, psd=np.where(band, s, 1.0), fs=design.fs, band=band)
        kind = "coloured"
    cov, diag = _estimate.covariance(_sqrt_factor(fm), free)
    meta = _estimate.expr_model(expr, var, xu, design.units, "fisher", noise=kind, fmin=fmin, fmax=fmax,
                                fixed=dict(fixed), condition=diag["condition"],
                                fisher=[[float(v) for v in row] for row in fm])
    return _estimate.finish(p0, cov, free, [pu[p] for p in free], chi2=None, dof=n - len(free), model=meta,
                            name=name or f"fisher({design.name})")


def _sqrt_factor(fm: np.ndarray) -> np.ndarray:
    """A matrix ``R`` with ``Rᵀ R = F`` (so :func:`_estimate.covariance` inverts F by SVD)."""
    lam, vec = np.linalg.eigh(0.5 * (fm + fm.T))
    lam = np.maximum(lam, 0.0)
    return (vec * np.sqrt(lam)).T
