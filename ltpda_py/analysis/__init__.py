"""Estimation on analysis objects: time-domain fits of model families, prediction with
propagated uncertainty, and the LPF force coefficients.

Registered operations (``lp.analysis.<name>``): :func:`tdfit`, :func:`predict`,
:func:`force_coefficients`. Numerics: :mod:`.tdfit` (modal simulation, whitening,
covariance from the Jacobian), :mod:`.forces` (linear least squares by SVD).
"""

from .forces import force_coefficients, lsq_svd
from .tdfit import correlation, predict, tdfit

__all__ = ["correlation", "force_coefficients", "lsq_svd", "predict", "tdfit"]
