"""Checks of uncertainty claims by pulls: ``(estimate - truth) / sigma`` over seeded realisations.

If the quoted ``sigma`` is right and the estimator unbiased, the pulls of ``N`` independent
realisations are a sample of a unit normal. :func:`check_pulls` tests that with stated
statistical tolerances: the mean within ``z`` standard errors (``1/sqrt(N)``) of 0, the
standard deviation within ``z`` standard errors (``1/sqrt(2(N-1))``) of 1, and a
Kolmogorov-Smirnov test against N(0, 1) at significance ``alpha``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["pull_summary", "check_pulls"]


def pull_summary(pulls: Any) -> dict[str, float]:
    """Mean, standard deviation and KS p-value (against N(0, 1)) of pulls, per column."""
    from scipy import stats

    p = np.asarray(pulls, dtype=np.float64)
    if p.ndim == 1:
        p = p[:, None]
    return {"n": p.shape[0], "mean": p.mean(axis=0), "std": p.std(axis=0, ddof=1),
            "ks_p": np.array([stats.kstest(col, "norm").pvalue for col in p.T])}


def check_pulls(pulls: Any, *, z: float = 4.0, alpha: float = 1e-3, label: str = "") -> dict[str, Any]:
    """Assert that pulls (shape (N,) or (N, k)) are consistent with a unit normal.

    Raises
    ------
    AssertionError
        With the offending statistic, its tolerance and the column.
    """
    s = pull_summary(pulls)
    n = s["n"]
    tol_mean = z / np.sqrt(n)
    tol_std = z / np.sqrt(2.0 * (n - 1))
    for j, (m, sd, ks) in enumerate(zip(s["mean"], s["std"], s["ks_p"])):
        where = f"{label}[{j}]"
        assert abs(m) < tol_mean, f"{where}: pull mean {m:.3f} outside ±{tol_mean:.3f} (N={n})"
        assert abs(sd - 1.0) < tol_std, f"{where}: pull std {sd:.3f} outside 1±{tol_std:.3f} (N={n})"
        assert ks > alpha, f"{where}: KS p-value {ks:.2g} < {alpha} (N={n})"
    return s
