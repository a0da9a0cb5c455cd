"""Gauss–Legendre rules on rectangles and the point-pair view-factor kernel.

Shared by the quadrature-based parts of the view-factor code: the visible fraction of
obstructed pairs (:mod:`.obstructed`), the ratio-form vector view factors of perpendicular
pairs (:mod:`.vector`) and the shadow integrals of the face-grid blocks
(:mod:`.shadow_quadrature`).
"""

from __future__ import annotations

import numpy as np

from ..geometry import IN_PLANE_AXES as _IN_PLANE

__all__ = ["gauss_rectangle"]


def gauss_rectangle(lo: np.ndarray, hi: np.ndarray, ng: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre product points on flat axis-aligned rectangles.

    Parameters
    ----------
    lo, hi : ndarray, shape (N, 3)
        Corners, m; the normal axis is the one where ``lo == hi``.
    ng : int
        Points per in-plane axis.

    Returns
    -------
    points : ndarray, shape (N, ng², 3)
    weights : ndarray, shape (ng²,)
        Normalised weights (sum 1), i.e. averages over the rectangle.
    """
    x, w = np.polynomial.legendre.leggauss(ng)
    t = 0.5 * (x + 1.0)
    w = 0.5 * w
    tt = np.stack(np.meshgrid(t, t, indexing="ij"), axis=-1).reshape(-1, 2)
    ww = np.outer(w, w).ravel()
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    ext = hi - lo
    ax = np.argmin(np.abs(ext), axis=1)
    pts = np.repeat(lo[:, None, :], tt.shape[0], axis=1)
    for a in range(3):
        m = np.flatnonzero(ax == a)
        if m.size == 0:
            continue
        for rank, r in enumerate(_IN_PLANE[a]):
            pts[m, :, r] = lo[m, r][:, None] + ext[m, r][:, None] * tt[:, rank][None, :]
    return pts, ww


def _kernel(p: np.ndarray, q: np.ndarray, np_: np.ndarray, nq: np.ndarray):
    """cosθ_p cosθ_q / (π r²) for point arrays broadcasting to (..., 3); returns K, d, r."""
    d = q - p
    r2 = np.einsum("...i,...i->...", d, d)
    cp = np.einsum("...i,...i->...", d, np_)
    cq = -np.einsum("...i,...i->...", d, nq)
    k = np.where((cp > 0) & (cq > 0), cp * cq, 0.0) / (np.pi * np.maximum(r2, 1e-300) ** 2)
    return k, d, np.sqrt(r2)


def _area(lo, hi):
    ext = hi - lo
    ax = np.argmin(np.abs(ext), axis=1)
    ext = ext.copy()
    ext[np.arange(len(ax)), ax] = 1.0
    return np.prod(ext, axis=1)


def _gauss01(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w
