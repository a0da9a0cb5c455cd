"""Standard errors of averaged-periodogram spectra (Welch and LPSD) for Gaussian noise.

An averaged periodogram :math:`\\hat S = K^{-1}\\sum_{a=1}^{K} |X_a|^2` of :math:`K` segments
with DFTs :math:`X_a = \\sum_n c_n x_{s_a+n}` (:math:`c_n`: window times phase, after the
detrending projection) has, for Gaussian noise whose spectrum is flat over the window's
bandwidth, the exact relative variance (Isserlis' theorem)

.. math::

    \\frac{\\operatorname{Var}\\hat S}{(\\operatorname{E}\\hat S)^2}
    = \\frac{1}{K^2} \\sum_{a,b} \\frac{|A(s_b - s_a)|^2 + |B(s_b - s_a)|^2}{A(0)^2},
    \\qquad A(d) = \\sum_n c_{n+d}\\,\\bar c_n, \\quad B(d) = \\sum_n c_{n+d}\\, c_n .

:math:`A` is the overlap correlation of two segments (Welch 1967; Percival & Walden 1993,
eq. 292b): overlapping segments are not independent, so the effective number of averages
:math:`K_{eff} = 1/\\text{(relative variance)}` is below :math:`K`. :math:`B`, the
pseudo-covariance, matters only near DC and Nyquist, where a real series' periodogram is
:math:`\\chi^2_1` rather than :math:`\\chi^2_2` (at DC without detrending the variance doubles).

The quoted standard error is :math:`\\hat S\\sqrt{\\text{relative variance}}`, and
:math:`2K_{eff}` is the number of degrees of freedom of the :math:`\\chi^2` confidence
intervals (LTPDA ``ao/psdconf``, whose ``sm`` sum is the :math:`A` term here).

Welch: the window is the same for every bin, the segments are equally spaced (step
:math:`D`), and the detrending projection is neglected — exact without detrending
(``detrend_order=-1``), and to well under 1 % above the first few bins with it (the bins that
LTPDA's 'Drop Window Samples' removes for a BH92 window). LPSD: the exact kernel rows of each
frequency are used, detrending included, with the plan's (irregular) segment starts.
"""

from __future__ import annotations

import numpy as np
import scipy.fft as sp_fft

__all__ = ["welch_relvar", "lpsd_relvar"]


def welch_relvar(win: np.ndarray, nfft: int, noverlap: int, navs: int) -> np.ndarray:
    """Relative variance of a mean-averaged Welch PSD at the ``nfft // 2 + 1`` one-sided bins.

    Parameters
    ----------
    win : numpy.ndarray
        Window samples (length ``nfft``).
    nfft, noverlap : int
        Segment length and overlap in samples.
    navs : int
        Number of averaged segments ``K``.

    Returns
    -------
    numpy.ndarray
        :math:`\\operatorname{Var}\\hat S_k / S_k^2`; ``1 / K`` for independent segments away
        from DC and Nyquist.
    """
    w = np.asarray(win, dtype=np.float64)
    step = nfft - noverlap
    nbin = nfft // 2 + 1
    k2 = (2 * np.arange(nbin)) % nfft  # B(d) is the window-product spectrum at bin 2k
    r0 = float(np.dot(w, w))
    total = np.zeros(nbin)
    m = 0
    while m < navs and m * step < nfft:
        d = m * step
        g = w[d:] * w[: nfft - d]
        a = float(np.sum(g))
        b = np.abs(sp_fft.fft(g, nfft)[k2])
        weight = float(navs) if m == 0 else 2.0 * (navs - m)  # ordered pairs (a, b) at lag m
        total += weight * (a * a + b * b)
        m += 1
    return total / (r0 * r0 * navs * navs)


def lpsd_relvar(cols: np.ndarray, starts: np.ndarray) -> float:
    """Relative variance of one LPSD frequency from its kernel rows and segment starts.

    Parameters
    ----------
    cols : numpy.ndarray
        (2, L) kernel rows: detrend-projected ``w cos θ_n`` and ``w sin θ_n``
        (:func:`ltpda_py.dsp._lpsd_kernel._columns`); the segment DFT is
        ``X = cols[0] · x - i cols[1] · x``.
    starts : numpy.ndarray
        Segment start indices (increasing).

    Returns
    -------
    float
        :math:`\\operatorname{Var}\\hat S / S^2` for Gaussian noise flat over the bin.
    """
    # X = Σ (u_n - i v_n) x_n: the products c_{n+d} c̄_n and c_{n+d} c_n from four real dot
    # products (single-threaded einsum, no temporaries), for every distinct segment offset d.
    u_, v_ = cols[0], cols[1]
    length = u_.size
    k = starts.size

    def dots(d: int) -> tuple[float, float]:
        u1, v1, u0, v0 = u_[d:], v_[d:], u_[: length - d], v_[: length - d]
        uu, vv = np.einsum("j,j->", u1, u0), np.einsum("j,j->", v1, v0)
        uv, vu = np.einsum("j,j->", u1, v0), np.einsum("j,j->", v1, u0)
        return float((uu + vv) ** 2 + (uv - vu) ** 2), float((uu - vv) ** 2 + (uv + vu) ** 2)

    a_sq, b_sq = dots(0)
    a0 = float(np.sqrt(a_sq))
    total = k * (a_sq + b_sq)
    if k > 1:
        steps = np.diff(starts)
        smin, smax = int(steps.min()), int(steps.max())
        for q in range(1, k):
            lo, hi = q * smin, q * smax  # every lag-q offset lies in [lo, hi]
            if lo >= length:
                break
            if lo == hi:  # equally spaced starts: K - q pairs at one offset
                a2, b2 = dots(lo)
                total += 2 * (k - q) * (a2 + b2)
                continue
            d = starts[q:] - starts[:-q]
            if hi >= length:
                d = d[d < length]
            counts = np.bincount(d - lo)
            for off in np.flatnonzero(counts).tolist():
                a2, b2 = dots(lo + off)
                total += 2 * int(counts[off]) * (a2 + b2)
    return float(total / (a0 * a0 * k * k))
