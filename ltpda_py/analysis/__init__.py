"""Estimation: from data back to models (issue 11; docs/analysis.md, docs/estimators.md).

* Generic estimators (:mod:`.estimators`): ``xfit``, ``linlsqsvd``, ``fdfit``, ``whiten1D``,
  ``noise_projection``, ``fisher``, ``mcmc``.
* The thermal-experiment loop: :func:`tdfit` (time-domain fit of a model family, with
  whitened residuals), :func:`predict` (propagated uncertainty of model outputs) and
  :func:`force_coefficients` (the LPF force coefficients from the TM acceleration).

Each is a registered operation returning a :class:`~ltpda_py.ParameterEstimate` (or a
Collection), replayable from its file.
"""

from . import (
    estimators,
    likelihoods,  # noqa: F401 - registers the tdfit and force_coefficients likelihoods for mcmc
)
from .estimators import *  # noqa: F403 - the estimators are the package's API
from .forces import force_coefficients, lsq_svd
from .tdfit import predict, tdfit

__all__ = ["estimators", *estimators.__all__, "force_coefficients", "lsq_svd", "predict", "tdfit"]
