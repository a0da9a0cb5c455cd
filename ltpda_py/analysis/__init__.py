"""Estimation: from data back to models (issue 11).

Generic estimators (:mod:`.estimators`): ``xfit``, ``linlsqsvd``, ``fdfit``, ``whiten1D``,
``noise_projection``, ``fisher``, ``mcmc``; each a registered operation returning a
:class:`~ltpda_py.ParameterEstimate` (or a Collection), replayable from its file.
"""

from . import estimators
from .estimators import *  # noqa: F403 - the estimators are the package's API

__all__ = ["estimators", *estimators.__all__]
