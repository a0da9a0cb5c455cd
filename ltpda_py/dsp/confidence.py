"""Confidence intervals of power spectral density estimates (LTPDA ``ao/psdconf``).

An averaged periodogram of Gaussian noise is distributed as :math:`S\\,\\chi^2_\\nu/\\nu` with
:math:`\\nu = 2 K_{eff}` degrees of freedom, :math:`K_{eff}` the number of averages corrected
for the segments' overlap (Welch 1967; Percival & Walden 1993, §6.17). Given an estimate
:math:`\\hat S`, the two-sided confidence interval of level :math:`c` is

.. math::

    \\frac{\\nu \\hat S}{\\chi^2_{\\nu}(1 - \\alpha/2)} \\le S \\le
    \\frac{\\nu \\hat S}{\\chi^2_{\\nu}(\\alpha/2)}, \\qquad \\alpha = 1 - c,

and the expected variance of the estimate is :math:`2\\hat S^2/\\nu`. The degrees of freedom
come from the estimate's own standard error (``dy`` of :func:`~ltpda_py.dsp.spectral.psd` /
:func:`~ltpda_py.dsp.spectral.lpsd`, :mod:`ltpda_py.dsp._uncertainty`):
:math:`\\nu = 2 (\\hat S/\\sigma_{\\hat S})^2`. LTPDA computes the same :math:`\\nu` from its
``sm`` overlap sum and rounds it to an integer; here it is kept exact (the :math:`\\chi^2`
quantiles are defined for any :math:`\\nu > 0`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import stats

from ..core.ao import frozen
from ..core.collection import make_collection
from ..core.errors import ShapeError
from ..core.registry import operation
from ..core.series import FrequencySeries
from ..core.units import DIMENSIONLESS, unit_pow

__all__ = ["psdconf"]

_PSD_OPS = ("dsp.psd", "dsp.lpsd")


def _conf_arg(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ShapeError(f"conf: expected a confidence level in (0, 1), e.g. 0.95, got {value!r}")
    c = float(value)
    if not 0.0 < c < 1.0:
        raise ShapeError(f"conf: expected a confidence level in (0, 1) (LTPDA's percent / 100), got {value!r}")
    return c


@operation("dsp.psdconf", 1, multi_output=True, normalize={"conf": _conf_arg})
def psdconf(p: FrequencySeries, conf: float = 0.95) -> Any:
    """Confidence interval and expected variance of a PSD estimate (LTPDA ``ao/psdconf``).

    Parameters
    ----------
    p : FrequencySeries
        A power spectral density (or power spectrum) made by ``psd`` or ``lpsd`` with mean
        averaging, carrying its standard error ``dy``.
    conf : float, default 0.95
        Confidence level in (0, 1) (LTPDA's ``conf`` in percent, divided by 100).

    Returns
    -------
    Collection
        ``lower`` and ``upper`` (the interval, units of ``p``), ``var`` (expected variance,
        units of ``p`` squared) and ``dof`` (dimensionless degrees of freedom ``2 K_eff``).

    Raises
    ------
    ShapeError
        If ``p`` has no ``dy``, is complex, or was not made by psd/lpsd (an ASD's relative
        error is half a PSD's, so it would give four times the degrees of freedom).
    """
    if not isinstance(p, FrequencySeries):
        raise TypeError(f"p: expected a FrequencySeries, got {type(p).__name__}")
    op = p.history.node.op if p.history is not None else None
    if op not in _PSD_OPS:
        raise ShapeError(f"p: psdconf needs a spectrum made by psd or lpsd (mean average), got one made by {op!r}; "
                         "for an ASD, compute the PSD's interval and take square roots")
    if p.dy is None:
        raise ShapeError(f"p: {p.name!r} has no standard error dy (median-averaged spectra have none)")
    if p.y.dtype.kind == "c" or np.any(p.y < 0):
        raise ShapeError(f"p: {p.name!r} must be a real, non-negative power spectrum")
    y = np.asarray(p.y, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        dof = np.where(p.dy > 0, 2.0 * (y / p.dy) ** 2, np.inf)
    alpha = 1.0 - conf
    finite = np.isfinite(dof) & (dof > 0)
    lo = np.array(y, copy=True)
    hi = np.array(y, copy=True)
    lo[finite] = y[finite] * dof[finite] / stats.chi2.ppf(1.0 - alpha / 2.0, dof[finite])
    hi[finite] = y[finite] * dof[finite] / stats.chi2.ppf(alpha / 2.0, dof[finite])
    var = np.where(finite, 2.0 * y**2 / np.where(finite, dof, 1.0), 0.0)

    def series(values: np.ndarray, units: Any, name: str) -> FrequencySeries:
        return p._replace(y=frozen(np.ascontiguousarray(values)), dy=None, units=units, name=name)


    members = [series(lo, p.units, "lower"), series(hi, p.units, "upper"),
               series(var, unit_pow(p.units, 2), "var"), series(dof, DIMENSIONLESS, "dof")]
    return make_collection(members, name=f"psdconf({p.name})")
