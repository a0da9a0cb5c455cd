"""Generic estimators of ltpda_py (issue 11): the public names in one place.

``lp.analysis.estimators.<name>`` is the path that exported scripts call. See
``docs/estimators.md`` for each estimator, its LTPDA counterpart, assumptions and how its
uncertainty is computed and tested.
"""

from ._estimate import correlation, evaluate
from .etfe import etfe
from .fdfit import fdfit, relative_errors, window_variance_factor
from .fisher import fisher, fisher_matrix
from .linlsq import linlsqsvd
from .mcmc import corner_plot, mcmc
from .noise_projection import noise_projection, noise_projection_v1
from .whiten import minimum_phase_taps, whiten1D, whitening_filter
from .xfit import xfit

__all__ = [
    "xfit", "linlsqsvd", "fdfit", "whiten1D", "whitening_filter", "noise_projection", "fisher", "mcmc",
    "evaluate", "correlation", "relative_errors", "window_variance_factor", "fisher_matrix", "minimum_phase_taps",
    "corner_plot", "etfe", "noise_projection_v1",
]
